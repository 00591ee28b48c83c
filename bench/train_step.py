"""Train-step throughput of the tiny, small and base models on this CPU: one ``Trainer.step``
(forward + all HAMSt3R losses + backward + AdamW step) on one fixed batch of real pairs.

    .venv/bin/python bench/train_step.py DATASET [--sizes tiny small base] [--resolution 224x168]
                                         [--batch-size 2] [--steps 3] [--threads 2]

Prints, per size, wall seconds per step, pairs/s and CPU seconds per step, with os.getloadavg().
Base follows the paper's encoder (ViT-B/14, frozen) and decoder (768/12/12).
"""

from __future__ import annotations

import argparse
import os
import time

import torch

from training.config import OptimConfig
from training.data import PairStream, SourceSpec, StreamConfig
from training.engine import Trainer
from training.losses import HAMSt3RLoss
from training.model import build_model, count_parameters


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("--sizes", nargs="+", default=["tiny", "small", "base"])
    ap.add_argument("--resolution", default="224x168")
    ap.add_argument("--batch-size", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    w, h = (int(x) for x in args.resolution.split("x"))
    stream = PairStream([SourceSpec(args.data)], batch_size=args.batch_size, seed=0,
                        config=StreamConfig(resolutions=((w, h),)))
    v1, v2, _ = next(iter(stream))
    crit = HAMSt3RLoss()
    for size in args.sizes:
        frozen = size != "tiny"  # the paper freezes its (pretrained) encoder; tiny trains from scratch
        model = build_model(size, freeze_encoder=frozen)
        trainer = Trainer(model, crit, OptimConfig(weight_decay=0.05, warmup_steps=0, min_lr_ratio=1.0, grad_clip=0.0),
                          total_steps=100)
        times, cpus = [], []
        for k in range(args.steps + 1):
            t0, c0 = time.perf_counter(), time.process_time()
            trainer.step([(v1, v2)])
            if k:  # the first step warms up allocators
                times.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - c0)
        s = sum(times) / len(times)
        print(f"{size}: {count_parameters(model) / 1e6:.1f}M params ({count_parameters(model, True) / 1e6:.1f}M trained), "
              f"{w}x{h}, batch {args.batch_size}: {s:.2f} s/step, {args.batch_size / s:.3f} pairs/s, "
              f"{sum(cpus) / len(cpus):.2f} CPU s/step, {args.threads} threads; loadavg {os.getloadavg()}", flush=True)
        del model, trainer


if __name__ == "__main__":
    main()
