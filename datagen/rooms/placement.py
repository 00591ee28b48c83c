"""Constraint placement of furniture in one plan room.

Candidates are :class:`~datagen.rooms.furniture.PieceParams`: a fit is tested on their box, and
a piece's mesh is built only once it is placed and asked for. Every placed piece has a world
footprint (an oriented rectangle, shapely) and a z interval. A candidate is accepted when its
footprint lies inside the room interior, clear of door keep-clear zones, of other pieces whose z
interval it shares, of the access zones kept in front of wardrobes, beds, sofas... and, when
taller than a window sill, of the strip in front of windows.

:class:`Occupancy` is what stands where in the room (deterministic); a :class:`Placer` is one
generation stage's view of it, drawing its placement choices from that stage's generator.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import numpy as np
import shapely
from shapely.geometry import Polygon

from datagen.rooms.furniture import Piece, PieceParams, build
from datagen.rooms.geometry import rotation_z

WALL_GAP = 0.02  # between a piece's back and the wall
Z_EPS = 1e-4


@dataclasses.dataclass
class Placed:
    """A placed piece: its parameters, pose (centre x, y, bottom z, ``facing``), world footprint
    and z interval, what holds it up (``support``: "floor", "wall", "ceiling" or the placed
    piece it stands on) and whether people and cameras must keep out of it (``collides``,
    by default the parameters')."""

    name: str
    params: PieceParams
    x: float
    y: float
    facing: float  # radians; the direction the piece's front (+y local) points to
    z: float
    footprint: Polygon
    z0: float
    z1: float
    bounds: tuple = ()
    support: Placed | str = "floor"
    collides: bool | None = None
    prebuilt: Piece | None = None  # a piece already built from equal parameters (a duplicate)
    prototype: str = ""  # the parameters' key where equal pieces share one mesh (clutter)

    def __post_init__(self) -> None:
        self.bounds = self.footprint.bounds
        if self.collides is None:
            self.collides = self.params.collides

    @functools.cached_property
    def piece(self) -> Piece:
        """The built piece (built on first use: candidates that are taken back never are)."""
        return self.prebuilt if self.prebuilt is not None else build(self.params)

    @property
    def rotation(self) -> np.ndarray:
        return rotation_z(self.facing - np.pi / 2)

    def to_world(self, local: np.ndarray) -> np.ndarray:
        return np.asarray(local, float) @ self.rotation.T + np.array([self.x, self.y, self.z])


def _overlap(a: Polygon, b: Polygon, ab: tuple, bb: tuple) -> bool:
    """Whether two footprints (with their bounds) share area; touching edges do not count."""
    if ab[0] >= bb[2] or bb[0] >= ab[2] or ab[1] >= bb[3] or bb[1] >= ab[3]:
        return False
    return a.intersects(b) and a.intersection(b).area > 1e-6


def footprint(x: float, y: float, facing: float, w: float, d: float) -> Polygon:
    """The oriented w x d rectangle centred on (x, y) whose local +y points along ``facing``."""
    c, s = np.sin(facing), -np.cos(facing)  # the rotation by facing - 90 deg
    hw, hd = w / 2, d / 2
    local = np.array([[-hw, -hd], [hw, -hd], [hw, hd], [-hw, hd]])
    world = local @ np.array([[c, s], [-s, c]]) + (x, y)
    return shapely.polygons(world)


class Occupancy:
    """The pieces placed in one room, their access zones and the room's keep-clear zones."""

    def __init__(self, room_polygon: Polygon, door_zones: list[Polygon],
                 window_zones: list[tuple[Polygon, float]], prefix: str) -> None:
        self.room = room_polygon
        self.inside = room_polygon.buffer(1e-6, join_style="mitre")
        self.room_bounds = tuple(np.asarray(room_polygon.bounds) + [-1e-6, -1e-6, 1e-6, 1e-6])
        self.doors = shapely.union_all(door_zones) if door_zones else Polygon()
        self.door_bounds = self.doors.bounds if door_zones else (0.0, 0.0, 0.0, 0.0)
        # Prepared geometries answer the many contains / intersects tests much faster.
        shapely.prepare(self.inside)
        shapely.prepare(self.doors)
        self.windows = [(z, z.bounds, sill) for z, sill in window_zones]  # (zone, bounds, sill)
        self.prefix = prefix
        self.placed: list[Placed] = []
        self.access: list[tuple[Polygon, tuple, str]] = []
        self.counts: dict[str, int] = {}
        self._edges: list | None = None

    # -- checks ---------------------------------------------------------------------------
    def floor_used(self) -> float:
        return float(shapely.union_all([p.footprint for p in self.placed if p.collides
                                        and p.z < 0.5]).area) if self.placed else 0.0

    def fits(self, poly: Polygon, z0: float, z1: float, *, rug: bool = False,
             owner: str | None = None, ignore_access: tuple[str, ...] = (),
             keep_windows_clear: bool = True) -> bool:
        """Whether a footprint ``poly`` over z in [z0, z1] may be placed; ``keep_windows_clear``
        False lets it stand in front of windows (curtains, which hang beside them)."""
        pb = poly.bounds
        rb = self.room_bounds
        if pb[0] < rb[0] or pb[1] < rb[1] or pb[2] > rb[2] or pb[3] > rb[3]:
            return False
        if not self.inside.contains(poly):
            return False
        if not self.doors.is_empty and _overlap(poly, self.doors, pb, self.door_bounds):
            return False
        if rug:
            return all(not (p.params.category == "rug" and _overlap(p.footprint, poly, p.bounds, pb))
                       for p in self.placed)
        for p in self.placed:
            if p.params.category == "rug":
                continue
            if p.z0 < z1 - Z_EPS and z0 < p.z1 - Z_EPS and _overlap(p.footprint, poly, p.bounds, pb):
                return False
        if z0 < 1.0:
            for zone, zb, name in self.access:
                if name != owner and name not in ignore_access and _overlap(zone, poly, zb, pb):
                    return False
        if keep_windows_clear:
            for zone, zb, sill in self.windows:
                if z1 > sill - 0.02 and _overlap(zone, poly, zb, pb):
                    return False
        return True

    # -- committing -----------------------------------------------------------------------
    def commit(self, piece: PieceParams, x: float, y: float, facing: float, z: float = 0.0,
               access_depth: float = 0.0, support: Placed | str = "floor", collides: bool | None = None,
               prebuilt: Piece | None = None) -> Placed:
        k = self.counts.get(piece.category, 0)
        self.counts[piece.category] = k + 1
        w, d, h = piece.size
        p = Placed(f"{self.prefix}{piece.category}{k}", piece, x, y, facing, z,
                   footprint(x, y, facing, w, d), z, z + h, support=support, collides=collides,
                   prebuilt=prebuilt)
        self.placed.append(p)
        if access_depth > 0:
            f = np.array([np.cos(facing), np.sin(facing)])
            c = np.array([x, y]) + f * (d / 2 + access_depth / 2)
            zone = footprint(c[0], c[1], facing, w, access_depth)
            self.access.append((zone, zone.bounds, p.name))
        return p

    def try_at(self, piece: PieceParams, x: float, y: float, facing: float, z: float = 0.0,
               access_depth: float = 0.0, ignore_access: tuple[str, ...] = (),
               support: Placed | str = "floor", keep_windows_clear: bool = True) -> Placed | None:
        w, d, h = piece.size
        poly = footprint(x, y, facing, w, d)
        if not self.fits(poly, z, z + h, rug=piece.category == "rug", ignore_access=ignore_access,
                         keep_windows_clear=keep_windows_clear):
            return None
        if access_depth > 0:
            f = np.array([np.cos(facing), np.sin(facing)])
            c = np.array([x, y]) + f * (d / 2 + access_depth / 2)
            zone = footprint(c[0], c[1], facing, w, access_depth)
            if not self.inside.contains(zone) or any(
                    p.z0 < 1.0 and p.params.category != "rug"
                    and _overlap(p.footprint, zone, p.bounds, zone.bounds) for p in self.placed):
                return None
        return self.commit(piece, x, y, facing, z, access_depth, support)

    # -- strategies -----------------------------------------------------------------------
    def wall_edges(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """(start (2,), direction (2,), length) of each interior wall face, CCW."""
        if self._edges is not None:
            return self._edges
        ring = np.asarray(shapely.geometry.polygon.orient(self.room, 1.0).exterior.coords)
        out = []
        for a, b in itertools.pairwise(ring):
            length = float(np.linalg.norm(b - a))
            if length > 0.3:
                out.append((a, (b - a) / length, length))
        self._edges = out
        return out



class Placer:
    """One stage's placement strategies over a room's :class:`Occupancy`: random choices
    (where along a wall, which free spot) come from the stage's own generator ``rng``."""

    def __init__(self, occupancy: Occupancy, rng: np.random.Generator) -> None:
        self.occupancy = occupancy
        self.rng = rng

    @property
    def room(self) -> Polygon:
        return self.occupancy.room

    @property
    def placed(self) -> list[Placed]:
        return self.occupancy.placed

    def floor_used(self) -> float:
        return self.occupancy.floor_used()

    def wall_edges(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        return self.occupancy.wall_edges()

    def try_at(self, piece: PieceParams, x: float, y: float, facing: float, z: float = 0.0,
               access_depth: float = 0.0, ignore_access: tuple[str, ...] = (),
               support: Placed | str = "floor", keep_windows_clear: bool = True) -> Placed | None:
        return self.occupancy.try_at(piece, x, y, facing, z, access_depth, ignore_access, support,
                                     keep_windows_clear)

    def against_wall(self, piece: PieceParams, tries: int = 25, access_depth: float = 0.0,
                     corner: bool = False, edge_filter=None, z: float = 0.0,
                     gap: float = WALL_GAP, support: Placed | str = "floor") -> Placed | None:
        """Back against a wall face, facing into the room; ``corner`` prefers edge ends."""
        w, d, _ = piece.size
        edges = [e for e in self.wall_edges() if e[2] >= w + 0.02 and (edge_filter is None or edge_filter(e))]
        if not edges:
            return None
        cdf = np.cumsum([e[2] for e in edges])
        picks = np.searchsorted(cdf, self.rng.random(tries) * cdf[-1], side="right")
        for pick in picks:
            a, direction, length = edges[min(int(pick), len(edges) - 1)]
            inward = np.array([-direction[1], direction[0]])
            if corner:
                u = w / 2 + 0.01 if self.rng.random() < 0.5 else length - w / 2 - 0.01
            else:
                u = float(self.rng.uniform(w / 2 + 0.01, length - w / 2 - 0.01))
            c = a + direction * u + inward * (d / 2 + gap)
            facing = float(np.arctan2(inward[1], inward[0]))
            placed = self.try_at(piece, c[0], c[1], facing, z, access_depth, support=support)
            if placed is not None:
                return placed
        return None

    def free_spot(self, piece: PieceParams, tries: int = 40, facing: float | None = None,
                  margin: float = 0.3) -> Placed | None:
        """Anywhere inside the room, ``margin`` from the walls."""
        x0, y0, x1, y1 = self.room.bounds
        w, d, _ = piece.size
        r = np.hypot(w, d) / 2 + margin
        for _ in range(tries):
            if x1 - x0 < 2 * r or y1 - y0 < 2 * r:
                return None
            x, y = self.rng.uniform(x0 + r, x1 - r), self.rng.uniform(y0 + r, y1 - r)
            f = float(self.rng.uniform(-np.pi, np.pi)) if facing is None else facing
            placed = self.try_at(piece, x, y, f)
            if placed is not None:
                return placed
        return None

    def beside(self, anchor: Placed, piece: PieceParams, side: int, gap: float = 0.03,
               along: float = 0.0) -> Placed | None:
        """Next to ``anchor`` against the same wall: side -1 = its left, +1 = its right."""
        aw, ad, _ = anchor.params.size
        w, d, _ = piece.size
        local = np.array([side * (aw / 2 + gap + w / 2), -ad / 2 + d / 2 + along, 0.0])
        c = anchor.to_world(local)
        return self.try_at(piece, c[0], c[1], anchor.facing)

    def on_top(self, support: Placed, piece: PieceParams, tries: int = 10) -> Placed | None:
        if support.params.top is None:
            return None
        sw, sd, _ = support.params.size
        w, d, _ = piece.size
        for _ in range(tries):
            lx = float(self.rng.uniform(-max(sw / 2 - w / 2 - 0.03, 0), max(sw / 2 - w / 2 - 0.03, 0)))
            ly = float(self.rng.uniform(-max(sd / 2 - d / 2 - 0.05, 0), max(sd / 2 - d / 2 - 0.05, 0)))
            c = support.to_world(np.array([lx, ly, 0.0]))
            poly = footprint(c[0], c[1], support.facing, w, d)
            if not support.footprint.buffer(1e-6).contains(poly):
                continue
            placed = self.try_at(piece, c[0], c[1], support.facing, support.params.top, support=support)
            if placed is not None:
                return placed
        return None

    def on_wall(self, piece: PieceParams, z: float, tries: int = 30, edge_filter=None) -> Placed | None:
        """Flat on a wall face with its bottom at height ``z`` (pictures, mirrors)."""
        return self.against_wall(piece, tries, z=z, edge_filter=edge_filter, gap=0.003, support="wall")
