"""Floor plans: single rectangular or L-shaped rooms and small apartments of 2-3 rooms.

Everything is axis-aligned. A plan is a set of disjoint rectangles (room interiors and the strips
of the interior walls between them) whose union is the floor polygon inside the exterior walls.
Walls are *runs*: a box swept along an axis, from which door and window openings are cut by
splitting it into pieces (no booleans).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon, box
from shapely.geometry.polygon import orient

from datagen.rooms.catalogue import APARTMENT_TYPES, LARGE_TYPES

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1

DOOR_CLEAR_DEPTH = 0.9  # metres kept free in front of a door on each side
DOOR_CLEAR_SIDE = 0.12


@dataclasses.dataclass
class PlanRoom:
    index: int
    room_type: str
    rects: list[Rect]  # interior, disjoint
    floor_rects: list[Rect]  # rects whose floor this room's flooring covers (interior + strips)

    @property
    def polygon(self) -> Polygon:
        key = tuple(self.rects)
        cached = self.__dict__.get("_polygon")
        if cached is None or cached[0] != key:
            cached = (key, shapely.union_all([box(*r) for r in self.rects]))
            self.__dict__["_polygon"] = cached
        return cached[1]

    @property
    def area(self) -> float:
        return float(sum((r[2] - r[0]) * (r[3] - r[1]) for r in self.rects))


@dataclasses.dataclass
class WallRun:
    """A wall box: points ``origin + u * direction + w * normal`` for u in [u0, u1], w in
    [w0, w1], z in [0, height]. ``rooms[0]`` lies on the w0 side, ``rooms[1]`` (or -1 for
    outside) on the w1 side."""

    name: str
    origin: np.ndarray  # (2,)
    direction: np.ndarray  # (2,) unit, axis-aligned
    normal: np.ndarray  # (2,) unit, from rooms[0] into the wall
    u0: float
    u1: float
    w0: float
    w1: float
    rooms: tuple[int, int]

    @property
    def exterior(self) -> bool:
        return self.rooms[1] < 0

    def point(self, u: float, w: float) -> np.ndarray:
        return self.origin + u * self.direction + w * self.normal


@dataclasses.dataclass
class Opening:
    """A door or window hole in a run, spanning u in [u - width/2, u + width/2], z in [z0, z1].
    ``kind``: "door" (open passage between rooms), "entry" (closed front door) or "window"."""

    kind: str
    run: int
    u: float
    width: float
    z0: float
    z1: float
    room: int = 0  # the room a window or entry door belongs to

    def face_segment(self, run: WallRun, side: int) -> np.ndarray:
        """(2, 2) the opening's span on the run's face towards ``run.rooms[side]``."""
        w = run.w0 if side == 0 else run.w1
        return np.array([run.point(self.u - self.width / 2, w), run.point(self.u + self.width / 2, w)])

    def zone(self, run: WallRun, side: int, depth: float, extra: float) -> Polygon:
        """The floor area of ``depth`` metres in front of the opening on ``side``."""
        sign = -1.0 if side == 0 else 1.0
        w = run.w0 if side == 0 else run.w1
        a = self.u - self.width / 2 - extra
        b = self.u + self.width / 2 + extra
        pts = [run.point(a, w), run.point(b, w), run.point(b, w + sign * depth),
               run.point(a, w + sign * depth)]
        return Polygon(pts)


@dataclasses.dataclass
class Plan:
    rooms: list[PlanRoom]
    strips: list[Rect]
    runs: list[WallRun]
    openings: list[Opening]
    height: float
    outline: np.ndarray  # (N, 2) CCW
    exterior_thickness: float

    @property
    def floor_polygon(self) -> Polygon:
        return Polygon(self.outline)

    def door_zones(self) -> list[Polygon]:
        """Keep-clear areas in front of every door, on each room side."""
        zones = []
        for op in self.openings:
            if op.kind == "window":
                continue
            run = self.runs[op.run]
            for side in (0, 1):
                if run.rooms[side] >= 0:
                    zones.append(op.zone(run, side, DOOR_CLEAR_DEPTH, DOOR_CLEAR_SIDE))
        return zones

    def windows_of_room(self, room: int) -> list[tuple[Opening, WallRun]]:
        return [(op, self.runs[op.run]) for op in self.openings
                if op.kind == "window" and op.room == room]


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def _room_dims(rng: np.random.Generator, area: float, aspect: tuple[float, float]) -> tuple[float, float]:
    r = _u(rng, *aspect)
    w, d = np.sqrt(area * r), np.sqrt(area / r)
    if rng.random() < 0.5:
        w, d = d, w
    return float(w), float(d)


def _draw(rng: np.random.Generator, weights: dict[str, float], allowed=None) -> str:
    names = [k for k, v in weights.items() if v > 0 and (allowed is None or k in allowed)]
    if not names:
        names = list(allowed or weights)
    p = np.array([max(weights.get(k, 0.0), 1e-9) for k in names])
    return names[int(rng.choice(len(names), p=p / p.sum()))]


def sample_plan(rng: np.random.Generator, types: dict[str, float],
                area_m2: dict[str, tuple[float, float]], height: tuple[float, float],
                apartment_prob: float, apartment_rooms: tuple[int, int],
                l_shape_prob: float) -> Plan:
    """A random floor plan whose bounding box is centred on the origin."""
    h = _u(rng, *height)
    t_int = _u(rng, 0.1, 0.16)
    t_ext = _u(rng, 0.2, 0.3)
    main = _draw(rng, types)
    rooms: list[PlanRoom] = []
    strips: list[tuple[Rect, int, int]] = []
    if main not in LARGE_TYPES and rng.random() < apartment_prob:
        n = int(rng.integers(apartment_rooms[0], apartment_rooms[1] + 1))
        others = []
        for _ in range(n - 1):
            others.append(_draw(rng, {k: v for k, v in types.items() if k not in others + [main]},
                                APARTMENT_TYPES))
        kinds = [main] + others
        # Secondary types may lack a recipe area range (all weights used up): a bedroom's.
        areas = [_u(rng, *area_m2.get(k, (9.0, 16.0))) for k in kinds]
        wa, da = _room_dims(rng, areas[0], (1.0, 1.5))
        wa, da = max(wa, 2.8), max(da, 2.8)
        rooms.append(PlanRoom(0, kinds[0], [(0.0, 0.0, wa, da)], [(0.0, 0.0, wa, da)]))
        x1 = wa + t_int
        if n == 2:
            db = float(np.clip(_u(rng, 0.6, 1.25) * da, 2.6, 9.0))
            wb = max(areas[1] / db, 2.6)
            rooms.append(PlanRoom(1, kinds[1], [(x1, 0.0, x1 + wb, db)], [(x1, 0.0, x1 + wb, db)]))
            m = min(da, db)
        else:
            wr = _u(rng, 2.6, 4.0)
            db, dc = max(areas[1] / wr, 2.6), max(areas[2] / wr, 2.6)
            rooms.append(PlanRoom(1, kinds[1], [(x1, 0.0, x1 + wr, db)], [(x1, 0.0, x1 + wr, db)]))
            y2 = db + t_int
            rooms.append(PlanRoom(2, kinds[2], [(x1, y2, x1 + wr, y2 + dc)],
                                  [(x1, y2, x1 + wr, y2 + dc)]))
            strips.append(((x1, db, x1 + wr, y2), 1, 2))
            m = min(da, y2 + dc)
        strips.insert(0, ((wa, 0.0, x1, m), 0, 1))
    else:
        area = _u(rng, *area_m2[main])
        if area >= 14.0 and rng.random() < l_shape_prob:
            fx, fy = _u(rng, 0.3, 0.5), _u(rng, 0.3, 0.5)
            w, d = _room_dims(rng, area / (1 - fx * fy), (1.0, 1.5))
            cw, cd = fx * w, fy * d
            # The L: the full-depth part left of the cut, and the part right of it below.
            rects = [(0.0, 0.0, w - cw, d), (w - cw, 0.0, w, d - cd)]
        else:
            w, d = _room_dims(rng, area, (1.0, 1.6))
            rects = [(0.0, 0.0, max(w, 2.6), max(d, 2.6))]
        rooms.append(PlanRoom(0, main, rects, list(rects)))
    # Random mirror / transpose so every orientation occurs, then centre the bounding box.
    flip_x, flip_y, swap = rng.random() < 0.5, rng.random() < 0.5, rng.random() < 0.5
    all_rects = [r for room in rooms for r in room.rects] + [s[0] for s in strips]
    bx0 = min(r[0] for r in all_rects)
    by0 = min(r[1] for r in all_rects)
    bx1 = max(r[2] for r in all_rects)
    by1 = max(r[3] for r in all_rects)
    cx, cy = (bx0 + bx1) / 2, (by0 + by1) / 2

    def tf(r: Rect) -> Rect:
        x0, y0, x1, y1 = r[0] - cx, r[1] - cy, r[2] - cx, r[3] - cy
        if flip_x:
            x0, x1 = -x1, -x0
        if flip_y:
            y0, y1 = -y1, -y0
        if swap:
            x0, y0, x1, y1 = y0, x0, y1, x1
        return (x0, y0, x1, y1)

    for room in rooms:
        room.rects = [tf(r) for r in room.rects]
        room.floor_rects = [tf(r) for r in room.floor_rects]
    strips = [(tf(s), a, b) for s, a, b in strips]
    for s, a, _b in strips:
        rooms[a].floor_rects.append(s)
    union = shapely.union_all([box(*r) for r in [r for room in rooms for r in room.rects]]
                              + [box(*s[0]) for s in strips])
    union = orient(shapely.simplify(union.buffer(0), 1e-9), 1.0)
    outline = np.asarray(union.exterior.coords)[:-1]
    plan = Plan(rooms=rooms, strips=[s[0] for s in strips], runs=[], openings=[], height=h,
                outline=outline, exterior_thickness=t_ext)
    _exterior_runs(plan, t_ext)
    for k, (s, a, b) in enumerate(strips):
        _strip_run(plan, k, s, a, b)
    _interior_doors(plan, rng)
    _entry_door(plan, rng)
    _windows(plan, rng)
    return plan


def _exterior_runs(plan: Plan, t: float) -> None:
    pts = plan.outline
    n = len(pts)
    polys = [room.polygon for room in plan.rooms]
    for i in range(n):
        a, b, c = pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
        d = (b - a) / np.linalg.norm(b - a)
        d_next = (c - b) / np.linalg.norm(c - b)
        convex = d[0] * d_next[1] - d[1] * d_next[0] > 0
        length = float(np.linalg.norm(b - a))
        normal = np.array([d[1], -d[0]])  # right of a CCW edge = outside
        mid = (a + b) / 2 - normal * 0.01
        room = next((k for k, p in enumerate(polys) if p.buffer(0.02).contains(shapely.Point(mid))), 0)
        plan.runs.append(WallRun(f"wall_ext{i}", a.copy(), d, normal, 0.0,
                                 length + (t if convex else -t), 0.0, t, (room, -1)))


def _strip_run(plan: Plan, k: int, s: Rect, a: int, b: int) -> None:
    x0, y0, x1, y1 = s
    pa = np.array(plan.rooms[a].polygon.centroid.coords[0])
    if x1 - x0 < y1 - y0:  # vertical strip: runs along +y
        origin, d = np.array([(x0 + x1) / 2, y0]), np.array([0.0, 1.0])
        half, length = (x1 - x0) / 2, y1 - y0
        normal = np.array([1.0, 0.0]) if pa[0] < origin[0] else np.array([-1.0, 0.0])
    else:
        origin, d = np.array([x0, (y0 + y1) / 2]), np.array([1.0, 0.0])
        half, length = (y1 - y0) / 2, x1 - x0
        normal = np.array([0.0, 1.0]) if pa[1] < origin[1] else np.array([0.0, -1.0])
    plan.runs.append(WallRun(f"wall_int{k}", origin, d, normal, 0.0, length, -half, half, (a, b)))


def _room_span(plan: Plan, run: WallRun, room: int, side: int) -> tuple[float, float] | None:
    """The u-interval of ``run`` whose face on ``side`` borders ``room``'s interior."""
    w = (run.w0 if side == 0 else run.w1) + (-0.02 if side == 0 else 0.02)
    seg = LineString([run.point(run.u0 - 1, w), run.point(run.u1 + 1, w)])
    part = plan.rooms[room].polygon.intersection(seg)
    if part.is_empty or part.length < 1e-6:
        return None
    coords = np.asarray(part.coords) if part.geom_type == "LineString" else \
        np.concatenate([np.asarray(g.coords) for g in part.geoms])
    u = (coords - run.origin) @ run.direction
    return float(u.min()), float(u.max())


def _free_interval(plan: Plan, run_index: int, lo: float, hi: float, width: float,
                   rng: np.random.Generator, gap: float = 0.25) -> float | None:
    """A centre u for an opening of ``width`` in [lo, hi] not within ``gap`` of other openings."""
    taken = [(op.u - op.width / 2 - gap, op.u + op.width / 2 + gap)
             for op in plan.openings if op.run == run_index]
    for _ in range(12):
        if hi - lo < width:
            return None
        u = _u(rng, lo + width / 2, hi - width / 2)
        if all(u + width / 2 <= a or u - width / 2 >= b for a, b in taken):
            return u
    return None


def _interior_doors(plan: Plan, rng: np.random.Generator) -> None:
    for k, run in enumerate(plan.runs):
        if run.exterior:
            continue
        a, b = run.rooms
        span_a = _room_span(plan, run, a, 0)
        span_b = _room_span(plan, run, b, 1)
        if span_a is None or span_b is None:
            continue
        lo, hi = max(span_a[0], span_b[0]) + 0.2, min(span_a[1], span_b[1]) - 0.2
        width = _u(rng, 0.8, 0.95)
        u = _free_interval(plan, k, lo, hi, width, rng)
        if u is None:
            u = (lo + hi) / 2
            width = min(width, hi - lo)
        plan.openings.append(Opening("door", k, u, width, 0.0, min(_u(rng, 2.0, 2.15), plan.height - 0.2)))
    # In a 3-room plan the first strip also borders room 2 on its far side: sometimes a door.
    if len(plan.rooms) == 3 and rng.random() < 0.5:
        k = next(i for i, r in enumerate(plan.runs) if not r.exterior)
        run = plan.runs[k]
        span_a, span_c = _room_span(plan, run, 0, 0), _room_span(plan, run, 2, 1)
        if span_a and span_c:
            lo, hi = max(span_a[0], span_c[0]) + 0.2, min(span_a[1], span_c[1]) - 0.2
            width = _u(rng, 0.8, 0.95)
            u = _free_interval(plan, k, lo, hi, width, rng)
            if u is not None:
                plan.openings.append(Opening("door", k, u, width, 0.0,
                                             min(2.05, plan.height - 0.2)))


def _exterior_spans(plan: Plan, room: int, margin: float) -> list[tuple[int, float, float]]:
    """(run, lo, hi): stretches of exterior wall facing ``room``, ``margin`` from its ends."""
    out = []
    for k, run in enumerate(plan.runs):
        if not run.exterior:
            continue
        span = _room_span(plan, run, room, 0)
        if span is None:
            continue
        lo = max(span[0], 0.0) + margin
        hi = min(span[1], run.u1 - plan.exterior_thickness) - margin
        if hi - lo > 0.9:
            out.append((k, lo, hi))
    return out


def _entry_door(plan: Plan, rng: np.random.Generator) -> None:
    spans = _exterior_spans(plan, 0, 0.35)
    rng.shuffle(spans)
    width = _u(rng, 0.85, 1.0)
    for k, lo, hi in spans:
        u = _free_interval(plan, k, lo, hi, width, rng)
        if u is not None:
            plan.openings.append(Opening("entry", k, u, width, 0.0,
                                         min(_u(rng, 2.0, 2.15), plan.height - 0.2), room=0))
            return


def _windows(plan: Plan, rng: np.random.Generator) -> None:
    for room in plan.rooms:
        spans = _exterior_spans(plan, room.index, 0.4)
        rng.shuffle(spans)
        big = room.room_type in LARGE_TYPES
        wanted = int(rng.integers(1, 4 if big else 3)) if rng.random() < 0.9 else 0
        for k, lo, hi in spans:
            if wanted <= 0:
                break
            for _ in range(1 + int(big)):
                if wanted <= 0:
                    break
                width = _u(rng, 0.8, min(2.4 if big else 1.8, hi - lo))
                sill = _u(rng, 0.75, 1.0) if rng.random() < 0.85 else _u(rng, 0.35, 0.5)
                top = min(plan.height - 0.25, sill + _u(rng, 1.1, 1.7))
                u = _free_interval(plan, k, lo, hi, width, rng, gap=0.4)
                if u is not None and top - sill > 0.6:
                    plan.openings.append(Opening("window", k, u, width, sill, top, room.index))
                    wanted -= 1
