"""Generation throughput per executor, and worker memory over a long run.

Usage: ``.venv/bin/python bench/generate.py [--out DIR] [--part throughput|memory|all]``,
``.venv/bin/python bench/generate.py --part recipe [--recipe YAML] [--recipe-scenes N]`` and
``.venv/bin/python bench/generate.py --costs DIR [DIR ...]``.

throughput: one small recipe rendered with 1 and 2 local workers and with Ray (local instance,
2 workers); prints views/min over the whole command (process start-up included) and over the
steady part (first to last finished scene, from the run's ``scenes.jsonl``).
memory: 50 tiny scenes with one worker, never recycled and recycled every 10 scenes; prints each
scene's resident memory (RSS) and the worker's peak, and the growth of the peak over the run.
recipe: the first N scenes of a full recipe (``manifests/hamst3r.yaml`` by default) rendered end
to end with ``hamgen generate --workers 1`` (one scene per shard, so each is written and
checked on its own: the scenes are those of the full recipe, a scene being a pure function of
the recipe seed and its index), then ``hamgen validate``; prints what ``--costs`` prints.
costs: per scene of finished runs (their ``logs/*/scenes.jsonl``): views, people, wall seconds,
CPU seconds per stage (scene spec, Blender scene build, RGB, data passes, reading them back,
scene record, shard writing) and the worker's peak RSS; then the mean and its extrapolation to
the full recipe's scene count.
Every number is printed next to the load average, since the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
# The stages of a scene's CPU seconds in scenes.jsonl (datagen.pipeline.work.render_scene).
STAGES = {"spec": "scene spec", "blender": "Blender build", "rgb": "RGB", "data": "data passes",
          "read": "read passes", "record": "scene record", "write": "shard write"}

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


def scene_entries(data: Path) -> list[dict]:
    """Every scene a run wrote into ``data/logs/*/scenes.jsonl``, with its people count (from
    the scene record in its shard)."""
    from datagen.dataset.shards import iter_samples, shard_paths

    people = {s.index: len(s.record["persons"]) for path in shard_paths(data)
              for s in iter_samples(path)}
    entries = [json.loads(line) for log in data.glob("logs/*/scenes.jsonl")
               for line in log.read_text().splitlines()]
    return [{**e, "persons": people.get(e["scene"])} for e in sorted(entries, key=lambda e: e["scene"])]


def print_costs(entries: list[dict], scenes: int) -> None:
    """Per scene: views, people, wall s, CPU s per stage, peak RSS; the mean, and the mean
    times ``scenes`` in CPU-hours."""
    head = "".join(f"{label:>15}" for label in STAGES.values())
    print(f"  {'scene':>6}{'views':>6}{'people':>7}{'wall s':>9}{head}{'CPU s':>9}{'peak MiB':>10}")
    totals = []
    for e in entries:
        cpu = e.get("cpu_s", {})
        total = sum(cpu.values())
        totals.append(total)
        cells = "".join(f"{cpu.get(stage, 0.0):>15.1f}" for stage in STAGES)
        print(f"  {e['scene']:>6}{e['views']:>6}{e['persons'] or '?':>7}{e['seconds']:>9.0f}{cells}"
              f"{total:>9.0f}{e['peak_rss_mb']:>10.0f}")
    if not entries:
        print("  no scene finished")
        return
    n = len(entries)
    mean = {stage: sum(e.get("cpu_s", {}).get(stage, 0.0) for e in entries) / n for stage in STAGES}
    per_scene = sum(totals) / n
    print(f"  {'mean':>6}{sum(e['views'] for e in entries) / n:>6.0f}{'':>7}"
          f"{sum(e['seconds'] for e in entries) / n:>9.0f}"
          + "".join(f"{mean[stage]:>15.1f}" for stage in STAGES) + f"{per_scene:>9.0f}")
    print("  share of the CPU: " + ", ".join(f"{label} {100 * mean[stage] / per_scene:.1f} %"
                                              for stage, label in STAGES.items()))
    hours = per_scene * scenes / 3600
    print(f"  {scenes} scenes: {hours:,.0f} CPU-hours (worker CPU; {per_scene / 60:.1f} CPU-min "
          f"per scene); " + ", ".join(f"{nodes} x 16 cores {hours / (16 * nodes):,.1f} h"
                                       for nodes in (1, 10, 100)))


def recipe_cost(out: Path, recipe_path: Path, scenes: int) -> None:
    """The first ``scenes`` scenes of ``recipe_path`` end to end, one per shard, then validated."""
    recipe = yaml.safe_load(recipe_path.read_text())
    full = recipe["scenes"]
    small = {**recipe, "scenes": scenes, "scenes_per_shard": 1}
    print(f"recipe: the first {scenes} of {full} scenes of {recipe_path.name}, 1 worker; "
          f"{os.cpu_count()} CPUs; {load()}", flush=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    wall, _ = run(small, out / "recipe", ["--workers", "1"])
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    print(f"  hamgen generate: {wall:.0f} s wall, {cpu:.0f} CPU-s (the command, its worker "
          f"and its start-up), peak RSS of a process {after.ru_maxrss / 1024:.0f} MiB; {load()}")
    proc = subprocess.run([sys.executable, "-m", "datagen.cli", "validate", str(out / "recipe" / "data")],
                          cwd=ROOT, capture_output=True, text=True, check=False)
    print(f"  hamgen validate: rc {proc.returncode}: {(proc.stdout + proc.stderr).strip()[-300:]}")
    print_costs(scene_entries(out / "recipe" / "data"), full)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench-generate")
    parser.add_argument("--part", choices=("throughput", "memory", "recipe", "all"), default="all",
                        help="all = throughput and memory")
    parser.add_argument("--recipe", type=Path, default=ROOT / "manifests" / "hamst3r.yaml")
    parser.add_argument("--recipe-scenes", type=int, default=2)
    parser.add_argument("--costs", type=Path, nargs="+", default=[],
                        help="print the per-scene costs of these finished runs' output folders")
    parser.add_argument("--concurrent", action="store_true",
                        help="memory: run the two configurations at the same time")
    parser.add_argument("--memory-scenes", type=int, default=MEMORY["scenes"])
    args = parser.parse_args()
    os.environ.setdefault("ANNY_CACHE_DIR", str(ROOT / ".cache" / "anny"))
    if args.costs:
        scenes = yaml.safe_load(args.recipe.read_text())["scenes"]
        print(f"costs of {', '.join(map(str, args.costs))}; extrapolated to {scenes} scenes "
              f"({args.recipe.name})")
        print_costs([e for data in args.costs for e in scene_entries(data)], scenes)
        return
    if args.part == "recipe":
        recipe_cost(args.out, args.recipe, args.recipe_scenes)
        return
    if args.part in ("throughput", "all"):
        throughput(args.out)
    if args.part in ("memory", "all"):
        MEMORY["scenes"] = args.memory_scenes
        memory(args.out, args.concurrent)


if __name__ == "__main__":
    main()
