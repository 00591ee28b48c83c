"""Blender build time, peak memory and RGB cost per view of default-recipe rooms, with their
clutter and without (the same room layout: the baseline drops the meshes of clutter categories);
with ``--flat`` also the cluttered rooms with every textured material replaced by a plain one of
its colour (what the shaders' detail costs).

For each scene index, each variant renders in a fresh process (so its peak RSS is its own),
the two variants interleaved scene by scene: the scene's room and cameras from
``datagen.scene.build_scene`` (people left out), ``--views`` of its views at the recipe's size,
the default render preset. Prints per scene and variant: objects, mesh datablocks, Blender build
seconds (wall and CPU), RGB seconds per view (wall and CPU), peak RSS; then the medians and the ratio of the
cluttered rooms' RGB per view to the baseline's.

    .venv/bin/python bench/rooms_render.py --scenes 6 --views 2
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

VARIANTS = ("no-clutter", "clutter")
FLAT = "flat-shaders"


def worker(seed: int, index: int, variant: str, views: int) -> dict:
    from datagen.blender.bpy_helpers import mesh_datablock_count
    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import Recipe
    from datagen.rooms.clutter import CLUTTER
    from datagen.scene import build_scene
    from datagen.spec import Material

    recipe = Recipe(seed=seed)
    spec = build_scene(recipe, index)
    spec.persons = []
    spec.cameras = spec.cameras[:views]
    if variant == "no-clutter":
        spec.room.meshes = [m for m in spec.room.meshes if m.category not in CLUTTER]
    elif variant == FLAT:
        for m in spec.room.meshes:
            m.materials = [mat if mat.kind in ("glass", "emission") else
                           Material(mat.base_color, mat.base_color, 1.0, mat.roughness, kind="plastic",
                                    metallic=mat.metallic) for mat in m.materials]
    renderer = BlenderRenderer(render_settings(recipe.render))
    t0, c0 = time.perf_counter(), time.process_time()
    built = renderer.build(spec)
    build_s, build_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    meshes = mesh_datablock_count()
    renderer.render_built(built, spec)
    t = renderer.timings
    return {"index": index, "variant": variant, "objects": len(spec.room.meshes), "datablocks": meshes,
            "faces": int(sum(len(m.faces) for m in spec.room.meshes)), "build_s": build_s, "build_cpu_s": build_cpu_s,
            "rgb_s": t.rgb_s / len(spec.cameras), "rgb_cpu_s": t.rgb_cpu_s / len(spec.cameras),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=6)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--views", type=int, default=2)
    parser.add_argument("--flat", action="store_true", help="also the flat-shader variant")
    parser.add_argument("--worker", nargs=2, metavar=("INDEX", "VARIANT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print("RESULT " + json.dumps(worker(args.seed, int(args.worker[0]), args.worker[1], args.views)))
        return
    variants = VARIANTS + ((FLAT,) if args.flat else ())
    rows: dict[str, list[dict]] = {v: [] for v in variants}
    for index in range(args.first, args.first + args.scenes):
        for variant in variants:
            out = subprocess.run([sys.executable, __file__, "--seed", str(args.seed), "--views", str(args.views),
                                  "--worker", str(index), variant], check=False, capture_output=True, text=True)
            lines = [line for line in out.stdout.splitlines() if line.startswith("RESULT ")]
            if out.returncode != 0 or not lines:
                raise SystemExit(f"scene {index} {variant} failed:\n{out.stderr[-3000:]}")
            row = json.loads(lines[-1][len("RESULT "):])
            rows[variant].append(row)
            print(f"scene {index:3d} {variant:12s} meshes {row['objects']:4d} datablocks {row['datablocks']:4d} "
                  f"faces {row['faces']:7d} build {row['build_s']:5.2f} s (CPU {row['build_cpu_s']:4.2f} s)  RGB/view {row['rgb_s']:5.2f} s "
                  f"(CPU {row['rgb_cpu_s']:5.2f} s)  peak RSS {row['peak_rss_mb']:6.0f} MB", flush=True)
    med = {v: {k: statistics.median(r[k] for r in rows[v]) for k in ("build_s", "build_cpu_s", "rgb_s", "rgb_cpu_s", "peak_rss_mb")}
           for v in variants}
    for v in variants:
        m = med[v]
        print(f"median {v:12s} build {m['build_s']:5.2f} s (CPU {m['build_cpu_s']:4.2f} s)  RGB/view {m['rgb_s']:5.2f} s (CPU {m['rgb_cpu_s']:5.2f} s)"
              f"  peak RSS {m['peak_rss_mb']:6.0f} MB")
    ratios = [c["rgb_s"] / b["rgb_s"] for b, c in zip(rows["no-clutter"], rows["clutter"])]
    cpu_ratios = [c["rgb_cpu_s"] / b["rgb_cpu_s"] for b, c in zip(rows["no-clutter"], rows["clutter"])]
    print(f"RGB per view, clutter / no clutter: median {statistics.median(ratios):.2f}x wall, "
          f"{statistics.median(cpu_ratios):.2f}x CPU (goal <= 1.5x); load average {os.getloadavg()}")
    if args.flat:
        flat = [c["rgb_s"] / f["rgb_s"] for f, c in zip(rows[FLAT], rows["clutter"])]
        print(f"RGB per view, textured / flat shaders: median {statistics.median(flat):.2f}x wall")


if __name__ == "__main__":
    main()
