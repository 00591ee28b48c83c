"""The training run: :func:`fit` trains a HAMSt3R model as a :class:`~training.config.TrainingConfig`
says and writes, under ``out``:

- ``checkpoint.pt``: latest checkpoint (atomic; :mod:`training.engine.checkpoint`), auto-resumed
- ``log.jsonl``: one JSON object per optimiser step (loss terms, lr, pairs/s, skipped samples)
- ``tb/``: TensorBoard scalars (``train/*``, ``heldout/*``) and image panels (``panels``)
- ``previews/pair-NN.png``: prediction-vs-ground-truth panels after training
- ``summary.json``: steps, losses, timings, held-out metrics at initialisation and at the end

The parts: :class:`~training.engine.trainer.Trainer` (the optimisation step, checkpoints),
:mod:`~training.engine.sinks` (log.jsonl, TensorBoard, progress bar, console),
:mod:`~training.engine.heldout` (evaluation) and :mod:`~training.engine.visuals` (panels,
previews); this module feeds them the data stream and keeps the schedule.

One process, or several under ``torchrun`` (DDP: gloo on CPU, NCCL on GPU; each process reads
its own share of the data).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import DataLoader

from datagen.atomic import atomic_write_json
from datagen.dataset.shards import ShardFormatError
from training.config import ConfigError, TrainingConfig
from training.data.stream import PairStream, SourceSpec, first_pairs
from training.engine.checkpoint import CHECKPOINT_NAME
from training.engine.distributed import (
    DistInfo,
    all_reduce_max,
    all_reduce_mean,
    cleanup,
    init_distributed,
)
from training.engine.heldout import evaluate_pairs
from training.engine.sinks import (
    ConsoleSink,
    JsonlSink,
    LogSink,
    ProgressSink,
    Sinks,
    TensorBoardSink,
)
from training.engine.trainer import Trainer, resolve_device, to_device
from training.engine.visuals import panel, write_previews
from training.model.hamst3r import count_parameters

HELDOUT_SEED = 12345  # the held-out pairs: the same ones at every evaluation and in every run


def fit(config: TrainingConfig, out: str | Path, *, log: Callable[[str], None] | None = print) -> dict[str, Any]:
    """Train as ``config`` says (from :func:`training.config.build_config`); returns the summary
    (also ``out/summary.json``; ``{}`` on processes other than the first). Resumes from
    ``out/checkpoint.pt`` when present and ``train.resume``; stops at ``train.steps`` (a total,
    so a resumed run continues up to it) or after ``train.minutes`` of this run's wall time,
    whichever comes first."""
    if not config.data.sources:
        raise ConfigError("data.sources: no training data given (--data DIR or a config with data.sources)")
    device = resolve_device(config.train.device)
    dist_info = init_distributed(device)
    if device.type == "cuda":
        device = torch.device("cuda", dist_info.local_rank)
        torch.cuda.set_device(device)
    say = (log or (lambda _m: None)) if dist_info.main else (lambda _m: None)
    if config.train.threads:
        torch.set_num_threads(config.train.threads)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        return _fit(config, out, device, dist_info, say)
    finally:
        cleanup(dist_info)


def _sinks(config: TrainingConfig, out: Path, start_step: int, say: Callable[[str], None]) -> Sinks:
    t = config.train
    sinks: list[LogSink] = [JsonlSink(out / "log.jsonl", start_step)]
    if t.tensorboard:
        sinks.append(TensorBoardSink(out / "tb", start_step=start_step, log_every=t.log_every,
                                     image_every=t.image_every))
    sinks.append(ProgressSink(t.steps, start_step, minutes=t.minutes) if t.progress
                 else ConsoleSink(say, t.log_every))
    return Sinks(sinks)


def _previous_heldout_init(summary_path: Path) -> dict[str, float] | None:
    """The held-out metrics at initialisation an earlier run of this folder recorded; None when
    its summary is absent or unreadable (then they are measured again, on the resumed model)."""
    try:
        previous = json.loads(summary_path.read_text())
    except (OSError, ValueError):
        return None
    found = previous.get("heldout_init") if isinstance(previous, dict) else None
    return found if isinstance(found, dict) else None


def _rounded(metrics: dict[str, float]) -> str:
    return json.dumps({k: round(v, 4) for k, v in metrics.items()})


def _fit(config: TrainingConfig, out: Path, device: torch.device, dist_info: DistInfo,
         say: Callable[[str], None]) -> dict[str, Any]:
    t, data = config.train, config.data
    trainer = Trainer.from_config(config, device=device, dist=dist_info, say=say)
    model, patch = trainer.model, trainer.model.config.patch_size
    ckpt = out / CHECKPOINT_NAME
    if t.resume and ckpt.is_file():
        trainer.resume(ckpt)
        say(f"resumed from {ckpt} at step {trainer.global_step}")
    start_step = trainer.global_step

    accum = config.optim.accum_steps
    stream = PairStream(list(data.sources), batch_size=t.batch_size, config=data.stream, patch_size=patch,
                        seed=t.seed, rank=dist_info.rank, world_size=dist_info.world_size,
                        start_batch=start_step * accum)
    loader = DataLoader(stream, batch_size=None, num_workers=t.workers, persistent_workers=False)
    batches = iter(loader)
    say(f"model {config.model.size}: {count_parameters(model):,} parameters "
        f"({count_parameters(model, trainable_only=True):,} trained); device {device}; "
        f"{dist_info.world_size} process(es); sources {', '.join(s.path for s in data.sources)}")

    resolution = data.stream.resolutions[0]
    heldout_pairs = []
    if data.heldout and dist_info.main:
        heldout_pairs = first_pairs(SourceSpec(data.heldout), data.heldout_pairs, resolution=resolution,
                                    seed=HELDOUT_SEED, pairs_per_scene=4, patch_size=patch)
    summary_path = out / "summary.json"
    heldout_init = _previous_heldout_init(summary_path) if start_step > 0 else None
    if heldout_pairs and heldout_init is None:
        heldout_init = evaluate_pairs(model, heldout_pairs, device)
        say(f"held-out at init: {_rounded(heldout_init)}")

    sinks = _sinks(config, out, start_step, say) if dist_info.main else Sinks([])
    try:
        try:
            run = _train(trainer, batches, sinks, config, heldout_pairs, ckpt, device, dist_info)
        finally:
            del batches, loader  # the loader's workers end here, before evaluation and previews
        step = trainer.global_step
        if dist_info.main:
            trainer.save(ckpt)
        total_skipped = round(all_reduce_mean(float(sum(run.skipped.values())), dist_info) * dist_info.world_size)
        if not dist_info.main:
            return {}
        heldout_final = evaluate_pairs(model, heldout_pairs, device) if heldout_pairs else None
        if heldout_final is not None:
            sinks.scalars(step, "heldout", heldout_final)
        preview_paths = []
        if t.previews:
            pairs = first_pairs(data.sources[0], t.previews, resolution=resolution, seed=0, patch_size=patch)
            preview_paths = write_previews(model, pairs, out / "previews", device)
    finally:
        sinks.close()
    if heldout_final is not None:
        say(f"held-out at step {step}: {_rounded(heldout_final)}")
    pairs_per_step = t.batch_size * accum * dist_info.world_size
    mean_step = float(np.mean(run.step_times)) if run.step_times else None
    summary = {
        "steps": step,
        "steps_run": len(run.step_times),
        "stopped_by": run.stopped_by,
        "first_loss": run.first_loss,
        "last_loss": run.last_loss,
        "seconds": round(time.monotonic() - run.start, 3),
        "time_per_step_s": round(mean_step, 4) if mean_step else None,
        "pairs_per_s": round(pairs_per_step / mean_step, 3) if mean_step else None,
        "skipped_samples": total_skipped,
        "skipped_examples": run.errors,
        "parameters": count_parameters(model),
        "trainable_parameters": count_parameters(model, trainable_only=True),
        "heldout_init": heldout_init,
        "heldout_final": heldout_final,
        "checkpoint": str(ckpt),
        "previews": [str(p) for p in preview_paths],
        "loadavg": list(os.getloadavg()),
        "config": trainer.record,
    }
    atomic_write_json(summary_path, summary)
    say(f"done: step {step}, loss {run.first_loss} -> {run.last_loss}, {summary['time_per_step_s']} s/step")
    return summary


@dataclasses.dataclass
class _Run:
    """What the step loop of one run saw."""

    start: float
    stopped_by: str = "steps"
    first_loss: float | None = None
    last_loss: float | None = None
    step_times: list[float] = dataclasses.field(default_factory=list)
    skipped: dict[int, int] = dataclasses.field(default_factory=dict)  # per reader, its running count
    errors: list[str] = dataclasses.field(default_factory=list)  # the first 20 distinct messages


def _train(trainer: Trainer, batches, sinks: LogSink, config: TrainingConfig, heldout_pairs: list,
           ckpt: Path, device: torch.device, dist_info: DistInfo) -> _Run:
    """Steps until ``train.steps`` or ``train.minutes``, with the schedule of records, panels,
    checkpoints and held-out evaluations."""
    t, accum = config.train, config.optim.accum_steps
    run = _Run(start=time.monotonic())
    deadline = run.start + 60.0 * t.minutes if t.minutes is not None else math.inf
    pairs_per_step = t.batch_size * accum * dist_info.world_size
    trainer.model.train()
    while t.steps is None or trainer.global_step < t.steps:
        if all_reduce_max(1.0 if time.monotonic() >= deadline else 0.0, dist_info) > 0:  # all stop together
            run.stopped_by = "minutes"
            break
        t0 = time.monotonic()
        data_s = 0.0
        micro = []
        for _ in range(accum):
            td = time.monotonic()
            v1, v2, info = next_batch(batches)
            data_s += time.monotonic() - td
            run.skipped[info["reader"]] = info["skipped"]
            run.errors[:] = (run.errors + [e for e in info["errors"] if e not in run.errors])[:20]
            micro.append((v1, v2))
        result = trainer.step(micro)
        step = result.step
        dt = time.monotonic() - t0
        run.step_times.append(dt)
        run.last_loss = result.loss
        run.first_loss = result.loss if run.first_loss is None else run.first_loss
        sinks.scalars(step, "train", {
            "loss": result.loss, **{k: round(v, 6) for k, v in result.terms.items()}, "lr": result.lr,
            "grad_norm": result.grad_norm, "data_s": round(data_s, 4), "step_s": round(dt, 4),
            "pairs_s": round(pairs_per_step / max(dt, 1e-9), 3), "skipped": sum(run.skipped.values())})
        sinks.image(step, "panels", lambda last=micro[-1]: _panel(trainer.model, *last, device))
        if t.checkpoint_every and step % t.checkpoint_every == 0 and dist_info.main:
            trainer.save(ckpt)
        if t.eval_every and heldout_pairs and step % t.eval_every == 0:
            sinks.scalars(step, "heldout", evaluate_pairs(trainer.model, heldout_pairs, device))
    return run


def next_batch(batches) -> tuple[dict, dict, dict]:
    """The next ``(view1, view2, info)`` of the loader. A data error raised in a DataLoader
    worker comes back as a new exception whose message is the worker's whole traceback; it is
    raised again with the original one-line message, as it reads without workers."""
    try:
        return next(batches)
    except ShardFormatError as exc:
        text = str(exc)
        if not (text.startswith("Caught ") and "\nOriginal Traceback" in text):
            raise
        qualified = f"{type(exc).__module__}.{type(exc).__qualname__}: "
        last = next((line for line in reversed(text.splitlines()) if line.startswith(qualified)), None)
        if last is None:
            raise
        raise type(exc)(last[len(qualified):]) from None


def _panel(model: torch.nn.Module, view1: dict, view2: dict, device: torch.device) -> np.ndarray:
    """The :func:`~training.engine.visuals.panel` of the first pair of a training batch, predicted
    as the model stands (no gradients)."""
    v1, v2 = to_device(view1, device), to_device(view2, device)
    with torch.no_grad():
        p1, p2 = model(v1, v2)
    return panel(v1, v2, p1, p2, 0)
