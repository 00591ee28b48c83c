"""One optimisation step at a time: :class:`Trainer` holds the model (wrapped in DDP when several
processes run), the criterion, AdamW and its schedule, and the step count; :meth:`Trainer.step`
trains on one batch, :meth:`Trainer.save` / :meth:`Trainer.resume` write and read checkpoints.
Data, logging, evaluation and the stopping rule are the caller's (:func:`training.engine.fit`).

A step = the given micro-batches (``optim.accum_steps`` of them in ``fit``); the loss is the mean
of per-sample losses over all of them and, under DDP, over all processes (each process passes
its own micro-batches; DDP averages the gradients).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import torch

from training.config import ModelSetup, OptimConfig, TrainingConfig
from training.engine.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from training.engine.distributed import DistInfo, all_reduce_max, all_reduce_mean
from training.engine.optim import build_optimizer
from training.losses.total import HAMSt3RLoss
from training.model.hamst3r import HAMSt3R, build_model
from training.model.weights import load_decoder_file, load_encoder_file

Batch = tuple[dict[str, Any], dict[str, Any]]
"""``(view1, view2)``: two collated view dicts (``img`` B x 3 x H x W, ...; :mod:`training.data.views`)."""

CPU = torch.device("cpu")
ALONE = DistInfo()  # one process, no DDP

AFRESH = "to start afresh (overwriting it), pass --no-resume (train.resume=false)"
"""The advice a resume error ends with."""

UNBOUNDED_STEPS = 10**6
"""The schedule's length when a run is bounded by minutes only."""


class NonFiniteLoss(FloatingPointError):
    """The loss became NaN or infinite; the message names the step."""


@dataclasses.dataclass(frozen=True)
class StepResult:
    """What one :meth:`Trainer.step` did: ``step`` (optimiser steps done, this one included),
    ``loss`` (the step's loss, averaged over processes), ``terms`` (this process's loss details:
    ``loss_<term>``, ``raw_<term>``, monitors such as ``regr``; means over the micro-batches),
    ``grad_norm`` (before clipping; None when clipping is off), ``lr`` (the next step's)."""

    step: int
    loss: float
    terms: dict[str, float]
    grad_norm: float | None
    lr: float


def resolve_device(name: str) -> torch.device:
    """``auto``: the GPU when there is one, else the CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def to_device(view: dict[str, Any], device: torch.device) -> dict[str, Any]:
    """The view dict with its tensors (nested dicts included) on ``device``."""
    out = {}
    for k, v in view.items():
        if torch.is_tensor(v):
            out[k] = v.to(device, non_blocking=True)
        elif isinstance(v, dict):
            out[k] = to_device(v, device)
        else:
            out[k] = v
    return out


def autocast_context(device: torch.device, amp: bool | str) -> contextlib.AbstractContextManager:
    """bf16 autocast on CUDA (``amp`` auto/true), nothing (fp32) otherwise."""
    if device.type == "cuda" and amp in ("auto", True):
        return torch.autocast("cuda", dtype=torch.bfloat16)
    return contextlib.nullcontext()


def forward_backward(model: torch.nn.Module, criterion: HAMSt3RLoss, view1: dict, view2: dict, *,
                     batch_total: int, autocast=contextlib.nullcontext, sync: bool = True,
                     check: Callable[[torch.Tensor, dict], None] | None = None) -> tuple[torch.Tensor, dict[str, float]]:
    """One micro-batch: forward, loss (per-sample terms summed and divided by ``batch_total``,
    the number of pairs of the whole step on this process), backward (under DDP ``no_sync``
    unless ``sync``). ``check(loss, details)`` runs before backward (the non-finite guard)."""
    ctx = contextlib.nullcontext() if sync or not hasattr(model, "no_sync") else model.no_sync()
    with ctx:
        with autocast():
            pred1, pred2 = model(view1, view2)
        loss, details = criterion(view1, view2, pred1, pred2, batch_total=batch_total)
        if check is not None:
            check(loss, details)
        loss.backward()
    return loss.detach(), details


def build_training_model(setup: ModelSetup, *, seed: int, say: Callable[[str], None]) -> HAMSt3R:
    """The model ``setup`` describes, initialised from ``seed``, pretrained weights loaded."""
    model = build_model(setup.model_config(), seed=seed)
    if setup.encoder_weights:
        rep = load_encoder_file(model, setup.encoder_weights)
        say(f"encoder weights: {rep.summary()}")
    if setup.decoder_weights:
        rep = load_decoder_file(model, setup.decoder_weights)
        say(f"MASt3R weights: {rep.summary()}")
    return model


def checkpoint_config(config: TrainingConfig, model: HAMSt3R) -> dict[str, Any]:
    """The plain-data config a checkpoint stores: ``config``'s, plus ``model.resolved`` (every
    :class:`~training.model.ModelConfig` field of ``model``) so the model can be rebuilt."""
    data = config.to_dict()
    data["model"]["resolved"] = model.config.to_dict()
    return data


class Trainer:
    """Model + criterion + optimiser + schedule + step count (module docstring).

    ``total_steps``: the schedule's length (cosine decay ends there); ``record``: the plain-data
    config checkpoints store (default: only ``model.resolved``, enough for
    :func:`~training.engine.load_model`)."""

    def __init__(self, model: HAMSt3R, criterion: HAMSt3RLoss, optim: OptimConfig, *, total_steps: int,
                 device: torch.device = CPU, dist: DistInfo = ALONE,
                 amp: bool | str = "auto", record: dict[str, Any] | None = None) -> None:
        self.device, self.dist, self.amp = device, dist, amp
        self.model = model.to(device)
        self.criterion = criterion
        self.grad_clip = optim.grad_clip
        self.optimizer, self.scheduler = build_optimizer(self.model, optim, total_steps)
        self.record = record if record is not None else {"model": {"resolved": model.config.to_dict()}}
        self.global_step = 0
        self.ddp_model: torch.nn.Module = self.model
        if dist.enabled:
            self.ddp_model = torch.nn.parallel.DistributedDataParallel(
                self.model, device_ids=[device.index] if device.type == "cuda" else None)

    @classmethod
    def from_config(cls, config: TrainingConfig, *, device: torch.device = CPU, dist: DistInfo = ALONE,
                    say: Callable[[str], None] = lambda _m: None) -> Trainer:
        """The trainer of ``config``: its model (``model``, seeded by ``train.seed``), criterion
        (``loss``), optimiser and schedule (``optim``, over ``train.steps``)."""
        model = build_training_model(config.model, seed=config.train.seed, say=say)
        steps = config.train.steps if config.train.steps is not None else UNBOUNDED_STEPS
        return cls(model, HAMSt3RLoss(config.loss), config.optim, total_steps=steps, device=device, dist=dist,
                   amp=config.train.amp, record=checkpoint_config(config, model))

    def _check_finite(self, loss: torch.Tensor, details: dict[str, float]) -> None:
        bad = 0.0 if bool(torch.isfinite(loss)) else 1.0
        if all_reduce_max(bad, self.dist) > 0:  # every process stops together
            terms = {k: v for k, v in details.items() if k.startswith("loss_")}
            raise NonFiniteLoss(f"step {self.global_step + 1}: non-finite loss ({float(loss.detach())}; "
                                f"terms {terms})")

    def step(self, micro_batches: Sequence[Batch]) -> StepResult:
        """One optimisation step on the micro-batches of one batch (views on any device):
        gradients of the mean per-sample loss over all of them, clipped, one AdamW and schedule
        step. Raises :class:`NonFiniteLoss` (before any update) when the loss is not finite."""
        if not micro_batches:
            raise ValueError("Trainer.step: no micro-batches")
        total = sum(int(v1["img"].shape[0]) for v1, _ in micro_batches)
        self.optimizer.zero_grad(set_to_none=True)
        loss_sum, terms = 0.0, {}
        last = len(micro_batches) - 1
        for i, (v1, v2) in enumerate(micro_batches):
            v1, v2 = to_device(v1, self.device), to_device(v2, self.device)
            loss, details = forward_backward(self.ddp_model, self.criterion, v1, v2, batch_total=total,
                                             autocast=lambda: autocast_context(self.device, self.amp),
                                             sync=i == last, check=self._check_finite)
            loss_sum += float(loss)
            for k, v in details.items():
                terms[k] = terms.get(k, 0.0) + v / len(micro_batches)
        grad_norm = None
        if self.grad_clip > 0:
            grad_norm = float(torch.nn.utils.clip_grad_norm_(self.model.parameters(), self.grad_clip))
        self.optimizer.step()
        self.scheduler.step()
        self.global_step += 1
        return StepResult(step=self.global_step, loss=all_reduce_mean(loss_sum, self.dist), terms=terms,
                          grad_norm=grad_norm, lr=self.scheduler.get_last_lr()[0])

    def save(self, path: str | Path) -> None:
        """Checkpoint the model, optimiser, schedule and step count (atomically)."""
        save_checkpoint(path, model=self.model, optimizer=self.optimizer, scheduler=self.scheduler,
                        step=self.global_step, config=self.record)

    def resume(self, path: str | Path) -> int:
        """Continue from the checkpoint at ``path``: states and step count restored, so the next
        :meth:`step` does what the interrupted run's next step would have. Returns the step count;
        :class:`~training.engine.CheckpointError` when the checkpoint is for another model."""
        try:
            state = load_checkpoint(path)
        except CheckpointError as exc:
            raise CheckpointError(f"{exc}; {AFRESH}") from None
        saved = state["config"].get("model", {}).get("resolved")
        mine = self.model.config.to_dict()
        if saved != mine:
            raise CheckpointError(f"{path}: made for another model ({saved}), not {mine}; "
                                  f"use another --out, or {AFRESH}")
        try:
            self.model.load_state_dict(state["model"])
            self.optimizer.load_state_dict(state["optimizer"])
            self.scheduler.load_state_dict(state["scheduler"])
        except (RuntimeError, ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
            raise CheckpointError(f"{path}: does not fit the model ({type(exc).__name__}: {exc}); {AFRESH}") from None
        self.global_step = state["step"]
        return self.global_step
