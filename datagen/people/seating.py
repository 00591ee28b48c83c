"""People on furniture: sitting on seat places (chairs, sofas, beds, benches, stools), hands on
the table a sitter faces, and lying on beds and long sofas."""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.humans import BodyModel
from datagen.people import interactions as ia
from datagen.people import motions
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
    LocalPerson,
    Look,
    library_body,
    pose_body,
)
from datagen.seeds import Seeds
from datagen.spec import PersonSpec, RoomSpec

SEAT_SPACING = 0.6  # metres of seat width per sitter
SEAT_KNEE_EXTENSION = (0.0, 20.0, 35.0, 50.0)  # degrees less knee flexion per sitting retry
SEAT_SLIDE_SHARE = 0.7  # of the seat depth the buttocks' back may slide forward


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
    surface along it, ``front`` (2,) the way its sitters face (away from a sofa's back)."""

    object: str
    category: str
    centre: np.ndarray
    head: np.ndarray
    length: float
    front: np.ndarray
    seat: dict


LIE_MIN_SOFA_M = 1.6  # sofas shorter than this (all cushions together) are not lain on
# How much longer than the surface a lying person may be: feet over a bed's open end, but not
# onto a sofa's arms (the body would rest on them, floating over the cushions).
LIE_OVERHANG_M = {"bed": 0.25, "sofa": 0.05}


def lying_places(room: RoomSpec) -> list[LyingPlace]:
    """One place per bed (from its two edge seats: the mattress centre between them, the long
    axis across their facing, the head end where the bed is tallest: headboard and pillows) and
    per sofa whose seats (cushions) together are at least :data:`LIE_MIN_SOFA_M` wide (along
    them, the head at either arm)."""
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
        for forward in (0.0, 0.06, 0.12):  # away from a sofa's back
            xy = place.centre[:2] + place.head * shift + across * forward
            z = float(place.centre[2])
            cand = person.fit(lowest_free, pid, xy, float(yaw), seat, (z - 0.03, z + 0.2),
                              room, obstacles, placed, clearance)
            if cand is not None:
                cand.spec.activity = "lying"
                cand.spec.contacts = [{"with": place.object, "part": "back"}]
                return cand
    return None



def try_sit(poses: Seeds, body: BodyModel, look: Look, room: RoomSpec,
            obstacles: list[Obstacle], placed: list[PlacedPerson],
            places: list[tuple[dict, np.ndarray, float, float]], pid: int,
            clearance: float) -> PlacedPerson | None:
    """Tries up to 4 seat places (taking them from ``places``), each with the knees less and
    less bent; every try is a new sitting pose from ``poses``, probed with the bare body and
    dressed at the first spot it fits (:class:`~datagen.people.collide.DressOnFit`)."""
    tries = 0
    for _ in range(min(len(places), 4)):
        seat_json, centre, yaw, depth = places.pop()
        for extend in SEAT_KNEE_EXTENSION:
            # Legs longer than the seat is high would push the feet through the floor: stretch
            # the knees (and point the toes) until they fit.
            offsets = {"left_knee": (-extend, 0, 0), "right_knee": (-extend, 0, 0),
                       "left_ankle": (extend / 3, 0, 0), "right_ankle": (extend / 3, 0, 0)}
            person = DressOnFit(body, library_body(body, look, "sitting",
                                                   poses.rng("seat", tries), offsets))
            tries += 1
            if _lift(person.local, centre) < -1e-3:
                continue
            first_fit = None  # the first spot the bare body fits, while a table is tried
            # Forward from the back edge to the front third: thighs shorter than a deep seat
            # put the calves into its front when the back is against the backrest.
            for slide in np.arange(0.03, max(depth * SEAT_SLIDE_SHARE, 0.05), 0.03):
                spot = (seat_json, centre, yaw, depth, float(slide))
                bare = person.dressed is None
                cand = _sit_at(person.local, pid, spot, room, obstacles, placed, clearance)
                if isinstance(cand, PlacedPerson) and bare:
                    table = table_in_front(cand.spec, room, obstacles)
                    if table is not None:
                        at_table = hands_on_table(person, table, body, room, obstacles, placed,
                                                  clearance, pid, spot)
                        if at_table is not None:
                            return at_table
                        # Further forward the hands may reach the top: slide on, and sit at
                        # the first spot if they never do.
                        first_fit = first_fit or spot
                        continue
                    cand = _sit_at(person.dress(), pid, spot, room, obstacles, placed,
                                   clearance)
                if isinstance(cand, PlacedPerson):
                    return cand
                if not cand.startswith("furniture"):
                    break
            if first_fit is not None:
                cand = _sit_at(person.dress(), pid, first_fit, room, obstacles, placed, clearance)
                if isinstance(cand, PlacedPerson):
                    return cand
    return None


def _lift(local: LocalPerson, centre: np.ndarray) -> float:
    """How high ``local``'s frame goes for its buttocks to rest just on a seat at ``centre``."""
    return float(centre[2] + 0.005 - local.seat_contact[0])


def _sit_at(local: LocalPerson, pid: int, spot: tuple, room: RoomSpec,
            obstacles: list[Obstacle], placed: list[PlacedPerson],
            clearance: float) -> PlacedPerson | str:
    """``local`` sitting at ``spot`` (seat record, centre (3,), yaw, depth, slide: how far the
    buttocks' back is from the seat's back edge), or why it cannot (``collision``'s reason,
    "floor" when the feet would go through it)."""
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
    cand = as_placed(spec)
    why = collision(cand.points, room, obstacles, placed, clearance)
    return cand if why is None else why


TABLE_KINDS = ("dining_table", "desk")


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


def hands_on_table(person: DressOnFit, table: Obstacle, body: BodyModel, room: RoomSpec,
                   obstacles: list[Obstacle], placed: list[PlacedPerson], clearance: float,
                   pid: int, spot: tuple) -> PlacedPerson | None:
    """A sitter at a table with both hands (and so the forearms) resting on its top: each arm of
    the bare sitter ``person`` (which fits at ``spot``, see :func:`_sit_at`) bent to a point
    30 cm ahead of its shoulder, approached from above until the hand touches
    (:func:`~datagen.people.pairs.reach_to_touch`); then posed, checked bare, dressed and
    checked again. None when an arm cannot touch or the result collides."""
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
    surface = ObstacleSurface(table)
    motion = local.motion
    for side, shoulder in (("left", 5), ("right", 6)):
        target = plain.spec.joints3d[shoulder] + 0.3 * facing
        target[:2] = np.clip(target[:2], table.lo[:2] + 0.05, table.hi[:2] - 0.05)
        target[2] = table.hi[2] + 0.02
        if np.linalg.norm(target - plain.spec.joints3d[shoulder]) > _arm_length(
                plain.spec.joints3d, side):
            return None  # out of reach: no arm bending needed to tell
        motion = reach_to_touch(motion, side, rot.T @ (target - shift),
                                rot.T @ np.array([0.0, 0.0, 1.0]), poser, offset, rot, shift,
                                surface)
        if motion is None:
            return None
    reached = DressOnFit(body, pose_body(body, look, motion, loose_ok=False))
    out = reached.fit(_sit_at, pid, spot, room, obstacles, placed, clearance)
    if not isinstance(out, PlacedPerson):
        return None
    out.spec.contacts = [{"with": table.name, "part": "left_hand"},
                         {"with": table.name, "part": "right_hand"}]
    return out
