"""People in the default recipe's scenes (issue goals of docs/people.md "Poses and activities"):
pose sources and activities, the share seated / lying on a bed or sofa, standing people near
furniture, people in contact, pose diversity (median nearest-neighbour MPJPE, COCO-23 joints,
root- and yaw-aligned, scaled to 1.7 m: datagen/people/pose_stats.py), the scene build time and
the framing of close views (aim face:/hand:/torso:): the share whose target person's head is cut
by the image edge (datagen.cameras.head_framing; goal <= 20 %). bpy-free: scene specs only.
Ctrl-C ends the scan early and prints the summary of the scenes built so far.
``--list`` also prints per scene what each person does (activity, seat, contacts).

    .venv/bin/python bench/poses.py [--scenes 40] [--recipe manifests/demo.yaml] [--list]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np

from datagen.cameras import head_framing
from datagen.people.pose_stats import canonical_joints, nearest_neighbour_mpjpe
from datagen.recipe import Recipe, load_recipe
from datagen.scene import build_scene

NEAR_FURNITURE_M = 0.10
CONTACT_M = 0.01
CLOSE_AIMS = ("face", "hand", "torso")


def _gap_to_furniture(points: np.ndarray, room) -> float:
    """Smallest distance (m) from a person's vertices to a colliding furniture mesh's box."""
    best = np.inf
    for _, lo, hi in room.obstacles():
        if hi[2] - lo[2] > room.height - 0.05:  # walls and full-height shell pieces
            continue
        d = np.maximum(np.maximum(lo - points, points - hi), 0.0)
        best = min(best, float(np.linalg.norm(d, axis=1).min()))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=40)
    parser.add_argument("--recipe", default=None, help="a recipe YAML (default: built-in)")
    parser.add_argument("--list", action="store_true", help="print each scene's people")
    args = parser.parse_args()
    recipe = load_recipe(args.recipe) if args.recipe else Recipe()

    build_scene(recipe, 10_000)  # warm: Anny's model, templates
    times, poses, sources, activities = [], [], Counter(), Counter()
    seated = lying_on = near = standing = 0
    multi = with_contact = 0
    people = 0
    close_views, head_cut = Counter(), Counter()
    n_views = 0
    for index in range(args.scenes):
        t0 = time.perf_counter()
        try:
            scene = build_scene(recipe, index)
        except KeyboardInterrupt:  # Ctrl-C: the summary of the scenes built so far
            print(f"interrupted: {index} of {args.scenes} scenes built", flush=True)
            break
        times.append(time.perf_counter() - t0)
        for p in scene.persons:
            people += 1
            poses.append(canonical_joints(p.joints3d, p.body.get("stature_m", 1.7)))
            sources[p.pose_source.split("#")[0].split(":")[0]] += 1
            activities[p.activity or "?"] += 1
            seated += p.activity == "sitting"
            lying_on += p.activity == "lying" and bool(p.seat) and \
                p.seat.get("category") in ("bed", "sofa")
            if p.activity in ("standing", "walking", "reaching", "waving", "leaning", "bending"):
                standing += 1
                pts = np.concatenate([m.vertices for m in p.meshes])
                near += _gap_to_furniture(pts, scene.room) <= NEAR_FURNITURE_M
        joints = {p.id: np.asarray(p.joints3d, dtype=float) for p in scene.persons}
        n_views += len(scene.cameras)
        for cam in scene.cameras:
            aim, _, target = cam.aim.partition(":")
            if aim in CLOSE_AIMS:
                close_views[aim] += 1
                head_cut[aim] += head_framing(cam, joints[int(target)]) == "cut"
        if args.list:
            print(f"scene {index} {scene.room.room_type}: " + "; ".join(
                f"{p.id} {p.activity}"
                + (f" on {p.seat.get('category')}" if p.seat else "")
                + "".join(f" {c['part']}>{c['with']}" for c in p.contacts)
                for p in scene.persons), flush=True)
        if len(scene.persons) >= 2:
            multi += 1
            with_contact += any(isinstance(c["with"], int) for p in scene.persons
                                for c in p.contacts)  # people, not furniture or walls
    nn = nearest_neighbour_mpjpe(np.stack(poses))
    print(f"scenes {len(times)}, people {people}")
    print("pose sources:", dict(sources))
    print("activities:", dict(activities))
    print(f"seated {seated / people:.1%} (goal >= 30 %)  lying on a bed or sofa "
          f"{lying_on / people:.1%} (goal >= 5 %)")
    print(f"standing people within {NEAR_FURNITURE_M * 100:.0f} cm of furniture "
          f"{near / max(standing, 1):.1%} (goal >= 20 %)")
    print(f"scenes with >= 2 people that have a contact pair {with_contact / max(multi, 1):.1%} "
          "(goal >= 20 %)")
    print(f"pose diversity: median NN-MPJPE {np.median(nn) * 100:.1f} cm over {len(nn)} people "
          f"(p10 {np.percentile(nn, 10) * 100:.1f}, p90 {np.percentile(nn, 90) * 100:.1f}; "
          "goal >= 15 cm)")
    n_close = sum(close_views.values())
    print(f"close views (aim face/hand/torso) {n_close} of {n_views} views; "
          f"target's head cut by the image edge {sum(head_cut.values()) / max(n_close, 1):.1%} "
          "(goal <= 20 %); per aim: " + ", ".join(
              f"{a} {head_cut[a]}/{close_views[a]}" for a in CLOSE_AIMS))
    print(f"scene build with people: median {np.median(times):.2f} s, p90 "
          f"{np.percentile(times, 90):.2f} s (goal <= 2 s)")


if __name__ == "__main__":
    main()
