"""People on free floor: the pose drawn for someone standing (walking, bending, crouching...) and
the search for a free spot, feet on the free floor, facing roughly the room's centre."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from datagen.humans import BodyModel
from datagen.people import motions
from datagen.people import skeleton as sk
from datagen.people.catalogue import POSE_FAMILIES
from datagen.people.collide import (
    DressOnFit,
    Obstacle,
    PlacedPerson,
    as_placed,
    collision,
)
from datagen.people.person import (
    BareBody,
    LocalPerson,
    Look,
    dress_body,
    library_body,
    pose_body,
)
from datagen.people.poses import library_pose
from datagen.people.prior import balanced, lean_to_balance
from datagen.people.retarget import Motion
from datagen.seeds import Seeds
from datagen.spec import RoomSpec

STANDING_ATTEMPTS = 60
POSE_EVERY = 20  # standing positions tried per pose before a new pose


def pick_family(rng: np.random.Generator, weights: dict[str, float]) -> str:
    names = [f.name for f in POSE_FAMILIES if not f.seated and weights.get(f.name, 0.0) > 0]
    if not names:
        return "standing"
    w = np.array([weights[f] for f in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def facing_towards(rng: np.random.Generator, xy: np.ndarray, target: np.ndarray) -> float:
    to = target - xy
    base = np.arctan2(to[1], to[0]) if np.linalg.norm(to) > 0.3 else rng.uniform(-np.pi, np.pi)
    return float(base + rng.normal(0.0, 0.6))



def sourced_motion(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                   activity: str | None = None):
    """A balanced prior or AMASS frame when ``cfg.motion``'s weights pick one of those
    (:func:`~datagen.people.motions.pick_source`), else None (the library's turn, or every
    draw toppled). ``activity``: the prior's activity when given (drawn otherwise)."""
    source = motions.pick_source(rng, cfg.motion)
    if source == "library":
        return None
    poser = motions.BodyPoser(body, look.phenotype.values)
    if source == "prior":
        return motions.prior_motion(rng, poser, activity)
    return motions.amass_motion(rng, cfg.motion.amass, poser)


def prior_or_standing(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                      activity: str | None = None):
    """An upright motion frame from the recipe's motion sources (``cfg.motion``): a prior or
    AMASS frame that balances (a prior one of ``activity`` when given), or the library's
    standing family."""
    motion = sourced_motion(rng, body, look, cfg, activity)
    if motion is not None:
        return motion
    from datagen.people.poses import library_pose

    return library_pose("standing", rng)


def try_stand(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
               room: RoomSpec, obstacles: list[Obstacle], placed: list[PlacedPerson],
               free_cells: np.ndarray, centre: np.ndarray, pid: int, cfg,
               clearance: float) -> PlacedPerson | None:
    """``rng``: the person's placement stream (positions, facings); ``poses``: its pose node."""
    if len(free_cells) == 0:
        return None
    grid = room.free_floor
    for attempt in range(STANDING_ATTEMPTS):
        if attempt % POSE_EVERY == 0:
            person = DressOnFit(body, standing_body(poses.rng("floor", attempt // POSE_EVERY),
                                                    body, look, cfg))
        j, i = free_cells[rng.integers(len(free_cells))]
        xy = np.asarray(grid.origin) + (np.array([i, j]) + rng.uniform(0.1, 0.9, 2)) * grid.cell
        yaw = facing_towards(rng, xy, centre)
        cand = person.fit(_stand_at, pid, xy, yaw, room, obstacles, placed, clearance)
        if cand is not None:
            return cand
    return None


def _stand_at(local: LocalPerson, pid: int, xy: np.ndarray, yaw: float, room: RoomSpec,
              obstacles: list[Obstacle], placed: list[PlacedPerson],
              clearance: float) -> PlacedPerson | None:
    """``local`` standing at ``xy`` facing ``yaw`` when its low vertices (< 12 cm) are on free
    floor and it collides with nothing, else None."""
    spec = local.placed(pid, (float(xy[0]), float(xy[1])), yaw)
    spec.activity = activity_of(local.motion)
    cand = as_placed(spec)
    if not room.free_floor.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
        return None
    if collision(cand.points, room, obstacles, placed, clearance) is not None:
        return None
    return cand


# What a person on free floor is doing, by the family of its pose; AMASS and prior: standing.
# The library's "leaning" family bends the torso over free floor: "bending" (a person who
# leans on a wall is "leaning").
ACTIVITY = {"walking": "walking", "leaning": "bending", "crouching": "crouching",
            "lying": "lying", "reaching": "reaching", "waving": "waving"}


def activity_of(motion) -> str:
    """What a person in ``motion`` on the free floor does: the prior's drawn activity
    (``meta["activity"]``), else its library family's (:data:`ACTIVITY`), else standing."""
    return motion.meta.get("activity") or ACTIVITY.get(motion.meta.get("family", ""), "standing")


def standing_person(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                    lean_back_deg: float = 0.0) -> LocalPerson:
    """``look`` dressed in a pose for the free floor from ``rng``: :func:`standing_body`,
    dressed."""
    return dress_body(body, standing_body(rng, body, look, cfg, lean_back_deg))


def standing_body(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                  lean_back_deg: float = 0.0) -> BareBody:
    """``look``'s bare body in a pose for the free floor from ``rng`` (one pose stream): the
    source by ``cfg.motion``'s weights (:func:`~datagen.people.motions.pick_source`), a library
    family by ``cfg.pose_families``; a prior or AMASS draw that never balances falls back to the
    library. ``lean_back_deg``: an upright pose (standing family or prior) tilted back by that
    much, for someone leaning against a wall (their back carries the rest of the weight)."""
    if lean_back_deg:
        motion = motions.lean_back(prior_or_standing(rng, body, look, cfg, "standing"),
                                   lean_back_deg)
        return pose_body(body, look, motion, loose_ok=True)
    motion = sourced_motion(rng, body, look, cfg)
    if motion is not None:
        return pose_body(body, look, motion, loose_ok=True)
    family = pick_family(rng, dict(cfg.pose_families))
    return library_body(body, look, family, rng)


# Someone meeting another (a partner, one shaken hands with) stands about upright: the spine
# bent forward at most this much in all (degrees; a prior standing draw bends up to 35, and two
# such bows over joined hands read as a ceremony), the gaze within PARTNER_GAZE_DEG (up > 0: at
# the other's face, or down at the hands).
PARTNER_MAX_BEND_DEG = 10.0
PARTNER_GAZE_DEG = (-25.0, 10.0)
# A partner stands with the feet at most motions.CLOSE_STANCE_M apart, drawn up to
# PARTNER_DRAWS times (the last kept): beside someone, a stance a step ahead or aside put a foot
# by theirs and the partner stepped out of reach.
PARTNER_DRAWS = 3
_SPINE = tuple(sk.BODY_JOINTS.index(j) - 1 for j in ("spine1", "spine2", "spine3"))


def partner_pose(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                 walking: bool = False) -> Motion:
    """A partner's pose: a standing one from the recipe's sources (:func:`~datagen.people.
    standing.prior_or_standing`) with the feet at most :data:`~datagen.people.motions.CLOSE_STANCE_M` apart (drawn up
    to :data:`PARTNER_DRAWS` times), stood up (:func:`upright`, leaned to balance again).
    ``walking``: a walking one instead (the prior's or AMASS's, else the library's walking
    family), for someone walking beside a walker."""
    poser = motions.BodyPoser(body, look.phenotype.values)
    if walking:
        motion = sourced_motion(rng, body, look, cfg, "walking")
        if motion is None:
            motion = library_pose("walking", rng)
        return upright(motion, poser, relean=True)
    for _ in range(PARTNER_DRAWS):
        motion = prior_or_standing(rng, body, look, cfg, "standing")
        if motions.feet_apart(poser.joints(motion)) <= motions.CLOSE_STANCE_M:
            break
    return upright(motion, poser, relean=True)


def upright(motion: Motion, poser: motions.BodyPoser, relean: bool) -> Motion:
    """One frame with the spine's forward bend cut to :data:`PARTNER_MAX_BEND_DEG` (each spine
    joint's share of the excess in proportion to its own bend) and the gaze brought within
    :data:`PARTNER_GAZE_DEG` (:func:`~datagen.people.motions.level_gaze`). ``relean``: leaned
    about the feet to balance again (:func:`~datagen.people.prior.lean_to_balance`); else kept
    only where it still balances. ``motion`` itself when nothing changed, or the result does
    not hold up."""
    body = motion.body.copy()
    euler = Rotation.from_rotvec(body[0, list(_SPINE)]).as_euler("xyz", degrees=True)
    forward = np.maximum(euler[:, 0], 0.0)
    excess = float(euler[:, 0].sum()) - PARTNER_MAX_BEND_DEG
    if excess > 0.0 and forward.sum() > 0.0:
        euler[:, 0] -= excess * forward / forward.sum()
        body[0, list(_SPINE)] = Rotation.from_euler("xyz", euler, degrees=True).as_rotvec()
    straight = motions.level_gaze(dataclasses.replace(motion, body=body), *PARTNER_GAZE_DEG)
    if excess <= 0.0 and "gaze_deg" not in straight.meta:
        return motion
    if relean:
        straight, ok = lean_to_balance(straight, poser, poser.body.faces)
    else:
        joints, verts = poser(straight)
        ok = balanced(joints, verts, poser.body.faces)
    return straight if ok else motion
