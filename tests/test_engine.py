"""Engine tests: Trainer steps overfitting one batch, a resumed Trainer continuing bit-exactly, DDP
gradient equivalence (2 gloo processes), kill -9 and resume on the same loss trajectory,
non-finite stop, checkpoints and load_model, schedule, log sinks."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp
from synthetic import tiny_config, write_dataset

from training.config import OptimConfig, config_from_dict
from training.data import PairStream, SourceSpec, StreamConfig
from training.data.stream import collate_views, first_pairs
from training.engine import (
    CheckpointError,
    NonFiniteLoss,
    Trainer,
    fit,
    load_checkpoint,
    load_model,
)
from training.engine.distributed import DistInfo
from training.engine.optim import lr_factor, param_groups
from training.engine.sinks import ConsoleSink, JsonlSink, Sinks, TensorBoardSink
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


def fixed_batch(dataset_dir: Path, seed: int = 1, size: int = 2) -> tuple[dict, dict]:
    """One batch at 56 x 42 without augmentation."""
    stream = PairStream([SourceSpec(str(dataset_dir))], batch_size=size, seed=seed,
                        config=StreamConfig(resolutions=((56, 42),), zoom_max=1.0, brightness=0, contrast=0,
                                            saturation=0))
    v1, v2, _ = next(iter(stream))
    return v1, v2


def test_overfit_one_batch(dataset_dir):
    """Tiny model, Trainer steps on one batch: each supervised quantity (3D error, segmentation
    CE / BCE / dice, DensePose L2, body-mask BCE; the mean of the last 5 steps) falls by >= 90 %."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small ops: one thread is several times faster than two on a busy machine
    try:
        batch = fixed_batch(dataset_dir)
        trainer = Trainer(build_model("tiny", freeze_encoder=False),
                          HAMSt3RLoss(LossConfig(seg_points=128, match_max=128, lambda_seg=0.1)),
                          OptimConfig(lr=2e-3, weight_decay=0.0, warmup_steps=5, min_lr_ratio=1.0, grad_clip=1.0),
                          total_steps=1000)
        keys = ("regr", "seg_ce", "seg_bce", "seg_dice", "raw_densepose", "raw_body")
        results = [trainer.step([batch]) for _ in range(STEPS_OVERFIT)]
    finally:
        torch.set_num_threads(threads)
    assert [r.step for r in results] == list(range(1, STEPS_OVERFIT + 1)) and trainer.global_step == STEPS_OVERFIT
    assert results[-1].loss < 0.5 * results[0].loss and results[0].grad_norm > 0
    for k in keys:
        last = sum(r.terms[k] for r in results[-5:]) / 5
        assert last <= 0.1 * results[0].terms[k], (k, results[0].terms[k], last)


STEPS_OVERFIT = 180


def test_trainer_resume_continues_bit_exactly(dataset_dir, tmp_path):
    """Four steps of two micro-batches each straight through equal, bit for bit (losses, loss
    terms, learning rates, weights), two steps, a checkpoint, and two more steps of a fresh
    trainer resumed from it."""
    it = iter(PairStream([SourceSpec(str(dataset_dir))], batch_size=1, seed=2,
                         config=StreamConfig(resolutions=((56, 42),), shuffle_buffer=2)))
    batches = [[next(it)[:2] for _ in range(2)] for _ in range(4)]
    optim = OptimConfig(lr=1e-3, warmup_steps=1)

    def trainer(seed: int) -> Trainer:
        return Trainer(build_model("tiny", seed=seed, freeze_encoder=False),
                       HAMSt3RLoss(LossConfig(seg_points=64, match_max=64)), optim, total_steps=4)

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        straight = trainer(0)
        reference = [straight.step(b) for b in batches]
        first = trainer(0)
        for b in batches[:2]:
            first.step(b)
        first.save(tmp_path / "checkpoint.pt")
        resumed = trainer(7)  # other initial weights: all of them must come from the checkpoint
        assert resumed.resume(tmp_path / "checkpoint.pt") == 2
        got = [resumed.step(b) for b in batches[2:]]
    finally:
        torch.set_num_threads(threads)
    assert got == reference[2:] and got[0].step == 3
    for (name, a), b in zip(straight.model.state_dict().items(), resumed.model.state_dict().values()):
        assert torch.equal(a, b), name
    other = Trainer(build_model("tiny", inst_queries=4), HAMSt3RLoss(), optim, total_steps=4)
    with pytest.raises(CheckpointError, match="made for another model"):
        other.resume(tmp_path / "checkpoint.pt")


def test_non_finite_loss_stops_before_the_update(dataset_dir):
    trainer = Trainer(build_model("tiny", freeze_encoder=False), HAMSt3RLoss(LossConfig(seg_points=64, match_max=64)),
                      OptimConfig(), total_steps=10)
    v1, v2 = fixed_batch(dataset_dir)
    before = {k: v.clone() for k, v in trainer.model.state_dict().items()}
    bad = {**v1, "img": torch.full_like(v1["img"], float("nan"))}
    with pytest.raises(NonFiniteLoss, match=r"^step 1: non-finite loss"):
        trainer.step([(bad, v2)])
    assert trainer.global_step == 0
    assert all(torch.equal(before[k], v) for k, v in trainer.model.state_dict().items())


def _ddp_worker(rank: int, world: int, init_file: str, batch_file: str, out_file: str) -> None:
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world)
    try:
        v1, v2 = torch.load(batch_file, weights_only=True)
        n = v1["img"].shape[0] // world

        def part(v):
            return {k: (part(x) if isinstance(x, dict) else x[rank * n:(rank + 1) * n]) for k, x in v.items()}

        trainer = Trainer(build_model("tiny", freeze_encoder=False), HAMSt3RLoss(LossConfig(seg_points=64, match_max=64)),
                          OptimConfig(grad_clip=0.0), total_steps=10, dist=DistInfo(rank=rank, world_size=world))
        result = trainer.step([(part(v1), part(v2))])
        if rank == 0:
            grads = {k: p.grad for k, p in trainer.model.named_parameters() if p.grad is not None}
            torch.save({"grads": grads, "loss": result.loss}, out_file)
    finally:
        dist.destroy_process_group()


def test_ddp_two_processes_match_one_process(dataset_dir, tmp_path):
    """A Trainer step under DDP (2 gloo processes, half the batch each) has the gradients and
    the loss of one process's step on the whole batch."""
    torch.set_num_threads(max(1, torch.get_num_threads()))
    pairs = first_pairs(SourceSpec(str(dataset_dir)), 4, resolution=(56, 42), pairs_per_scene=1)
    v1 = collate_views([p[0] for p in pairs])
    v2 = collate_views([p[1] for p in pairs])
    v1 = {k: v for k, v in v1.items() if k not in ("dataset", "label", "instance")}
    v2 = {k: v for k, v in v2.items() if k not in ("dataset", "label", "instance")}
    torch.save((v1, v2), tmp_path / "batch.pt")
    mp.spawn(_ddp_worker, args=(2, str(tmp_path / "init"), str(tmp_path / "batch.pt"), str(tmp_path / "grads.pt")),
             nprocs=2, join=True)
    got = torch.load(tmp_path / "grads.pt", weights_only=True)
    ddp = got["grads"]
    trainer = Trainer(build_model("tiny", freeze_encoder=False), HAMSt3RLoss(LossConfig(seg_points=64, match_max=64)),
                      OptimConfig(grad_clip=0.0), total_steps=10)
    loss = trainer.step([(v1, v2)]).loss
    single = {k: p.grad for k, p in trainer.model.named_parameters() if p.grad is not None}
    assert math.isclose(got["loss"], loss, rel_tol=1e-5)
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
    cfg = dataclasses.replace(cfg, optim=dataclasses.replace(cfg.optim, lr=1e12, grad_clip=0.0, warmup_steps=0))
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
    assert config_from_dict(config) == cfg  # the stored config is the schema's plain data
    assert config["model"]["resolved"] == model.config.to_dict()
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


def test_log_sinks_keep_their_own_schedules(tmp_path):
    log = tmp_path / "log.jsonl"
    jsonl = JsonlSink(log)
    for step in (1, 2, 3):
        jsonl.scalars(step, "train", {"loss": float(step)})
    jsonl.scalars(3, "heldout", {"regr": 1.0})  # log.jsonl holds step records only
    jsonl.close()
    assert [json.loads(line) for line in log.read_text().splitlines()] == [
        {"step": s, "loss": float(s)} for s in (1, 2, 3)]
    resumed = JsonlSink(log, start_step=2)  # a run resumed at step 2 rewrites what came after
    resumed.scalars(3, "train", {"loss": 9.0})
    resumed.close()
    assert [json.loads(line)["loss"] for line in log.read_text().splitlines()] == [1.0, 2.0, 9.0]
    JsonlSink(log).close()
    assert log.read_text() == ""  # a fresh run starts the log anew

    lines: list[str] = []
    console = Sinks([ConsoleSink(lines.append, log_every=3)])
    for step in range(1, 7):
        console.scalars(step, "train", {"loss": 1.0, "regr": 0.5, "step_s": 0.1, "pairs_s": 2.0})
    assert [line.split(":")[0] for line in lines] == ["step 1", "step 3", "step 6"]

    drawn: list[int] = []
    tb = TensorBoardSink(tmp_path / "tb", log_every=2, image_every=3)
    for step in range(1, 7):
        tb.image(step, "panels", lambda step=step: (drawn.append(step), np.zeros((4, 4, 3), np.uint8))[1])
        tb.scalars(step, "train", {"loss": 1.0, "grad_norm": None})
    tb.close()
    assert drawn == [3, 6] and any((tmp_path / "tb").iterdir())  # images drawn only when shown
