"""People at furniture: standing at a counter, desk, table or shelf, facing it, or leaning back
against a wall; moved towards the target until the closest spot that collides with nothing."""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.humans import BodyModel
from datagen.people.collide import Obstacle, PlacedPerson, as_placed, collision, dilate
from datagen.people.motions import CLOSE_STANCE_M, feet_apart, level_gaze
from datagen.people.person import BareBody, LocalPerson, Look, dress_body, pose_body
from datagen.people.standing import activity_of, standing_body
from datagen.seeds import Seeds
from datagen.spec import FloorGrid, RoomSpec

NEAR_KINDS = frozenset({"kitchen_counter", "desk", "dining_table", "coffee_table", "side_table",
                        "bookshelf", "cabinet", "tv_stand", "wardrobe", "nightstand", "fridge",
                        "dumbbell_rack", "treadmill"})
NEAR_TRIES = 6
LEAN_BACK_DEG = (4.0, 10.0)
LEAN_SHARE = 0.3  # of people placed at something, those who lean on a wall
# Someone standing at furniture stands with the feet at most motions.CLOSE_STANCE_M apart: a
# prior stance a step ahead or to the side is a lunge at a counter. Poses are drawn up to
# AT_FURNITURE_DRAWS times until one does (six: standing draws that level only in a half squat
# topple, prior.STANDING_MAX_KNEE_DEG, and four left a counter's test person 47 cm apart).
AT_FURNITURE_DRAWS = 6
NOT_AT_FURNITURE = ("walking", "lying", "floor_sitting")  # no one at furniture does these
# Furniture whose top is below this (m) is looked at (a counter, a desk, a table): the gaze of
# someone standing at it is brought within AT_TOP_GAZE_DEG (up > 0; level_gaze), not tipped back.
LOOKED_AT_BELOW_M = 1.3
AT_TOP_GAZE_DEG = (-50.0, 5.0)


def near_targets(room: RoomSpec, obstacles: list[Obstacle]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, lo, hi) of the furniture people stand at (counters, desks, tables, shelves...) and
    of every wall segment, as ("wall", a, b) with its two floor corners in lo/hi."""
    cats = {m.name: m.category for m in room.meshes}
    out = [(ob.name, ob.lo, ob.hi) for ob in obstacles if cats.get(ob.name) in NEAR_KINDS]
    outline = np.asarray(room.outline, dtype=float)
    for a, b in zip(outline, np.roll(outline, -1, axis=0)):
        if np.linalg.norm(b - a) > 1.0:
            out.append(("wall", np.array([*a, 0.0]), np.array([*b, 0.0])))
    return out


def try_near(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
              room: RoomSpec, obstacles: list[Obstacle], placed: list[PlacedPerson], pid: int, cfg,
              clearance: float) -> PlacedPerson | None:
    """Standing at a piece of furniture, facing it (at a counter, a desk, a shelf), or leaning
    back against a wall: a random side and point of the target, the person moved towards it
    along that side's normal until the closest position that collides with nothing (to 5 mm).
    The feet stay within one cell of the free floor (so doors stay clear)."""
    targets = near_targets(room, obstacles)
    if not targets:
        return None
    grid = room.free_floor
    # Feet may leave the free floor by a cell at furniture and two at walls (its wall margin is
    # 0.15 m), never more: doors' keep-clear zones stay clear.
    reach_furniture = FloorGrid(grid.origin, grid.cell, dilate(grid.free))
    reach_wall = FloorGrid(grid.origin, grid.cell, dilate(reach_furniture.free))
    for attempt in range(NEAR_TRIES):
        walls = [t for t in targets if t[0] == "wall"]
        furniture = [t for t in targets if t[0] != "wall"]
        pool = walls if not furniture or (walls and rng.random() < LEAN_SHARE) else furniture
        name, lo, hi = pool[int(rng.integers(len(pool)))]
        if name == "wall":
            a, b = lo[:2], hi[:2]
            point = a + rng.uniform(0.2, 0.8) * (b - a)
            edge = (b - a) / np.linalg.norm(b - a)
            normal = np.array([-edge[1], edge[0]])  # inwards: the outline is counter-clockwise
            facing = float(np.arctan2(normal[1], normal[0]))  # back to the wall
            bare = standing_body(poses.rng("near", attempt), body, look, cfg,
                                 lean_back_deg=float(rng.uniform(*LEAN_BACK_DEG)))
        else:
            side = int(rng.integers(4))
            axis, sign = side // 2, 1.0 if side % 2 else -1.0
            normal = np.zeros(2)
            normal[axis] = sign
            point = np.where(np.arange(2) == axis, hi[:2] if sign > 0 else lo[:2],
                             rng.uniform(lo[:2] + 0.1, np.maximum(hi[:2] - 0.1, lo[:2] + 0.1)))
            facing = float(np.arctan2(-normal[1], -normal[0]))  # towards the furniture
            bare = at_furniture_body(poses.rng("near", attempt), body, look, cfg,
                                     looks_at_top=float(hi[2]) < LOOKED_AT_BELOW_M)
        yaw = facing + float(rng.normal(0.0, 0.15))
        reach = reach_wall if name == "wall" else reach_furniture
        # The bare body first: where it cannot stand, the dressed person cannot either; nor
        # can it lean on a wall its bare back stays far from (clothes and a backpack stand
        # out less than :data:`BARE_WALL_SLACK_M`).
        bare_best = _closest(bare.local, pid, point, normal, yaw, reach, room, obstacles,
                             placed, clearance)
        if bare_best is None or (name == "wall" and gap_to(
                bare_best.points, name, lo, hi, obstacles, room) > CONTACT_M + BARE_WALL_SLACK_M):
            continue
        best = _closest(dress_body(body, bare), pid, point, normal, yaw, reach, room, obstacles,
                        placed, clearance)
        if best is None:
            continue
        gap = gap_to(best.points, name, lo, hi, obstacles, room)
        if name == "wall" and gap > CONTACT_M:
            continue  # the feet could not get close enough for the back to touch
        best.spec.activity = "leaning" if name == "wall" else activity_of(bare.local.motion)
        if gap <= CONTACT_M:
            best.spec.contacts = [{"with": name, "part": "back" if name == "wall" else "front"}]
        return best
    return None


def at_furniture_body(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                      looks_at_top: bool) -> BareBody:
    """``look``'s bare body in a pose for standing at furniture (:func:`standing_body`, drawn
    from ``rng`` until it does not walk or lie (:data:`NOT_AT_FURNITURE`) and its feet are at most :data:`~datagen.people.motions.CLOSE_STANCE_M`
    apart, at most
    :data:`AT_FURNITURE_DRAWS` times; when none does, the one that stands with the feet
    closest); with ``looks_at_top`` its gaze brought within
    :data:`AT_TOP_GAZE_DEG` (re-posed only when it was not)."""
    fallback, fallback_key = None, None
    for _ in range(AT_FURNITURE_DRAWS):
        bare = standing_body(rng, body, look, cfg)
        # No one stands there mid-stride, lies or sits there; failing that, the draw that stands with
        # the feet closest.
        key = (activity_of(bare.motion) in NOT_AT_FURNITURE, feet_apart(bare.local.joints))
        if key[1] <= CLOSE_STANCE_M and not key[0]:
            break
        if fallback_key is None or key < fallback_key:
            fallback, fallback_key = bare, key
    else:
        bare = fallback
    if not looks_at_top:
        return bare
    motion = bare.motion
    if bare.local.hand_pose != "motion":  # the look's fingers (filled in by posing), not a clip's
        motion = dataclasses.replace(motion, hands=None)
    levelled = level_gaze(motion, *AT_TOP_GAZE_DEG)
    return bare if levelled is motion else pose_body(body, look, levelled, bare.loose_ok)


def _closest(local: LocalPerson, pid: int, point: np.ndarray, normal: np.ndarray, yaw: float,
             reach: FloorGrid, room: RoomSpec, obstacles: list[Obstacle],
             placed: list[PlacedPerson], clearance: float) -> PlacedPerson | None:
    """``local`` facing ``yaw`` at the closest distance (bisected over 0-0.9 m, 9 steps) from
    ``point`` along ``normal`` at which it collides with nothing and its low vertices stay on
    ``reach``'s free cells; None when no distance tried fits."""
    best = None
    lo_d, hi_d = 0.0, 0.9
    for _ in range(9):
        mid = (lo_d + hi_d) / 2
        xy = point + normal * mid
        cand = as_placed(local.placed(pid, (float(xy[0]), float(xy[1])), yaw))
        ok = reach.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all() and \
            collision(cand.points, room, obstacles, placed, clearance, (cand.lo, cand.hi)) is None
        if ok:
            best, hi_d = cand, mid
        else:
            lo_d = mid
    return best


CONTACT_M = 0.01
# How much closer to a wall than the bare body a dressed person's nearest point may come (a
# backpack is at most 17 cm deep, clothes a few cm): a bare leaner farther off than this plus
# CONTACT_M is not dressed (~0.5 s) only to be turned away.
BARE_WALL_SLACK_M = 0.25


def gap_to(points: np.ndarray, name: str, lo: np.ndarray, hi: np.ndarray,
         obstacles: list[Obstacle], room: RoomSpec) -> float:
    """Distance (m) from a person's vertices to the target: a furniture mesh (its surface
    samples) or a wall segment (the floor line a-b, in 2D)."""
    if name == "wall":
        a, b = lo[:2], hi[:2]
        ab = b - a
        t = np.clip((points[:, :2] - a) @ ab / (ab @ ab), 0.0, 1.0)
        return float(np.linalg.norm(points[:, :2] - (a + t[:, None] * ab), axis=1).min())
    ob = next(o for o in obstacles if o.name == name)
    dist, idx = ob.tree.query(points, distance_upper_bound=0.5)
    found = np.isfinite(dist)
    if not found.any():
        return 0.5
    # Near a face the distance along its normal is exact; the nearest sample (2 cm apart)
    # would overstate it by up to half the spacing.
    close = found & (dist < 0.05)
    if close.any():
        i = idx[close]
        along = np.einsum("ij,ij->i", points[close] - ob.samples[i], ob.normals[i])
        return float(max(along.min(), 0.0))
    return float(dist[found].min())

