"""Rooms engine speed: seconds to build a furnished room spec (pure Python) and to build it in
Blender (meshes, shader graphs, lights, world; no render), median over 20 seeds, with objects
and faces per room.

    .venv/bin/python bench/rooms.py [--seeds 20]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from datagen.recipe import RoomRecipe
from datagen.rooms import build_room
from datagen.seeds import Seeds
from datagen.spec import CameraSpec, SceneSpec, intrinsics, look_at_cam2world

SHELL = {"floor", "ceiling", "wall", "skirting", "door_frame", "door", "window", "glass",
         "ground"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args()

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    cam = CameraSpec("v00", 64, 48, intrinsics(64, 48, 60.0),
                     look_at_cam2world(np.array([0.0, -1.0, 1.5]), np.array([0.0, 1.0, 1.0])))
    build_room(RoomRecipe(), Seeds(10_000))  # warm caches (imports, templates)
    spec_s, spec_cpu_s, blender_s, blender_cpu_s, objects, faces, materials = [], [], [], [], [], [], []
    for seed in range(args.seeds):
        t0, c0 = time.perf_counter(), time.process_time()
        room = build_room(RoomRecipe(), Seeds(seed))
        spec_s.append(time.perf_counter() - t0)
        spec_cpu_s.append(time.process_time() - c0)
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
    print(f"\nmedian over {args.seeds} seeds: spec {np.median(spec_s):.3f} s "
          f"(cpu {np.median(spec_cpu_s):.3f} s), Blender build {np.median(blender_s):.3f} s "
          f"(cpu {np.median(blender_cpu_s):.3f} s, max {max(blender_s):.3f} s); "
          f"objects per room {np.median(objects):.0f} "
          f"(min {min(objects)}, max {max(objects)}), faces {np.median(faces):.0f} "
          f"(max {max(faces)})")
    print(f"load average {os.getloadavg()}, {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
