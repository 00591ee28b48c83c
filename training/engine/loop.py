"""The training loop: :func:`fit` trains a HAMSt3R model from a training config (see
:mod:`training.config`) and writes, under ``out``:

- ``checkpoint.pt``: latest checkpoint (atomic; :mod:`training.engine.checkpoint`), auto-resumed
- ``log.jsonl``: one JSON object per optimiser step (loss terms, lr, pairs/s, skipped samples)
- ``tb/``: TensorBoard scalars (``train/*``, ``heldout/*``) and image panels (``panels``)
- ``previews/pair-NN.png``: prediction-vs-ground-truth panels after training
- ``summary.json``: steps, losses, timings, held-out metrics at initialisation and at the end

One process, or several under ``torchrun`` (DDP: gloo on CPU, NCCL on GPU; each process reads
its own share of the data). A step = ``optim.accum_steps`` micro-batches of ``train.batch_size``
pairs per process; the loss is the mean of per-sample losses over all of them and all processes.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image
from torch.utils.data import DataLoader

from datagen.atomic import atomic_write_json
from training.data.stream import PairStream, SourceSpec, StreamConfig, first_pairs
from training.engine.checkpoint import (
    CHECKPOINT_NAME,
    CheckpointError,
    load_checkpoint,
    model_config_of,
    save_checkpoint,
)
from training.engine.distributed import (
    DistInfo,
    all_reduce_max,
    all_reduce_mean,
    cleanup,
    init_distributed,
)
from training.engine.heldout import evaluate_pairs
from training.engine.optim import build_optimizer
from training.engine.visuals import panel
from training.losses.total import HAMSt3RLoss, LossConfig
from training.model.hamst3r import HAMSt3R, build_model, count_parameters
from training.model.weights import (
    load_encoder_weights,
    load_mast3r_weights,
    read_state_dict,
)


class NonFiniteLoss(FloatingPointError):
    """The loss became NaN or infinite; the message names the step."""


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def source_specs(config: dict[str, Any]) -> list[SourceSpec]:
    out = []
    for s in config["data"]["sources"]:
        s = dict(s)
        if s.get("supervise") is not None:
            s["supervise"] = tuple(s["supervise"])
        out.append(SourceSpec(**s))
    if not out:
        raise ValueError("data.sources: no training data given (--data DIR or a config with data.sources)")
    return out


def stream_config(config: dict[str, Any]) -> StreamConfig:
    d = config["data"]
    return StreamConfig(resolutions=tuple(tuple(int(x) for x in r) for r in d["resolutions"]),
                        pairs_per_scene=d["pairs_per_scene"], min_covis=d["min_covis"],
                        shuffle_buffer=d["shuffle_buffer"], zoom_max=d["zoom_max"], brightness=d["brightness"],
                        contrast=d["contrast"], saturation=d["saturation"])


def make_model(config: dict[str, Any], say: Callable[[str], None]) -> HAMSt3R:
    """The model of ``config["model"]``, pretrained weights loaded, encoder frozen as resolved
    (``auto``: frozen iff encoder weights were loaded). Stores the resolved ModelConfig fields in
    ``config["model"]["resolved"]`` so :func:`~training.engine.checkpoint.load_model` can rebuild it."""
    m = config["model"]
    base = model_config_of({"model": {k: v for k, v in m.items() if k != "resolved"}})
    freeze = m["freeze_encoder"]
    if freeze == "auto":
        freeze = m["encoder_weights"] is not None
    fields = {**base, "freeze_encoder": bool(freeze)}
    model = build_model(fields, seed=config["train"]["seed"])
    if m["encoder_weights"]:
        rep = load_encoder_weights(model, read_state_dict(m["encoder_weights"]))
        say(f"encoder weights: {len(rep.loaded)} tensors loaded, {len(rep.skipped)} skipped, {len(rep.missing)} missing")
    if m["decoder_weights"]:
        rep = load_mast3r_weights(model, read_state_dict(m["decoder_weights"]))
        say(f"MASt3R weights: {len(rep.loaded)} tensors loaded, {len(rep.skipped)} skipped")
    m["resolved"] = model.config.to_dict()
    return model


def to_device(view: dict[str, Any], device: torch.device) -> dict[str, Any]:
    out = {}
    for k, v in view.items():
        if torch.is_tensor(v):
            out[k] = v.to(device, non_blocking=True)
        elif isinstance(v, dict):
            out[k] = to_device(v, device)
        else:
            out[k] = v
    return out


def autocast_context(device: torch.device, amp) -> contextlib.AbstractContextManager:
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


def truncate_log(path: Path, step: int) -> None:
    """Keep only the log records up to ``step`` (a resumed run rewrites what came after)."""
    if not path.is_file():
        return
    keep = [line for line in path.read_text().splitlines()
            if line.strip() and json.loads(line).get("step", 0) <= step]
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(line + "\n" for line in keep))
    os.replace(tmp, path)


def write_previews(model: torch.nn.Module, pairs: list, out_dir: Path, device: torch.device) -> list[Path]:
    """``pair-NN.png`` panels (:func:`training.engine.visuals.panel`) for ``pairs``."""
    from training.data.stream import collate_views
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    was = model.training
    model.eval()
    with torch.no_grad():
        for k, (a, b) in enumerate(pairs):
            v1, v2 = to_device(collate_views([a]), device), to_device(collate_views([b]), device)
            p1, p2 = model(v1, v2)
            img = panel(v1, v2, p1, p2, 0)
            path = out_dir / f"pair-{k:02d}.png"
            tmp = path.with_name(path.name + ".tmp")
            Image.fromarray(img).save(tmp, format="PNG")
            os.replace(tmp, path)
            paths.append(path)
    model.train(was)
    return paths


def fit(config: dict[str, Any], out: str | Path, *, log: Callable[[str], None] | None = print) -> dict[str, Any]:
    """Train as ``config`` says (validated by :func:`training.config.build_config`); returns the
    summary (also ``out/summary.json``). Resumes from ``out/checkpoint.pt`` when present and
    ``train.resume``; stops at ``train.steps`` (a total, so a resumed run continues up to it)
    or after ``train.minutes`` of this run's wall time, whichever comes first."""
    config = copy.deepcopy(config)
    t_cfg = config["train"]
    device = resolve_device(t_cfg["device"])
    dist_info = init_distributed(device)
    if device.type == "cuda":
        device = torch.device("cuda", dist_info.local_rank)
        torch.cuda.set_device(device)
    say = (log or (lambda _m: None)) if dist_info.main else (lambda _m: None)
    if t_cfg["threads"]:
        torch.set_num_threads(int(t_cfg["threads"]))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        return _fit(config, out, device, dist_info, say)
    finally:
        cleanup(dist_info)


def _fit(config: dict, out: Path, device: torch.device, dist_info: DistInfo, say: Callable[[str], None]) -> dict:
    t_cfg, o_cfg = config["train"], config["optim"]
    specs = source_specs(config)
    model = make_model(config, say).to(device)
    total_steps = int(t_cfg["steps"]) if t_cfg["steps"] is not None else 10**9
    optimizer, scheduler = build_optimizer(model, o_cfg, total_steps if t_cfg["steps"] is not None else 10**6)
    criterion = HAMSt3RLoss(LossConfig(**config["loss"]))
    ckpt = out / CHECKPOINT_NAME
    step = 0
    if t_cfg["resume"] and ckpt.is_file():
        state = load_checkpoint(ckpt)
        saved = state["config"].get("model", {}).get("resolved")
        if saved != config["model"]["resolved"]:
            raise CheckpointError(f"{ckpt}: made for another model ({saved}), not {config['model']['resolved']}; "
                                  f"use another --out or train.resume=false")
        try:
            model.load_state_dict(state["model"])
            optimizer.load_state_dict(state["optimizer"])
            scheduler.load_state_dict(state["scheduler"])
        except (RuntimeError, ValueError, KeyError) as exc:
            raise CheckpointError(f"{ckpt}: does not fit the model ({exc})") from exc
        step = int(state["step"])
        say(f"resumed from {ckpt} at step {step}")
        if dist_info.main:
            truncate_log(out / "log.jsonl", step)
    elif dist_info.main and (out / "log.jsonl").exists():
        (out / "log.jsonl").unlink()

    ddp_model: torch.nn.Module = model
    if dist_info.enabled:
        ddp_model = torch.nn.parallel.DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None)

    accum, bsz = int(o_cfg["accum_steps"]), int(t_cfg["batch_size"])
    stream = PairStream(specs, batch_size=bsz, config=stream_config(config), patch_size=model.config.patch_size,
                        seed=t_cfg["seed"], rank=dist_info.rank, world_size=dist_info.world_size,
                        start_batch=step * accum)
    loader = DataLoader(stream, batch_size=None, num_workers=int(t_cfg["workers"]),
                        persistent_workers=False)
    batches = iter(loader)
    say(f"model {config['model']['size']}: {count_parameters(model):,} parameters "
        f"({count_parameters(model, trainable_only=True):,} trained); device {device}; "
        f"{dist_info.world_size} process(es); sources {', '.join(s.path for s in specs)}")

    heldout_pairs = []
    resolution = tuple(config["data"]["resolutions"][0])
    if config["data"]["heldout"] and dist_info.main:
        heldout_pairs = first_pairs(SourceSpec(config["data"]["heldout"]), config["data"]["heldout_pairs"],
                                    resolution=resolution, seed=12345, pairs_per_scene=4,
                                    patch_size=model.config.patch_size)
    summary_path = out / "summary.json"
    previous = json.loads(summary_path.read_text()) if step > 0 and summary_path.is_file() else {}
    heldout_init = previous.get("heldout_init")
    if heldout_pairs and heldout_init is None:
        heldout_init = evaluate_pairs(model, heldout_pairs, device)
        say(f"held-out at init: {json.dumps({k: round(v, 4) for k, v in heldout_init.items()})}")

    writer = None
    if t_cfg["tensorboard"] and dist_info.main:
        # imported late: tensorboard is slow to import
        from torch.utils.tensorboard import SummaryWriter
        writer = SummaryWriter(str(out / "tb"), purge_step=step + 1 if step else None)
    progress = None
    if t_cfg["progress"] and dist_info.main:
        from tqdm import tqdm
        progress = tqdm(total=t_cfg["steps"], initial=step, unit="step", dynamic_ncols=True, mininterval=2.0)

    autocast = lambda: autocast_context(device, t_cfg["amp"])
    start = time.monotonic()
    deadline = start + 60.0 * t_cfg["minutes"] if t_cfg["minutes"] is not None else math.inf
    first_loss = last_loss = None
    step_times: list[float] = []
    skipped: dict[int, int] = {}
    errors: list[str] = []
    stop = "steps"
    model.train()

    def check(loss: torch.Tensor, details: dict) -> None:
        bad = 0.0 if bool(torch.isfinite(loss)) else 1.0
        if all_reduce_max(bad, dist_info) > 0:
            raise NonFiniteLoss(f"step {step + 1}: non-finite loss ({float(loss.detach())}; terms "
                                f"{ {k: v for k, v in details.items() if k.startswith('loss_')} })")

    try:
        with open(out / "log.jsonl", "a") if dist_info.main else contextlib.nullcontext() as logf:
            while t_cfg["steps"] is None or step < t_cfg["steps"]:
                over = 1.0 if time.monotonic() >= deadline else 0.0
                if all_reduce_max(over, dist_info) > 0:
                    stop = "minutes"
                    break
                t0 = time.monotonic()
                optimizer.zero_grad(set_to_none=True)
                data_s = 0.0
                agg: dict[str, float] = {}
                loss_sum = 0.0
                last = None
                for micro in range(accum):
                    td = time.monotonic()
                    v1, v2, info = next(batches)
                    data_s += time.monotonic() - td
                    skipped[info["reader"]] = info["skipped"]
                    errors[:] = (errors + [e for e in info["errors"] if e not in errors])[:20]
                    v1, v2 = to_device(v1, device), to_device(v2, device)
                    loss, details = forward_backward(ddp_model, criterion, v1, v2, batch_total=bsz * accum,
                                                     autocast=autocast, sync=micro == accum - 1, check=check)
                    loss_sum += float(loss)
                    for k, v in details.items():
                        agg[k] = agg.get(k, 0.0) + v / accum
                    last = (v1, v2)
                grad_norm = None
                if o_cfg["grad_clip"] > 0:
                    grad_norm = float(torch.nn.utils.clip_grad_norm_(model.parameters(), o_cfg["grad_clip"]))
                optimizer.step()
                scheduler.step()
                step += 1
                dt = time.monotonic() - t0
                step_times.append(dt)
                last_loss = all_reduce_mean(loss_sum, dist_info)
                first_loss = last_loss if first_loss is None else first_loss
                pairs_s = bsz * accum * dist_info.world_size / max(dt, 1e-9)
                if dist_info.main:
                    record = {"step": step, "loss": last_loss, **{k: round(v, 6) for k, v in agg.items()},
                              "lr": scheduler.get_last_lr()[0], "grad_norm": grad_norm,
                              "data_s": round(data_s, 4), "step_s": round(dt, 4), "pairs_s": round(pairs_s, 3),
                              "skipped": sum(skipped.values())}
                    logf.write(json.dumps(record) + "\n")
                    logf.flush()
                    if progress is not None:
                        progress.update(1)
                        progress.set_postfix(loss=f"{last_loss:.3f}", pairs_s=f"{pairs_s:.2f}", refresh=False)
                    if writer is not None and (step % max(1, t_cfg["log_every"]) == 0 or step == 1):
                        for k, v in record.items():
                            if isinstance(v, (int, float)) and k != "step":
                                writer.add_scalar(f"train/{k}", v, step)
                    if writer is not None and t_cfg["image_every"] and step % t_cfg["image_every"] == 0 and last:
                        with torch.no_grad():
                            p1, p2 = model(*last)
                        writer.add_image("panels", panel(last[0], last[1], p1, p2, 0), step, dataformats="HWC")
                    if progress is None and (step == 1 or step % max(1, t_cfg["log_every"]) == 0):
                        say(f"step {step}: loss {last_loss:.4f} regr {agg.get('regr', 0):.4f} "
                            f"({dt:.2f} s, {pairs_s:.2f} pairs/s)")
                if t_cfg["checkpoint_every"] and step % t_cfg["checkpoint_every"] == 0 and dist_info.main:
                    save_checkpoint(ckpt, model=model, optimizer=optimizer, scheduler=scheduler, step=step, config=config)
                if (t_cfg["eval_every"] and heldout_pairs and step % t_cfg["eval_every"] == 0 and writer is not None):
                    for k, v in evaluate_pairs(model, heldout_pairs, device).items():
                        writer.add_scalar(f"heldout/{k}", v, step)
    finally:
        if progress is not None:
            progress.close()
        del batches, loader
    if dist_info.main:
        save_checkpoint(ckpt, model=model, optimizer=optimizer, scheduler=scheduler, step=step, config=config)
    total_skipped = round(all_reduce_mean(float(sum(skipped.values())), dist_info) * dist_info.world_size)
    if not dist_info.main:
        return {}

    heldout_final = evaluate_pairs(model, heldout_pairs, device) if heldout_pairs else None
    if heldout_final is not None:
        say(f"held-out at step {step}: {json.dumps({k: round(v, 4) for k, v in heldout_final.items()})}")
        if writer is not None:
            for k, v in heldout_final.items():
                writer.add_scalar(f"heldout/{k}", v, step)
    preview_paths = []
    if t_cfg["previews"]:
        pairs = first_pairs(specs[0], t_cfg["previews"], resolution=resolution, seed=0,
                            patch_size=model.config.patch_size)
        preview_paths = write_previews(model, pairs, out / "previews", device)
    if writer is not None:
        writer.close()
    summary = {
        "steps": step,
        "steps_run": len(step_times),
        "stopped_by": stop,
        "first_loss": first_loss,
        "last_loss": last_loss,
        "seconds": round(time.monotonic() - start, 3),
        "time_per_step_s": round(float(np.mean(step_times)), 4) if step_times else None,
        "pairs_per_s": round(bsz * accum * dist_info.world_size / float(np.mean(step_times)), 3) if step_times else None,
        "skipped_samples": total_skipped,
        "skipped_examples": errors,
        "parameters": count_parameters(model),
        "trainable_parameters": count_parameters(model, trainable_only=True),
        "heldout_init": heldout_init,
        "heldout_final": heldout_final,
        "checkpoint": str(ckpt),
        "previews": [str(p) for p in preview_paths],
        "loadavg": list(os.getloadavg()),
        "config": config,
    }
    atomic_write_json(summary_path, summary)
    say(f"done: step {step}, loss {first_loss} -> {last_loss}, {summary['time_per_step_s']} s/step")
    return summary
