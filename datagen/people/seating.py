"""People on furniture: sitting on seat places (chairs, sofas, beds, benches, stools), hands on
the table a sitter faces, and lying on beds and long sofas."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from datagen.humans import BodyModel
from datagen.people import interactions as ia
from datagen.people import motions
from datagen.people.catalogue import pose_family
from datagen.people.collide import (
    DressOnFit,
    Obstacle,
    ObstacleSurface,
    PlacedPerson,
    as_placed,
    collision,
    lowest_free,
)
from datagen.people.pairs import reach_to_touch
from datagen.people.person import (
    SEAT_GAP_M,
    BareBody,
    LocalPerson,
    Look,
    library_body,
    pose_body,
    undraped,
)
from datagen.people.poses import angles_motion, arm_gesture, clip_angles, sample_angles
from datagen.people.surface_distance import SurfaceDistance
from datagen.seeds import Seeds
from datagen.spec import PersonSpec, RoomSpec

SEAT_SPACING = 0.6  # metres of seat width per sitter
SEAT_SLIDE_SHARE = 0.7  # of the seat depth the buttocks' back may slide forward


def bag_put_down(look: Look) -> Look:
    """``look`` without its bag: people who sit or lie put their bag down (a shoulder bag at
    the hip goes through the seat, a backpack through the backrest)."""
    return look if look.bag is None else dataclasses.replace(look, bag=None)


def seat_places(room: RoomSpec) -> list[tuple[dict, np.ndarray, float, float]]:
    """(seat json, centre (3,), yaw, depth) per sitting place; a wide seat holds several."""
    places = []
    for seat in room.seats:
        n = max(1, int(seat.width // SEAT_SPACING))
        across = np.array([-np.sin(seat.yaw), np.cos(seat.yaw), 0.0])
        for k in range(n):
            off = (k - (n - 1) / 2) * seat.width / n
            centre = np.asarray(seat.position, float) + off * across
            record = {**seat.to_json(), "place": [round(float(c), 4) for c in centre],
                      "place_width": round(seat.width / n, 4)}
            places.append((record, centre, float(seat.yaw), float(seat.depth)))
    return places



@dataclasses.dataclass(frozen=True)
class LyingPlace:
    """Where a person may lie: a bed's mattress or a long sofa's seat. ``centre`` (3,) on the
    surface, ``head`` (2,) unit vector from the centre towards the head end, ``length`` of the
    surface along it, ``front`` (2,) the way its sitters face (away from a sofa's back; on a
    double bed's half, towards that half's edge)."""

    object: str
    category: str
    centre: np.ndarray
    head: np.ndarray
    length: float
    front: np.ndarray
    seat: dict


LIE_BACK_OFF_M = 0.08  # towards the foot end, when the head end caught the hair
LIE_MIN_SOFA_M = 1.6  # sofas shorter than this (all cushions together) are not lain on
# How much longer than the surface a lying person may be: feet over a bed's open end, but not
# onto a sofa's arms (the body would rest on them, floating over the cushions).
LIE_OVERHANG_M = {"bed": 0.25, "sofa": 0.05}


LIE_DOUBLE_BED_M = 1.3  # a bed at least this wide holds two liers side by side


def lying_places(room: RoomSpec) -> list[LyingPlace]:
    """One place per bed (from its two edge seats: the mattress centre between them, the long
    axis across their facing, the head end where the bed is tallest: headboard and pillows),
    two side by side on a bed at least :data:`LIE_DOUBLE_BED_M` wide (each centred on its half),
    and one per sofa whose seats (cushions) together are at least :data:`LIE_MIN_SOFA_M` wide
    (along them, the head at either arm)."""
    meshes = {m.name: m for m in room.meshes}
    by_object: dict[str, list] = {}
    for seat in room.seats:
        by_object.setdefault(seat.object, []).append(seat)
    out = []
    for name, seats in sorted(by_object.items()):
        first = seats[0]
        across = np.array([np.cos(first.yaw), np.sin(first.yaw)])
        axis = np.array([-across[1], across[0]])
        if first.category == "bed" and len(seats) >= 2 and name in meshes:
            centre = np.mean([s.position for s in seats], axis=0)
            v = np.asarray(meshes[name].vertices, float)
            t = (v[:, :2] - centre[:2]) @ axis
            hi_end = v[t > 0.3][:, 2].max(initial=0.0)
            lo_end = v[t < -0.3][:, 2].max(initial=0.0)
            head = axis if hi_end >= lo_end else -axis
            length = float(np.ptp(t))
            # The centre between the edge seats lies towards the foot: the mattress centre is
            # the middle of the bed's extent along its axis.
            centre = centre.copy()
            centre[:2] += axis * float((t.max() + t.min()) / 2)
            width = float(np.ptp((v[:, :2] - centre[:2]) @ across))
            if width >= LIE_DOUBLE_BED_M:
                for side in (-1.0, 1.0):
                    half = centre.copy()
                    half[:2] += across * side * width / 4
                    out.append(LyingPlace(name, first.category, half, head, length,
                                          across * side, first.to_json()))
                continue
        elif first.category == "sofa" and sum(s.width for s in seats) >= LIE_MIN_SOFA_M:
            # A sofa's seats are its cushions side by side: lie along all of them.
            centre = np.mean([s.position for s in seats], axis=0)
            head, length = axis, float(sum(s.width for s in seats))
        else:
            continue
        out.append(LyingPlace(name, first.category, centre, head, length, across,
                              first.to_json()))
    return out


def try_lie(poses: Seeds, body: BodyModel, look: Look, room: RoomSpec,
             obstacles: list[Obstacle], placed: list[PlacedPerson], beds: list[LyingPlace],
             pid: int, clearance: float) -> PlacedPerson | None:
    """On the back along a bed or long sofa (taking the place from ``beds``), the head towards
    its head end, the neck flexed so the head rests higher (on pillows or an arm); lowered
    until the body rests on the surface (the lowest height with no collision, found to 4 mm)."""
    look = bag_put_down(look)
    for tries in range(min(len(beds), 2)):
        place = beds.pop()
        rng = poses.rng("lie", tries)
        # Arms along the body and legs together: a sofa seat is ~0.6 m deep.
        offsets = {"neck": (float(rng.uniform(10, 30)), 0.0, 0.0),
                   "head": (float(rng.uniform(5, 20)), 0.0, 0.0),
                   "left_shoulder": (0.0, 0.0, -10.0), "right_shoulder": (0.0, 0.0, 10.0),
                   "left_hip": (0.0, 0.0, -6.0), "right_hip": (0.0, 0.0, 6.0)}
        person = DressOnFit(body, library_body(body, look, "lying", rng, offsets))
        local = person.local  # the bare body: the extent on the surface and the facing
        pts = local.all_vertices()
        head_local = local.joints[0, :2] - local.pelvis[:2]  # nose
        theta = np.arctan2(place.head[1], place.head[0]) - np.arctan2(head_local[1], head_local[0])
        rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        along = (pts[:, :2] - local.pelvis[:2]) @ rot.T @ place.head
        if np.ptp(along) > place.length + LIE_OVERHANG_M[place.category]:
            continue  # a person longer than the bed or sofa
        # Centre the body's extent on the surface, shifted a little towards the head end.
        shift = -(along.max() + along.min()) / 2 + min(0.05, (place.length - np.ptp(along)) / 2)
        across = np.array([place.head[1], -place.head[0]])
        across *= np.sign(np.dot(across, place.front)) or 1.0
        yaw = theta - np.pi / 2
        seat = {**place.seat, "lying": True}
        # Away from a sofa's back; then off the headboard or arm, where the hair hit it.
        for back, forward in itertools.product((0.0, LIE_BACK_OFF_M), (0.0, 0.06, 0.12, 0.18)):
            xy = place.centre[:2] + place.head * (shift - back) + across * forward
            z = float(place.centre[2])
            cand = person.fit(lowest_free, pid, xy, float(yaw), seat, (z - 0.03, z + 0.2),
                              room, obstacles, placed, clearance)
            if cand is not None:
                cand.spec.activity = "lying"
                cand.spec.contacts = [{"with": place.object, "part": "back"}]
                return cand
    return None



SIT_PLACES = 3  # seat places tried per sitter
SIT_POSES = 3  # sitting poses drawn per place
KNEE_EXTENSION_MAX = 55.0  # degrees the knees may open for the feet to reach the floor
SLIDE_STEP = 0.03
SHOE_SHELL_M = 0.012  # a shoe's upper under the foot and over the sole
# A sitter's feet may stand this far over the floor before the knees turn the shins towards the
# vertical to bring them down (by up to KNEE_LOWER_MAX degrees), to KNEE_LOWER_STEP_DEG.
FEET_FLOAT_M = 0.015
KNEE_LOWER_MAX = 40.0
KNEE_LOWER_STEP_DEG = 2.5


def try_sit(poses: Seeds, body: BodyModel, look: Look, room: RoomSpec,
            obstacles: list[Obstacle], placed: list[PlacedPerson],
            places: list[tuple[dict, np.ndarray, float, float]], pid: int,
            clearance: float) -> PlacedPerson | None:
    """Tries up to :data:`SIT_PLACES` seat places (taking them from ``places``), each with up to
    :data:`SIT_POSES` sitting poses from ``poses`` fitted to the seat (:func:`_seated_pose`):
    the knees opened until the feet reach the floor, the buttocks slid forward from the
    backrest until the bare body fits; where the seat's own backrest, arms or front still
    catch the body, the pose is refitted once (:func:`_refit`). At a table the sitter's hands
    rest on its top where they reach (:func:`hands_on_table`, tried once); dressed once, at the
    spot the bare body fits (:class:`~datagen.people.collide.DressOnFit`)."""
    look = bag_put_down(look)
    k = 0
    for _ in range(min(len(places), SIT_PLACES)):
        seat_json, centre, yaw, depth = places.pop()
        for _ in range(SIT_POSES):
            rng = poses.rng("seat", k)
            k += 1
            angles = sample_angles("sitting", rng)
            bare = _seated_pose(body, look, angles, centre)
            if bare is None:
                continue
            spot, why = _first_spot(bare.local, pid, seat_json, centre, yaw, depth, room,
                                    obstacles, placed, clearance, margin=BARE_MARGIN_M)
            if spot is None and why is not None and why[1]:
                angles = _refit(angles, why, rng)
                bare = _seated_pose(body, look, angles, centre)
                if bare is None:
                    continue
                spot, why = _first_spot(bare.local, pid, seat_json, centre, yaw, depth, room,
                                        obstacles, placed, clearance, margin=BARE_MARGIN_M)
            if spot is None:
                if why is not None and why[0] in ("person", "wall"):
                    break  # the place itself is blocked: the next place
                continue
            person = DressOnFit(body, bare)
            table = table_in_front(spot[0].spec, room, obstacles)
            if table is not None:
                at_table = _at_table(body, look, angles, table, seat_json, centre, yaw, depth,
                                     room, obstacles, placed, clearance, pid, rng, (bare, spot))
                if at_table is not None:
                    return at_table
            # Long hair may go through the backrest or a table's edge, and shoes through the
            # floor or a table's legs, where the bare body did not: with them alone (built
            # first, and kept for dressing) a sitter that sits at no slide is turned away, as
            # the dressed sitter would be (it wears them at the same place).
            if _first_spot(undraped(body, bare), pid, seat_json, centre, yaw, depth, room,
                           obstacles, placed, clearance, start=spot[1][4])[0] is None:
                continue
            # The clothes (a skirt over the seat's front, a coat behind) may collide where the
            # bare body did not: slide on with the dressed sitter.
            dressed, _ = _first_spot(person.dress(), pid, seat_json, centre, yaw, depth, room,
                                     obstacles, placed, clearance, start=spot[1][4])
            if dressed is not None:
                return dressed[0]
    return None


TABLE_LEAN_DEG = (14.0, 7.0)  # spine1, spine2 forward flexion of a sitter reaching a table top


def _at_table(body: BodyModel, look: Look, angles: dict[str, np.ndarray], table: Obstacle,
              seat_json: dict, centre: np.ndarray, yaw: float, depth: float, room: RoomSpec,
              obstacles: list[Obstacle], placed: list[PlacedPerson], clearance: float,
              pid: int, rng: np.random.Generator,
              upright: tuple[BareBody, tuple]) -> PlacedPerson | None:
    """The sitter of ``angles`` leaning in towards ``table`` (:data:`TABLE_LEAN_DEG`, the head
    kept level) at the front-most slide that fits, its hands resting on the top
    (:func:`hands_on_table`); where the leaning pose's own arms or hands catch the table, they
    go to the lap first (``rng`` draws how, :func:`_refit`): the reach re-poses them anyway.
    ``upright``: the bare sitter of ``angles`` as drawn (:func:`_seated_pose`) and its first
    spot ((placed sitter, spot), :func:`_first_spot`), which the caller found to fit. None
    where it does not fit or the hands do not reach."""
    a = dict(angles)
    a["spine1"] = a["spine1"] + np.array([TABLE_LEAN_DEG[0], 0.0, 0.0])
    a["spine2"] = a["spine2"] + np.array([TABLE_LEAN_DEG[1], 0.0, 0.0])
    a["neck"] = a["neck"] - np.array([sum(TABLE_LEAN_DEG) / 2, 0.0, 0.0])
    a = clip_angles(a)
    found = None
    # Leaning in; with the arms on the lap where the pose's own catch the table; upright as
    # the pose was drawn (it fits: the hands reach from farther back).
    for tried in range(3):
        if a is angles:  # upright as drawn: posed and fitted by the caller already
            (bare, found), why = upright, None
        else:
            bare = _seated_pose(body, look, a, centre)
            if bare is not None:
                found, why = _first_spot(bare.local, pid, seat_json, centre, yaw, depth, room,
                                         obstacles, placed, clearance, margin=BARE_MARGIN_M)
        if found is not None or tried == 2:
            break
        if tried == 0 and bare is not None and why is not None and why[1] in ("arms", "legs"):
            # Hands on the lap are nearest the knees: a "legs" catch may be the hands too.
            a = _refit(a, (why[0], "arms"), rng)
        else:
            a = angles
    if found is None:
        return None
    # Forward to the front-most slide that fits: the shoulders nearest the top, where the
    # hands reach it most often (one reach per sitter, at that spot).
    spot = found[1]
    for slide in np.arange(spot[4] + SLIDE_STEP, max(depth * SEAT_SLIDE_SHARE, 0.05), SLIDE_STEP):
        ahead = (*spot[:4], float(slide))
        if not isinstance(_sit_at(bare.local, pid, ahead, room, obstacles, placed, clearance,
                                  BARE_MARGIN_M), PlacedPerson):
            break
        spot = ahead
    return hands_on_table(DressOnFit(body, bare), table, body, room, obstacles, placed,
                          clearance, pid, spot)


def _seated_pose(body: BodyModel, look: Look, angles: dict[str, np.ndarray],
                 centre: np.ndarray) -> BareBody | None:
    """The bare sitter of ``angles`` (Euler degrees per joint) with its knees opened (and its
    toes pointed a third as much) by the least angle, to 2 degrees, that keeps the feet out of
    the floor when the buttocks rest on the seat at ``centre`` (3,); None when even
    :data:`KNEE_EXTENSION_MAX` does not. Feet that would float more than :data:`FEET_FLOAT_M`
    over the floor are brought down (:func:`_feet_down`)."""

    def posed(extend: float) -> BareBody:
        a = dict(angles)
        for side in ("left", "right"):
            a[f"{side}_knee"] = angles[f"{side}_knee"] - np.array([extend, 0.0, 0.0])
            a[f"{side}_ankle"] = angles[f"{side}_ankle"] + np.array([extend / 3, 0.0, 0.0])
        motion = angles_motion("sitting", clip_angles(a), 0.0, 1, 30.0)
        return pose_body(body, look, motion, loose_ok=pose_family("sitting").upright)

    # The bare feet stay the shoes' soles (and the shoe's shell) above the floor: the dressed
    # sitter, lifted alike, stands its soles on it.
    soles = max((max(g.sole) for g in look.garments if g.sole is not None), default=0.0)
    floor = soles + SHOE_SHELL_M if soles > 0 else -1e-3
    bare = posed(0.0)
    if _lift(bare.local, centre) >= floor:
        return _feet_down(posed, bare, centre, floor)
    lo, hi = 0.0, KNEE_EXTENSION_MAX
    best = posed(hi)
    if _lift(best.local, centre) < floor:
        return None
    while hi - lo > 2.0:
        mid = (lo + hi) / 2
        cand = posed(mid)
        if _lift(cand.local, centre) >= floor:
            hi, best = mid, cand
        else:
            lo = mid
    return best


def _feet_down(posed, bare: BareBody, centre: np.ndarray, floor: float) -> BareBody:
    """``bare`` (``posed(0.0)``) with its knees turned by the least angle, to
    :data:`KNEE_LOWER_STEP_DEG`, that brings the lower foot within :data:`FEET_FLOAT_M` of
    ``floor`` (both knees alike: bent further where the shins reach forward, opened where they
    are tucked back under the seat); ``bare`` itself when its feet are that low already, or as
    low as :data:`KNEE_LOWER_MAX` gets them when they cannot reach. ``posed(extend)``: the sitter
    with the knees opened by ``extend`` degrees (bent further for a negative one)."""
    lift = _lift(bare.local, centre)
    if lift <= floor + FEET_FLOAT_M:
        return bare
    # The lower foot's shin, from the vertical (the sitter faces -Y): reaching forward it comes
    # down as the knee bends, tucked back as it opens, lowest when upright. A shin upright
    # already leaves the feet where they are (a child's feet hang off a high seat).
    j = bare.local.joints
    knee, ankle = (13, 15) if j[15, 2] <= j[16, 2] else (14, 16)
    shin = float(np.degrees(np.arctan2(j[knee, 1] - j[ankle, 1], j[knee, 2] - j[ankle, 2])))
    if abs(shin) < KNEE_LOWER_STEP_DEG:
        return bare
    way = -1.0 if shin > 0 else 1.0
    lo, hi = 0.0, min(KNEE_LOWER_MAX, abs(shin))
    best = posed(way * hi)
    if _lift(best.local, centre) < floor:  # past the floor: the least turn that does not go in
        best = bare
        while hi - lo > KNEE_LOWER_STEP_DEG:
            mid = (lo + hi) / 2
            cand = posed(way * mid)
            cand_lift = _lift(cand.local, centre)
            if cand_lift < floor:
                hi = mid
            else:
                lo, best = mid, cand
                if cand_lift <= floor + FEET_FLOAT_M:
                    break
        return best
    return best if _lift(best.local, centre) < lift else bare


def _first_spot(local: LocalPerson, pid: int, seat_json: dict, centre: np.ndarray, yaw: float,
                depth: float, room: RoomSpec, obstacles: list[Obstacle],
                placed: list[PlacedPerson], clearance: float, start: float = SLIDE_STEP,
                margin: float = 0.0):
    """((placed sitter, spot), None) at the first slide (from ``start`` metres off the backrest
    forward in :data:`SLIDE_STEP` steps, over :data:`SEAT_SLIDE_SHARE` of the seat depth) where
    ``local`` fits, else (None, why): what the body hit last, as (kind, body part) with kind "own"
    (the seat's own object), "furniture", "person", "wall", "floor" or "ceiling" and the part
    (:func:`_body_part_hit`)."""
    hit = None  # the last furniture hit: (kind, the obstacle, the spot)
    for slide in np.arange(start, max(depth * SEAT_SLIDE_SHARE, 0.05), SLIDE_STEP):
        spot = (seat_json, centre, yaw, depth, float(slide))
        cand = _sit_at(local, pid, spot, room, obstacles, placed, clearance, margin)
        if isinstance(cand, PlacedPerson):
            return (cand, spot), None
        kind, _, name = cand.partition(":")
        if kind == "furniture":
            ob = next(o for o in obstacles if o.name == name)
            hit = ("own" if name == seat_json["object"] else "furniture", ob, spot)
            # The part hit is named only where it decides (the seat's own backrest is hit at
            # most slides but the last).
            if hit[0] == "furniture" and slide > 2 * SLIDE_STEP:
                part = _part_hit(local, pid, hit)
                if part == "legs":
                    return None, (hit[0], part)  # sliding on pushes the feet further in
            continue
        return None, (kind, "")
    return None, None if hit is None else (hit[0], _part_hit(local, pid, hit))


def _part_hit(local: LocalPerson, pid: int, hit: tuple) -> str:
    """The body part (:func:`_body_part_hit`) of ``local`` that a furniture ``hit`` (kind,
    obstacle, spot) caught."""
    at = _placed_at(local, pid, hit[2])
    return _body_part_hit(at.points, at.spec.joints3d, hit[1])


def _placed_at(local: LocalPerson, pid: int, spot: tuple) -> PlacedPerson:
    seat_json, centre, yaw, depth, slide = spot
    facing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    back_edge = centre - facing * (depth / 2 - slide)
    xy = back_edge[:2] + facing[:2] * local.seat_contact[1]
    return as_placed(local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=_lift(local, centre),
                                  seat=seat_json))


# COCO-23 joints by the body part they stand for, to name what a furniture collision caught.
_PART_JOINTS = {"head": (0, 1, 2, 3, 4), "arms": (5, 6, 7, 8, 9, 10), "torso": (11, 12),
                "legs": tuple(range(13, 23))}


def _body_part_hit(points: np.ndarray, joints: np.ndarray, ob: Obstacle) -> str:
    """The part ("head", "arms", "torso", "legs") whose joint is nearest to the body's
    deepest vertex inside ``ob``; ``points`` (N, 3) world vertices, ``joints`` (23, 3) COCO."""
    near = np.all((points >= ob.lo - 0.02) & (points <= ob.hi + 0.02), axis=1)
    idx = np.flatnonzero(near)
    if len(idx) == 0:
        return ""
    depth = ob.inside_depth(points[idx])
    deepest = points[idx[int(np.argmax(depth))]]
    joint = int(np.argmin(np.linalg.norm(joints - deepest, axis=1)))
    return next(part for part, js in _PART_JOINTS.items() if joint in js)


def _refit(angles: dict[str, np.ndarray], why: tuple[str, str],
           rng: np.random.Generator) -> dict[str, np.ndarray]:
    """``angles`` changed where the body hit its seat or what is in front: arms on an armrest or
    a backrest go to the lap, a torso or head in the backrest leans forward, legs in the
    seat's front or a table's (coffee table's) fold the knees in."""
    _, part = why
    a = dict(angles)
    if part == "arms":
        for side in ("left", "right"):
            lap: dict[str, np.ndarray] = {}
            arm_gesture(lap, side, "lap", rng)
            mirror = np.array([1.0, -1.0, -1.0]) if side == "right" else np.ones(3)
            for joint, value in lap.items():
                a[joint] = value * mirror
    elif part in ("torso", "head"):
        a["spine1"] = a["spine1"] + np.array([12.0, 0.0, 0.0])
        a["spine2"] = a["spine2"] + np.array([6.0, 0.0, 0.0])
        a["neck"] = a["neck"] - np.array([6.0, 0.0, 0.0])
    elif part == "legs":
        for side in ("left", "right"):
            a[f"{side}_knee"] = np.maximum(a[f"{side}_knee"], np.array([95.0, 0.0, 0.0]))
            a[f"{side}_hip"] = a[f"{side}_hip"] * np.array([1.0, 0.5, 0.5])
    return clip_angles(a)


def _lift(local: LocalPerson, centre: np.ndarray) -> float:
    """How high ``local``'s frame goes for its buttocks to rest just on a seat at ``centre``."""
    return float(centre[2] + SEAT_GAP_M - local.seat_contact[0])


# The bare sitter is tried moved this far each way but down (and must fit each time) before it
# is dressed: clothes stand 1-3 cm off the body, and a bare body that touches the backrest, an
# armrest or the table's apron would be dressed only to be turned away.
BARE_MARGIN_M = 0.01
_MARGIN_STEPS = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0]])


def _sit_at(local: LocalPerson, pid: int, spot: tuple, room: RoomSpec,
            obstacles: list[Obstacle], placed: list[PlacedPerson],
            clearance: float, margin: float = 0.0,
            arms_on: tuple[Obstacle, list[str]] | None = None) -> PlacedPerson | str:
    """``local`` sitting at ``spot`` (seat record, centre (3,), yaw, depth, slide: how far the
    buttocks' back is from the seat's back edge), or why it cannot (``collision``'s reason,
    "floor" when the feet would go through it); with a ``margin`` (m), it must also fit moved
    that far along each of x, -x, y, -y and z. Cloth pressed onto the seat (and, with
    ``arms_on`` (table, sides), under the resting arms onto the table) is lifted onto it first
    (:func:`cloth_onto`)."""
    seat_json, centre, yaw, depth, slide = spot
    facing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    lift = _lift(local, centre)
    if lift < -1e-3:
        return "floor"
    # Local +Y (the back) maps to -facing; put the buttocks' back near the seat's back.
    back_edge = centre - facing * (depth / 2 - slide)
    xy = back_edge[:2] + facing[:2] * local.seat_contact[1]
    spec = local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=lift, seat=seat_json)
    spec.activity = "sitting"
    own = next((ob for ob in obstacles if ob.name == seat_json.get("object")), None)
    if own is not None:
        cloth_onto(spec, own, float(centre[2]), CLOTH_PRESS_M)
    if arms_on is not None:
        table, sides = arms_on
        cloth_onto(spec, table, float(table.hi[2]), SLEEVE_PRESS_M,
                   resting_arms(spec.joints3d, sides))
    cand = as_placed(spec)
    why = collision(cand.points, room, obstacles, placed, clearance, (cand.lo, cand.hi))
    for step in _MARGIN_STEPS if margin and why is None else ():
        # Moving every point moves their box alike (rounding is monotonic: the same bounds).
        shift = margin * step
        why = collision(cand.points + shift, room, obstacles, placed, clearance,
                        (cand.lo + shift, cand.hi + shift))
        if why is not None:
            break
    return cand if why is None else why


# Cloth a sitter presses onto what it rests on: garment vertices inside the seat's own mesh no
# deeper than this under its top are lifted onto it (fitted trousers and a skirt's cover step
# leave cloth 1-4 cm under the top in front of the pelvis, where the body holds it on the seat),
# and so are those of the sleeves under forearms resting on a table.
CLOTH_PRESS_M = 0.05
CLOTH_ON_TOP_M = 0.002  # over the top, where pressed cloth lies
CLOTH_IN_BODY_M = 0.001  # lifted cloth may come at most this far inside its wearer
SLEEVE_PRESS_M = 0.10  # a sleeve hanging under an arm on a table top, at most this deep under it
ARM_CLOTH_M = 0.2  # garment vertices this close to a resting arm's bones are its sleeve


def cloth_onto(spec: PersonSpec, ob: Obstacle, top: float, depth: float,
               near: np.ndarray | None = None) -> int:
    """Lift the garment vertices of the placed person ``spec`` (world meshes, changed in place)
    that lie inside ``ob`` at most ``depth`` metres under the height ``top`` onto it
    (:data:`CLOTH_ON_TOP_M` over it): cloth squeezed between a body and what it rests on is a
    contact, not a collision. ``near``: (K, 2, 3) bone segments; only garment vertices within
    :data:`ARM_CLOTH_M` of one are lifted (all when None). Accessories, hair and the body are
    left as they are (a bag in the seat is a collision). Returns how many vertices moved."""
    moved = 0
    body = None
    for mesh in spec.meshes:
        if mesh.role != "garment":
            continue
        v = mesh.vertices
        band = (v[:, 2] < top + 0.01) & (v[:, 2] > top - depth)
        band &= np.all((v[:, :2] >= ob.lo[:2]) & (v[:, :2] <= ob.hi[:2]), axis=1)
        idx = np.flatnonzero(band)
        if len(idx) and near is not None:
            idx = idx[_segment_distance(v[idx].astype(float), near) < ARM_CLOTH_M]
        if len(idx) == 0:
            continue
        inside = idx[ob.inside_depth(v[idx].astype(float)) > 0.0]
        if len(inside) == 0:
            continue
        lifted = v[inside].astype(float)
        lifted[:, 2] = np.maximum(lifted[:, 2], top + CLOTH_ON_TOP_M)
        if body is None:
            skin = next(m for m in spec.meshes if m.role == "body")
            body = SurfaceDistance(np.asarray(skin.vertices, float), np.asarray(skin.faces))
        # Cloth lifted into the wearer (a thigh lower than the top at the seat's front edge)
        # stays where it was: that is a collision, not cloth resting on the top.
        keep = body.signed(lifted)[0] >= -CLOTH_IN_BODY_M
        v[inside[keep], 2] = lifted[keep, 2]
        moved += int(keep.sum())
    return moved


def _segment_distance(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(N,) distance from each of ``points`` (N, 3) to the nearest of ``segments`` (K, 2, 3)."""
    out = np.full(len(points), np.inf)
    for a, b in segments:
        ab = b - a
        t = np.clip((points - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        out = np.minimum(out, np.linalg.norm(points - (a + t[:, None] * ab), axis=1))
    return out


def resting_arms(joints: np.ndarray, sides: list[str]) -> np.ndarray:
    """(2K, 2, 3) the upper-arm and forearm-to-palm segments of the ``sides`` arms, from COCO
    ``joints`` (23, 3)."""
    segs = []
    for side in sides:
        k = {"left": 0, "right": 1}[side]
        shoulder, elbow = joints[5 + k], joints[7 + k]
        segs += [(shoulder, elbow), (elbow, ia.palm_centre(joints, side))]
    return np.asarray(segs, float)


TABLE_KINDS = ("dining_table", "desk", "kitchen_counter")


def _arm_length(joints: np.ndarray, side: str) -> float:
    """Shoulder to palm centre of a straight arm (m), from COCO ``joints`` (23, 3)."""
    shoulder, elbow, wrist = (joints[{"left": k, "right": k + 1}[side]] for k in (5, 7, 9))
    forearm = np.linalg.norm(wrist - elbow)
    return float(np.linalg.norm(elbow - shoulder) + forearm * (1 + ia.PALM_FRACTION))


def table_in_front(spec: PersonSpec, room: RoomSpec, obstacles: list[Obstacle]):
    """The table or desk a sitter faces (its box 35-65 cm in front of the hips, its top 10-45 cm
    above them), or None."""
    cats = {m.name: m.category for m in room.meshes}
    hips = spec.joints3d[[11, 12]].mean(axis=0)
    facing = np.array([np.cos(spec.yaw), np.sin(spec.yaw)])
    for ob in obstacles:
        if cats.get(ob.name) not in TABLE_KINDS or not 0.1 <= ob.hi[2] - hips[2] <= 0.45:
            continue
        for reach_m in (0.35, 0.5, 0.65):
            ahead = hips[:2] + reach_m * facing
            if np.all(ahead >= ob.lo[:2]) and np.all(ahead <= ob.hi[:2]):
                return ob
    return None


DRESSED_BACK_OFF_M = 0.045  # how far a dressed table sitter may go back from the bare one's slide
HAND_INTO_TOP_M = 0.08  # how far past the top's near edge a resting hand lies at least
PRE_REACH_M = np.array([0.0, 0.0, 0.15])  # over the resting hand, reached first
ARM_SPAN_SHARE = 0.85  # of the straight arm's length from shoulder to palm, for a resting hand
# The bare hand and forearm reach a top this much higher than it is: the sleeve over the forearm
# then lies on it within the 1 cm tolerance rather than through it.
SLEEVE_ROOM_M = 0.012


class _RaisedSurface:
    """``surface`` (an interactions.Surface) lifted by ``dz`` metres."""

    def __init__(self, surface, dz: float) -> None:
        self.surface, self.shift = surface, np.array([0.0, 0.0, dz])

    def depth(self, points: np.ndarray) -> np.ndarray:
        return self.surface.depth(points - self.shift)

    def distance(self, points: np.ndarray) -> np.ndarray:
        return self.surface.distance(points - self.shift)


def _ahead_to_box(xy: np.ndarray, direction: np.ndarray, ob: Obstacle) -> float:
    """How far (m, >= 0) from ``xy`` (2,) along the unit ``direction`` (2,) the obstacle's box
    begins in plan (0 when ``xy`` is over it already or the ray misses it)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (ob.lo[:2] - xy) / direction
        t1 = (ob.hi[:2] - xy) / direction
    near = np.where(np.isnan(t0), -np.inf, np.minimum(t0, t1))
    far = np.where(np.isnan(t1), np.inf, np.maximum(t0, t1))
    enter, leave = float(near.max()), float(far.min())
    return max(enter, 0.0) if enter <= leave and np.isfinite(enter) else 0.0


HAND_CLEAR_OF_M = 0.04  # in plan, between a resting palm and the things standing on the top
HAND_ASIDE_M = (0.0, 0.12, -0.08)  # beside a plate in front: outwards first, then inwards


def _resting_point(shoulder: np.ndarray, facing: np.ndarray, outwards: float, ahead: float,
                   table: Obstacle, on_top: list[Obstacle]) -> np.ndarray | None:
    """(3,) where a hand rests on ``table``'s top ahead of ``shoulder`` (3,) along ``facing``
    (3,), straight or moved aside (:data:`HAND_ASIDE_M`, ``outwards`` +1 for the left hand's
    side, -1 for the right's): the farthest point up to ``ahead`` metres (in plan) over the top
    itself (a round top leaves its box's corners empty), :data:`HAND_CLEAR_OF_M` clear of the
    boxes of ``on_top`` (plates, glasses) and at least :data:`HAND_INTO_TOP_M` past its near
    edge, 2 cm over the top; None when there is none."""
    nearest = _ahead_to_box(shoulder[:2], facing[:2], table) + HAND_INTO_TOP_M
    aside = np.array([-facing[1], facing[0], 0.0])
    for dist, across in itertools.product(np.arange(ahead, nearest - 1e-9, -0.03), HAND_ASIDE_M):
        point = shoulder + dist * facing + across * outwards * aside
        point[:2] = np.clip(point[:2], table.lo[:2] + 0.05, table.hi[:2] - 0.05)
        point[2] = table.hi[2]
        if any(np.all(point[:2] > ob.lo[:2] - HAND_CLEAR_OF_M)
               and np.all(point[:2] < ob.hi[:2] + HAND_CLEAR_OF_M) for ob in on_top):
            continue
        if np.isfinite(table.tree.query(point, distance_upper_bound=0.025)[0]):
            return point + np.array([0.0, 0.0, 0.02])
    return None


def hands_on_table(person: DressOnFit, table: Obstacle, body: BodyModel, room: RoomSpec,
                   obstacles: list[Obstacle], placed: list[PlacedPerson], clearance: float,
                   pid: int, spot: tuple) -> PlacedPerson | None:
    """A sitter at a table with its hands (and so the forearms) resting on its top: each arm of
    the bare sitter ``person`` (which fits at ``spot``, see :func:`_sit_at`) bent, the palm
    flat, to the point straight ahead of its shoulder where the arm a little bent comes down to
    the top (:func:`_resting_point`), reached first from over it and then approached from above
    until the hand touches (:func:`~datagen.people.pairs.reach_to_touch`); an arm that cannot
    keeps the pose's own. Then posed, checked bare, dressed and checked again. None when
    neither arm touches or the result collides."""
    local = person.bare.local
    centre, yaw = spot[1], spot[2]
    plain = _sit_at(local, pid, spot, room, obstacles, placed, clearance)
    if not isinstance(plain, PlacedPerson):
        return None
    xy, lift = np.asarray(plain.spec.position), _lift(local, centre)
    theta = yaw + np.pi / 2
    rot = np.array([[np.cos(theta), -np.sin(theta), 0.0], [np.sin(theta), np.cos(theta), 0.0],
                    [0.0, 0.0, 1.0]])
    shift = np.array([xy[0], xy[1], lift])
    facing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    look = local.look
    poser = motions.BodyPoser(body, look.phenotype.values)
    offset = local.joints[11] - poser(local.motion)[0][11]
    surface = _RaisedSurface(ObstacleSurface(table), SLEEVE_ROOM_M)
    motion = local.motion
    resting = []
    on_top = [ob for ob in obstacles if ob is not table and ob.lo[2] >= table.hi[2] - 0.02
              and np.all(ob.lo[:2] < table.hi[:2]) and np.all(ob.hi[:2] > table.lo[:2])]
    for side, shoulder, outwards in (("left", 5, 1.0), ("right", 6, -1.0)):
        start = plain.spec.joints3d[shoulder]
        # The palm where the arm, a little bent, comes down to the top: the forearm then slopes
        # down onto it over the edge rather than up from under it (a palm just past the edge
        # left the elbow below the top, the forearm through its edge).
        drop = start[2] - (table.hi[2] + 0.02)
        span = ARM_SPAN_SHARE * _arm_length(plain.spec.joints3d, side)
        target = None if drop >= span else _resting_point(
            start, facing, outwards, float(np.sqrt(span ** 2 - drop ** 2)), table, on_top)
        if target is None:
            continue  # out of reach, or no top there: no arm bending needed to tell
        # Reached from high over the top first: the fit keeps the elbow it starts from, so the
        # elbow stays up and behind the hand instead of under the top's edge.
        over, _ = ia.reach(motion, side, rot.T @ (target + PRE_REACH_M - shift), poser, offset,
                           max_evals=30, tolerance=ia.REACH_TOLERANCE)
        reached = reach_to_touch(over, side, rot.T @ (target - shift),
                                 rot.T @ np.array([0.0, 0.0, 1.0]), poser, offset, rot, shift,
                                 surface, flat=True)
        if reached is not None:
            motion = reached
            resting.append(f"{side}_hand")
    if not resting:
        return None
    posed = DressOnFit(body, pose_body(body, look, motion, loose_ok=False))
    if not isinstance(_sit_at(posed.local, pid, spot, room, obstacles, placed, clearance,
                              BARE_MARGIN_M), PlacedPerson):
        return None
    # The bare sitter was slid as far forward as it fits; its clothes stand off the body, so
    # the dressed one may go back a little (its hands move with it, over the top). With its
    # hair and shoes alone first (:func:`undraped`): where they fit at no step back, neither
    # does the dressed sitter, which wears them at the same place.
    arms_on = (table, [p.split("_")[0] for p in resting])
    if _backed_off(undraped(body, posed.bare), pid, spot, room, obstacles, placed, clearance,
                   arms_on) is None:
        return None
    out = _backed_off(posed.dress(), pid, spot, room, obstacles, placed, clearance, arms_on)
    if out is None:
        return None
    out.spec.contacts = [{"with": table.name, "part": part} for part in resting]
    return out


def _backed_off(local: LocalPerson, pid: int, spot: tuple, room: RoomSpec,
                obstacles: list[Obstacle], placed: list[PlacedPerson], clearance: float,
                arms_on: tuple[Obstacle, list[str]]) -> PlacedPerson | None:
    """``local`` sitting at ``spot`` with its arms on a table (``arms_on``, see
    :func:`_sit_at`), or as little back from it as fits, to :data:`DRESSED_BACK_OFF_M` in
    half :data:`SLIDE_STEP` steps; None where it fits at none."""
    for back in np.arange(0.0, DRESSED_BACK_OFF_M + 1e-9, SLIDE_STEP / 2):
        if spot[4] - back < 0.0:
            break
        out = _sit_at(local, pid, (*spot[:4], float(spot[4] - back)), room, obstacles, placed,
                      clearance, arms_on=arms_on)
        if isinstance(out, PlacedPerson):
            return out
    return None
