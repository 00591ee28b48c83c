"""Things in people's hands (docs/people.md): how often each hold gets its thing, what it costs,
and a sheet of people holding each, rendered with the recipe's default preset.

    python bench/props_sheet.py rates --per 12
    python bench/props_sheet.py sheet --out docs/people-props.png

``rates``: for each hold (the prior's two-hand holds box, book, photo, texting; the one-arm
gestures phone and cup; a walker's phone, cup and box), ``--per`` prior poses on as many looks,
dressed: how many got their thing, and the CPU seconds ``props.build_props`` took per holding
person. ``sheet``: one 518 x 392 tile per hold, the first pose from ``--seed`` whose thing is
built, alone in a grey studio, the camera 1.4 m away and ``--angle`` degrees round from the front.
"""

from __future__ import annotations

import argparse
import collections
import os
import time
from pathlib import Path

import numpy as np

HOLDS = ("box", "book", "photo", "texting", "phone", "cup", "walk_phone", "walk_cup", "walk_box")
TWO_HAND = ("box", "book", "photo", "texting")


def _holds(motion, hold: str) -> bool:
    """Whether the prior pose ``motion`` is one of ``hold`` (see :data:`HOLDS`)."""
    meta = motion.meta
    if hold.startswith("walk_"):
        return meta.get("accent") == hold[5:]
    if hold in TWO_HAND:
        return meta.get("arms") == hold
    return meta.get("arms") == "own" and hold in (meta["left_arm"], meta["right_arm"])


def _people(hold: str, seed: int, count: int, built_only: bool):
    """Up to ``count`` (dressed person, CPU-s of build_props) of ``hold`` from ``seed``'s draws."""
    from datagen.humans import body_model
    from datagen.people import prior as pp
    from datagen.people import props as pr
    from datagen.people.person import dress_body, pose_body, sample_look
    from datagen.recipe import Recipe
    from datagen.seeds import Seeds

    body = body_model()
    recipe = Recipe()
    activity = "walking" if hold.startswith("walk_") else "standing"
    cost: list[float] = []
    build = pr.build_props

    def timed(*args):
        t = time.process_time()
        out = build(*args)
        cost.append(time.process_time() - t)
        return out

    import datagen.people.person as person_module
    person_module.pr.build_props = timed  # bench only: time the step inside dress_body
    try:
        found = 0
        for k in range(seed * 10000, seed * 10000 + 5000):
            motion = pp.prior_pose(np.random.default_rng(k), activity=activity)
            if not _holds(motion, hold):
                continue
            look = sample_look(Seeds(seed).child("person", k), body, recipe.persons)
            cost.clear()
            local = dress_body(body, pose_body(body, look, motion))
            if built_only and not local.props:
                continue
            yield k, local, sum(cost)
            found += 1
            if found == count:
                return
    finally:
        person_module.pr.build_props = build


def rates(per: int, seed: int) -> None:
    costs = []
    for hold in HOLDS:
        got = collections.Counter()
        for _, local, cost in _people(hold, seed, per, built_only=False):
            got["tried"] += 1
            got["built"] += bool(local.props)
            costs.append(cost)
        print(f"{hold:>11}: {got['built']}/{got['tried']} built", flush=True)
    print(f"build_props: median {np.median(costs):.3f} CPU-s, max {np.max(costs):.3f} "
          f"over {len(costs)} holding people (load {os.getloadavg()[0]:.1f})")


def sheet(out: Path, seed: int, angle: float, holds: list[str]) -> None:
    from PIL import Image
    from sheets import label, write_sheet

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe
    from datagen.scene import box_room
    from datagen.spec import (
        CameraSpec,
        Material,
        SceneSpec,
        intrinsics,
        look_at_cam2world,
    )

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    grey = Material((0.55, 0.55, 0.56), (0.5, 0.5, 0.52), 0.3, 0.8)
    tiles = []
    for hold in holds:
        k, local, _ = next(_people(hold, seed, 1, built_only=True))
        person = local.placed(1, (0.0, 0.3), -np.pi / 2)
        room = box_room((6.0, 6.0, 3.0), grey, grey, grey, 260.0, (1.0, 0.97, 0.92))
        held = np.concatenate([m.vertices for m in person.meshes if m.role == "prop"])
        centre = 0.6 * held.mean(axis=0) + 0.4 * np.asarray(person.joints3d)[[5, 6]].mean(axis=0)
        a = np.radians(angle)
        eye = centre + np.array([1.4 * np.sin(a), -1.4 * np.cos(a), 0.3])
        cam = CameraSpec("v00", 518, 392, intrinsics(518, 392, 45.0),
                         look_at_cam2world(eye, centre))
        spec = SceneSpec(index=0, seed=seed, room=room, persons=[person], cameras=[cam])
        t0 = time.perf_counter()
        view = renderer.render(spec)[0]
        kinds = "+".join(p["kind"] for p in person.props)
        print(f"{hold} (draw {k}): {kinds}, {time.perf_counter() - t0:.1f} s", flush=True)
        tiles.append(label(Image.fromarray(view.rgb), f"{hold}: {kinds}"))
    write_sheet(tiles, 3, out)
    print(f"wrote {out} ({len(tiles)} tiles)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("rates", "sheet"))
    ap.add_argument("--per", type=int, default=12)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--angle", type=float, default=25.0)
    ap.add_argument("--holds", default=",".join(HOLDS[:6]))
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    if args.kind == "rates":
        rates(args.per, args.seed)
    else:
        if args.out is None:
            ap.error("sheet needs --out")
        sheet(args.out, args.seed, args.angle, args.holds.split(","))


if __name__ == "__main__":
    main()
