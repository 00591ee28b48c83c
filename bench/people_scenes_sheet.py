"""A contact sheet of the default recipe's scenes showing people with furniture and with each
other (docs/people.md "Poses and activities"): lying on beds and sofas, sitting, leaning,
standing at furniture, touching pairs.

Scans the default recipe's scene specs (bpy-free, ``datagen.scene.build_scene``) and picks
``--count`` scenes that between them show every kind of interaction, or takes ``--indices``.
Each tile is one 518 x 392 view at the default render preset from a camera of its own: in the
free space (``FreeSpace.camera_ok``), in front of the interacting people, framing their
keypoints. The tile's label says per person in view what they do (activity, seat, contacts);
each person's id is written over their head.

    .venv/bin/python bench/people_scenes_sheet.py --out docs/people-activities.png
    .venv/bin/python bench/people_scenes_sheet.py --indices 3,7,12 --out /tmp/sheet.png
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
from datagen.recipe import Recipe, RenderRecipe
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
KINDS = ("lying", "sitting", "leaning", "at furniture", "touching")
STANDING = ("standing", "walking", "reaching", "waving")


def person_kinds(p: PersonSpec) -> set[str]:
    """The interactions ``p`` shows, of :data:`KINDS`."""
    kinds = set()
    if p.activity == "lying" and p.seat and p.seat.get("category") in ("bed", "sofa"):
        kinds.add("lying")
    if p.activity == "sitting":
        kinds.add("sitting")
    if p.activity == "leaning":
        kinds.add("leaning")
    if any(isinstance(c["with"], int) for c in p.contacts):
        kinds.add("touching")
    elif p.activity in STANDING and any(isinstance(c["with"], str) for c in p.contacts):
        kinds.add("at furniture")
    return kinds


def focus_people(scene: SceneSpec) -> list[PersonSpec]:
    """The people a tile frames: a touching pair first, else the rarest interaction's person,
    plus whoever interacts within 2.5 m of them (at most 3 in all)."""
    rank = {k: n for n, k in enumerate(KINDS)}
    interacting = [p for p in scene.persons if person_kinds(p)]
    if not interacting:
        return scene.persons[:1]
    by_id = {p.id: p for p in scene.persons}
    touching = [p for p in interacting if "touching" in person_kinds(p)]
    if touching:
        first = touching[0]
        chosen = [first] + [by_id[c["with"]] for c in first.contacts
                            if isinstance(c["with"], int) and c["with"] in by_id]
    else:
        chosen = [min(interacting, key=lambda p: min(rank[k] for k in person_kinds(p)))]
    ids = list(dict.fromkeys(p.id for p in chosen))
    centre = np.asarray(chosen[0].position)
    for p in interacting:
        if len(ids) < 3 and p.id not in ids and \
                np.linalg.norm(np.asarray(p.position) - centre) < 2.5:
            ids.append(p.id)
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


def pick_scenes(recipe: Recipe, count: int, first: int, scan: int,
                seconds: float) -> list[SceneSpec]:
    """``count`` scenes of the ``scan`` from index ``first`` (or those built within ``seconds``)
    that between them show every kind of interaction: each scene is kept while some kind has
    fewer than ``count / len(KINDS)`` scenes showing it. Ordered to show the most kinds first
    (the rarest first on ties), so that a sheet cut short still shows the most."""
    start = time.perf_counter()
    want = -(-count // len(KINDS))
    shown = {k: 0 for k in KINDS}
    picked: list[SceneSpec] = []
    spare: list[tuple[int, SceneSpec]] = []
    for index in range(first, first + scan):
        if time.perf_counter() - start > seconds:
            print(f"scan stopped after {seconds:.0f} s at scene {index}", flush=True)
            break
        scene = build_scene(recipe, index)
        kinds = set().union(*(person_kinds(p) for p in scene.persons))
        print(f"scene {index} {scene.room.room_type}: " + (", ".join(sorted(kinds)) or "-"),
              flush=True)
        if any(shown[k] < want for k in kinds):
            picked.append(scene)
            for k in kinds:
                shown[k] += 1
        elif kinds:
            spare.append((len(kinds), scene))
        if len(picked) == count:
            break
    spare.sort(key=lambda t: -t[0])
    picked += [s for _, s in spare[:count - len(picked)]]

    def order(scene: SceneSpec) -> tuple[int, int]:
        kinds = set().union(*(person_kinds(p) for p in scene.persons))
        return -len(kinds), min((KINDS.index(k) for k in kinds), default=len(KINDS))

    return sorted(picked, key=order)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=12)
    parser.add_argument("--first", type=int, default=0, help="the first scene index to scan")
    parser.add_argument("--scan", type=int, default=60, help="scenes to scan for interactions")
    parser.add_argument("--scan-seconds", type=float, default=float("inf"),
                        help="stop scanning after this long and render what was picked")
    parser.add_argument("--indices", default="", help="comma-separated scene indices instead")
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--out", type=Path, default=Path("docs/people-activities.png"))
    args = parser.parse_args()

    from datagen.blender.renderer import BlenderRenderer, render_settings

    recipe = Recipe()
    if args.indices:
        scenes = [build_scene(recipe, int(i)) for i in args.indices.split(",")]
    else:
        scenes = pick_scenes(recipe, args.count, args.first, args.scan, args.scan_seconds)
    print("scenes:", ",".join(str(s.index) for s in scenes), flush=True)
    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    cols = min(args.columns, len(scenes))
    rows = -(-len(scenes) // cols)
    sheet = Image.new("RGB", (cols * WIDTH, rows * HEIGHT), (255, 255, 255))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for k, scene in enumerate(scenes):
        people = focus_people(scene)
        cam = framing_camera(scene, people, recipe.cameras.clearance_m)
        if cam is None:
            print(f"scene {scene.index}: no free camera position, skipped")
            continue
        t0 = time.perf_counter()
        view = renderer.render(dataclasses.replace(scene, cameras=[cam]))[0]
        in_view = [p for p in scene.persons
                   if keypoints_in_frame(cam, np.asarray(p.joints3d)).mean() > 0.3]
        lines = [f"#{scene.index} {scene.room.room_type}"] + [describe(p) for p in in_view]
        print(" | ".join(lines) + f"  ({time.perf_counter() - t0:.0f} s, load "
              f"{os.getloadavg()[0]:.1f})", flush=True)
        img = Image.fromarray(np.asarray(view.rgb[..., :3]))
        draw = ImageDraw.Draw(img)
        for n, line in enumerate(lines):
            draw.text((4, 3 + 11 * n), line, fill=(255, 255, 255), stroke_width=2,
                      stroke_fill=(0, 0, 0))
        for p in in_view:
            uv, z = cam.project(np.asarray(p.joints3d, dtype=float)[:1] + [0.0, 0.0, 0.25])
            if z[0] > 0:
                draw.text((float(uv[0, 0]) - 3, float(uv[0, 1])), str(p.id), fill=(255, 255, 0),
                          stroke_width=2, stroke_fill=(0, 0, 0))
        sheet.paste(img, ((k % cols) * WIDTH, (k // cols) * HEIGHT))
        # Written after every tile, so a long run leaves a partial sheet to look at.
        tmp = args.out.with_suffix(".tmp.png")
        sheet.save(tmp)
        os.replace(tmp, args.out)
    print(f"wrote {args.out} ({len(scenes)} scenes)")


if __name__ == "__main__":
    main()
