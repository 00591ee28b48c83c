"""How often a side hug comes about: the pair test's setting (two standing people in an empty
6 x 5 m room, the partner drawn to hug, library standing poses) over ``--seeds`` scene seeds,
printing per seed whether the hug held (and the hips' gap, the elbow's flexion), then the rate
and the CPU seconds per attempt.

    .venv/bin/python bench/hugs.py --seeds 12
    .venv/bin/python bench/hugs.py --seeds 12 --kind side_hug --first 0
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people.placement import place_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)


def pair_recipe(kind: str):
    """The recipe of the pair test: every second person tries ``kind`` with the first."""
    return recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 1.0,
        "pair_kinds": {kind: 1.0}, "motion": {"library": 1.0, "prior": 0.0},
        "pose_families": {"standing": 1.0}}})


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
    args = ap.parse_args()
    body = body_model()
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    held, cpu = 0, 0.0
    for seed in range(args.first, args.first + args.seeds):
        t0 = time.process_time()
        people = place_persons(pair_recipe(args.kind), room, Seeds(seed).child("persons"), body,
                               count=2)
        dt = time.process_time() - t0
        cpu += dt
        touching = [p for p in people if any(c.get("kind") == args.kind for c in p.contacts)]
        ok = len(touching) == 2
        held += ok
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


if __name__ == "__main__":
    main()
