"""Engine tests: overfitting one batch, DDP gradient equivalence (2 gloo processes), kill -9 and
resume on the same loss trajectory, non-finite stop, checkpoints and load_model, schedule."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from test_training_synth import tiny_config, write_dataset

from training.data import PairStream, SourceSpec, StreamConfig
from training.data.stream import collate_views, first_pairs
from training.engine import (
    CheckpointError,
    NonFiniteLoss,
    fit,
    forward_backward,
    load_checkpoint,
    load_model,
)
from training.engine.optim import build_optimizer, lr_factor, param_groups
from training.losses import HAMSt3RLoss, LossConfig
from training.model import build_model

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("engine") / "ds", n_shards=2, per_shard=2)


def test_schedule_and_no_decay_groups():
    assert lr_factor(0, warmup=10, total=100, min_ratio=0.1) == pytest.approx(0.1)
    assert lr_factor(9, warmup=10, total=100, min_ratio=0.1) == pytest.approx(1.0)
    assert lr_factor(10, warmup=10, total=100, min_ratio=0.1) == pytest.approx(1.0)
    assert lr_factor(55, warmup=10, total=100, min_ratio=0.1) == pytest.approx(0.55)
    assert lr_factor(100, warmup=10, total=100, min_ratio=0.1) == pytest.approx(0.1)
    model = build_model("tiny", freeze_encoder=False)
    decay, no_decay = param_groups(model, 0.05)
    names = {id(p): n for n, p in model.named_parameters()}
    nd = {names[id(p)] for p in no_decay["params"]}
    assert no_decay["weight_decay"] == 0.0 and decay["weight_decay"] == 0.05
    assert "dec_norm.weight" in nd and "decoder_embed.bias" in nd and "encoder.pos_embed" in nd
    assert all(p.ndim >= 2 for p in decay["params"])


def test_overfit_one_batch(dataset_dir):
    """Tiny model, one batch: each supervised quantity (3D error, segmentation CE / BCE / dice,
    DensePose L2, body-mask BCE; the mean of the last 5 steps) falls by >= 90 %."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small ops: one thread is several times faster than two on a busy machine
    try:
        stream = PairStream([SourceSpec(str(dataset_dir))], batch_size=2, seed=1,
                            config=StreamConfig(resolutions=((56, 42),), zoom_max=1.0, brightness=0, contrast=0,
                                                saturation=0))
        v1, v2, _ = next(iter(stream))
        model = build_model("tiny", freeze_encoder=False)
        crit = HAMSt3RLoss(LossConfig(seg_points=128, match_max=128, lambda_seg=0.1))
        opt, sched = build_optimizer(model, {"lr": 2e-3, "weight_decay": 0.0, "betas": [0.9, 0.95],
                                             "warmup_steps": 5, "min_lr_ratio": 1.0}, 1000)
        keys = ("regr", "seg_ce", "seg_bce", "seg_dice", "raw_densepose", "raw_body")
        history = []
        for _ in range(STEPS_OVERFIT):
            opt.zero_grad()
            _, d = forward_backward(model, crit, v1, v2, batch_total=2)
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            sched.step()
            history.append({k: d[k] for k in keys})
    finally:
        torch.set_num_threads(threads)
    for k in keys:
        last = sum(h[k] for h in history[-5:]) / 5
        assert last <= 0.1 * history[0][k], (k, history[0][k], last)


STEPS_OVERFIT = 180


def _ddp_worker(rank: int, world: int, init_file: str, batch_file: str, out_file: str) -> None:
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world)
    try:
        v1, v2 = torch.load(batch_file, weights_only=True)
        n = v1["img"].shape[0] // world

        def part(v):
            return {k: (part(x) if isinstance(x, dict) else x[rank * n:(rank + 1) * n]) for k, x in v.items()}

        model = torch.nn.parallel.DistributedDataParallel(build_model("tiny", freeze_encoder=False))
        crit = HAMSt3RLoss(LossConfig(seg_points=64, match_max=64))
        forward_backward(model, crit, part(v1), part(v2), batch_total=n)
        if rank == 0:
            torch.save({k: p.grad for k, p in model.module.named_parameters() if p.grad is not None}, out_file)
    finally:
        dist.destroy_process_group()


def test_ddp_two_processes_match_one_process(dataset_dir, tmp_path):
    torch.set_num_threads(max(1, torch.get_num_threads()))
    pairs = first_pairs(SourceSpec(str(dataset_dir)), 4, resolution=(56, 42), pairs_per_scene=1)
    v1 = collate_views([p[0] for p in pairs])
    v2 = collate_views([p[1] for p in pairs])
    v1 = {k: v for k, v in v1.items() if k not in ("dataset", "label", "instance")}
    v2 = {k: v for k, v in v2.items() if k not in ("dataset", "label", "instance")}
    torch.save((v1, v2), tmp_path / "batch.pt")
    mp.spawn(_ddp_worker, args=(2, str(tmp_path / "init"), str(tmp_path / "batch.pt"), str(tmp_path / "grads.pt")),
             nprocs=2, join=True)
    ddp = torch.load(tmp_path / "grads.pt", weights_only=True)
    model = build_model("tiny", freeze_encoder=False)
    forward_backward(model, HAMSt3RLoss(LossConfig(seg_points=64, match_max=64)), v1, v2, batch_total=4)
    single = {k: p.grad for k, p in model.named_parameters() if p.grad is not None}
    assert set(ddp) == set(single) and len(single) > 50
    flat_d = torch.cat([ddp[k].flatten() for k in single])
    flat_s = torch.cat([single[k].flatten() for k in single])
    assert float((flat_d - flat_s).norm() / flat_s.norm()) < 1e-4
    scale = float(flat_s.abs().max())
    for k, g in single.items():  # float32 reduction order differs: compare at the largest gradient's scale
        assert float((ddp[k] - g).abs().max()) <= 1e-4 * scale, k


def _run_cli(data: Path, out: Path, steps: int) -> subprocess.Popen:
    args = [sys.executable, "-m", "training.cli", "fit", "--data", str(data), "--out", str(out), "--steps", str(steps),
            "--resolution", "84x56", "--threads", "1", "--checkpoint-every", "2", "train.progress=false",
            "train.tensorboard=false", "train.previews=0", "loss.seg_points=64", "loss.match_max=64",
            "data.shuffle_buffer=3"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _losses(out: Path) -> list[tuple[int, float]]:
    return [(r["step"], r["loss"]) for r in map(json.loads, (out / "log.jsonl").read_text().splitlines())]


def test_kill_9_then_resume_continues_the_same_trajectory(dataset_dir, tmp_path):
    steps = 8
    ref = _run_cli(dataset_dir, tmp_path / "ref", steps)
    assert ref.wait(timeout=600) == 0, ref.stdout.read()
    reference = _losses(tmp_path / "ref")
    assert [s for s, _ in reference] == list(range(1, steps + 1))

    out = tmp_path / "killed"
    proc = _run_cli(dataset_dir, out, steps)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline:
        if (out / "log.jsonl").is_file() and len((out / "log.jsonl").read_text().splitlines()) >= 3:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved = load_checkpoint(out / "checkpoint.pt")["step"]
    assert 2 <= saved < steps
    resumed = _run_cli(dataset_dir, out, steps)
    text = resumed.communicate(timeout=600)[0]
    assert resumed.returncode == 0, text
    assert f"resumed from {out / 'checkpoint.pt'} at step {saved}" in text
    got = _losses(out)
    assert [s for s, _ in got] == list(range(1, steps + 1))
    for (s, a), (_, b) in zip(got, reference):
        assert math.isclose(a, b, rel_tol=1e-5, abs_tol=1e-6), (s, a, b)


def test_non_finite_loss_stops_naming_the_step(dataset_dir, tmp_path):
    cfg = tiny_config(dataset_dir, steps=20)
    cfg["optim"]["lr"] = 1e12
    cfg["optim"]["grad_clip"] = 0.0
    cfg["optim"]["warmup_steps"] = 0
    with pytest.raises(NonFiniteLoss, match=r"step \d+: non-finite loss"):
        fit(cfg, tmp_path / "nan", log=None)


def test_checkpoint_is_plain_and_load_model_rebuilds(dataset_dir, tmp_path):
    cfg = tiny_config(dataset_dir, steps=2)
    fit(cfg, tmp_path / "run", log=None)
    ckpt = tmp_path / "run" / "checkpoint.pt"
    state = torch.load(ckpt, weights_only=True)  # plain data only
    assert state["step"] == 2 and state["config"]["model"]["size"] == "tiny" and state["scheduler"]["last_epoch"] == 2
    model, config = load_model(ckpt)
    assert not model.training and config["train"]["steps"] == 2
    img = torch.rand(1, 3, 42, 56) * 2 - 1
    with torch.no_grad():
        a, _ = model(img, img)
    fresh = build_model("tiny", freeze_encoder=False)
    fresh.load_state_dict(state["model"])
    with torch.no_grad():
        b, _ = fresh.eval()(img, img)
    assert torch.equal(a["pts3d"], b["pts3d"])
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="bad.pt"):
        load_model(bad)
    torch.save({"format": "other"}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="other.pt"):
        load_checkpoint(tmp_path / "other.pt")
    assert not list((tmp_path / "run").glob("*.tmp"))
