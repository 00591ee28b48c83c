"""Put people into a room: on free floor or on seats, never inside each other, furniture or walls.

Standing people (and crouching/lying ones) stand on a free cell of ``RoomSpec.free_floor`` with
their lowest point at z = 0, facing roughly the room's centre. Sitters go on an unused
``RoomSpec.seats`` place (sofas hold several), buttocks on the seat surface, back against the
seat's back edge, facing the seat's yaw; their feet must not go through the floor.

Every candidate is checked at mesh level (:func:`collision`) against the people already placed
(no vertex of one closer than ``PERSON_CLEARANCE`` to a vertex of another: with Anny's ~1-2 cm
triangles this rules out interpenetration), against every colliding furniture mesh (no vertex
more than ``FURNITURE_TOLERANCE`` inside it, via the closest triangle and its normal), the walls
(every vertex inside the outline, ``RoomSpec.contains``) and the ceiling. Cheap bounding-box tests
run first, so most candidates cost one KD-tree query or none.

Random streams, below the persons stage's :class:`~datagen.seeds.Seeds` node: "count", "seats"
(the order seat places are offered in) and per person ``child("person", pid)``: its look
(:func:`~datagen.people.person.sample_look`), "placement" (sit or stand, positions and facings
tried) and one pose stream per pose tried: ("pose", "floor", k) for the k-th pose on free floor
(family and angles) and ("pose", "seat", k) for the k-th sitting one. A person's draws thus
never shift another's, nor one stage's another stage's; only the collision checks couple them.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from datagen.humans import BodyModel
from datagen.people import motions
from datagen.people.catalogue import POSE_FAMILIES
from datagen.people.person import (
    LocalPerson,
    Look,
    build_local_person,
    library_person,
    sample_look,
)
from datagen.seeds import Seeds
from datagen.spec import FloorGrid, PersonSpec, RoomSpec

PERSON_CLEARANCE = 0.02  # metres between two people's meshes
FURNITURE_TOLERANCE = 0.01  # how deep a vertex may sit in furniture (seat cushions)
WALL_MARGIN = 0.005  # how close a vertex may come to a wall (a leaning back touches it)
SEAT_SPACING = 0.6  # metres of seat width per sitter
STANDING_ATTEMPTS = 60
POSE_EVERY = 20  # standing positions tried per pose before a new pose
SEAT_KNEE_EXTENSION = (0.0, 20.0, 35.0, 50.0)  # degrees less knee flexion per sitting retry


class PlacementError(RuntimeError):
    pass


FURNITURE_SAMPLE_SPACING = 0.02  # metres between surface samples of furniture
SEARCH_RADIUS = 0.25


@dataclasses.dataclass
class _Obstacle:
    """A colliding furniture mesh as dense surface samples with their face normals: a point's
    depth inside is -(p - q) . n for its nearest sample q, exact under flat faces whatever the
    sample spacing, conservative at edges."""

    name: str
    lo: np.ndarray
    hi: np.ndarray
    samples: np.ndarray  # (S, 3)
    normals: np.ndarray  # (S, 3) outward
    tree: cKDTree

    def inside_depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) how far each point is inside the mesh (<= 0: outside). Points farther than
        ``SEARCH_RADIUS`` from every sample count as outside: a connected mesh that goes deeper
        crosses the surface, and its points there are caught (the search is also ~100x faster
        with the bound)."""
        dist, idx = self.tree.query(points, distance_upper_bound=SEARCH_RADIUS)
        found = np.isfinite(dist)
        depth = np.zeros(len(points))
        i = idx[found]
        depth[found] = -np.einsum("ij,ij->i", points[found] - self.samples[i], self.normals[i])
        return depth


def furniture_obstacles(room: RoomSpec) -> list[_Obstacle]:
    out = []
    for m in room.meshes:
        if not m.collides or m.category in ("floor", "ceiling", "wall"):
            continue
        mesh = trimesh.Trimesh(np.asarray(m.vertices, float), np.asarray(m.faces), process=False)
        keep = mesh.area_faces > 1e-10
        if not keep.any():
            continue
        count = int(np.clip(mesh.area / FURNITURE_SAMPLE_SPACING**2, 64, 200_000))
        samples, face = trimesh.sample.sample_surface(mesh, count, seed=0)
        # Face corners too, so thin parts (legs, edges) are never missed between samples.
        samples = np.concatenate([samples, mesh.triangles_center, mesh.vertices])
        normals = np.concatenate([mesh.face_normals[face], mesh.face_normals,
                                  mesh.vertex_normals])
        lo, hi = m.bounds()
        out.append(_Obstacle(m.name, lo, hi, samples, normals, cKDTree(samples)))
    return out


@dataclasses.dataclass
class _Placed:
    spec: PersonSpec
    points: np.ndarray  # all vertices (N, 3)
    lo: np.ndarray
    hi: np.ndarray
    tree: cKDTree | None = None

    def kdtree(self) -> cKDTree:
        if self.tree is None:
            self.tree = cKDTree(self.points)
        return self.tree


def collision(points: np.ndarray, room: RoomSpec, obstacles: list[_Obstacle],
              others: list[_Placed], clearance: float = PERSON_CLEARANCE) -> str | None:
    """Why ``points`` (N, 3) world vertices of one person cannot be there, or None. A quick
    pass on every 7th vertex rejects most bad candidates before the full check."""
    why = _collision(points[::7], room, obstacles, others, clearance)
    return why if why is not None else _collision(points, room, obstacles, others, clearance)


def _collision(points: np.ndarray, room: RoomSpec, obstacles: list[_Obstacle],
               others: list[_Placed], clearance: float) -> str | None:
    lo, hi = points.min(axis=0), points.max(axis=0)
    if hi[2] > room.height - 0.03:
        return "ceiling"
    if lo[2] < -1e-4:
        return "floor"
    if not room.contains(points[:, :2], WALL_MARGIN).all():
        return "wall"
    for ob in obstacles:
        if (lo > ob.hi + FURNITURE_TOLERANCE).any() or (hi < ob.lo - FURNITURE_TOLERANCE).any():
            continue
        near = np.all((points >= ob.lo - 0.02) & (points <= ob.hi + 0.02), axis=1)
        if near.any() and (ob.inside_depth(points[near]) > FURNITURE_TOLERANCE).any():
            return f"furniture:{ob.name}"
    for other in others:
        if (lo > other.hi + clearance).any() or (hi < other.lo - clearance).any():
            continue
        near = np.all((points >= other.lo - clearance) & (points <= other.hi + clearance), axis=1)
        if near.any():
            dist, _ = other.kdtree().query(points[near], distance_upper_bound=clearance)
            if np.isfinite(dist).any():
                return f"person:{other.spec.id}"
    return None


def _count(rng: np.random.Generator, lo: int, hi: int, mode: float) -> int:
    ks = np.arange(lo, hi + 1)
    w = np.exp(-0.5 * ((ks - np.clip(mode, lo, hi)) / 1.8) ** 2)
    return int(rng.choice(ks, p=w / w.sum()))


def _seat_places(room: RoomSpec) -> list[tuple[dict, np.ndarray, float, float]]:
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


def _pick_family(rng: np.random.Generator, weights: dict[str, float]) -> str:
    names = [f.name for f in POSE_FAMILIES if not f.seated and weights.get(f.name, 0.0) > 0]
    if not names:
        return "standing"
    w = np.array([weights[f] for f in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def _facing(rng: np.random.Generator, xy: np.ndarray, target: np.ndarray) -> float:
    to = target - xy
    base = np.arctan2(to[1], to[0]) if np.linalg.norm(to) > 0.3 else rng.uniform(-np.pi, np.pi)
    return float(base + rng.normal(0.0, 0.6))


def place_persons(recipe, room: RoomSpec, seeds: Seeds, body: BodyModel,
                  count: int | None = None) -> list[PersonSpec]:
    """``recipe.persons`` says how many (count range, mode), which pose families, how often
    people sit; raises :class:`PlacementError` when not even one person fits."""
    cfg = recipe.persons
    n = count if count is not None else _count(seeds.rng("count"), *cfg.count, cfg.count_mode)
    obstacles = furniture_obstacles(room)
    places = _seat_places(room)
    seeds.rng("seats").shuffle(places)
    beds = lying_places(room)
    seeds.rng("beds").shuffle(beds)
    free_cells = np.argwhere(room.free_floor.free)  # (K, 2) as (j, i)
    centre = np.asarray(room.outline, float).mean(axis=0)
    placed: list[_Placed] = []
    clearance = max(PERSON_CLEARANCE, cfg.spacing)
    for pid in range(1, n + 1):
        person_seeds = seeds.child("person", pid)
        look = sample_look(person_seeds, body, cfg)
        where = person_seeds.rng("placement")
        poses = person_seeds.child("pose")
        person = None
        if placed and where.random() < cfg.pair_prob:
            person = _try_partner(where, poses, body, look, room, obstacles, placed, pid, cfg,
                                  clearance)
        draw = where.random()
        if person is not None:
            pass
        elif beds and draw < cfg.lying_prob:
            person = _try_lie(poses, body, look, room, obstacles, placed, beds, pid, clearance)
        elif places and draw < cfg.lying_prob + cfg.sitting_prob:
            person = _try_sit(poses, body, look, room, obstacles, placed, places, pid, clearance)
        if person is None and where.random() < cfg.near_furniture_prob:
            person = _try_near(where, poses, body, look, room, obstacles, placed, pid, cfg,
                               clearance)
        if person is None:
            person = _try_stand(where, poses, body, look, room, obstacles, placed, free_cells,
                                centre, pid, cfg, clearance)
        if person is None:
            if not placed:
                raise PlacementError(f"no room for even one person in a {room.room_type} room "
                                     f"with {room.free_floor.free_area_m2():.1f} m^2 free floor")
            break  # the room is full: fewer people than drawn
        placed.append(person)
    return [p.spec for p in placed]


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


LIE_MIN_SOFA_M = 1.6  # sofas shorter than this are not lain on


def lying_places(room: RoomSpec) -> list[LyingPlace]:
    """One place per bed (from its two edge seats: the mattress centre between them, the long
    axis across their facing, the head end where the bed is tallest: headboard and pillows) and
    per sofa seat at least :data:`LIE_MIN_SOFA_M` wide (head at either arm)."""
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
        elif first.category == "sofa" and first.width >= LIE_MIN_SOFA_M:
            centre, head, length = np.asarray(first.position, float), axis, float(first.width)
        else:
            continue
        out.append(LyingPlace(name, first.category, centre, head, length, across,
                              first.to_json()))
    return out


def _try_lie(poses: Seeds, body: BodyModel, look: Look, room: RoomSpec,
             obstacles: list[_Obstacle], placed: list[_Placed], beds: list[LyingPlace],
             pid: int, clearance: float) -> _Placed | None:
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
        local = library_person(body, look, "lying", rng, offsets)
        pts = local.all_vertices()
        head_local = local.joints[0, :2] - local.pelvis[:2]  # nose
        theta = np.arctan2(place.head[1], place.head[0]) - np.arctan2(head_local[1], head_local[0])
        rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        along = (pts[:, :2] - local.pelvis[:2]) @ rot.T @ place.head
        if np.ptp(along) > place.length + 0.25:
            continue  # a person much longer than the bed or sofa
        # Centre the body's extent on the surface, shifted a little towards the head end.
        shift = -(along.max() + along.min()) / 2 + min(0.05, (place.length - np.ptp(along)) / 2)
        across = np.array([place.head[1], -place.head[0]])
        across *= np.sign(np.dot(across, place.front)) or 1.0
        yaw = theta - np.pi / 2
        seat = {**place.seat, "lying": True}
        for forward in (0.0, 0.06, 0.12):  # away from a sofa's back
            xy = place.centre[:2] + place.head * shift + across * forward
            z = float(place.centre[2])
            cand = _lowest_free(local, pid, xy, float(yaw), seat, (z - 0.03, z + 0.2), room,
                                obstacles, placed, clearance)
            if cand is not None:
                cand.spec.activity = "lying"
                cand.spec.contacts = [{"with": place.object, "part": "back"}]
                return cand
    return None


NEAR_KINDS = frozenset({"kitchen_counter", "desk", "dining_table", "coffee_table", "side_table",
                        "bookshelf", "cabinet", "tv_stand", "wardrobe", "nightstand", "fridge",
                        "dumbbell_rack", "treadmill"})
NEAR_TRIES = 6
LEAN_BACK_DEG = (4.0, 10.0)
LEAN_SHARE = 0.3  # of people placed at something, those who lean on a wall


def _near_targets(room: RoomSpec, obstacles: list[_Obstacle]) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(name, lo, hi) of the furniture people stand at (counters, desks, tables, shelves...) and
    of every wall segment, as ("wall", a, b) with its two floor corners in lo/hi."""
    cats = {m.name: m.category for m in room.meshes}
    out = [(ob.name, ob.lo, ob.hi) for ob in obstacles if cats.get(ob.name) in NEAR_KINDS]
    outline = np.asarray(room.outline, dtype=float)
    for a, b in zip(outline, np.roll(outline, -1, axis=0)):
        if np.linalg.norm(b - a) > 1.0:
            out.append(("wall", np.array([*a, 0.0]), np.array([*b, 0.0])))
    return out


def _try_near(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
              room: RoomSpec, obstacles: list[_Obstacle], placed: list[_Placed], pid: int, cfg,
              clearance: float) -> _Placed | None:
    """Standing at a piece of furniture, facing it (at a counter, a desk, a shelf), or leaning
    back against a wall: a random side and point of the target, the person moved towards it
    along that side's normal until the closest position that collides with nothing (to 5 mm).
    The feet stay within one cell of the free floor (so doors stay clear)."""
    targets = _near_targets(room, obstacles)
    if not targets:
        return None
    grid = room.free_floor
    # Feet may leave the free floor by a cell at furniture and two at walls (its wall margin is
    # 0.15 m), never more: doors' keep-clear zones stay clear.
    reach_furniture = FloorGrid(grid.origin, grid.cell, _dilate(grid.free))
    reach_wall = FloorGrid(grid.origin, grid.cell, _dilate(reach_furniture.free))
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
            local = standing_person(poses.rng("near", attempt), body, look, cfg,
                                    lean_back_deg=float(rng.uniform(*LEAN_BACK_DEG)))
        else:
            side = int(rng.integers(4))
            axis, sign = side // 2, 1.0 if side % 2 else -1.0
            normal = np.zeros(2)
            normal[axis] = sign
            point = np.where(np.arange(2) == axis, hi[:2] if sign > 0 else lo[:2],
                             rng.uniform(lo[:2] + 0.1, np.maximum(hi[:2] - 0.1, lo[:2] + 0.1)))
            facing = float(np.arctan2(-normal[1], -normal[0]))  # towards the furniture
            local = standing_person(poses.rng("near", attempt), body, look, cfg)
        yaw = facing + float(rng.normal(0.0, 0.15))
        reach = reach_wall if name == "wall" else reach_furniture
        near_far = (0.0, 0.9)
        best = None
        lo_d, hi_d = near_far
        for _ in range(9):  # bisect the distance from the target's side to the pelvis
            mid = (lo_d + hi_d) / 2
            xy = point + normal * mid
            spec = local.placed(pid, (float(xy[0]), float(xy[1])), yaw)
            cand = _as_placed(spec)
            ok = reach.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all() and \
                collision(cand.points, room, obstacles, placed, clearance) is None
            if ok:
                best, hi_d = cand, mid
            else:
                lo_d = mid
        if best is None:
            continue
        gap = _gap(best.points, name, lo, hi, obstacles, room)
        if name == "wall" and gap > CONTACT_M:
            continue  # the feet could not get close enough for the back to touch
        best.spec.activity = "leaning" if name == "wall" else "standing"
        if gap <= CONTACT_M:
            best.spec.contacts = [{"with": name, "part": "back" if name == "wall" else "front"}]
        return best
    return None


CONTACT_M = 0.01


def _gap(points: np.ndarray, name: str, lo: np.ndarray, hi: np.ndarray,
         obstacles: list[_Obstacle], room: RoomSpec) -> float:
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


def _dilate(mask: np.ndarray) -> np.ndarray:
    """A boolean grid grown by one cell in the four directions."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out


PAIR_TRIES = 3


def _try_partner(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
                 room: RoomSpec, obstacles: list[_Obstacle], placed: list[_Placed], pid: int,
                 cfg, clearance: float) -> _Placed | None:
    """A person who joins one already standing: beside them with a hand on their shoulder or
    holding their hand (the arm bent by :func:`~datagen.people.interactions.reach`, then moved
    in 5 mm steps until the hand touches: a gap under 1 cm and nothing deeper than 1 cm inside
    the other, mesh-level), facing them in conversation (0.8-1.3 m), or side by side."""
    from datagen.people import interactions as ia

    anchors = [p for p in placed if p.spec.activity in ("standing", "walking")
               and not p.spec.contacts and not p.spec.seat]
    if not anchors:
        return None
    anchor = anchors[int(rng.integers(len(anchors)))]
    b = anchor.spec
    names = sorted(k for k, v in cfg.pair_kinds.items() if v > 0)
    if not names:
        return None
    w = np.array([cfg.pair_kinds[k] for k in names])
    kind = names[int(rng.choice(len(names), p=w / w.sum()))]
    others = [p for p in placed if p is not anchor]
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw)])
    left_of_b = np.array([-facing_b[1], facing_b[0]])
    grid = room.free_floor
    for attempt in range(PAIR_TRIES):
        local = standing_person(poses.rng("pair", attempt), body, look, cfg)
        if kind == "conversation":
            dist = float(rng.uniform(0.8, 1.3))
            ang = float(rng.uniform(-0.5, 0.5))
            direction = facing_b * np.cos(ang) + left_of_b * np.sin(ang)
            xy = np.asarray(b.position) + dist * direction
            yaw = float(np.arctan2(-direction[1], -direction[0]) + rng.normal(0.0, 0.15))
        else:
            side_sign = 1.0 if rng.random() < 0.5 else -1.0  # partner on b's left or right
            gap = float(rng.uniform(0.55, 0.7)) if kind != "side_by_side" else \
                float(rng.uniform(0.65, 0.9))
            xy = np.asarray(b.position) + side_sign * gap * left_of_b
            yaw = float(b.yaw + rng.normal(0.0, 0.1))
        spec = local.placed(pid, (float(xy[0]), float(xy[1])), yaw)
        cand = _as_placed(spec)
        if not grid.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
            continue
        if kind in ("conversation", "side_by_side"):
            if collision(cand.points, room, obstacles, placed, clearance) is None:
                cand.spec.activity = "standing"
                return cand
            continue
        # The arm nearer b reaches b's near shoulder top or b's near hand.
        side_a = "right" if side_sign > 0 else "left"  # b is to the partner's right when left of b
        b_side = "left" if side_sign > 0 else "right"
        if kind == "hand_on_shoulder":
            sh = b.joints3d[5 if b_side == "left" else 6]
            surf = ia.Surface(b)
            # The top of the shoulder: within 5 cm of the joint across and at most 12 cm above
            # it (so not the head, nor hair hanging over the shoulder from above).
            near = surf.points[(np.linalg.norm(surf.points[:, :2] - sh[:2], axis=1) < 0.05)
                               & (surf.points[:, 2] < sh[2] + 0.12)]
            if len(near) == 0:
                continue
            target_world = near[np.argmax(near[:, 2])] + np.array([0.0, 0.0, 0.025])
            approach_world = np.array([0.0, 0.0, 1.0])  # the palm comes down on the shoulder
        else:
            towards = np.r_[np.asarray(xy) - np.asarray(b.position), 0.0]
            approach_world = towards / np.linalg.norm(towards)  # palm to palm, from the side
            target_world = ia.palm_centre(b.joints3d, b_side) + 0.03 * approach_world
        theta = yaw + np.pi / 2
        rot = np.array([[np.cos(theta), -np.sin(theta), 0.0], [np.sin(theta), np.cos(theta), 0.0],
                        [0.0, 0.0, 1.0]])
        target_local = rot.T @ (target_world - np.array([xy[0], xy[1], 0.0]))
        poser = motions.BodyPoser(body, look.phenotype.values)
        offset = local.joints[11] - poser(local.motion)[0][11]
        motion = _reach_to_touch(local.motion, side_a, target_local, rot.T @ approach_world,
                                 poser, offset, rot, np.array([xy[0], xy[1], 0.0]),
                                 ia.Surface(b))
        if motion is None:
            continue
        reached = build_local_person(body, look, motion, loose_ok=True)
        toward = np.r_[np.asarray(b.position) - np.asarray(xy), 0.0]
        toward = toward[:2] / np.linalg.norm(toward[:2])
        for step in np.arange(0.0, 0.025, 0.005):  # the touch, then up to 2 cm closer
            pxy = np.asarray(xy) + step * toward
            cand = _as_placed(reached.placed(pid, (float(pxy[0]), float(pxy[1])), yaw))
            gap, deepest = ia.contact(cand.spec, b, side_a)
            if deepest > ia.MAX_DEPTH_M:
                break
            if gap > ia.CONTACT_M:
                continue
            if not grid.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
                break
            if collision(cand.points, room, obstacles, others, clearance) is not None:
                break
            cand.spec.activity = "standing"
            part = "shoulder" if kind == "hand_on_shoulder" else f"{b_side}_hand"
            cand.spec.contacts = [{"with": b.id, "part": f"{side_a}_hand", "kind": kind}]
            b.contacts = [*b.contacts, {"with": pid, "part": part, "kind": kind}]
            return cand
    return None


def _reach_to_touch(motion, side: str, target_local: np.ndarray, approach: np.ndarray, poser,
                    offset: np.ndarray, rot: np.ndarray, shift: np.ndarray,
                    other) -> object | None:
    """The arm bent to the target from the ``approach`` side (a unit vector, local frame): the
    palm aimed 6 cm out along it, then closer in 1 cm steps while the bare hand stays out of
    ``other`` (an interactions.Surface), until it touches (gap under 1 cm); None when it
    never does."""
    from datagen.people import interactions as ia

    current = motion
    for out in np.arange(0.06, -0.021, -0.01):
        current, miss = ia.reach(current, side, target_local + out * approach,
                                 poser, offset, max_evals=30)
        if miss > 0.04:
            return None
        joints, verts = poser(current)
        world = (verts + offset) @ rot.T + shift
        wj = (joints + offset) @ rot.T + shift
        axis = wj[ia.WRIST[side]] - wj[ia.ELBOW[side]]
        rel = world - wj[ia.WRIST[side]]
        hand = world[(rel @ axis > -0.01 * np.linalg.norm(axis))
                     & (np.linalg.norm(rel, axis=1) < 0.15)]
        if other.depth(world).max(initial=0.0) > ia.MAX_DEPTH_M:
            return None
        if other.distance(hand).min() <= ia.CONTACT_M:
            return current
    return None


def _lowest_free(local: LocalPerson, pid: int, xy: np.ndarray, yaw: float, seat: dict | None,
                 z_range: tuple[float, float], room: RoomSpec, obstacles: list[_Obstacle],
                 placed: list[_Placed], clearance: float) -> _Placed | None:
    """``local`` at ``xy``, ``yaw`` and the lowest height in ``z_range`` (to 4 mm) at which it
    collides with nothing: resting on what is below it. None when even the top is taken."""

    def at(z: float) -> _Placed:
        return _as_placed(local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=z, seat=seat))

    lo, hi = z_range
    if collision(at(hi).points, room, obstacles, placed, clearance) is not None:
        return None
    while hi - lo > 0.004:
        mid = (lo + hi) / 2
        if collision(at(mid).points, room, obstacles, placed, clearance) is None:
            hi = mid
        else:
            lo = mid
    return at(hi)


def _as_placed(spec: PersonSpec) -> _Placed:
    pts = np.concatenate([m.vertices for m in spec.meshes]).astype(float)
    return _Placed(spec, pts, pts.min(axis=0), pts.max(axis=0))


def _sourced_motion(rng: np.random.Generator, body: BodyModel, look: Look, cfg):
    """A balanced prior or AMASS frame when ``cfg.motion``'s weights pick one of those
    (:func:`~datagen.people.motions.pick_source`), else None (the library's turn, or every
    draw toppled)."""
    source = motions.pick_source(rng, cfg.motion)
    if source == "library":
        return None
    poser = motions.BodyPoser(body, look.phenotype.values)
    if source == "prior":
        return motions.prior_motion(rng, poser)
    return motions.amass_motion(rng, cfg.motion.amass, poser)


def prior_or_standing(rng: np.random.Generator, body: BodyModel, look: Look, cfg):
    """An upright motion frame from the recipe's motion sources (``cfg.motion``): a prior or
    AMASS frame that balances, or the library's standing family."""
    motion = _sourced_motion(rng, body, look, cfg)
    if motion is not None:
        return motion
    from datagen.people.poses import library_pose

    return library_pose("standing", rng)


def _try_stand(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
               room: RoomSpec, obstacles: list[_Obstacle], placed: list[_Placed],
               free_cells: np.ndarray, centre: np.ndarray, pid: int, cfg,
               clearance: float) -> _Placed | None:
    """``rng``: the person's placement stream (positions, facings); ``poses``: its pose node."""
    if len(free_cells) == 0:
        return None
    grid = room.free_floor
    for attempt in range(STANDING_ATTEMPTS):
        if attempt % POSE_EVERY == 0:
            local = standing_person(poses.rng("floor", attempt // POSE_EVERY), body, look, cfg)
            feet = local.all_vertices()
            feet = feet[feet[:, 2] < 0.12][:, :2]
        j, i = free_cells[rng.integers(len(free_cells))]
        xy = np.asarray(grid.origin) + (np.array([i, j]) + rng.uniform(0.1, 0.9, 2)) * grid.cell
        yaw = _facing(rng, xy, centre)
        theta = yaw + np.pi / 2
        rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
        if not grid.free_at(feet[::5] @ rot.T + xy).all():
            continue
        spec = local.placed(pid, (float(xy[0]), float(xy[1])), yaw)
        spec.activity = ACTIVITY.get(local.motion.meta.get("family", ""), "standing")
        cand = _as_placed(spec)
        if collision(cand.points, room, obstacles, placed, clearance) is None:
            return cand
    return None


# What a person on free floor is doing, by the family of its pose; AMASS and prior: standing.
# The library's "leaning" family bends the torso over free floor: "bending" (a person who
# leans on a wall is "leaning").
ACTIVITY = {"walking": "walking", "leaning": "bending", "crouching": "crouching",
            "lying": "lying", "reaching": "reaching", "waving": "waving"}


def standing_person(rng: np.random.Generator, body: BodyModel, look: Look, cfg,
                    lean_back_deg: float = 0.0) -> LocalPerson:
    """``look`` in a pose for the free floor from ``rng`` (one pose stream): the source by
    ``cfg.motion``'s weights (:func:`~datagen.people.motions.pick_source`), a library family by
    ``cfg.pose_families``; a prior or AMASS draw that never balances falls back to the library.
    ``lean_back_deg``: an upright pose (standing family or prior) tilted back by that much, for
    someone leaning against a wall (their back carries the rest of the weight)."""
    if lean_back_deg:
        motion = motions.lean_back(prior_or_standing(rng, body, look, cfg), lean_back_deg)
        return build_local_person(body, look, motion, loose_ok=True)
    motion = _sourced_motion(rng, body, look, cfg)
    if motion is not None:
        return build_local_person(body, look, motion, loose_ok=True)
    family = _pick_family(rng, dict(cfg.pose_families))
    return library_person(body, look, family, rng)


def _try_sit(poses: Seeds, body: BodyModel, look: Look, room: RoomSpec,
            obstacles: list[_Obstacle], placed: list[_Placed],
            places: list[tuple[dict, np.ndarray, float, float]], pid: int,
            clearance: float) -> _Placed | None:
    """Tries up to 4 seat places (taking them from ``places``), each with the knees less and
    less bent; every try is a new sitting pose from ``poses``."""
    tries = 0
    for _ in range(min(len(places), 4)):
        seat_json, centre, yaw, depth = places.pop()
        facing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        for extend in SEAT_KNEE_EXTENSION:
            # Legs longer than the seat is high would push the feet through the floor: stretch
            # the knees (and point the toes) until they fit.
            offsets = {"left_knee": (-extend, 0, 0), "right_knee": (-extend, 0, 0),
                       "left_ankle": (extend / 3, 0, 0), "right_ankle": (extend / 3, 0, 0)}
            local = library_person(body, look, "sitting", poses.rng("seat", tries), offsets)
            tries += 1
            contact_z, back_y = local.seat_contact
            lift = centre[2] + 0.005 - contact_z  # buttocks just on the seat surface
            if lift < -1e-3:
                continue
            # Local +Y (the back) maps to -facing; put the buttocks' back near the seat's back.
            for slide in np.arange(0.03, max(depth / 2, 0.05), 0.03):
                back_edge = centre - facing * (depth / 2 - slide)
                xy = back_edge[:2] + facing[:2] * back_y
                spec = local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=float(lift),
                                    seat=seat_json)
                spec.activity = "sitting"
                cand = _as_placed(spec)
                why = collision(cand.points, room, obstacles, placed, clearance)
                if why is None:
                    table = _table_in_front(cand.spec, room, obstacles)
                    if table is not None:
                        cand = _hands_on_table(cand, local, table, body, look, room, obstacles,
                                               placed, clearance, pid, (xy, yaw, float(lift)),
                                               seat_json)
                    return cand
                if not why.startswith("furniture"):
                    break
    return None


TABLE_KINDS = ("dining_table", "desk")


class _ObstacleSurface:
    """A furniture obstacle seen as a surface to touch (the interface of
    :class:`~datagen.people.interactions.Surface`)."""

    def __init__(self, ob: _Obstacle) -> None:
        self.ob = ob

    def depth(self, points: np.ndarray) -> np.ndarray:
        return self.ob.inside_depth(points)

    def distance(self, points: np.ndarray) -> np.ndarray:
        return self.ob.tree.query(points, distance_upper_bound=0.5)[0]


def _table_in_front(spec: PersonSpec, room: RoomSpec, obstacles: list[_Obstacle]):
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


def _hands_on_table(cand: _Placed, local: LocalPerson, table: _Obstacle, body: BodyModel,
                    look: Look, room: RoomSpec, obstacles: list[_Obstacle],
                    placed: list[_Placed], clearance: float, pid: int, where: tuple,
                    seat: dict) -> _Placed:
    """A sitter at a table with both hands (and so the forearms) resting on its top: each arm
    bent to a point 30 cm ahead of its shoulder, approached from above until the hand touches
    (:func:`_reach_to_touch`). Keeps ``cand`` as it is when an arm cannot touch or the result
    collides."""
    xy, yaw, lift = where
    theta = yaw + np.pi / 2
    rot = np.array([[np.cos(theta), -np.sin(theta), 0.0], [np.sin(theta), np.cos(theta), 0.0],
                    [0.0, 0.0, 1.0]])
    shift = np.array([xy[0], xy[1], lift])
    facing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    poser = motions.BodyPoser(body, look.phenotype.values)
    offset = local.joints[11] - poser(local.motion)[0][11]
    surface = _ObstacleSurface(table)
    motion = local.motion
    for side, shoulder in (("left", 5), ("right", 6)):
        target = cand.spec.joints3d[shoulder] + 0.3 * facing
        target[:2] = np.clip(target[:2], table.lo[:2] + 0.05, table.hi[:2] - 0.05)
        target[2] = table.hi[2] + 0.02
        motion = _reach_to_touch(motion, side, rot.T @ (target - shift),
                                 rot.T @ np.array([0.0, 0.0, 1.0]), poser, offset, rot, shift,
                                 surface)
        if motion is None:
            return cand
    seated = build_local_person(body, look, motion, loose_ok=False)
    spec = seated.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=lift, seat=seat)
    out = _as_placed(spec)
    if collision(out.points, room, obstacles, placed, clearance) is not None:
        return cand
    spec.activity = "sitting"
    spec.contacts = [{"with": table.name, "part": "left_hand"},
                     {"with": table.name, "part": "right_hand"}]
    return out
