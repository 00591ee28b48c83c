"""Cost and quality of each render preset on one fixed scene with 5 people.

For each preset: seconds per view of the RGB render and of the exact data passes (the
annotation render plus reading its EXR back into the dataset's maps), PSNR of the RGB
against a 256-spp reference of the same views (denoised, so the reference's own noise does not
cap the PSNR), and the peak RSS of the process that rendered it (each preset renders in its own
process).

The data passes are timed once as the pipeline runs them (after the beauty renders) and then
``--rounds`` more times on the same scene, interleaved with the Cycles floor: a 1-sample render
of the same views with a plain black material override, the Combined pass only and glass and
lights excluded, which is the least any 1-sample annotation render of this scene can cost.
Medians are printed, because a single 1-sample render varies by +-15 % on a shared machine.

    .venv/bin/python bench/render.py                       # draft, default, high at 518x392
    .venv/bin/python bench/render.py --presets default --set samples=6 --set adaptive_threshold=0.08
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from datagen.dataset.codecs import decode_png

WIDTH, HEIGHT = 518, 392


def bench_recipe(views: int):
    from datagen.recipe import recipe_from_dict

    return recipe_from_dict({
        "name": "bench-render", "seed": 5, "scenes": 1, "scenes_per_shard": 1,
        "persons": {"count": [5, 5]},
        "cameras": {"views": views, "width": WIDTH, "height": HEIGHT, "rigs": {"arc": 1.0}},
    })


def data_pass_rounds(renderer, built, spec, rounds: int) -> dict[str, list[tuple[float, float]]]:
    """``rounds`` interleaved timings of the annotation passes (render + read back) and of the
    floor layer on an already rendered scene: ``{"data": [...], "floor": [...]}``, each round's
    (CPU s, wall s) summed over the views."""
    from datagen.blender.annotations import floor_layer

    floor = floor_layer(built.scene).name

    def annotate(tmp: Path) -> None:
        for path in renderer.render_annotation_files(built, spec.cameras, tmp).values():
            renderer.maps_from_file(path)

    def bare(tmp: Path) -> None:
        renderer.render_annotation_files(built, spec.cameras, tmp, floor)

    times: dict[str, list[tuple[float, float]]] = {"data": [], "floor": []}
    with tempfile.TemporaryDirectory(prefix="hamgen-bench-") as tmp_name:
        for k in range(rounds):
            for kind, run in ((("data", annotate), ("floor", bare))[:: 1 if k % 2 == 0 else -1]):
                c0, t0 = time.process_time(), time.perf_counter()
                run(Path(tmp_name))
                times[kind].append((time.process_time() - c0, time.perf_counter() - t0))
    return times


def render_one(preset_name: str, overrides: dict[str, float], spec_path: Path, out: Path,
               panel: Path | None = None, rounds: int = 0) -> dict:
    """Render the snapshot scene with one preset in this process; write PNGs, return timings."""
    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.render_presets import preset
    from datagen.spec_io import load_spec

    spec = load_spec(spec_path)
    renderer = BlenderRenderer(RenderSettings(preset=preset(preset_name, **overrides),
                                              device="cpu"))
    t0 = time.perf_counter()
    built = renderer.build(spec)
    result = renderer.render_built(built, spec)
    total = time.perf_counter() - t0
    t = renderer.timings
    times = {"data": [(t.data_cpu_s + t.read_cpu_s, t.data_s + t.read_s)], "floor": []}
    if rounds:
        for kind, more in data_pass_rounds(renderer, built, spec, rounds).items():
            times[kind] += more
    data_cpu = [c for c, _ in times["data"]]
    data_wall = [w for _, w in times["data"]]
    floor_cpu = [c for c, _ in times["floor"]]
    out.mkdir(parents=True, exist_ok=True)
    from PIL import Image

    for view in result:
        Image.fromarray(view.rgb).save(out / f"{view.name}.png")
    if panel is not None:
        from datagen.dataset.preview import view_row

        panel.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(view_row(result[0])).save(panel)
    n = len(result)
    return {"views": n, "persons": len(spec.persons), "total_s": total,
            "build_s": t.build_s, "rgb_s_per_view": t.rgb_s / n,
            "rgb_cpu_s_per_view": t.rgb_cpu_s / n,
            # The data passes include reading their EXR back into the dataset's maps.
            "data_s_per_view": statistics.median(data_wall) / n,
            "data_cpu_s_per_view": statistics.median(data_cpu) / n,
            "data_cpu_s_per_view_all": [c / n for c in data_cpu],
            "floor_cpu_s_per_view": statistics.median(floor_cpu) / n if floor_cpu else None,
            "scene_sha": scene_sha(spec),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def scene_sha(spec) -> str:
    return hashlib.sha256(json.dumps(spec.to_json(), sort_keys=True).encode()).hexdigest()[:12]


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else float(10.0 * np.log10(255.0**2 / mse))


def run_child(name: str, overrides: list[str], spec_path: Path, out: Path,
              panel: Path | None = None, rounds: int = 0) -> dict:
    cmd = [sys.executable, __file__, "--child", name, "--spec", str(spec_path), "--out", str(out),
           "--rounds", str(rounds)]
    if panel is not None:
        cmd += ["--panel", str(panel)]
    for o in overrides:
        cmd += ["--set", o]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise SystemExit(f"render of {name} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def parse_overrides(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        key, _, value = item.partition("=")
        out[key] = int(value) if value.isdigit() else (
            value == "true" if value in ("true", "false") else
            value if not value.replace(".", "", 1).isdigit() else float(value))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--presets", nargs="+", default=["draft", "default", "high"])
    ap.add_argument("--views", type=int, default=2)
    ap.add_argument("--reference-samples", type=int, default=256)
    ap.add_argument("--no-psnr", action="store_true", help="timings only: skip the reference "
                    "render (minutes per view) and print no PSNR")
    ap.add_argument("--set", action="append", default=[], help="override a preset field")
    ap.add_argument("--rounds", type=int, default=4, help="extra timings of the data passes, "
                    "interleaved with the Cycles floor (0: the pipeline's one timing, no floor)")
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "hamgen-bench-render")
    ap.add_argument("--panel", type=Path, help="write view 0 of the default preset as an "
                    "annotation panel (RGB, depth, instances, body mask, template, parts)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--spec", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()

    if args.child:
        print(json.dumps(render_one(args.child, parse_overrides(args.set), args.spec,
                                    args.out / args.child, args.panel, args.rounds)))
        return

    from datagen.spec_io import load_spec

    cores = os.cpu_count()
    # One scene, snapshot once: every preset and the reference render exactly this spec, even
    # while the scene generators change. Delete the folder to bench a fresh scene.
    args.out.mkdir(parents=True, exist_ok=True)
    spec_path = args.out / f"scene-{args.views}v.npz"
    if not spec_path.exists():
        from datagen.scene import build_scene
        from datagen.spec_io import save_spec

        save_spec(build_scene(bench_recipe(args.views), 0), spec_path)
    ref_dir = args.out / f"reference-{args.reference_samples}spp-{args.views}v"
    if not args.no_psnr and not (ref_dir / "done.json").exists():
        # The reference: many samples, no early stop, the high preset's bounces, denoised.
        ref_info = run_child("high", [f"samples={args.reference_samples}",
                                      "adaptive_threshold=0.0005"], spec_path, args.out)
        if ref_dir.exists():
            shutil.rmtree(ref_dir)
        (args.out / "high").rename(ref_dir)
        (ref_dir / "done.json").write_text(json.dumps(ref_info))
    reference = "no reference (--no-psnr)"
    if not args.no_psnr:
        ref_info = json.loads((ref_dir / "done.json").read_text())
        reference = (f"reference {args.reference_samples} spp: "
                     f"{ref_info['rgb_s_per_view']:.1f} s/view")
    spec = load_spec(spec_path)
    print(f"machine: {cores} cores, load average {os.getloadavg()[0]:.2f}; {WIDTH}x{HEIGHT}, "
          f"scene {scene_sha(spec)} with {len(spec.persons)} persons, {args.views} views; "
          f"{reference}")
    print("wall = seconds on this machine now; cpu/c = process CPU seconds / cores, what an "
          "idle machine would take if rendering kept every core busy; data = median of "
          f"{1 + args.rounds} timings; floor = a bare 1-sample render of the same views")
    print(f"{'preset':<8} {'RGB wall':>8} {'RGB cpu/c':>9} {'data wall':>9} {'data cpu/c':>10} "
          f"{'data/RGB':>8} {'floor/RGB':>9} {'PSNR dB':>8} {'min PSNR':>8} {'RSS MB':>7}  "
          "overrides")
    for name in args.presets:
        info = run_child(name, args.set, spec_path, args.out,
                         args.panel if name == "default" else None, args.rounds)
        scores = [float("nan") if args.no_psnr else
                  psnr(decode_png((args.out / name / f"v{v:02d}.png").read_bytes()),
                       decode_png((ref_dir / f"v{v:02d}.png").read_bytes()))
                  for v in range(args.views)]
        rgb_cpu = info["rgb_cpu_s_per_view"]
        floor = info["floor_cpu_s_per_view"]
        print(f"{name:<8} {info['rgb_s_per_view']:>8.2f} {rgb_cpu / cores:>9.2f} "
              f"{info['data_s_per_view']:>9.3f} {info['data_cpu_s_per_view'] / cores:>10.3f} "
              f"{info['data_cpu_s_per_view'] / rgb_cpu:>8.1%} "
              f"{'-' if floor is None else f'{floor / rgb_cpu:.1%}':>9} "
              f"{np.mean(scores):>8.2f} {min(scores):>8.2f} {info['peak_rss_mb']:>7.0f}  "
              f"{' '.join(args.set)}", flush=True)
        print(f"{'':<8} data/RGB of each timing: "
              + " ".join(f"{c / rgb_cpu:.1%}" for c in info["data_cpu_s_per_view_all"]))
    print(f"load average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
