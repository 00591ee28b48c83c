"""Rooms engine: how full the default recipe's rooms are and how fast they build.

Part one (no Blender) builds ``--specs`` room specs of the default room recipe and prints the
issue-18 goals: objects per scene (instances), small objects (largest side < 40 cm), categories
used overall, table-top coverage (tables, desks, counters) and storage-top coverage (shelves,
cabinet, dresser and nightstand tops) as clutter area over usable surface area summed over all
specs, the share of rooms with windows (kitchens and gyms aside) that have curtains, and the
spec build time. Part two builds ``--seeds`` of them in Blender (meshes, shader graphs, lights,
world; no render) and prints seconds, objects and faces per room.

    .venv/bin/python bench/rooms.py [--specs 200] [--seeds 20] [--no-blender] [--undressed]
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import os
import time

import numpy as np

from datagen.recipe import RoomRecipe
from datagen.rooms import build_room
from datagen.seeds import Seeds
from datagen.spec import CameraSpec, RoomSpec, SceneSpec, intrinsics, look_at_cam2world

SHELL = {"floor", "ceiling", "wall", "skirting", "door_frame", "door", "window", "glass",
         "ground"}
TABLE_TOPS = ("table", "desk", "counter")
STORAGE_TOPS = ("shelf", "storage_top", "nightstand")
SMALL_M = 0.4
NO_CURTAINS = ("kitchen", "gym")

GOALS = {"objects": 60, "small": 25, "categories": 60, "table_cover": 0.30, "storage_cover": 0.50,
         "curtains": 0.50, "spec_s": 2.0}


def window_rooms(room: RoomSpec) -> collections.Counter:
    """Windows per plan room index: the room whose rectangle holds the point just inside the
    window's middle."""
    out: collections.Counter = collections.Counter()
    for op in room.meta["openings"]:
        if op["kind"] != "window":
            continue
        p = (np.array(op["a"]) + np.array(op["b"])) / 2 + 0.05 * np.array(op["normal"])
        for k, r in enumerate(room.meta["rooms"]):
            if any(x0 - 1e-6 <= p[0] <= x1 + 1e-6 and y0 - 1e-6 <= p[1] <= y1 + 1e-6
                   for x0, y0, x1, y1 in r["rects"]):
                out[k] += 1
                break
    return out


def curtained_rooms(room: RoomSpec) -> tuple[int, int]:
    """(rooms with windows that may have curtains, those of them that do)."""
    eligible = [k for k in window_rooms(room) if room.meta["rooms"][k]["type"] not in NO_CURTAINS]
    with_curtains = sum(any(m.category == "curtain" and m.name.startswith(f"r{k}_") for m in room.meshes)
                        for k in eligible)
    return len(eligible), with_curtains


def spec_stats(cfg: RoomRecipe, count: int) -> dict:
    build_room(cfg, Seeds(10_000))  # warm caches (imports, templates)
    spec_s, spec_cpu_s, objects, small, faces = [], [], [], [], []
    categories: collections.Counter = collections.Counter()
    cover = collections.defaultdict(lambda: [0.0, 0.0])
    windows = curtains = 0
    for seed in range(count):
        t0, c0 = time.perf_counter(), time.process_time()
        room = build_room(cfg, Seeds(seed))
        spec_s.append(time.perf_counter() - t0)
        spec_cpu_s.append(time.process_time() - c0)
        objects.append(len(room.instances))
        small.append(sum(max(i["size_m"]) < SMALL_M for i in room.instances))
        categories.update(i["category"] for i in room.instances)
        faces.append(room.meta["faces"])
        for kind, s in room.meta.get("surfaces", {}).items():
            cover[kind][0] += s["area_m2"]
            cover[kind][1] += s["covered_m2"]
        eligible, with_curtains = curtained_rooms(room)
        windows += eligible
        curtains += with_curtains

    def share(kinds) -> float:
        area = sum(cover[k][0] for k in kinds)
        return sum(cover[k][1] for k in kinds) / area if area else 0.0

    return {"objects": float(np.median(objects)), "objects_p5": float(np.percentile(objects, 5)),
            "small": float(np.median(small)), "categories": len(categories),
            "table_cover": share(TABLE_TOPS), "storage_cover": share(STORAGE_TOPS),
            "curtains": curtains / max(windows, 1), "spec_s": float(np.median(spec_s)),
            "spec_cpu_s": float(np.median(spec_cpu_s)), "spec_max_s": float(max(spec_s)),
            "faces": float(np.median(faces)), "faces_max": int(max(faces)),
            "per_kind": {k: (round(a, 2), round(c / a, 3) if a else 0.0) for k, (a, c) in sorted(cover.items())},
            "category_counts": categories}


def print_goals(stats: dict, count: int) -> None:
    def mark(key: str, higher: bool = True) -> str:
        ok = stats[key] >= GOALS[key] if higher else stats[key] <= GOALS[key]
        return "ok" if ok else "MISSED"

    print(f"over {count} room specs of the default room recipe:")
    print(f"  objects per scene (median)       {stats['objects']:6.1f}  (p5 {stats['objects_p5']:.0f})"
          f"   goal >= {GOALS['objects']}  {mark('objects')}")
    print(f"  small objects (< 40 cm, median)  {stats['small']:6.1f}   goal >= {GOALS['small']}  {mark('small')}")
    print(f"  categories used                  {stats['categories']:6d}   goal >= {GOALS['categories']}  "
          f"{mark('categories')}")
    print(f"  table-top coverage               {100 * stats['table_cover']:5.1f} %  goal >= 30 %  "
          f"{mark('table_cover')}")
    print(f"  storage-top coverage             {100 * stats['storage_cover']:5.1f} %  goal >= 50 %  "
          f"{mark('storage_cover')}")
    print(f"  rooms with windows with curtains {100 * stats['curtains']:5.1f} %  goal >= 50 %  "
          f"{mark('curtains')}")
    print(f"  spec build (median)              {stats['spec_s']:6.3f} s (cpu {stats['spec_cpu_s']:.3f} s, "
          f"max {stats['spec_max_s']:.3f} s)  goal <= {GOALS['spec_s']} s  {mark('spec_s', higher=False)}")
    print(f"  faces per scene                  {stats['faces']:8.0f} (max {stats['faces_max']})")
    print("  coverage per support kind (area m^2, share): "
          + ", ".join(f"{k} {a} / {100 * c:.0f} %" for k, (a, c) in stats["per_kind"].items()))
    print("  categories: " + ", ".join(f"{k} {n}" for k, n in stats["category_counts"].most_common()))


def blender_stats(cfg: RoomRecipe, seeds: int) -> None:
    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    cam = CameraSpec("v00", 64, 48, intrinsics(64, 48, 60.0),
                     look_at_cam2world(np.array([0.0, -1.0, 1.5]), np.array([0.0, 1.0, 1.0])))
    spec_s, blender_s, blender_cpu_s, objects, faces, materials = [], [], [], [], [], []
    for seed in range(seeds):
        t0 = time.perf_counter()
        room = build_room(cfg, Seeds(seed))
        spec_s.append(time.perf_counter() - t0)
        t0, c0 = time.perf_counter(), time.process_time()
        built = renderer.build(SceneSpec(index=seed, seed=seed, room=room, persons=[], cameras=[cam]))
        blender_s.append(time.perf_counter() - t0)
        blender_cpu_s.append(time.process_time() - c0)
        materials.append(built.material_count)
        objects.append(sum(m.category not in SHELL for m in room.meshes))
        faces.append(room.meta["faces"])
        del built
        print(f"seed {seed:2d}: {'+'.join(r['type'] for r in room.meta['rooms']):26s} "
              f"objects {objects[-1]:3d} meshes {len(room.meshes):3d} faces {faces[-1]:6d} "
              f"materials {materials[-1]:3d} spec {spec_s[-1]:.3f} s blender {blender_s[-1]:.3f} s",
              flush=True)
    print(f"\nmedian over {seeds} seeds: spec {np.median(spec_s):.3f} s, Blender build {np.median(blender_s):.3f} s "
          f"(cpu {np.median(blender_cpu_s):.3f} s, max {max(blender_s):.3f} s); "
          f"objects per room {np.median(objects):.0f} "
          f"(min {min(objects)}, max {max(objects)}), faces {np.median(faces):.0f} "
          f"(max {max(faces)})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--specs", type=int, default=200, help="room specs for the goals (no Blender)")
    parser.add_argument("--seeds", type=int, default=20, help="rooms built in Blender")
    parser.add_argument("--no-blender", action="store_true", help="only the spec statistics")
    parser.add_argument("--undressed", action="store_true", help="room.dressing false (the baseline)")
    args = parser.parse_args()
    cfg = dataclasses.replace(RoomRecipe(), dressing=not args.undressed)
    if args.specs:
        print_goals(spec_stats(cfg, args.specs), args.specs)
    if not args.no_blender and args.seeds:
        blender_stats(cfg, args.seeds)
    print(f"load average {os.getloadavg()}, {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
