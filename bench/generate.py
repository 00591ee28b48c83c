"""Generation throughput per executor, and worker memory over a long run.

Usage: ``.venv/bin/python bench/generate.py [--out DIR] [--part throughput|memory|all]``

throughput: one small recipe rendered with 1 and 2 local workers and with Ray (local instance,
2 workers); prints views/min over the whole command (process start-up included) and over the
steady part (first to last finished scene, from the run's ``scenes.jsonl``).
memory: 50 tiny scenes with one worker, never recycled and recycled every 10 scenes; prints each
scene's resident memory (RSS) and the worker's peak, and the growth of the peak over the run.
Every number is printed next to the load average, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]

# One furnished single room of moderate size (the rooms engine without apartments).
ROOM = {"types": {"bedroom": 1.0, "living": 1.0}, "area_m2": {"bedroom": [9.0, 14.0],
        "living": [15.0, 22.0]}, "apartment_prob": 0.0}
THROUGHPUT = {
    "name": "bench-throughput", "seed": 3, "scenes": 8, "scenes_per_shard": 1,
    "room": ROOM,
    "persons": {"count": [1, 3]},
    "cameras": {"views": 3, "width": 128, "height": 96, "rigs": {"arc": 1.0}},
    "render": {"preset": "draft"},
}
MEMORY = {
    "name": "bench-memory", "seed": 4, "scenes": 50, "scenes_per_shard": 1,
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 12.0]},
             "apartment_prob": 0.0},
    "persons": {"count": [1, 2]},
    "cameras": {"views": 2, "width": 64, "height": 48, "rigs": {"arc": 1.0}},
    "render": {"preset": "draft"},
}


def load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def run(recipe: dict, out: Path, args: list[str]) -> tuple[float, list[dict]]:
    """Wall seconds of one ``hamgen generate`` and its per-scene log entries."""
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    path = out / "recipe.yaml"
    path.write_text(yaml.safe_dump(recipe))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "datagen.cli", "generate", str(path),
                           "--out", str(out / "data"), *args], cwd=ROOT, capture_output=True,
                          check=False, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        raise SystemExit(f"hamgen generate {' '.join(args)} failed ({proc.returncode})")
    entries = [json.loads(line) for log in (out / "data" / "logs").glob("*/scenes.jsonl")
               for line in log.read_text().splitlines()]
    return wall, sorted(entries, key=lambda e: e["t"])


def throughput(out: Path) -> None:
    print(f"throughput: {THROUGHPUT['scenes']} scenes x {THROUGHPUT['cameras']['views']} views "
          f"at {THROUGHPUT['cameras']['width']}x{THROUGHPUT['cameras']['height']}, draft preset; "
          f"{os.cpu_count()} CPUs")
    print(f"  {'executor':<18}{'wall s':>8}{'views/min':>11}{'steady views/min':>18}  load")
    for label, args in (("local, 1 worker", ["--workers", "1"]),
                        ("local, 2 workers", ["--workers", "2"]),
                        ("ray, 2 workers", ["--executor", "ray", "--workers", "2"])):
        before = load()
        wall, entries = run(THROUGHPUT, out / label.replace(", ", "-").replace(" ", ""), args)
        views_total = sum(e["views"] for e in entries)
        first, last = entries[0], entries[-1]
        steady_views = sum(e["views"] for e in entries[1:])
        steady = 60 * steady_views / (last["t"] - first["t"]) if len(entries) > 1 else 0.0
        print(f"  {label:<18}{wall:>8.1f}{60 * views_total / wall:>11.1f}{steady:>18.1f}  "
              f"{before} -> {load()}", flush=True)


def memory(out: Path, concurrent: bool) -> None:
    """RSS of one worker over the run, never recycled and recycled every 10 scenes (the two
    runs one after the other, or at the same time with ``concurrent``: RSS does not depend on
    it, wall time does)."""
    print(f"memory: {MEMORY['scenes']} scenes at {MEMORY['cameras']['width']}x"
          f"{MEMORY['cameras']['height']}, 1 worker per run"
          f"{', both runs at the same time' if concurrent else ''}")
    configs = (("no recycling", 1000), ("recycle every 10", 10))
    before = load()
    results: dict[str, tuple[float, list[dict]]] = {}

    def one(label: str, recycle: int) -> None:
        recipe = {**MEMORY, "workers": {"recycle_after": recycle}}
        results[label] = run(recipe, out / f"memory-{recycle}", ["--workers", "1"])

    if concurrent:
        threads = [threading.Thread(target=one, args=c) for c in configs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    else:
        for c in configs:
            one(*c)
    curves = {}
    for label, _ in configs:
        wall, entries = results[label]
        curves[label] = entries
        pids = sorted({e["pid"] for e in entries}, key=[e["pid"] for e in entries].index)
        peaks = [e["peak_rss_mb"] for e in entries]
        print(f"  {label}: {wall:.0f} s, {len(pids)} worker process(es); peak RSS first scene "
              f"{peaks[0]:.0f} MiB, last {peaks[-1]:.0f} MiB, max {max(peaks):.0f} MiB "
              f"({100 * (max(peaks) / peaks[0] - 1):+.1f} % over the run); {before} -> {load()}",
              flush=True)
        per_worker = [max(e["peak_rss_mb"] for e in entries if e["pid"] == pid) for pid in pids]
        print(f"    peak RSS per worker process: {', '.join(f'{p:.0f}' for p in per_worker)} MiB "
              f"(spread {100 * (max(per_worker) / min(per_worker) - 1):.1f} %)")
    print("  RSS curve (MiB; rss / worker peak so far, per scene in render order):")
    labels = list(curves)
    print(f"  {'scene#':>6}" + "".join(f"{lab:>28}" for lab in labels))
    for k in range(max(len(c) for c in curves.values())):
        cells = []
        for lab in labels:
            e = curves[lab][k] if k < len(curves[lab]) else None
            cells.append(f"{e['rss_mb']:>10.0f} / {e['peak_rss_mb']:<6.0f} pid {e['pid']:<6}"
                         if e else " " * 28)
        print(f"  {k:>6}" + "".join(f"{c:>28}" for c in cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench-generate")
    parser.add_argument("--part", choices=("throughput", "memory", "all"), default="all")
    parser.add_argument("--concurrent", action="store_true",
                        help="memory: run the two configurations at the same time")
    parser.add_argument("--memory-scenes", type=int, default=MEMORY["scenes"])
    args = parser.parse_args()
    os.environ.setdefault("ANNY_CACHE_DIR", str(ROOT / ".cache" / "anny"))
    if args.part in ("throughput", "all"):
        throughput(args.out)
    if args.part in ("memory", "all"):
        MEMORY["scenes"] = args.memory_scenes
        memory(args.out, args.concurrent)


if __name__ == "__main__":
    main()
