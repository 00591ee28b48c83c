"""How often a side hug comes about: the pair test's setting (two standing people in an empty
6 x 5 m room, the partner drawn to hug, standing poses from the default sources or the library's
alone) over ``--seeds`` scene seeds,
the first ``--seeds`` seeds whose first person can be hugged (others are listed as
skipped), printing per seed whether the hug held (and the hips' gap, the elbow's flexion), then the rate
and the CPU seconds per attempt.

    .venv/bin/python bench/hugs.py --seeds 12
    .venv/bin/python bench/hugs.py --seeds 12 --kind side_hug --first 0
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people.hugs import can_hug
from datagen.people.placement import place_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)


def pair_recipe(kind: str, motion: str = "default"):
    """The recipe of the pair test: every second person tries ``kind`` with the first; the
    standing poses from the default recipe's sources (``motion`` "default": mostly the prior)
    or the library's standing family alone ("library")."""
    persons = {"sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0,
               "pair_prob": 1.0, "pair_kinds": {kind: 1.0}, "pose_families": {"standing": 1.0}}
    if motion == "library":
        persons["motion"] = {"library": 1.0, "prior": 0.0}
    return recipe_from_dict({"persons": persons})


def hip_gap(a, b) -> float:
    """The bare bodies' smallest distance between the two hip regions (m): skin points from
    the pelvis down to 15 cm below it."""
    def hips(p):
        v = np.asarray(p.meshes[0].vertices, float)
        z = float(np.asarray(p.joints3d)[11:13, 2].mean())
        return v[(v[:, 2] > z - 0.15) & (v[:, 2] < z + 0.05)]
    from scipy.spatial import cKDTree

    return float(cKDTree(hips(b)).query(hips(a))[0].min())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--first", type=int, default=1)
    ap.add_argument("--kind", default="side_hug")
    ap.add_argument("--sheet", type=Path, default=None,
                    help="render the held pairs (front and back, 518 x 392) into this PNG")
    ap.add_argument("--motion", choices=("default", "library"), default="default",
                    help="standing poses: the default recipe's sources, or the library's alone")
    args = ap.parse_args()
    body = body_model()
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    held, cpu, tried, seed = 0, 0.0, 0, args.first - 1
    pairs_held = []
    while tried < args.seeds:
        seed += 1
        first, = place_persons(pair_recipe(args.kind, args.motion), room,
                               Seeds(seed).child("persons"), body, count=1)
        if args.kind == "side_hug" and not can_hug(first):
            print(f"seed {seed:3d}: skipped (the first person {first.activity}, not upright)")
            continue
        tried += 1
        t0 = time.process_time()
        people = place_persons(pair_recipe(args.kind, args.motion), room, Seeds(seed).child("persons"), body,
                               count=2)
        dt = time.process_time() - t0
        cpu += dt
        touching = [p for p in people if any(c.get("kind") == args.kind for c in p.contacts)]
        ok = len(touching) == 2
        held += ok
        if ok:
            pairs_held.append((seed, people))
        line = f"seed {seed:3d}: {'held' if ok else 'missed'}  {dt:6.1f} CPU-s"
        if ok:
            a, b = people
            hugger = next(p for p in people if p.contacts[0]["part"].endswith("_hand"))
            side = hugger.contacts[0]["part"].split("_")[0]
            j = np.asarray(hugger.joints3d)
            s, e, w = j[5 if side == "left" else 6], j[ia.ELBOW[side]], j[ia.WRIST[side]]
            bend = np.degrees(np.arccos(np.clip(
                (s - e) @ (w - e) / np.linalg.norm(s - e) / np.linalg.norm(w - e), -1, 1)))
            line += (f"  hips {100 * hip_gap(a, b):4.1f} cm apart, elbow {bend:5.1f} deg,"
                     f" contacts {[c['part'] for p in people for c in p.contacts]}")
        print(line, flush=True)
    print(f"{args.kind}: {held}/{args.seeds} held, {cpu / args.seeds:.1f} CPU-s per attempt")
    if args.sheet is not None and pairs_held:
        render_sheet(room, pairs_held, args.sheet)


def render_sheet(room, pairs_held, out: Path, size: tuple[int, int] = (518, 392)) -> None:
    """Each held pair from the front and from behind (3/4 views, up to 2.4 m away), rendered with
    the default preset, captioned by seed, side by side in ``out``."""
    from PIL import Image
    from sheets import caption, write_sheet

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe
    from datagen.spec import CameraSpec, SceneSpec, intrinsics, look_at_cam2world

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    tiles = []
    for seed, people in pairs_held:
        centre = np.mean([p.position for p in people], axis=0)
        yaw = people[0].yaw
        lo, hi = np.min(room.outline, axis=0) + 0.2, np.max(room.outline, axis=0) - 0.2
        for name, turn in (("front", 0.5), ("back", np.pi - 0.5)):
            d = np.array([np.cos(yaw + turn), np.sin(yaw + turn)])
            # 2.4 m away, nearer where a wall is closer: the camera stays inside the room
            far = next((r for r in (2.4, 2.0, 1.7, 1.4)
                        if np.all((centre + r * d > lo) & (centre + r * d < hi))), 1.2)
            eye = np.r_[centre + far * d, 1.5]
            cam = CameraSpec("v00", *size, intrinsics(*size, 60.0),
                             look_at_cam2world(eye, np.r_[centre, 1.1]))
            spec = SceneSpec(index=seed, seed=seed, room=room, persons=people, cameras=[cam])
            img = Image.fromarray(renderer.render(spec)[0].rgb)
            tiles.append(caption(img, f"seed {seed} {name}"))
    write_sheet(tiles, 2, out)
    print(f"wrote {out} ({len(tiles)} tiles)")


if __name__ == "__main__":
    main()
