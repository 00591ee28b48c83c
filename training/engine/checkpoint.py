"""Checkpoints: ``{"format", "model", "optimizer", "scheduler", "step", "config"}`` with the
config as plain data, written atomically (temp file, fsync, rename), read with
``torch.load(weights_only=True)``. :func:`load_model` rebuilds a trained model from one."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from training.config import TrainingConfig
from training.model.hamst3r import HAMSt3R, build_model, get_config

CHECKPOINT_FORMAT = "hamtrain-checkpoint/2"
CHECKPOINT_NAME = "checkpoint.pt"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message names the file."""


def save_checkpoint(path: str | Path, *, model: torch.nn.Module, optimizer: torch.optim.Optimizer | None,
                    scheduler: Any | None, step: int, config: TrainingConfig | dict[str, Any],
                    extra: dict[str, Any] | None = None) -> None:
    """Write a checkpoint atomically: ``<path>.tmp``, fsync, ``os.replace``. ``config``: a
    :class:`~training.config.TrainingConfig` (stored as its plain data) or plain data already
    (e.g. :func:`~training.engine.trainer.checkpoint_config`'s, with ``model.resolved``)."""
    path = Path(path)
    if isinstance(config, TrainingConfig):
        config = config.to_dict()
    tmp = path.with_name(path.name + ".tmp")
    state = {"format": CHECKPOINT_FORMAT, "model": model.state_dict(),
             "optimizer": optimizer.state_dict() if optimizer is not None else {},
             "scheduler": scheduler.state_dict() if scheduler is not None else {},
             "step": int(step), "config": config, "extra": extra or {}}
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read and check a checkpoint (``weights_only=True``); :class:`CheckpointError` naming the
    file (and the field) when it is missing, unreadable, not ours or a field has the wrong type."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for bad bytes / unsafe pickles
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from exc
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        got = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint (format {got!r})")
    missing = [k for k in ("model", "optimizer", "scheduler", "step", "config") if k not in state]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {', '.join(missing)}")
    for key in ("model", "optimizer", "scheduler", "config", "extra"):
        if key in state and not isinstance(state[key], dict):
            raise CheckpointError(f"{path}: field {key!r} is a {type(state[key]).__name__}, expected a dict")
    step = state["step"]
    if isinstance(step, bool) or not isinstance(step, int) or step < 0:
        raise CheckpointError(f"{path}: field 'step' is {step!r} ({type(step).__name__}), expected a count >= 0")
    model = state["config"].get("model", {})
    if not isinstance(model, dict):
        raise CheckpointError(f"{path}: field 'config.model' is a {type(model).__name__}, expected a dict")
    return state


def model_config_of(config: TrainingConfig | dict[str, Any]) -> dict[str, Any]:
    """The full :class:`~training.model.ModelConfig` fields a training config resolves to: a
    checkpoint's stored config (plain data: ``model.resolved`` when present, else the size's
    fields with ``model.overrides``) or a :class:`~training.config.TrainingConfig`."""
    if isinstance(config, TrainingConfig):
        config = config.to_dict()
    m = config["model"]
    base = get_config(m["size"]).to_dict() if "size" in m else {}
    base.update(m.get("overrides") or {})
    if "resolved" in m:
        base.update(m["resolved"])
    return base


def load_model(ckpt_path: str | Path, device: str | torch.device = "cpu") -> tuple[HAMSt3R, dict[str, Any]]:
    """``(model, config)`` from a checkpoint: the model rebuilt from the saved config, weights
    loaded, in eval mode on ``device``; ``config`` the plain-data training config."""
    state = load_checkpoint(ckpt_path)
    config = state["config"]
    try:
        model = build_model(model_config_of(config))
        model.load_state_dict(state["model"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        raise CheckpointError(f"{ckpt_path}: does not rebuild a model ({exc})") from exc
    return model.to(device).eval(), config
