"""Dressing: clutter from the registry (:mod:`datagen.rooms.clutter`) on the furniture's support
surfaces, on the floor along the walls and by the entry door, and on the walls.

A room's furniture exposes its surfaces (:attr:`~datagen.rooms.furniture.PieceParams.supports`:
table, desk and counter tops, every empty shelf with its clear height, cabinet and nightstand
tops, bed and sofa seats, chair seats). Each surface draws a target share of its area to cover
(Infinigen's densities: storage tops and shelves 50-100 %, other tops 20-100 %, scaled per room
type) and is filled until it reaches it or stops finding room: in rows along the back for
shelves, counters and cabinets (books stand in rows), scattered elsewhere.

An item rests on its surface (its local z = 0 on the surface's height), stays inside the
surface rectangle and out of its keep-out areas (a desk's monitor, a worktop's sink and hob),
overlaps no other item on the surface (rectangles in the surface's frame) and no other placed
piece in 3D (boxes in world, footprints where they meet), and keeps out of the strip in front
of windows when it rises above the sill. An item wholly inside its support's box collides with
nothing people or cameras would not already hit, so it is marked non-colliding; any item that
rises above its support collides. Floor items stand against walls, out of door zones and
access zones, and only while the free floor keeps its share; wall items hang above furniture.

Every random draw comes from the stage's own streams (``room/k/dressing``: ``choices`` and one
``piece/i`` per sampled item), so the clutter never shifts the furniture. Equal parameters are
built once and share a prototype key (linked duplicates in Blender).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.rooms import clutter
from datagen.rooms import furniture as fu
from datagen.rooms.furniture import Piece, Surface, build
from datagen.rooms.placement import Occupancy, Placed, Placer, footprint

# Target share of a surface's free area to cover, (low, high), by support kind (Infinigen
# Indoors: 50-100 % of storage tops, 20-100 % of other tops; storage aims a little higher,
# as packing falls short of the target by about a tenth).
FILL: dict[str, tuple[float, float]] = {
    "shelf": (0.6, 1.0), "storage_top": (0.6, 1.0), "nightstand": (0.6, 1.0),
    "table": (0.2, 1.0), "desk": (0.2, 1.0), "counter": (0.2, 1.0),
}
# ...and where a piece's tops see less use than its kind's (a coffee table holds a few things).
FILL_BY_PIECE: dict[str, tuple[float, float]] = {"coffee_table": (0.15, 0.6), "side_table": (0.2, 0.8)}
STORAGE = frozenset({"shelf", "storage_top", "nightstand"})
ROWS = frozenset({"shelf", "storage_top", "counter"})  # filled in rows from the back edge
# Seats hold a few soft things at most (count range), and a chair holds clothes now and then.
SEAT_ITEMS: dict[str, tuple[int, int]] = {"bed": (1, 4), "sofa": (0, 3)}
CHAIR_PROB = 0.15
# How full the room type is kept, times the fill drawn above.
DENSITY: dict[str, float] = {"living": 1.0, "bedroom": 1.0, "kitchen": 1.0, "dining": 1.0,
                             "office": 1.0, "studio": 0.9, "gym": 0.4, "hall": 0.6}
# Mean number of floor and wall items per room.
FLOOR_ITEMS: dict[str, float] = {"living": 4.0, "bedroom": 5.0, "kitchen": 3.0, "dining": 2.0,
                                 "office": 3.0, "studio": 4.0, "gym": 6.0, "hall": 5.0}
WALL_ITEMS: dict[str, float] = {"living": 1.2, "bedroom": 1.0, "kitchen": 1.2, "dining": 1.0,
                                "office": 1.2, "studio": 1.2, "gym": 0.6, "hall": 1.5}
# Mean number of wall shelves per room, and the chance of a side table beside each sofa,
# armchair and bed side without a nightstand.
WALL_SHELVES: dict[str, float] = {"living": 2.0, "bedroom": 2.0, "kitchen": 2.0, "dining": 1.5,
                                  "office": 2.0, "studio": 2.0, "gym": 1.0, "hall": 1.5}
SIDE_TABLE_PROB = 0.7
SIDE_TABLE_BY = frozenset({"sofa", "armchair"})
# Dining tables laid for a meal, and the chance each chair at a laid table gets a setting.
LAID_TABLE_PROB = 0.5
SETTING_PROB = 0.85
SETTING_CHAIR_REACH = 0.75  # a chair this close to the table's edge sits at it, m
REPEAT_PROB = 0.3  # the next item on a surface is the same as the last (pairs, sets; one prototype)...
REPEATABLE = frozenset({"mug", "water_glass", "wine_glass", "teacup", "bowl", "plates", "bottle", "candles",
                        "jars", "storage_box", "basket", "book_row", "succulent", "potted_plant",
                        "towels_folded", "oil_bottles"})  # ...for the kinds that come in sets
# Tops above this height (a wardrobe's) hold only things people keep up there.
HIGH_TOP = 1.7
HIGH_KINDS = frozenset({"storage_box", "basket", "folded_blanket", "book_stack", "towels_folded"})
CEILING_GAP = 0.05  # clutter stays this far below the ceiling, m
# Kinds placed by the entry door when the room has one.
BY_THE_DOOR = frozenset({"shoes", "backpack", "handbag"})
# Relative weights of kinds on a support (default 1): books mostly stand in rows on shelves.
WEIGHTS: dict[tuple[str, str], float] = {("shelf", "book_row"): 8.0, ("storage_top", "book_row"): 1.5,
                                         ("shelf", "book_stack"): 2.0}
KIND_WEIGHTS: dict[str, float] = {"table_clock": 0.3, "figurine": 0.6, "picture_frame": 0.7}  # everywhere
GAP = (0.003, 0.025)  # between neighbours in a row, m
EDGE = 0.01  # rows start this far in from the surface's back edge, m
MAX_FAILS = 18  # a surface stops after this many candidates in a row that found no room
MAX_TRIES = 120  # candidates per surface at most
SCATTER_TRIES = 6  # positions tried per scattered candidate
MIN_FREE_FRACTION_FLOOR = 0.02  # floor items leave this much more than the room's free share


@dataclasses.dataclass
class _Row:
    """Filling a surface in rows: the current row's back edge and depth so far, and where along
    it the next item goes (surface frame)."""

    y0: float
    depth: float
    cursor: float


@dataclasses.dataclass
class _Spot:
    """One surface of one placed support, with the items on it so far: rectangles (x0, y0, x1,
    y1) in the surface's frame (the support's local frame)."""

    support: Placed
    surface: Surface
    boxes: list[tuple[float, float, float, float]]
    covered: float = 0.0

    def free(self, r: tuple[float, float, float, float]) -> bool:
        s = self.surface
        if r[0] < s.x0 - 1e-9 or r[1] < s.y0 - 1e-9 or r[2] > s.x1 + 1e-9 or r[3] > s.y1 + 1e-9:
            return False
        return not any(r[0] < b[2] and b[0] < r[2] and r[1] < b[3] and b[1] < r[3]
                       for b in self.boxes)


def usable_area(surface: Surface) -> float:
    """The surface's area less its keep-out rectangles (clipped to it), m^2."""
    lost = 0.0
    for x0, y0, x1, y1 in surface.keepout:
        w = min(x1, surface.x1) - max(x0, surface.x0)
        d = min(y1, surface.y1) - max(y0, surface.y0)
        lost += max(w, 0.0) * max(d, 0.0)
    return max(surface.area - lost, 0.0)


def choice_cdf(p: np.ndarray) -> np.ndarray:
    """(K,) the cumulative shares that numpy's ``Generator.choice`` searches for probabilities
    ``p`` (K,): their running sums over the last (so they end at exactly 1)."""
    cdf = p.cumsum()
    cdf /= cdf[-1]
    return cdf


def pick(rng: np.random.Generator, cdf: np.ndarray) -> int:
    """``int(rng.choice(K, p=p))`` for ``cdf`` = :func:`choice_cdf` of ``p``: numpy's own draw
    (one ``random()`` searched for in the cumulative shares, right side), the same index from
    the same stream, without its checks of ``p`` (ten times the draw's cost, paid for every
    item a room's dressing samples with shares it has checked once)."""
    return int(cdf.searchsorted(rng.random(), side="right"))


class Dresser:
    """Places clutter in one room: the stage's placer and streams, the room type, and the
    built prototypes shared by equal parameters."""

    def __init__(self, placer: Placer, seeds, room_type: str, style, prototypes: dict[str, Piece],
                 height: float) -> None:
        self.placer = placer
        self.height = height
        self.occupancy: Occupancy = placer.occupancy
        self.rng = placer.rng
        self.seeds = seeds
        self.room_type = room_type
        self.style = style
        self.prototypes = prototypes
        self._items = 0
        self.coverage: dict[str, list[float]] = {}  # support kind -> [usable area, covered area], m^2
        # (support, names) -> the kinds that suit and the cumulative sums of their shares
        self._kinds: dict[tuple[str, frozenset[str] | None], tuple[list, np.ndarray]] = {}

    # -- sampling -------------------------------------------------------------------------
    def _choices(self, support: str, names: frozenset[str] | None) -> tuple[list, np.ndarray]:
        """The kinds for ``support`` (those of ``names`` if given) and the :func:`choice_cdf`
        of their shares (K,), for :func:`pick`."""
        key = (support, names)
        if key not in self._kinds:
            kinds = clutter.kinds_for(support, self.room_type)
            w = np.array([WEIGHTS.get((support, k.name), KIND_WEIGHTS.get(k.name, 1.0)) for k in kinds])
            p = w / w.sum() if len(kinds) else w
            if names is not None:
                keep = [i for i, k in enumerate(kinds) if k.name in names]
                kinds, p = [kinds[i] for i in keep], p[keep] / p[keep].sum()
            self._kinds[key] = (kinds, choice_cdf(p) if len(kinds) else p)
        return self._kinds[key]

    def sample(self, support: str, names: frozenset[str] | None = None):
        """Parameters of one item for ``support`` (one of ``names`` if given), each from a fresh
        stream; None when no kind suits."""
        kinds, cdf = self._choices(support, names)
        if not kinds:
            return None
        k = kinds[pick(self.rng, cdf)]
        return k.sample(self._piece_rng(), self.style)

    def _prebuilt(self, params) -> tuple[str, Piece]:
        key = params.key()
        piece = self.prototypes.get(key)
        if piece is None:
            piece = self.prototypes[key] = build(params)
        return key, piece

    # -- checks ---------------------------------------------------------------------------
    def clear_in_3d(self, poly, z0: float, z1: float, support: Placed | None) -> bool:
        """No placed piece but the support (and rugs) shares the footprint over [z0, z1]; out
        of the window strips above their sills."""
        pb = poly.bounds
        for p in self.occupancy.placed:
            if p is support or p.params.category == "rug":
                continue
            b = p.bounds
            if pb[0] >= b[2] or b[0] >= pb[2] or pb[1] >= b[3] or b[1] >= pb[3]:
                continue
            if p.z0 < z1 - 1e-4 and z0 < p.z1 - 1e-4 and poly.intersection(p.footprint).area > 1e-6:
                return False
        for zone, zb, sill in self.occupancy.windows:
            if z1 > sill - 0.02 and not (pb[0] >= zb[2] or zb[0] >= pb[2] or pb[1] >= zb[3] or zb[1] >= pb[3]) \
                    and poly.intersection(zone).area > 1e-6:
                return False
        return True

    # -- surfaces -------------------------------------------------------------------------
    def place_on(self, spot: _Spot, params, lx: float, ly: float, yaw: float,
                 tally: _Spot | None = None) -> Placed | None:
        """``params`` at (lx, ly) of the spot's surface turned ``yaw`` from the support's
        facing, if it fits; committed to the occupancy (and its area to ``tally``, by default
        the spot)."""
        w, d, h = params.size
        c, s = abs(np.cos(yaw)), abs(np.sin(yaw))
        hx, hy = (c * w + s * d) / 2, (s * w + c * d) / 2
        rect = (lx - hx, ly - hy, lx + hx, ly + hy)
        surface, support = spot.surface, spot.support
        if h > min(surface.clear, self.height - CEILING_GAP - support.z - surface.z) or not spot.free(rect):
            return None
        if any(rect[0] < k[2] and k[0] < rect[2] and rect[1] < k[3] and k[1] < rect[3] for k in surface.keepout):
            return None
        centre = support.to_world(np.array([lx, ly, surface.z]))
        facing = float(support.facing + yaw)
        poly = footprint(centre[0], centre[1], facing, w, d)
        z0 = float(centre[2])
        if not self.clear_in_3d(poly, z0, z0 + h, support):
            return None
        key, piece = self._prebuilt(params)
        placed = self.occupancy.commit(params, float(centre[0]), float(centre[1]), facing, z0, support=support,
                                       collides=not _inside_box(poly, z0 + h, support), prebuilt=piece)
        placed.prototype = key
        spot.boxes.append(rect)
        (tally or spot).covered += w * d
        return placed

    def fill(self, spot: _Spot, target: float) -> None:
        """Items on one surface until they cover ``target`` m^2 or no more fit."""
        s = spot.surface
        row = _Row(s.y0 + EDGE, 0.0, s.x0 + float(self.rng.uniform(0.0, 0.06))) if s.kind in ROWS else None
        fails = tries = 0
        names = HIGH_KINDS if spot.support.z + s.z > HIGH_TOP else None
        last = None
        while spot.covered < target and fails < MAX_FAILS and tries < MAX_TRIES:
            tries += 1
            params = last if last is not None and self.rng.random() < REPEAT_PROB else self.sample(s.kind, names)
            if params is None:
                return
            if params.size[2] > s.clear:
                placed = None
            elif row is not None:
                placed = self._next_in_row(spot, row, params)
                if row.y0 >= s.y1:
                    return
            else:
                placed = self._scattered(spot, params)
            last = params if placed is not None and params.category in REPEATABLE else None
            fails = 0 if placed is not None else fails + 1

    def _next_in_row(self, spot: _Spot, row: _Row, params) -> Placed | None:
        """``params`` next along the current row from the back edge (past anything in the way);
        a new row in front of it when it is full."""
        s = spot.surface
        w, d, _ = params.size
        if w > s.x1 - s.x0:
            return None
        for _ in range(6):
            if row.y0 + d > s.y1:
                return None  # too deep for what is left in front of the rows
            x = row.cursor + float(self.rng.uniform(*GAP)) + w / 2
            if x + w / 2 > s.x1:
                if row.depth == 0.0 and row.cursor <= s.x0 + 0.06:
                    return None  # too wide for the surface
                row.y0 += row.depth + float(self.rng.uniform(*GAP))
                row.depth = 0.0
                row.cursor = s.x0 + float(self.rng.uniform(0.0, 0.04))
                continue
            row.cursor = x + w / 2
            placed = self.place_on(spot, params, x, row.y0 + d / 2, 0.0)
            if placed is not None:
                row.depth = max(row.depth, d)
                return placed
        return None

    def _scattered(self, spot: _Spot, params, turns=(0.0, np.pi / 2, np.pi, -np.pi / 2),
                   jitter: float = 0.25) -> Placed | None:
        """``params`` at random spots of the surface, turned by one of ``turns`` +- ``jitter``."""
        s = spot.surface
        w, d, _ = params.size
        for _ in range(SCATTER_TRIES):
            yaw = float(turns[int(self.rng.integers(len(turns)))] + self.rng.uniform(-jitter, jitter))
            c, si = abs(np.cos(yaw)), abs(np.sin(yaw))
            hx, hy = (c * w + si * d) / 2, (si * w + c * d) / 2
            if s.x1 - s.x0 < 2 * hx or s.y1 - s.y0 < 2 * hy:
                continue
            placed = self.place_on(spot, params, float(self.rng.uniform(s.x0 + hx, s.x1 - hx)),
                                   float(self.rng.uniform(s.y0 + hy, s.y1 - hy)), yaw)
            if placed is not None:
                return placed
        return None

    # -- furniture that comes with the dressing -----------------------------------------
    def add_furniture(self, height: float, min_free: float) -> None:
        """Wall shelves and side tables (they hold clutter; without the dressing they are not
        there either)."""
        pl, rng = self.placer, self.rng
        for _ in range(int(rng.poisson(WALL_SHELVES.get(self.room_type, 0.5)))):
            z = float(rng.uniform(1.1, 1.6))
            shelf = fu.sample_wall_shelf(self._piece_rng(), self.style, height - 0.2 - z)
            if z + shelf.size[2] < height - 0.2:
                pl.on_wall(shelf, z, tries=15)
        for anchor in [p for p in pl.placed if p.params.category in SIDE_TABLE_BY]:
            if rng.random() >= SIDE_TABLE_PROB:
                continue
            table = fu.sample_side_table(self._piece_rng(), self.style)
            if not self._floor_ok(table, min_free):
                continue
            for side in (-1, 1) if rng.random() < 0.5 else (1, -1):
                if pl.beside(anchor, table, side, gap=0.05, along=0.03) is not None:
                    break

    def _piece_rng(self) -> np.random.Generator:
        self._items += 1
        return self.seeds.rng("piece", self._items - 1)

    def lay_table(self, spot: _Spot) -> None:
        """A place setting (a plate, cutlery on the diner's right, a glass above it) at the
        table's edge in front of each chair drawn up to it."""
        table = spot.support
        tw, td, _ = table.params.size
        round_top = bool(getattr(table.params, "round_top", False))
        radius = tw / 2
        inv = table.rotation[:2, :2]
        settings = None
        for chair in [p for p in self.occupancy.placed if p.params.category == "chair" and p.support == "floor"]:
            local = (np.array([chair.x - table.x, chair.y - table.y]) @ inv)
            if round_top:
                dist = float(np.linalg.norm(local))
                if dist > radius + SETTING_CHAIR_REACH or dist < 1e-6:
                    continue
                inward = -local / dist
                edge = -inward * radius
            elif abs(local[1]) > td / 2 and abs(local[0]) < tw / 2:
                if abs(local[1]) - td / 2 > SETTING_CHAIR_REACH:
                    continue
                inward = np.array([0.0, -np.sign(local[1])])
                edge = np.array([local[0], np.sign(local[1]) * td / 2])
            elif abs(local[0]) > tw / 2 and abs(local[1]) < td / 2:
                if abs(local[0]) - tw / 2 > SETTING_CHAIR_REACH:
                    continue
                inward = np.array([-np.sign(local[0]), 0.0])
                edge = np.array([np.sign(local[0]) * tw / 2, local[1]])
            else:
                continue
            if self.rng.random() >= SETTING_PROB:
                continue
            right = np.array([-inward[1], inward[0]]) * -1.0  # the diner's right, facing inward
            yaw = float(np.arctan2(inward[1], inward[0]) - np.pi / 2)
            if settings is None:  # one matching set for the table
                plate = self.sample("table", frozenset({"plates"}))
                if plate is None:
                    return
                if getattr(plate, "count", 1) != 1:
                    plate = dataclasses.replace(plate, count=1)
                settings = (plate, self.sample("table", frozenset({"cutlery"})),
                            self.sample("table", frozenset({"wine_glass", "water_glass"})))
            plate, cutlery, glass = settings
            r = plate.size[0] / 2
            centre = edge + inward * (r + 0.04)
            if self._place_setting_item(spot, plate, centre, yaw, round_top, radius) is None:
                continue
            if cutlery is not None:
                self._place_setting_item(spot, cutlery, centre + right * (r + 0.02 + cutlery.size[0] / 2), yaw,
                                         round_top, radius)
            if glass is not None:
                self._place_setting_item(spot, glass, centre + inward * (r + 0.02) + right * r * 0.8, yaw,
                                         round_top, radius)

    def _place_setting_item(self, spot: _Spot, params, centre: np.ndarray, yaw: float, round_top: bool,
                            radius: float) -> Placed | None:
        if round_top:
            # The round top's edge bounds it, not the square the scatter uses.
            w, d, _ = params.size
            if np.linalg.norm(centre) + np.hypot(w, d) / 2 > radius - 0.01:
                return None
            wide = dataclasses.replace(spot.surface, x0=-radius, y0=-radius, x1=radius, y1=radius)
            return self.place_on(_Spot(spot.support, wide, spot.boxes), params, float(centre[0]), float(centre[1]),
                                 yaw, spot)
        return self.place_on(spot, params, float(centre[0]), float(centre[1]), yaw)

    def dress_surfaces(self, pieces: list[Placed]) -> None:
        density = DENSITY.get(self.room_type, 1.0)
        for support in pieces:
            surfaces = support.params.supports
            if any(s.kind == "chair" for s in surfaces):
                self.dress_chair(support, surfaces)
                continue
            for surface in surfaces:
                spot = _Spot(support, surface, [])
                self._count_standing(spot)
                tally = self.coverage.setdefault(surface.kind, [0.0, 0.0])
                if surface.kind == "table" and support.params.category == "dining_table" \
                        and self.rng.random() < LAID_TABLE_PROB:
                    self.lay_table(spot)
                if surface.kind in FILL:
                    lo, hi = FILL_BY_PIECE.get(support.params.category, FILL[surface.kind])
                    share = min(1.0, float(self.rng.uniform(lo, hi)) * density)
                    self.fill(spot, share * usable_area(surface))
                elif surface.kind in SEAT_ITEMS:
                    lo, hi = SEAT_ITEMS[surface.kind]
                    turns = (0.0,) if surface.kind == "sofa" else (0.0, np.pi / 2, np.pi, -np.pi / 2)
                    for _ in range(int(self.rng.integers(lo, hi + 1))):
                        params = self.sample(surface.kind)
                        if params is None:
                            break
                        self._scattered(spot, params, turns, 0.2)
                tally[0] += usable_area(surface)
                tally[1] += spot.covered

    def _count_standing(self, spot: _Spot) -> None:
        """Pieces already standing on the spot's surface (a lamp, a TV) take their room on it
        and count as covering it."""
        s, support = spot.surface, spot.support
        for p in self.occupancy.placed:
            if p.support is not support or abs(p.z - (support.z + s.z)) > 1e-3:
                continue
            local = (np.array([p.x - support.x, p.y - support.y]) @ support.rotation[:2, :2])
            yaw = p.facing - support.facing
            w, d, _ = p.params.size
            c, si = abs(np.cos(yaw)), abs(np.sin(yaw))
            hx, hy = (c * w + si * d) / 2, (si * w + c * d) / 2
            rect = (local[0] - hx, local[1] - hy, local[0] + hx, local[1] + hy)
            spot.boxes.append(rect)
            spot.covered += max(min(rect[2], s.x1) - max(rect[0], s.x0), 0.0) * \
                max(min(rect[3], s.y1) - max(rect[1], s.y0), 0.0)

    def dress_chair(self, chair: Placed, surfaces: tuple[Surface, ...]) -> None:
        """Now and then one thing on a chair: a bag or a cushion on the seat, or clothes hung
        over the back."""
        if self.rng.random() >= CHAIR_PROB:
            return
        params = self.sample("chair")
        if params is None:
            return
        hang = hasattr(params, "hang_height")
        surface = next((s for s in surfaces if s.hang == hang), None)
        if surface is None:
            return
        spot = _Spot(chair, surface, [])
        if hang:
            self.hang_on(spot, params)
        else:
            self._scattered(spot, params, (0.0,), 0.2)

    def hang_on(self, spot: _Spot, params) -> Placed | None:
        """Draped over the spot's rail: the inside of the fold (``params.hang_height`` above the
        item's z = 0, at its local y ``params.hang_y``) on the rail's top and centre line."""
        s, support = spot.surface, spot.support
        w, d, h = params.size
        local = np.array([0.5 * (s.x0 + s.x1), 0.5 * (s.y0 + s.y1) - params.hang_y, s.z - params.hang_height])
        centre = support.to_world(local)
        poly = footprint(centre[0], centre[1], support.facing, w, d)
        z0 = float(centre[2])
        occ = self.occupancy
        if z0 < 0.0 or not occ.inside.contains(poly) or (not occ.doors.is_empty and occ.doors.intersects(poly)) \
                or not self.clear_in_3d(poly, z0, z0 + h, support):
            return None
        key, piece = self._prebuilt(params)
        placed = self.occupancy.commit(params, float(centre[0]), float(centre[1]), support.facing, z0,
                                       support=support, collides=True, prebuilt=piece)
        placed.prototype = key
        return placed

    # -- floor and walls ------------------------------------------------------------------
    def _floor_ok(self, params, min_free: float) -> bool:
        w, d, _ = params.size
        return self.placer.floor_used() + w * d <= (1 - min_free - MIN_FREE_FRACTION_FLOOR) * self.placer.room.area

    def dress_floor(self, count: int, min_free: float, entry: tuple[np.ndarray, np.ndarray, float] | None) -> None:
        """``count`` floor items against the walls (mostly in corners); things for the door by
        the entry door when there is one (``entry``: its centre on the wall face (2,), the
        inward normal (2,), its width)."""
        if entry is not None:
            for _ in range(int(self.rng.integers(1, 4))):
                params = self.sample("floor", BY_THE_DOOR)
                if params is not None and self._floor_ok(params, min_free):
                    self.by_the_door(params, *entry)
        for _ in range(count):
            params = self.sample("floor")
            if params is None:
                return
            if self._floor_ok(params, min_free):
                self._commit_prototype(self.placer.against_wall(params, tries=12, corner=self.rng.random() < 0.6,
                                                                gap=0.03))

    def by_the_door(self, params, centre: np.ndarray, inward: np.ndarray, width: float) -> Placed | None:
        """Against the wall just beside the door's keep-clear zone, on either side."""
        w, d, _ = params.size
        along = np.array([inward[1], -inward[0]])
        facing = float(np.arctan2(inward[1], inward[0]))
        for side in (-1, 1) if self.rng.random() < 0.5 else (1, -1):
            for extra in (0.02, 0.15, 0.3):
                c = centre + along * side * (width / 2 + 0.13 + extra + w / 2) + inward * (d / 2 + 0.03)
                placed = self.placer.try_at(params, float(c[0]), float(c[1]), facing)
                if placed is not None:
                    return self._commit_prototype(placed)
        return None

    def dress_walls(self, count: int, height: float) -> None:
        """``count`` wall items, their bottoms 1.0-1.8 m up (below the ceiling)."""
        for _ in range(count):
            params = self.sample("wall")
            if params is None:
                return
            z = float(self.rng.uniform(1.0, 1.8))
            if z + params.size[2] < height - 0.15:
                self._commit_prototype(self.placer.on_wall(params, z, tries=12))

    def _commit_prototype(self, placed: Placed | None) -> Placed | None:
        if placed is not None:
            key, piece = self._prebuilt(placed.params)
            placed.prebuilt = piece
            placed.prototype = key
        return placed


def _inside_box(poly, z1: float, support: Placed) -> bool:
    """Whether the item's footprint and top lie inside the support's axis-aligned box (the box
    people and cameras already avoid): only for supports turned by a multiple of 90 degrees,
    whose box is their mesh's box exactly."""
    quarter = support.facing / (np.pi / 2)
    if abs(quarter - round(quarter)) > 1e-6:
        return False
    b, s = poly.bounds, support.bounds
    return b[0] >= s[0] - 1e-6 and b[1] >= s[1] - 1e-6 and b[2] <= s[2] + 1e-6 and b[3] <= s[3] + 1e-6 \
        and z1 <= support.z1 + 1e-6


def dress_room(placer: Placer, seeds, room_type: str, style, height: float, min_free: float,
               entry: tuple[np.ndarray, np.ndarray, float] | None,
               prototypes: dict[str, Piece]) -> dict[str, list[float]]:
    """Clutter on the surfaces of every piece placed so far, on the floor and on the walls.
    Returns per support kind [usable area, area covered by clutter] in m^2."""
    dresser = Dresser(placer, seeds, room_type, style, prototypes, height)
    dresser.add_furniture(height, min_free)
    pieces = [p for p in placer.placed if p.params.supports]
    dresser.dress_surfaces(pieces)
    rng = placer.rng
    dresser.dress_floor(int(rng.poisson(FLOOR_ITEMS.get(room_type, 1.0))), min_free, entry)
    dresser.dress_walls(int(rng.poisson(WALL_ITEMS.get(room_type, 1.0))), height)
    return dresser.coverage


__all__ = ["DENSITY", "FILL", "STORAGE", "Dresser", "dress_room", "usable_area"]
