"""Render random furnished rooms from an overview camera into a contact sheet (docs/rooms.md).

Each tile is one room (recipe defaults, scene indices 0..N-1 of --seed: the room of the scene's
first attempt, from its "room" seed stream), rendered at 518x392 with the default render preset
from a camera in a free corner of the first room, looking across it. Prints per room: type(s),
objects, faces, build and render seconds, clipped share. ``--closeups`` renders instead close
views of dressed surfaces (shelves, tables, counters, cabinets in turn), one per tile, the camera
in front of the piece looking down at it.

    .venv/bin/python bench/rooms_sheet.py --count 12 --out docs/rooms-contact-sheet.png
    .venv/bin/python bench/rooms_sheet.py --closeups --count 8 --out docs/rooms-closeups.png
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from sheets import label as label_band
from sheets import to_image, write_sheet

from datagen.recipe import Recipe, RenderRecipe
from datagen.rooms.lighting import clipped_share
from datagen.scene import scene_seed
from datagen.seeds import Seeds
from datagen.spec import CameraSpec, RoomSpec, SceneSpec, intrinsics, look_at_cam2world

WIDTH, HEIGHT = 518, 392  # overridden by --half for quick looks
SHELL = {"floor", "ceiling", "wall", "skirting", "door_frame", "door", "window", "glass",
         "ground"}


def overview_camera(room: RoomSpec, rng: np.random.Generator) -> CameraSpec:
    """A camera at eye height in the first room that sees the most furniture: candidates in
    from its corners and wall midpoints, each looking across the room; scored by how many
    pieces' centres project into the image (ties broken by viewing distance)."""
    rects = room.meta["rooms"][0]["rects"]
    x0 = min(r[0] for r in rects)
    y0 = min(r[1] for r in rects)
    x1 = max(r[2] for r in rects)
    y1 = max(r[3] for r in rects)
    boxes = room.obstacles()
    centres = np.array([m.vertices.mean(axis=0) for m in room.meshes if m.category not in SHELL])
    z = min(1.65, room.height - 0.3)
    mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    anchors = [(x0, y0), (x1, y0), (x0, y1), (x1, y1), (mid[0], y0), (mid[0], y1), (x0, mid[1]),
               (x1, mid[1])]
    best = None
    for ax, ay in anchors:
        inward = mid - np.array([ax, ay])
        inward /= max(np.linalg.norm(inward), 1e-9)
        for inset in (0.35, 0.7, 1.0, 1.4):
            eye = np.array([ax + inward[0] * inset * 1.2, ay + inward[1] * inset * 1.2, z])
            if not room.contains(eye[None, :2], 0.25)[0]:
                continue
            if any(np.all(eye >= lo - 0.15) and np.all(eye <= hi + 0.15) for _, lo, hi in boxes):
                continue
            far = np.array([ax, ay]) + inward * np.hypot(x1 - x0, y1 - y0) * 0.75
            for target in (np.array([*mid, 0.8]), np.array([*far, 0.9])):
                cam = CameraSpec("v00", WIDTH, HEIGHT, intrinsics(WIDTH, HEIGHT, 80.0),
                                 look_at_cam2world(eye, target))
                uv, depth = cam.project(centres) if len(centres) else (np.zeros((0, 2)), np.zeros(0))
                seen = (depth > 0.5) & (uv[:, 0] > 0) & (uv[:, 0] < WIDTH) & (uv[:, 1] > 0) \
                    & (uv[:, 1] < HEIGHT)
                score = seen.sum() + 0.1 * np.linalg.norm(target[:2] - eye[:2]) + rng.uniform(0, 0.05)
                if best is None or score > best[0]:
                    best = (score, cam)
    if best is None:
        return CameraSpec("v00", WIDTH, HEIGHT, intrinsics(WIDTH, HEIGHT, 80.0),
                          look_at_cam2world(np.array([*mid, room.height * 0.6]),
                                            np.array([x1, y1, 0.9])))
    return best[1]


# The close-up sheet cycles through these groups of supports.
CLOSEUP_GROUPS = (("bookshelf", "wall_shelf"), ("dining_table", "coffee_table", "side_table", "desk"),
                  ("kitchen_counter",), ("cabinet", "tv_stand", "nightstand", "wardrobe"))


def closeup_camera(room: RoomSpec, support: int, rng: np.random.Generator) -> CameraSpec | None:
    """A camera in front of the support (instance index ``support``), above its top surface,
    framing the items on it: of 16 directions around it, the free spot that sees most of them."""
    objects = [m for m in room.meshes if m.category not in SHELL]
    items = np.array([objects[k].vertices.mean(axis=0) for k, r in enumerate(room.instances)
                      if r["support"] == support])
    if not len(items):
        return None
    target = items.mean(axis=0)
    size = float(max(np.ptp(items[:, 0]), np.ptp(items[:, 1]), np.ptp(items[:, 2]), 0.5))
    dist = float(np.clip(0.8 * size / np.tan(np.radians(30.0)), 0.9, 2.4))
    boxes = room.obstacles()
    best = None
    for k in range(16):
        a = 2 * np.pi * k / 16
        for scale in (1.0, 0.8, 0.65):
            eye = np.array([target[0] + np.cos(a) * dist * scale, target[1] + np.sin(a) * dist * scale,
                            min(target[2] + 0.45 * dist * scale, room.height - 0.2)])
            if not room.contains(eye[None, :2], 0.2)[0]:
                continue
            if any(np.all(eye >= b_lo - 0.1) and np.all(eye <= b_hi + 0.1) for _, b_lo, b_hi in boxes):
                continue
            cam = CameraSpec("v00", WIDTH, HEIGHT, intrinsics(WIDTH, HEIGHT, 60.0), look_at_cam2world(eye, target))
            uv, depth = cam.project(items)
            seen = (depth > 0.2) & (uv[:, 0] > 0) & (uv[:, 0] < WIDTH) & (uv[:, 1] > 0) & (uv[:, 1] < HEIGHT)
            # Ties go to the farther (more of the piece in view) and a random one.
            score = seen.mean() + 0.05 * scale + 0.01 * rng.uniform()
            if best is None or score > best[0]:
                best = (score, cam)
            break
    return None if best is None or best[0] < 0.6 else best[1]


def pick_closeup(room: RoomSpec, group: tuple[str, ...]) -> int | None:
    """The instance of ``group`` holding the most items, if one holds at least three."""
    counts: dict[int, int] = {}
    for r in room.instances:
        if isinstance(r["support"], int):
            counts[r["support"]] = counts.get(r["support"], 0) + 1
    cands = [(n, k) for k, n in counts.items() if room.instances[k]["category"] in group and n >= 3]
    return max(cands)[1] if cands else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=12)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("docs/rooms-contact-sheet.png"))
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--half", action="store_true", help="259x196 tiles, for a quick look")
    parser.add_argument("--people", action="store_true",
                        help="whole scenes (people placed by datagen.scene), overview camera")
    parser.add_argument("--closeups", action="store_true",
                        help="close views of dressed shelves, tables, counters and cabinets")
    args = parser.parse_args()
    global WIDTH, HEIGHT
    if args.half:
        WIDTH, HEIGHT = WIDTH // 2, HEIGHT // 2

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.rooms import build_room

    recipe = Recipe(seed=args.seed)
    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    tiles = []
    index = args.first - 1
    while len(tiles) < args.count and index < args.first + 20 * args.count:
        index += 1
        seeds = Seeds(scene_seed(recipe.seed, index))
        t0 = time.perf_counter()
        if args.people:
            from datagen.scene import build_scene

            scene = build_scene(recipe, index)
            room, persons = scene.room, scene.persons
        else:
            room, persons = build_room(recipe.room, seeds.child("room")), []
        t_spec = time.perf_counter() - t0
        label = ""
        if args.closeups:
            support = pick_closeup(room, CLOSEUP_GROUPS[len(tiles) % len(CLOSEUP_GROUPS)])
            cam = None if support is None else closeup_camera(room, support, seeds.rng("closeup_camera"))
            if cam is None:
                continue
            label = room.instances[support]["category"]
        else:
            cam = overview_camera(room, seeds.rng("overview_camera"))
        spec = SceneSpec(index=index, seed=recipe.seed, room=room, persons=persons, cameras=[cam])
        t0 = time.perf_counter()
        view = renderer.render(spec)[0]
        t_render = time.perf_counter() - t0
        share = clipped_share(view.rgb)
        types = "+".join(r["type"] for r in room.meta["rooms"])
        n_obj = sum(1 for m in room.meshes if m.category not in SHELL)
        print(f"scene {index}: {types:28s} objects {n_obj:3d} faces {room.meta['faces']:6d} "
              f"spec {t_spec:.3f} s render {t_render:5.1f} s clipped {100 * share:.2f} % "
              f"{'day' if room.meta['daylight'] else 'night'}", flush=True)
        tiles.append(label_band(to_image(view.rgb), f"#{index} {label or types}  "
                                f"{'day' if room.meta['daylight'] else 'night'}  "
                                f"clipped {100 * share:.1f}%"))
    write_sheet(tiles, args.columns, args.out)
    print(f"wrote {args.out} ({len(tiles)} rooms); load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
