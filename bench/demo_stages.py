"""Time each stage of ``make demo`` on this machine and print where the time goes.

Usage: ``.venv/bin/python bench/demo_stages.py [--out DIR] [--minutes M]``. Runs the same
commands as the Makefile's ``demo`` target (environment creation excluded), one after another.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(label: str, cmd: list[str], results: list[tuple[str, float]]) -> str:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout + proc.stderr)
        raise SystemExit(f"{label} failed ({proc.returncode})")
    results.append((label, elapsed))
    return proc.stdout + proc.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench-demo")
    parser.add_argument("--minutes", type=float, default=3.0)
    args = parser.parse_args()
    bin_dir = Path(sys.executable).parent
    out = args.out
    results: list[tuple[str, float]] = []
    cache = Path(os.environ.get("ANNY_CACHE_DIR", ROOT / ".cache" / "anny"))
    cold = not any(cache.glob("**/*.pth")) if cache.exists() else True
    log = run("generate", [str(bin_dir / "hamgen"), "generate", "manifests/demo.yaml", "--out",
                           str(out / "demo"), "--force"], results)
    run("validate", [str(bin_dir / "hamgen"), "validate", str(out / "demo")], results)
    run("preview", [str(bin_dir / "hamgen"), "preview", str(out / "demo"), "--out",
                    str(out / "preview.png")], results)
    run("train", [str(bin_dir / "hamtrain"), "fit", "--data", str(out / "demo"), "--out",
                  str(out / "train"), "--minutes", str(args.minutes), "--steps", "100000"], results)
    manifest = json.loads((out / "demo" / "dataset.json").read_text())
    summary = json.loads((out / "train" / "summary.json").read_text())
    total = sum(t for _, t in results)
    print(f"demo: {manifest['scenes']} scenes, {manifest['views']} views at "
          f"{manifest['recipe']['cameras']['width']}x{manifest['recipe']['cameras']['height']}, "
          f"{manifest['recipe']['render']['samples']} spp; Anny cache {'cold' if cold else 'warm'}; "
          f"{os.cpu_count()} CPUs")
    for label, t in results:
        print(f"  {label:<10} {t:8.1f} s  {100 * t / total:5.1f} %")
    print(f"  {'total':<10} {total:8.1f} s")
    for line in log.splitlines():
        if line.startswith("render time:"):
            print(f"  generate breakdown: {line[len('render time: '):]}")
    print(f"  train: {summary.get('steps')} steps, loss {summary.get('first_loss'):.3f} -> "
          f"{summary.get('last_loss'):.3f}, {summary['time_per_step_s']:.3f} s/step")


if __name__ == "__main__":
    main()
