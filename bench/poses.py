"""People in the default recipe's scenes (issue goals of docs/people.md "Poses and activities"):
pose sources and activities, the share seated / lying on a bed or sofa, standing people near
furniture, people in contact, pose diversity (median nearest-neighbour MPJPE, COCO-23 joints,
root- and yaw-aligned, scaled to 1.7 m: datagen/people/pose_stats.py), the scene build time and
the framing of close views (aim face:/hand:/torso:): the share whose target person's head is cut
by the image edge (datagen.cameras.head_framing; goal <= 20 %), the seats and lying places the
rooms offer, and interpenetrations deeper than 1 cm (people-people outside declared touches,
people-furniture by trimesh containment, people-walls), checked independently of placement's
own test. bpy-free: scene specs only; ``--workers`` builds scenes in that many processes (the
build time is each scene's CPU seconds, ``time.process_time``, so it means the same with any
number of workers). Ctrl-C ends the scan early and prints the summary of the scenes built so far.
``--list`` also prints per scene what each person does (activity, seat, contacts).
Per activity, where the diversity median is lost: its people's median NN-MPJPE inside their
group of 200 (the nearest neighbour among the whole group) and how many fall below 15 cm
(:func:`activity_breakdown`); ``--save NPZ`` keeps the canonical joints and activities for
comparing runs.

    .venv/bin/python bench/poses.py [--scenes 200] [--workers 2] [--recipe manifests/demo.yaml] [--list]
        [--save poses.npz]
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FuturesTimeout

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from datagen.cameras import head_framing
from datagen.people import interactions as ia
from datagen.people.pose_stats import canonical_joints, nearest_neighbour_mpjpe
from datagen.people.seating import lying_places, seat_places
from datagen.recipe import Recipe, load_recipe
from datagen.scene import build_scene

DIVERSITY_GROUP = 200  # the issue measures pose diversity among this many people
DIVERSITY_GOAL_M = 0.15
NEAR_FURNITURE_M = 0.10
CONTACT_M = 0.01
PENETRATION_M = 0.01  # the people contract: nothing deeper than 1 cm inside anything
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


def _interpenetrations(scene) -> list[str]:
    """What in ``scene`` goes deeper than :data:`PENETRATION_M` into what: people into each
    other (vertices closer than that, or for a declared touch, deeper by
    ``interactions.contact``), into colliding furniture (trimesh containment and distance) and
    through the walls (``RoomSpec.contains``)."""
    out = []
    room = scene.room
    pts = [np.concatenate([m.vertices for m in p.meshes]).astype(float) for p in scene.persons]
    furniture = [m for m in room.meshes
                 if m.collides and m.category not in ("floor", "ceiling", "wall")]
    for p, v in zip(scene.persons, pts, strict=True):
        if not room.contains(v[:, :2]).all():
            out.append(f"{p.id}>wall")
        for m in furniture:
            lo, hi = m.bounds()
            near = v[np.all((v > lo) & (v < hi), axis=1)]
            if len(near) == 0:
                continue
            tm = trimesh.Trimesh(np.asarray(m.vertices, float), m.faces, process=False)
            # One piece at a time: the union of overlapping closed pieces (an armchair's
            # cushions in its frame) confuses a ray-parity inside test.
            for piece in tm.split(only_watertight=False):
                if not piece.is_watertight:
                    continue
                inside = piece.contains(near)
                if inside.any() and trimesh.proximity.closest_point(
                        piece, near[inside])[1].max() > PENETRATION_M + 1e-3:
                    out.append(f"{p.id}>{m.name}")
                    break
    for i, a in enumerate(scene.persons):
        tree = cKDTree(pts[i])
        for j in range(i + 1, len(pts)):
            b = scene.persons[j]
            touch = [c for c in a.contacts + b.contacts if c["with"] in (a.id, b.id)]
            if touch:
                toucher, touched = (a, b) if any(c["with"] == b.id for c in a.contacts) else (b, a)
                side = next((c["part"] for c in toucher.contacts if c["with"] == touched.id),
                            "right_hand").split("_")[0]
                if side in ("left", "right") and \
                        ia.contact(toucher, touched, side)[1] > ia.MAX_DEPTH_M + 1e-3:
                    out.append(f"{a.id}>{b.id}")
                continue
            gap, _ = tree.query(pts[j], distance_upper_bound=PENETRATION_M)
            if np.isfinite(gap).any():
                out.append(f"{a.id}>{b.id}")
    return out


def _measure(job: tuple[Recipe, int, bool]) -> dict:
    """One scene built and summed up: what its people do and how it was built (picklable, so
    a worker process sends it back)."""
    recipe, index, check = job
    t0 = time.process_time()
    scene = build_scene(recipe, index)
    cpu = time.process_time() - t0
    people = []
    for p in scene.persons:
        pts = np.concatenate([m.vertices for m in p.meshes])
        people.append({
            "id": p.id, "activity": p.activity or "?", "seat": p.seat, "contacts": p.contacts,
            "source": p.pose_source.split("#")[0].split(":")[0],
            "joints": canonical_joints(p.joints3d, p.body.get("stature_m", 1.7)),
            "gap": _gap_to_furniture(pts, scene.room)})
    joints = {p.id: np.asarray(p.joints3d, dtype=float) for p in scene.persons}
    cams = []
    for cam in scene.cameras:
        aim, _, target = cam.aim.partition(":")
        cams.append((aim, aim in CLOSE_AIMS and head_framing(cam, joints[int(target)]) == "cut"))
    return {"index": index, "cpu": cpu, "room": scene.room.room_type, "people": people,
            "cams": cams, "seats": len(seat_places(scene.room)),
            "lying_places": len(lying_places(scene.room)),
            "penetrations": _interpenetrations(scene) if check else []}


def diversity_groups(count: int, size: int = DIVERSITY_GROUP) -> list[slice]:
    """Consecutive groups of ``size`` of ``count`` people (one group of all when fewer)."""
    if count < size:
        return [slice(0, count)]
    return [slice(k, k + size) for k in range(0, count - size + 1, size)]


def activity_breakdown(poses: np.ndarray, activities: list[str],
                       size: int = DIVERSITY_GROUP) -> dict[str, tuple[int, float, int]]:
    """Per activity (count, median NN-MPJPE in metres, how many below
    :data:`DIVERSITY_GOAL_M`), each person's nearest neighbour taken among its whole group
    (:func:`diversity_groups`); ``poses`` (N, 23, 3) canonical joints, ``activities`` (N,)."""
    nn = np.full(len(poses), np.nan)
    for group in diversity_groups(len(poses), size):
        nn[group] = nearest_neighbour_mpjpe(poses[group])
    acts = np.asarray(activities)
    keep = np.isfinite(nn)
    out = {}
    for name in sorted(set(acts[keep]), key=lambda n: -np.sum(acts[keep] == n)):
        mine = nn[keep & (acts == name)]
        out[str(name)] = (len(mine), float(np.median(mine)), int((mine < DIVERSITY_GOAL_M).sum()))
    return out


def _warm() -> None:
    build_scene(Recipe(), 10_000)  # Anny's model, templates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--recipe", default=None, help="a recipe YAML (default: built-in)")
    parser.add_argument("--list", action="store_true", help="print each scene's people")
    parser.add_argument("--workers", type=int, default=1, help="processes building scenes")
    parser.add_argument("--no-check", action="store_true",
                        help="skip the interpenetration check (trimesh containment per person)")
    parser.add_argument("--save", default=None,
                        help="write the canonical joints and activities to this .npz")
    parser.add_argument("--seconds", type=float, default=None,
                        help="wall-clock bound: no scene is started after it, and the summary "
                             "covers the scenes built by then")
    args = parser.parse_args()
    recipe = load_recipe(args.recipe) if args.recipe else Recipe()

    jobs = [(recipe, index, not args.no_check) for index in range(args.scenes)]
    deadline = None if args.seconds is None else time.monotonic() + args.seconds
    results = []
    try:
        if args.workers > 1:
            ctx = multiprocessing.get_context("spawn")  # torch threads: no fork
            with ProcessPoolExecutor(args.workers, mp_context=ctx, initializer=_warm) as pool:
                pending = [pool.submit(_measure, job) for job in jobs]
                for future in pending:  # in scene order, kept as they come in
                    remaining = None if deadline is None else deadline - time.monotonic()
                    if remaining is not None and remaining <= 0:
                        break
                    try:
                        results.append(future.result(timeout=remaining))
                    except FuturesTimeout:
                        break
                pool.shutdown(wait=False, cancel_futures=True)
        else:
            _warm()
            for job in jobs:
                if deadline is not None and time.monotonic() > deadline:
                    break
                results.append(_measure(job))
    except KeyboardInterrupt:  # Ctrl-C: the summary of the scenes built so far
        print(f"interrupted: {len(results)} of {args.scenes} scenes built", flush=True)
    if len(results) < args.scenes:
        print(f"summary over {len(results)} of {args.scenes} scenes", flush=True)
    if not results:
        raise SystemExit("no scene was built")
    times, poses, sources, activities = [], [], Counter(), Counter()
    person_activities = []
    seated = lying_on = near = standing = 0
    multi = with_contact = 0
    people = 0
    close_views, head_cut = Counter(), Counter()
    n_views = 0
    seats, beds, penetrations = [], [], []
    for res in results:
        times.append(res["cpu"])
        seats.append(res["seats"])
        beds.append(res["lying_places"])
        penetrations += [f"scene {res['index']}: {w}" for w in res["penetrations"]]
        for p in res["people"]:
            people += 1
            poses.append(p["joints"])
            sources[p["source"]] += 1
            activities[p["activity"]] += 1
            person_activities.append(p["activity"])
            seated += p["activity"] == "sitting"
            lying_on += p["activity"] == "lying" and bool(p["seat"]) and \
                p["seat"].get("category") in ("bed", "sofa")
            if p["activity"] in ("standing", "walking", "reaching", "waving", "leaning",
                                 "bending"):
                standing += 1
                near += p["gap"] <= NEAR_FURNITURE_M
        n_views += len(res["cams"])
        for aim, cut in res["cams"]:
            if aim in CLOSE_AIMS:
                close_views[aim] += 1
                head_cut[aim] += cut
        if args.list:
            print(f"scene {res['index']} {res['room']}: " + "; ".join(
                f"{p['id']} {p['activity']}"
                + (f" on {p['seat'].get('category')}" if p["seat"] else "")
                + "".join(f" {c['part']}>{c['with']}" for c in p["contacts"])
                for p in res["people"]), flush=True)
        if len(res["people"]) >= 2:
            multi += 1
            with_contact += any(isinstance(c["with"], int) for p in res["people"]
                                for c in p["contacts"])  # people, not furniture or walls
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
    if len(poses) >= 2 * DIVERSITY_GROUP:
        # The goal is stated among 200 people, and a nearest neighbour comes closer the more
        # people there are: the median per group of 200 people of consecutive scenes too.
        groups = [np.median(nearest_neighbour_mpjpe(np.stack(poses[k:k + DIVERSITY_GROUP])))
                  for k in range(0, len(poses) - DIVERSITY_GROUP + 1, DIVERSITY_GROUP)]
        print(f"  per {DIVERSITY_GROUP} people ({len(groups)} groups of consecutive scenes): "
              f"median NN-MPJPE mean {np.mean(groups) * 100:.1f} cm "
              f"(min {min(groups) * 100:.1f}, max {max(groups) * 100:.1f})")
    groups = diversity_groups(len(poses))
    covered = groups[-1].stop
    print(f"  per activity (nearest neighbour within {len(groups)} group(s) of "
          f"{covered // len(groups)}, {covered} people): people, median NN-MPJPE, "
          f"below {DIVERSITY_GOAL_M * 100:.0f} cm")
    for name, (count, median, below) in activity_breakdown(
            np.stack(poses), person_activities).items():
        print(f"    {name:14s} {count:4d}  {median * 100:5.1f} cm  {below:4d} "
              f"({below / count:.0%})")
    if args.save:
        np.savez(args.save, joints=np.stack(poses), activities=np.array(person_activities),
                 scenes=np.array([r["index"] for r in results for _ in r["people"]]))
    n_close = sum(close_views.values())
    print(f"close views (aim face/hand/torso) {n_close} of {n_views} views; "
          f"target's head cut by the image edge {sum(head_cut.values()) / max(n_close, 1):.1%} "
          "(goal <= 20 %); per aim: " + ", ".join(
              f"{a} {head_cut[a]}/{close_views[a]}" for a in CLOSE_AIMS))
    print(f"seat places per scene: mean {np.mean(seats):.1f} (none in "
          f"{np.mean(np.asarray(seats) == 0):.0%} of scenes); lying places per scene: mean "
          f"{np.mean(beds):.2f} (none in {np.mean(np.asarray(beds) == 0):.0%})")
    if args.no_check:
        print("interpenetrations: not checked (--no-check)")
    else:
        print(f"interpenetrations deeper than {PENETRATION_M * 100:.0f} cm: {len(penetrations)} "
              "(goal 0)" + "".join(f"\n  {w}" for w in penetrations))
    print(f"scene build with people: median {np.median(times):.2f} CPU-s, p90 "
          f"{np.percentile(times, 90):.2f} CPU-s (goal <= 2 s)")


if __name__ == "__main__":
    main()
