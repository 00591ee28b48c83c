"""Pose diversity of the default recipe's people, pose only (issue 17 item 2: >= 15 cm).

Draws people the way placement poses them (datagen/people/placement.py) without building scenes,
garments or rooms: a phenotype from the recipe's age mix, then what the person does by the shares
below (measured from bench/poses.py on the default recipe: sitters on seats, people lying on a bed
or sofa, wall leaners, and everyone else on free floor, at furniture or with a partner, whose pose
comes from ``persons.motion`` and ``persons.pose_families``), posed as a bare body
(``motions.BodyPoser``). Prints the median nearest-neighbour MPJPE (COCO-23 joints, root- and
yaw-aligned, scaled to 1.7 m: datagen/people/pose_stats.py) over all draws, the median distance
between two poses (all, and the prior's), per activity (a free-floor person's as
``floor:<the prior's activity or the library family>``), per pose source and per kind (the prior's stance, a lying pose's side, a library family), and the
seconds per pose. ``--joints`` adds, per activity, what each joint group adds to the distance to
the nearest neighbour (its share of the MPJPE, cm): which parts of the body make poses differ.
``--nearest N`` lists the N people closest to another one, each with what they and that nearest
one are (activity and the pose's choices: stance, arms, accent, lying side): the clusters to
attack.

    .venv/bin/python bench/pose_diversity.py [--draws 200] [--seed 0] [--recipe manifests/demo.yaml]
        [--joints] [--nearest 30]
"""

from __future__ import annotations

import argparse
import time
from collections import Counter

import numpy as np

from datagen.humans import body_model
from datagen.people import motions
from datagen.people.person import height_table
from datagen.people.phenotypes import sample_phenotype
from datagen.people.pose_stats import canonical_joints, nearest_neighbour_mpjpe
from datagen.people.poses import library_pose
from datagen.recipe import Recipe, load_recipe

# What people do in the default recipe's scenes (bench/poses.py, 40 scenes): the seats and beds a
# room offers cap sitting and lying below their recipe probabilities.
SHARES = {"sitting": 0.30, "lying": 0.05, "wall": 0.05, "floor": 0.60}
LEAN_BACK_DEG = (4.0, 10.0)  # placement's wall lean
# placement._try_lie: arms along the body, legs together, the head raised on a pillow.
# COCO-23 joint groups for --joints: the face points, the arms, the hips, the legs, the feet.
JOINT_GROUPS = {"face": (0, 1, 2, 3, 4), "shoulders": (5, 6), "elbows": (7, 8),
                "wrists": (9, 10), "hips": (11, 12), "knees": (13, 14), "ankles": (15, 16),
                "feet": (17, 18, 19, 20, 21, 22)}
LYING_OFFSETS = {"left_shoulder": (0.0, 0.0, -10.0), "right_shoulder": (0.0, 0.0, 10.0),
                 "left_hip": (0.0, 0.0, -6.0), "right_hip": (0.0, 0.0, 6.0)}


def _library_family(rng: np.random.Generator, weights: dict[str, float]) -> str:
    from datagen.people.catalogue import POSE_FAMILIES

    names = [f.name for f in POSE_FAMILIES if not f.seated and weights.get(f.name, 0.0) > 0]
    w = np.array([weights[n] for n in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def _floor_motion(rng: np.random.Generator, poser: motions.BodyPoser, cfg):
    """placement.standing_person's choice: a balanced prior/AMASS frame or a library family."""
    source = motions.pick_source(rng, cfg.motion)
    motion = None
    if source == "prior":
        motion = motions.prior_motion(rng, poser)
    elif source == "amass":
        motion = motions.amass_motion(rng, cfg.motion.amass, poser)
    if motion is None:
        motion = library_pose(_library_family(rng, dict(cfg.pose_families)), rng)
    return motion


def _kind(motion) -> str:
    """What the pose is within its source: the prior's stance, a lying side, a library family."""
    meta = motion.meta
    return meta.get("stance") or meta.get("lying") or meta.get("family", "amass")


# The pose's choices --nearest prints (those a motion's meta has, in this order).
DETAIL_KEYS = ("stance", "legs", "torso", "arms", "left_arm", "right_arm", "accent", "free_foot", "gaze", "lying")


def _detail(motion) -> str:
    """The pose's choices, "/"-joined (:data:`DETAIL_KEYS`; a library family's name)."""
    meta = motion.meta
    parts = [str(meta[k]) for k in DETAIL_KEYS if meta.get(k) not in (None, "")]
    return "/".join(parts) or meta.get("family", "amass")


def draw(rng: np.random.Generator, body, cfg) -> tuple[str, str, np.ndarray, str, str]:
    """(activity, pose source, canonical joints (23, 3), kind: :func:`_kind`, the choices:
    :func:`_detail`) of one person."""
    ph = sample_phenotype(rng, height_table(body), dict(cfg.age_mix))
    poser = motions.BodyPoser(body, ph.values)
    names = list(SHARES)
    activity = names[int(rng.choice(len(names), p=np.array([SHARES[n] for n in names])))]
    if activity == "sitting":
        motion = library_pose("sitting", rng)
    elif activity == "lying":
        offsets = {"neck": (float(rng.uniform(10, 30)), 0.0, 0.0),
                   "head": (float(rng.uniform(5, 20)), 0.0, 0.0), **LYING_OFFSETS}
        motion = library_pose("lying", rng, offsets=offsets)
    elif activity == "wall":
        source = motions.pick_source(rng, cfg.motion)
        # A leaner stands (placement's standing.prior_or_standing with activity "standing").
        motion = motions.prior_motion(rng, poser, "standing") if source == "prior" else None
        motion = motions.lean_back(motion or library_pose("standing", rng),
                                   float(rng.uniform(*LEAN_BACK_DEG)))
    else:
        motion = _floor_motion(rng, poser, cfg)
    joints, _ = poser(motion)
    if activity == "floor":  # what the person does there: the prior's activity, a family's
        activity = f"floor:{motion.meta.get('activity') or motion.meta.get('family', 'amass')}"
    return (activity, motion.source.split(":")[0], canonical_joints(joints, ph.stature_m),
            _kind(motion), _detail(motion))


def _summary(label: str, poses: list[np.ndarray]) -> str:
    if len(poses) < 2:
        return f"{label}: {len(poses)} draw(s)"
    nn = nearest_neighbour_mpjpe(np.stack(poses)) * 100
    return (f"{label}: median NN-MPJPE {np.median(nn):.1f} cm over {len(nn)} (p10 "
            f"{np.percentile(nn, 10):.1f}, p90 {np.percentile(nn, 90):.1f})")


def joint_shares(poses: np.ndarray) -> np.ndarray:
    """(N, len(JOINT_GROUPS)) each pose's distance to its nearest other pose split by joint group
    (metres; a row sums to the pose's NN-MPJPE); ``poses`` (N, 23, 3)."""
    per_joint = np.linalg.norm(poses[:, None] - poses[None], axis=-1)  # (N, N, 23)
    dist = per_joint.mean(axis=-1)
    np.fill_diagonal(dist, np.inf)
    nearest = per_joint[np.arange(len(poses)), dist.argmin(axis=1)]  # (N, 23)
    return np.stack([nearest[:, list(idx)].sum(axis=1) / poses.shape[1]
                     for idx in JOINT_GROUPS.values()], axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--recipe", default=None, help="a recipe YAML (default: built-in)")
    parser.add_argument("--joints", action="store_true",
                        help="per activity, each joint group's share of the NN distance")
    parser.add_argument("--nearest", type=int, default=0, metavar="N",
                        help="list the N people nearest to another one and what both are")
    args = parser.parse_args()
    cfg = (load_recipe(args.recipe) if args.recipe else Recipe()).persons
    body = body_model()
    rng = np.random.default_rng(args.seed)
    draw(rng, body, cfg)  # warm: Anny's model, the height table
    t0 = time.perf_counter()
    people = [draw(rng, body, cfg) for _ in range(args.draws)]
    seconds = (time.perf_counter() - t0) / args.draws
    poses = [p[2] for p in people]
    nn = nearest_neighbour_mpjpe(np.stack(poses))
    print(f"{args.draws} draws, {seconds * 1000:.0f} ms per pose; activities "
          f"{dict(Counter(p[0] for p in people))}, sources {dict(Counter(p[1] for p in people))}")
    print(_summary("all", poses) + " (goal >= 15 cm)")
    # How far apart two poses typically are: the spread the nearest neighbours come from.
    for label, group in (("all", poses), ("prior", [p[2] for p in people if p[1] == "prior"])):
        if len(group) >= 2:
            g = np.stack(group)
            dist = np.linalg.norm(g[:, None] - g[None], axis=-1).mean(axis=-1)
            pairs = dist[np.triu_indices(len(g), 1)]
            print(f"  typical distance between two poses ({label}): median "
                  f"{np.median(pairs) * 100:.1f} cm over {len(g)}")
    # Per group: each person's nearest neighbour among the whole set, grouped by what they do.
    for key, index in (("activity", 0), ("source", 1), ("kind", 3)):
        for name in sorted({p[index] for p in people}):
            mine = np.array([p[index] == name for p in people])
            print(f"  {key} {name}: median NN-MPJPE (to anyone) {np.median(nn[mine]) * 100:.1f} "
                  f"cm over {mine.sum()}")

    if args.joints:
        shares = joint_shares(np.stack(poses)) * 100
        print("  share of the NN-MPJPE per joint group (cm, mean over the activity): "
              + ", ".join(JOINT_GROUPS))
        for name in sorted({p[0] for p in people}):
            mine = np.array([p[0] == name for p in people])
            cells = " ".join(f"{v:5.1f}" for v in shares[mine].mean(axis=0))
            print(f"  joints {name:22s} {cells}  (over {mine.sum()})")

    if args.nearest:
        stacked = np.stack(poses)
        dist = np.linalg.norm(stacked[:, None] - stacked[None], axis=-1).mean(axis=-1)
        np.fill_diagonal(dist, np.inf)
        print(f"  the {args.nearest} people nearest to another (cm, who, their nearest):")
        for i in np.argsort(nn)[:args.nearest]:
            j = int(dist[i].argmin())
            print(f"  {nn[i] * 100:5.1f} {people[i][0]} {people[i][4]}  <->  "
                  f"{people[j][0]} {people[j][4]}")


if __name__ == "__main__":
    main()
