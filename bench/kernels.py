"""What the compiled dressing kernels (datagen/people/kernels.py) cost to compile and to load:
each kernel's first call (CPU-s) in a fresh process with an empty numba cache (what the CI and a new
render worker pay once), then in a second fresh process that loads the cache the first wrote.

    .venv/bin/python bench/kernels.py [--cache-dir DIR]

Both processes use ``NUMBA_CACHE_DIR`` (a fresh temporary directory unless ``--cache-dir``):
numba writes its cache there, as it does in its user-wide cache directory when the package
directory is read-only. Prints per kernel the CPU seconds of its first call, and the totals.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

# Run in the child processes: every kernel called once on tiny inputs, each call timed.
_CHILD = r"""
import json, time
t0 = time.process_time()
import numpy as np
from datagen.people import kernels as k
out = {"import": time.process_time() - t0}
f3 = k.frozen(np.random.default_rng(0).random((8, 3)))
i1 = k.frozen(np.arange(8), np.int64)
calls = {
    "closest_on_candidates": lambda: k.closest_on_candidates(
        np.zeros((2, 3)), np.zeros((2, 3), np.int64), *[np.ones((3, 3))] * 3,
        *[np.ones(3)] * 3, np.ones((3, 3))),
    "cloth_step": lambda: k.cloth_step(
        np.zeros((3, 3)), np.zeros(3), k.frozen([[0, 1], [1, 2]], np.int64), np.ones(2),
        np.ones(2), np.ones(3), 0.1, 2, np.zeros(1, np.int64), np.zeros((1, 3)),
        np.zeros(3, np.int64), np.ones(3)),
    "push_off_vertices": lambda: k.push_off_vertices(
        np.zeros((2, 3)), np.zeros((2, 1), np.int64), np.ones((1, 3)), np.ones((1, 3)),
        np.ones(2), -np.inf),
    "grid_nearest": lambda: k.NearestGrid(np.random.default_rng(1).random((20, 3))).query(
        np.zeros((2, 3)), k=2),
    "fan_witnesses": lambda: k.fan_witnesses(
        f3, f3, f3, f3, f3, f3, k.frozen(np.zeros(9), np.int64), i1, i1, i1,
        k.frozen([0], np.int64), 0.0, 0.04, 1e-3),
    "cross_pairs": lambda: k.cross_pairs(
        f3, f3, f3, f3, f3, f3, k.frozen(np.ones(8)), i1, i1, i1, i1, 0.0, 0.04, 1e-3,
        np.zeros(8, np.int64)),
}
for name, call in calls.items():
    t = time.process_time()
    call()
    out[name] = time.process_time() - t
print(json.dumps(out))
"""


def run_child(cache_dir: str) -> dict[str, float]:
    """The CPU seconds of each first call in a fresh interpreter caching in ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    done = subprocess.run([sys.executable, "-c", _CHILD], env=env, check=True,
                          capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cache-dir", help="numba cache directory (default: a fresh one)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as fresh:
        cache_dir = args.cache_dir or fresh
        cold = run_child(cache_dir)
        warm = run_child(cache_dir)
        files = sum(len(names) for _, _, names in os.walk(cache_dir))
    print(f"{'kernel':24s} {'compile CPU-s':>14s} {'cached CPU-s':>13s}")
    for name in cold:
        print(f"{name:24s} {cold[name]:14.3f} {warm[name]:13.3f}")
    kernels = [n for n in cold if n != "import"]
    print(f"\nfirst calls in all: {sum(cold[n] for n in kernels):.2f} CPU-s with an empty cache, "
          f"{sum(warm[n] for n in kernels):.2f} CPU-s loading it ({files} cache files written)")


if __name__ == "__main__":
    main()
