"""Training loop: :func:`fit` trains a :class:`training.model.PairNet` on a ``hamgen-shards/1``
dataset with the DUSt3R confidence loss, logging, atomic checkpoints, resume and previews.

Outputs under ``out``:

- ``log.jsonl``: one JSON object per optimiser step (``step``, ``loss``, loss details, timings)
- ``checkpoint.pt``: ``{"format", "model", "optimizer", "step", "config"}`` (atomic write)
- ``previews/pair-NN.png``: input | GT depth | predicted depth (z of view 1's pointmap) | confidence
- ``summary.json``: steps, first/last loss, time per step, ...
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np
import torch
from PIL import Image
from torch.utils.data import DataLoader

from datagen.preview import colorize
from datagen.shards import atomic_write_json
from training.data.shards import DEFAULT_RESOLUTION, PairDataset, collate_pairs
from training.losses import conf_regr3d_loss
from training.model.net import PairNet, build_model, count_parameters, get_config

CHECKPOINT_FORMAT = "hamtrain-checkpoint/1"
CHECKPOINT_NAME = "checkpoint.pt"


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used; the message names the file."""


# ----------------------------------------------------------------------------------- checkpoints

def save_checkpoint(path: str | Path, model: torch.nn.Module, optimizer: torch.optim.Optimizer,
                    step: int, config: dict[str, Any]) -> None:
    """``torch.save`` to ``<path>.tmp``, fsync, then ``os.replace`` into place."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    state = {"format": CHECKPOINT_FORMAT, "model": model.state_dict(),
             "optimizer": optimizer.state_dict(), "step": int(step), "config": config}
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Load and check a checkpoint written by :func:`save_checkpoint` (``weights_only=True``).
    Raises :class:`CheckpointError` naming the file when it is missing, unreadable or foreign."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint to resume from")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for bad bytes / unsafe pickles
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from exc
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        got = state.get("format") if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(f"{path}: not a {CHECKPOINT_FORMAT} checkpoint (format {got!r})")
    missing = [k for k in ("model", "optimizer", "step", "config") if k not in state]
    if missing:
        raise CheckpointError(f"{path}: checkpoint lacks {', '.join(missing)}")
    return state


def restore(path: Path, state: dict[str, Any], model: torch.nn.Module,
            optimizer: torch.optim.Optimizer, config: dict[str, Any]) -> int:
    """Load ``state`` into model and optimiser after checking it was made with the same model;
    returns the saved step."""
    saved = state["config"]
    if saved.get("model") != config["model"]:
        raise CheckpointError(f"{path}: made for model {saved.get('size')!r} {saved.get('model')}, "
                              f"not {config['size']!r} {config['model']}")
    try:
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
    except (RuntimeError, ValueError, KeyError) as exc:
        raise CheckpointError(f"{path}: does not fit the model ({exc})") from exc
    return int(state["step"])


# ----------------------------------------------------------------------------------- data

def batches(dataset: PairDataset, batch_size: int, num_workers: int, start_epoch: int = 0) -> Iterator[tuple[dict, dict]]:
    """Endless stream of collated ``(view1, view2)`` batches, epoch after epoch."""
    epoch = start_epoch
    while True:
        dataset.set_epoch(epoch)
        loader = DataLoader(dataset, batch_size=batch_size, num_workers=num_workers,
                            collate_fn=collate_pairs, drop_last=True)
        got = False
        for batch in loader:
            got = True
            yield batch
        if not got:
            raise RuntimeError(f"{dataset.root}: epoch {epoch} gave no full batch of {batch_size} pairs "
                               f"({dataset.skipped} samples skipped)")
        epoch += 1


# ----------------------------------------------------------------------------------- previews

def preview_row(img: torch.Tensor, gt_depth: torch.Tensor, valid: torch.Tensor,
                pred_pts: torch.Tensor, conf: torch.Tensor) -> np.ndarray:
    """One row H x 4W x 3 uint8: image (3xHxW in [-1,1]) | GT depth (HxW) | predicted depth (z of
    the HxWx3 pointmap) | log confidence (HxW)."""
    rgb = ((img.permute(1, 2, 0).numpy() + 1.0) * 127.5).clip(0, 255).astype(np.uint8)
    valid_np = valid.numpy().astype(bool)
    panels = [rgb, colorize(gt_depth.numpy(), valid_np),
              colorize(pred_pts[..., 2].numpy(), valid_np if valid_np.any() else None),
              colorize(np.log(conf.numpy()))]
    return np.concatenate(panels, axis=1)


def write_previews(model: PairNet, dataset: PairDataset, out_dir: Path, n: int) -> list[Path]:
    """Run the model on the first ``n`` pairs of ``dataset`` and write ``pair-NN.png`` rows."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    model.eval()
    with torch.no_grad():
        for k, (v1, v2) in enumerate(dataset):
            if k >= n:
                break
            p1, _ = model(v1["img"][None], v2["img"][None])
            row = preview_row(v1["img"], v1["depthmap"], v1["valid_mask"], p1["pts3d"][0], p1["conf"][0])
            path = out_dir / f"pair-{k:02d}.png"
            tmp = path.with_name(path.name + ".tmp")
            Image.fromarray(row).save(tmp, format="PNG")
            os.replace(tmp, path)
            paths.append(path)
    model.train()
    return paths


# ----------------------------------------------------------------------------------- fit

def fit(data: str | Path, out: str | Path, *, steps: int | None = None, minutes: float | None = None,
        size: str = "tiny", batch_size: int = 2, lr: float = 1e-4, weight_decay: float = 0.05,
        resolution: tuple[int, int] = DEFAULT_RESOLUTION, seed: int = 0, resume: bool | str | Path = False,
        pairs_per_scene: int = 2, num_workers: int = 0, alpha: float = 0.2, grad_clip: float = 1.0,
        checkpoint_every: int = 50, previews: int = 4,
        log: Callable[[str], None] | None = print) -> dict[str, Any]:
    """Train until step ``steps`` (a total: a resumed run continues from the saved step up to it)
    and/or for ``minutes`` of wall time, whichever comes first. ``resume``: False, True (resume
    from ``out/checkpoint.pt``) or a checkpoint path. Returns the summary (also in
    ``out/summary.json``)."""
    if steps is None and minutes is None:
        raise ValueError("give steps and/or minutes")
    if steps is not None and steps < 0 or minutes is not None and minutes < 0:
        raise ValueError("steps and minutes must be >= 0")
    say = log or (lambda _msg: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model_config = get_config(size)
    config = {"size": size, "model": model_config.to_dict(), "resolution": list(resolution),
              "batch_size": batch_size, "lr": lr, "weight_decay": weight_decay, "seed": seed,
              "alpha": alpha, "pairs_per_scene": pairs_per_scene, "data": str(data)}

    model = build_model(model_config, seed=seed)
    optimizer = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay, betas=(0.9, 0.95))
    step = 0
    if resume:
        ckpt_path = out / CHECKPOINT_NAME if resume is True else Path(resume)
        step = restore(ckpt_path, load_checkpoint(ckpt_path), model, optimizer, config)
        say(f"resumed from {ckpt_path} at step {step}")

    # data order depends on the step we start from, so a resumed run sees fresh pairs
    dataset = PairDataset(data, resolution=resolution, patch_size=model_config.patch_size,
                          pairs_per_scene=pairs_per_scene, seed=seed + 1_000_003 * step)
    stream = batches(dataset, batch_size, num_workers)
    say(f"model {size}: {count_parameters(model):,} parameters; data {dataset.name}: "
        f"{dataset.manifest.get('scenes')} scenes in {len(dataset.shards)} shards")

    start = time.monotonic()
    deadline = start + 60.0 * minutes if minutes is not None else math.inf
    first_loss = last_loss = None
    step_times: list[float] = []
    ckpt = out / CHECKPOINT_NAME
    stop = "steps"
    model.train()
    with open(out / "log.jsonl", "a") as logf:
        while steps is None or step < steps:
            if time.monotonic() >= deadline:
                stop = "minutes"
                break
            t0 = time.monotonic()
            v1, v2 = next(stream)
            t1 = time.monotonic()
            pred1, pred2 = model(v1["img"], v2["img"])
            loss, details = conf_regr3d_loss(v1, v2, pred1, pred2, alpha=alpha)
            if not torch.isfinite(loss):
                raise FloatingPointError(f"step {step + 1}: loss is {float(loss)}")
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            if grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
            optimizer.step()
            t2 = time.monotonic()
            step += 1
            last_loss = loss.item()
            first_loss = last_loss if first_loss is None else first_loss
            step_times.append(t2 - t0)
            record = {"step": step, "loss": last_loss, **details, "lr": lr,
                      "data_s": round(t1 - t0, 4), "step_s": round(t2 - t0, 4), "skipped": dataset.skipped}
            logf.write(json.dumps(record) + "\n")
            logf.flush()
            if step == 1 or step % 10 == 0:
                say(f"step {step}: loss {last_loss:.4f} regr {details['regr']:.4f} ({t2 - t0:.2f} s)")
            if checkpoint_every > 0 and step % checkpoint_every == 0:
                save_checkpoint(ckpt, model, optimizer, step, config)
    save_checkpoint(ckpt, model, optimizer, step, config)

    preview_set = PairDataset(data, resolution=resolution, patch_size=model_config.patch_size,
                              pairs_per_scene=1, seed=seed, shuffle_buffer=0)
    preview_paths = write_previews(model, preview_set, out / "previews", previews)
    summary = {
        "steps": step,
        "steps_run": len(step_times),
        "stopped_by": stop,
        "first_loss": first_loss,
        "last_loss": last_loss,
        "seconds": round(time.monotonic() - start, 3),
        "time_per_step_s": round(float(np.mean(step_times)), 4) if step_times else None,
        "time_per_step_median_s": round(float(np.median(step_times)), 4) if step_times else None,
        "skipped_samples": dataset.skipped + preview_set.skipped,
        "parameters": count_parameters(model),
        "checkpoint": str(ckpt),
        "previews": [str(p) for p in preview_paths],
        "config": config,
    }
    atomic_write_json(out / "summary.json", summary)
    say(f"done: step {step}, loss {first_loss} -> {last_loss}, {summary['time_per_step_s']} s/step")
    return summary
