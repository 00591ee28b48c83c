"""Loader throughput: pairs/s of the training stream (decode + covisibility pair choice + crop/
resize to the training resolution + colour jitter + collate), in one process (= one core).

    .venv/bin/python bench/loader_pairs.py DATASET [--resolution 518x392] [--pairs 64]

Prints pairs per wall second and pairs per CPU second of this process (the per-core figure; on
a shared machine the wall figure is lower), with os.getloadavg().
"""

from __future__ import annotations

import argparse
import os
import time

import torch

from training.data import PairStream, SourceSpec, StreamConfig


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("data")
    ap.add_argument("--resolution", default="518x392")
    ap.add_argument("--pairs", type=int, default=64)
    ap.add_argument("--batch-size", type=int, default=4)
    args = ap.parse_args()
    torch.set_num_threads(1)
    w, h = (int(x) for x in args.resolution.split("x"))
    stream = PairStream([SourceSpec(args.data)], batch_size=args.batch_size, seed=0,
                        config=StreamConfig(resolutions=((w, h),), shuffle_buffer=16))
    it = iter(stream)
    next(it)  # warm-up: opens shards, fills the shuffle buffer
    n = 0
    t0, c0 = time.perf_counter(), time.process_time()
    while n < args.pairs:
        v1, _, _ = next(it)
        n += v1["img"].shape[0]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    native = "x".join(str(x) for x in v1["img"].shape[-1:-3:-1])
    print(f"loader {w}x{h} (batch tensors {native}), {n} pairs: {n / wall:.1f} pairs/s wall, "
          f"{n / cpu:.1f} pairs per CPU-second (one core); loadavg {os.getloadavg()}")


if __name__ == "__main__":
    main()
