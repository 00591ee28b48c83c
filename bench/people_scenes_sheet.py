"""A contact sheet of the default recipe's scenes showing people with furniture and with each
other (docs/people.md "Poses and activities"): sitting at a table, lying on a bed or sofa,
leaning on a wall, standing at a counter, and every pair kind (a hand on a shoulder, holding
hands, in conversation, side by side).

Scans the default recipe's scene specs (bpy-free, ``datagen.scene.build_scene``) and picks
``--count`` tiles that between them show every kind of :data:`KINDS` (a scene may give a tile
to each of up to three of its kinds), or takes ``--indices``.
Each tile is one 518 x 392 view at the default render preset from a camera of its own: in the
free space (``FreeSpace.camera_ok``), in front of the people showing the tile's kind, framing
their keypoints. The tile's label names the kind, then says per person in view what they do
(activity, seat, contacts); each person's id is written over their head.

    .venv/bin/python bench/people_scenes_sheet.py --showcase --out docs/people-activities.png
    .venv/bin/python bench/people_scenes_sheet.py --scan 40 --scan-only
    .venv/bin/python bench/people_scenes_sheet.py --indices 3,7=lying,12 --out /tmp/sheet.png
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from datagen.cameras import FreeSpace, keypoints_in_frame
from datagen.recipe import Recipe, RenderRecipe, recipe_from_dict
from datagen.scene import build_scene
from datagen.spec import (
    CameraSpec,
    PersonSpec,
    SceneSpec,
    intrinsics,
    look_at_cam2world,
)

WIDTH, HEIGHT = 518, 392
HFOV_DEG = 62.0
# What the sheet must show, each at least once (docs/people.md "Poses and activities"): the
# activities with furniture and walls, then every pair kind the recipe draws (pair_kinds).
ACTIVITY_KINDS = ("sitting at a table", "lying", "leaning on a wall", "at a counter")
KINDS = ACTIVITY_KINDS + tuple(k for k, w in Recipe().persons.pair_kinds.items() if w > 0)
# Shown when a picked scene has them, never sought.
EXTRA_KINDS = ("sitting", "at furniture")
STANDING = ("standing", "walking", "reaching", "waving")
TABLES = ("dining_table", "desk", "coffee_table", "side_table")
COUNTERS = ("kitchen_counter",)
# Conversation and side-by-side partners touch no one, so the spec records no contact for them:
# they are recognised by where they stand (datagen/people/pairs.py: facing one another
# 0.8-1.3 m apart; side by side 0.65-0.9 m apart facing the same way).
CONVERSATION_M = (0.75, 1.35)
SIDE_BY_SIDE_M = (0.6, 0.95)


def _facing(p: PersonSpec) -> np.ndarray:
    return np.array([np.cos(p.yaw), np.sin(p.yaw)])


def _free_standing(p: PersonSpec) -> bool:
    return p.activity in STANDING and not p.seat and not p.contacts


def scene_kinds(scene: SceneSpec) -> dict[str, list[int]]:
    """The interactions of :data:`KINDS` and :data:`EXTRA_KINDS` the scene shows, each with the
    ids of the people showing it (the first pair found of a pair kind)."""
    category = {m.name: m.category for m in scene.room.meshes}
    kinds: dict[str, list[int]] = {}

    def add(kind: str, *ids: int) -> None:
        if kind not in kinds:
            kinds[kind] = list(ids)

    for p in scene.persons:
        touched = {category.get(c["with"], c["with"]) for c in p.contacts
                   if isinstance(c["with"], str)}
        if p.activity == "lying" and p.seat and p.seat.get("category") in ("bed", "sofa"):
            add("lying", p.id)
        elif p.activity == "sitting":
            add("sitting at a table" if touched & set(TABLES) else "sitting", p.id)
        elif p.activity == "leaning" and "wall" in touched:
            add("leaning on a wall", p.id)
        elif p.activity in STANDING and touched:
            add("at a counter" if touched & set(COUNTERS) else "at furniture", p.id)
        for c in p.contacts:
            if isinstance(c["with"], int) and c.get("kind"):
                add(c["kind"], p.id, c["with"])
    free = [p for p in scene.persons if _free_standing(p)]
    for a in free:
        for b in free:
            if a.id >= b.id:
                continue
            ab = np.asarray(b.position, dtype=float) - np.asarray(a.position, dtype=float)
            dist = float(np.linalg.norm(ab))
            if dist < 1e-6:
                continue
            towards = ab / dist
            if CONVERSATION_M[0] <= dist <= CONVERSATION_M[1] and \
                    max(_facing(a) @ towards, -_facing(b) @ towards) > np.cos(0.6):
                add("conversation", a.id, b.id)
            elif SIDE_BY_SIDE_M[0] <= dist <= SIDE_BY_SIDE_M[1] and \
                    _facing(a) @ _facing(b) > np.cos(0.45) and abs(_facing(a) @ towards) < 0.3:
                add("side_by_side", a.id, b.id)
    return kinds


def focus_people(scene: SceneSpec, kind: str | None) -> list[PersonSpec]:
    """The people a tile frames: those showing ``kind`` (else the scene's first interaction of
    :data:`KINDS` order, else its first person), plus whoever interacts within 2.5 m of them
    (at most 3 in all)."""
    by_id = {p.id: p for p in scene.persons}
    kinds = scene_kinds(scene)
    if kind not in kinds:
        kind = next((k for k in KINDS + EXTRA_KINDS if k in kinds), None)
    if kind is None:
        return scene.persons[:1]
    ids = [i for i in kinds[kind] if i in by_id]
    centre = np.asarray(by_id[ids[0]].position, dtype=float)
    for k in KINDS + EXTRA_KINDS:
        for i in kinds.get(k, []):
            if len(ids) < 3 and i not in ids and \
                    np.linalg.norm(np.asarray(by_id[i].position) - centre) < 2.5:
                ids.append(i)
    return [by_id[i] for i in ids]


def framing_camera(scene: SceneSpec, people: list[PersonSpec], clearance: float) -> CameraSpec | None:
    """A camera in the free space seeing the keypoints (N, 3) of ``people``: candidates around
    them (24 azimuths, 4 distances, 2 heights), scored by the share of keypoints in the image
    and unoccluded, then by how frontal the view is to the people's mean facing."""
    joints = np.concatenate([np.asarray(p.joints3d, dtype=float) for p in people])
    lo, hi = joints.min(axis=0), joints.max(axis=0)
    target = (lo + hi) / 2
    size = max(float(np.linalg.norm((hi - lo)[:2])), (hi - lo)[2] * WIDTH / HEIGHT, 0.8) + 0.5
    fit = 0.5 * size / np.tan(np.deg2rad(HFOV_DEG) / 2)
    facing = np.mean([[np.cos(p.yaw), np.sin(p.yaw)] for p in people], axis=0)
    front = np.arctan2(facing[1], facing[0]) if np.linalg.norm(facing) > 0.2 else 0.0
    space = FreeSpace(scene.room, scene.persons, clearance)
    K = intrinsics(WIDTH, HEIGHT, HFOV_DEG)
    best = None
    for k in range(24):
        az = front + np.pi * (k // 2) / 12 * (1 if k % 2 == 0 else -1)
        for scale in (1.0, 1.25, 0.8, 1.6):
            for lift in (0.55, 0.15):
                eye = np.array([target[0] + np.cos(az) * fit * scale,
                                target[1] + np.sin(az) * fit * scale,
                                min(max(target[2] + lift, 0.9), scene.room.height - 0.35)])
                if not space.camera_ok(eye, close=True):
                    continue
                cam = CameraSpec("v00", WIDTH, HEIGHT, K, look_at_cam2world(eye, target))
                seen = keypoints_in_frame(cam, joints)
                seen[seen] = space.unoccluded(eye, joints[seen])
                score = seen.mean() + 0.1 * np.cos(az - front) - 0.02 * scale
                if best is None or score > best[0]:
                    best = (score, cam)
    return None if best is None else best[1]


def describe(p: PersonSpec) -> str:
    """One person's label: id, activity, seat and contacts."""
    text = f"{p.id} {p.activity or '?'}"
    if p.seat:
        text += f" on {p.seat.get('category')}"
    for c in p.contacts:
        other = f"P{c['with']}" if isinstance(c["with"], int) else str(c["with"]).split("_", 1)[-1]
        text += f", {c['part']}>{other}"
    return text


MAX_TILES_PER_SCENE = 3
# --showcase: the default recipe with every interaction likelier and 3-5 people, so that a
# handful of scenes (each build costs minutes on a loaded machine) show every kind.
SHOWCASE = {"persons": {"count": [3, 5], "count_mode": 4.0, "sitting_prob": 0.5,
                        "lying_prob": 0.5, "near_furniture_prob": 0.6, "pair_prob": 0.7}}


def pick_tiles(recipe: Recipe, count: int, first: int, scan: int,
               seconds: float) -> list[tuple[SceneSpec, str | None]]:
    """``count`` tiles, each a scene of the ``scan`` from index ``first`` (or of those built
    within ``seconds``) and the kind of :data:`KINDS` it frames, between them every kind. A
    scene gives a tile to each of its kinds that no tile frames yet and, while enough tiles are
    left for the kinds still missing, to each framed by fewer than ``count / len(KINDS)`` tiles
    (at most :data:`MAX_TILES_PER_SCENE`: a scene build costs far more than a tile's render).
    Ordered as :data:`KINDS`."""
    start = time.perf_counter()
    want = -(-count // len(KINDS))
    framed = {k: 0 for k in KINDS}
    tiles: list[tuple[SceneSpec, str | None]] = []
    spare: list[tuple[SceneSpec, str | None]] = []
    for index in range(first, first + scan):
        if time.perf_counter() - start > seconds:
            print(f"scan stopped after {seconds:.0f} s at scene {index}", flush=True)
            break
        scene = build_scene(recipe, index)
        found = scene_kinds(scene)
        print(f"scene {index} {scene.room.room_type}: "
              + (", ".join(f"{k} {found[k]}" for k in found) or "-"), flush=True)
        kinds = sorted((k for k in KINDS if k in found), key=lambda k: (framed[k], KINDS.index(k)))
        taken = 0
        for kind in kinds:
            missing = sum(framed[k] == 0 for k in KINDS if k != kind)
            if taken < MAX_TILES_PER_SCENE and len(tiles) < count and (
                    framed[kind] == 0 or (framed[kind] < want and len(tiles) < count - missing)):
                tiles.append((scene, kind))
                framed[kind] += 1
                taken += 1
        if not taken and found:
            spare.append((scene, kinds[0] if kinds else next(iter(found))))
        if len(tiles) == count or (all(framed.values()) and len(tiles) + len(spare) >= count):
            break
    tiles += spare[:count - len(tiles)]
    print("tiles per kind: " + ", ".join(f"{k} {n}" for k, n in framed.items()), flush=True)
    order = KINDS + EXTRA_KINDS
    return sorted(tiles, key=lambda t: order.index(t[1]) if t[1] in order else len(order))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=12)
    parser.add_argument("--first", type=int, default=0, help="the first scene index to scan")
    parser.add_argument("--scan", type=int, default=60, help="scenes to scan for interactions")
    parser.add_argument("--scan-seconds", type=float, default=float("inf"),
                        help="stop scanning after this long and render what was picked")
    parser.add_argument("--indices", default="",
                        help="comma-separated scene indices instead, each optionally with the "
                             "kind its tile frames (e.g. 3,7=lying,12=holding_hands)")
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--scan-only", action="store_true",
                        help="print each scanned scene's interactions and the pick; render nothing")
    parser.add_argument("--showcase", action="store_true",
                        help="scenes of the default recipe with interactions made likelier "
                             "(SHOWCASE), instead of the default recipe's own")
    parser.add_argument("--out", type=Path, default=Path("docs/people-activities.png"))
    args = parser.parse_args()

    recipe = recipe_from_dict(SHOWCASE) if args.showcase else Recipe()
    if args.indices:
        built: dict[int, SceneSpec] = {}
        tiles = []
        for item in args.indices.split(","):
            index, _, kind = item.partition("=")
            if kind and kind not in KINDS + EXTRA_KINDS:
                parser.error(f"--indices: unknown kind {kind!r} (one of "
                             f"{', '.join(KINDS + EXTRA_KINDS)})")
            if int(index) not in built:
                built[int(index)] = build_scene(recipe, int(index))
                found = scene_kinds(built[int(index)])
                print(f"scene {index}: " + (", ".join(f"{k} {found[k]}" for k in found) or "-"),
                      flush=True)
            tiles.append((built[int(index)], kind or None))
    else:
        tiles = pick_tiles(recipe, args.count, args.first, args.scan, args.scan_seconds)
    print("tiles: " + ",".join(f"{s.index}={k}" if k else str(s.index) for s, k in tiles),
          flush=True)
    if args.scan_only:
        return

    from datagen.blender.renderer import BlenderRenderer, render_settings

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    cols = min(args.columns, len(tiles))
    rows = -(-len(tiles) // cols)
    sheet = Image.new("RGB", (cols * WIDTH, rows * HEIGHT), (255, 255, 255))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # A scene's tiles are views of one render (one Blender build per scene), placed in tile order.
    by_scene: dict[int, list[int]] = {}
    for k, (scene, _) in enumerate(tiles):
        by_scene.setdefault(scene.index, []).append(k)
    for slots in by_scene.values():
        scene = tiles[slots[0]][0]
        cams = {}
        for k in slots:
            cam = framing_camera(scene, focus_people(scene, tiles[k][1]),
                                 recipe.cameras.clearance_m)
            if cam is None:
                print(f"scene {scene.index} ({tiles[k][1]}): no free camera position, skipped")
                continue
            cams[k] = dataclasses.replace(cam, name=f"v{len(cams):02d}")
        if not cams:
            continue
        t0 = time.perf_counter()
        views = renderer.render(dataclasses.replace(scene, cameras=list(cams.values())))
        for (k, cam), view in zip(cams.items(), views):
            kind = tiles[k][1]
            in_view = [p for p in scene.persons
                       if keypoints_in_frame(cam, np.asarray(p.joints3d)).mean() > 0.3]
            lines = [f"#{scene.index} {scene.room.room_type}: {kind or 'scene'}"] + \
                [describe(p) for p in in_view]
            print(" | ".join(lines) + f"  ({time.perf_counter() - t0:.0f} s for the scene's "
                  f"{len(cams)} tile(s), load {os.getloadavg()[0]:.1f})", flush=True)
            img = Image.fromarray(np.asarray(view.rgb[..., :3]))
            draw = ImageDraw.Draw(img)
            for n, line in enumerate(lines):
                draw.text((4, 3 + 11 * n), line, fill=(255, 255, 255), stroke_width=2,
                          stroke_fill=(0, 0, 0))
            for p in in_view:
                uv, z = cam.project(np.asarray(p.joints3d, dtype=float)[:1] + [0.0, 0.0, 0.25])
                if z[0] > 0:
                    draw.text((float(uv[0, 0]) - 3, float(uv[0, 1])), str(p.id),
                              fill=(255, 255, 0), stroke_width=2, stroke_fill=(0, 0, 0))
            sheet.paste(img, ((k % cols) * WIDTH, (k // cols) * HEIGHT))
        # Written after every scene, so a long run leaves a partial sheet to look at.
        tmp = args.out.with_suffix(".tmp.png")
        sheet.save(tmp)
        os.replace(tmp, args.out)
    print(f"wrote {args.out} ({len(tiles)} tiles of {len(by_scene)} scenes)")


if __name__ == "__main__":
    main()
