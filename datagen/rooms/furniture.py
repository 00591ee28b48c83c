"""Parametric furniture and decor in two steps (Infinigen's asset-factory idea).

``sample_<name>(rng, ...)`` makes every random choice of one piece (dimensions, proportions,
parts, materials) and returns a frozen parameters dataclass; :func:`build` turns parameters into
a :class:`Piece` and draws nothing. Parameters know their piece's category and box
(:attr:`PieceParams.size`, computed from the parameters with the primitives' own vertex
functions, so it equals the built mesh's box), so the placer tests fits on parameters and only
the pieces it keeps are ever built.

Local frame: x = width (left-right, centred), y = depth with the *front* at +y (the side a
user faces; back at -y, against a wall), z up from the floor (0). The placer rotates +y to the
direction the piece faces.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import ClassVar, NamedTuple

import numpy as np

from datagen.rooms import palettes as pal
from datagen.rooms.geometry import Extent, MeshBuilder, rotation_x, rotation_z
from datagen.spec import Material


@dataclasses.dataclass(frozen=True)
class LocalSeat:
    x: float
    y: float
    z: float
    yaw: float  # local facing angle; 0 = facing the piece's front (+y)
    width: float
    depth: float


@dataclasses.dataclass(frozen=True)
class LocalLight:
    """A light carried by a piece (lamp bulb); energy in watts; colour filled in later."""

    x: float
    y: float
    z: float
    energy: float
    radius: float


@dataclasses.dataclass
class Piece:
    """A built piece in its local frame: ``mesh`` centred in x and y, standing on z = 0."""

    category: str
    mesh: MeshBuilder
    materials: list[Material]
    size: tuple[float, float, float]  # width, depth, height of the mesh's bounding box
    seats: list[LocalSeat] = dataclasses.field(default_factory=list)
    lights: list[LocalLight] = dataclasses.field(default_factory=list)
    collides: bool = True
    top: float | None = None  # height of a surface things can stand on


class Drawing(NamedTuple):
    """What a parameters object draws, in its drawing frame (before centring)."""

    mesh: MeshBuilder
    materials: list[Material]
    seats: Sequence[LocalSeat] = ()
    lights: Sequence[LocalLight] = ()


@dataclasses.dataclass(frozen=True)
class Surface:
    """A flat rectangle things can rest on, in a piece's frame: x in [x0, x1], y in [y0, y1] at
    height ``z``, with ``clear`` metres of free space above it. ``kind`` names it for the
    clutter (a :data:`datagen.rooms.clutter.SUPPORTS` name: "table", "shelf", "counter"...);
    ``keepout`` lists rectangles (x0, y0, x1, y1) of the area that hold the piece's own parts
    (a desk's monitor, a worktop's sink and hob). A ``hang`` surface is a rail (a chair's
    back): draped things hang over it rather than stand inside it."""

    kind: str
    x0: float
    y0: float
    x1: float
    y1: float
    z: float
    clear: float
    keepout: tuple[tuple[float, float, float, float], ...] = ()
    hang: bool = False

    @property
    def area(self) -> float:
        return (self.x1 - self.x0) * (self.y1 - self.y0)

    def shifted(self, offset: np.ndarray) -> Surface:
        dx, dy, dz = (float(c) for c in offset)
        return dataclasses.replace(
            self, x0=self.x0 + dx, y0=self.y0 + dy, x1=self.x1 + dx, y1=self.y1 + dy, z=self.z + dz,
            keepout=tuple((a + dx, b + dy, c + dx, d + dy) for a, b, c, d in self.keepout))


@dataclasses.dataclass(frozen=True)
class PieceParams:
    """Every random choice of one piece. Subclasses give :meth:`extent` (the box of their parts
    as drawn) and :meth:`draw` (the parts themselves); both are pure functions of the fields."""

    category: ClassVar[str] = ""
    collides: ClassVar[bool] = True

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (3,), hi (3,)): the axis-aligned box of the parts in the drawing frame."""
        raise NotImplementedError

    def draw(self) -> Drawing:
        raise NotImplementedError

    def surface(self) -> float | None:
        """Drawing-frame height of a surface things can stand on, if any."""
        return None

    def support_areas(self) -> tuple[Surface, ...]:
        """The surfaces clutter may rest on, in the drawing frame (tops, shelves, seats)."""
        return ()

    @functools.cached_property
    def supports(self) -> tuple[Surface, ...]:
        """:meth:`support_areas` in the local frame (the built piece's)."""
        return tuple(s.shifted(self.offset) for s in self.support_areas())

    @functools.cached_property
    def offset(self) -> np.ndarray:
        """(3,) shift from the drawing frame to the local frame: centred in x and y, and
        pieces drawn below z = 0 (hanging from the ceiling) lifted to start at 0."""
        lo, hi = self.box
        return np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -min(lo[2], 0.0)])

    @functools.cached_property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`extent`, computed once (it may draw every part into a box-only sink)."""
        return self.extent()

    @functools.cached_property
    def size(self) -> tuple[float, float, float]:
        """Width, depth and height (top above the local z = 0) of the built piece's box."""
        lo, hi = self.box
        return float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] + self.offset[2])

    @property
    def top(self) -> float | None:
        s = self.surface()
        return None if s is None else float(s + self.offset[2])


def build(params: PieceParams) -> Piece:
    """The piece ``params`` describe, centred in its local frame. Deterministic: no rng."""
    mesh, materials, seats, lights = params.draw()
    dx, dy, dz = params.offset
    mesh.translate(params.offset)
    return Piece(params.category, mesh, list(materials), params.size,
                 [dataclasses.replace(s, x=s.x + dx, y=s.y + dy, z=s.z + dz) for s in seats],
                 [dataclasses.replace(li, x=li.x + dx, y=li.y + dy, z=li.z + dz) for li in lights],
                 params.collides, params.top)


@dataclasses.dataclass
class Style:
    """A room's shared materials, so its furniture matches."""

    wood: Material
    wood2: Material
    fabric: Material
    fabric2: Material
    metal: Material
    accent: Material

    @staticmethod
    def sample(rng: np.random.Generator) -> Style:
        return Style(wood=pal.wood(rng), wood2=pal.wood(rng), fabric=pal.fabric(rng),
                     fabric2=pal.fabric(rng), metal=pal.metal(rng, ("steel", "black", "brass",
                                                                    "chrome")),
                     accent=pal.plastic(rng))


CLEAR_TOP = 0.7  # free height above an open top (tables, cabinets): what the clutter may be


def _top(kind: str, w: float, d: float, z: float, rim: float = 0.02,
         keepout: tuple[tuple[float, float, float, float], ...] = ()) -> Surface:
    """The w x d top at height z centred on the origin, ``rim`` in from its edges."""
    return Surface(kind, -w / 2 + rim, -d / 2 + rim, w / 2 - rim, d / 2 - rim, z, CLEAR_TOP, keepout)


def _u(rng, lo, hi) -> float:
    return float(rng.uniform(lo, hi))


def _chance(rng, p: float) -> bool:
    return bool(rng.random() < p)


def _box_extent(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(lo, float), np.asarray(hi, float)


def _legs(b: MeshBuilder, w: float, d: float, h: float, inset: float, r: float, slot: int,
          round_legs: bool = True) -> None:
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (w / 2 - inset), sy * (d / 2 - inset)
            if round_legs:
                b.frustum((x, y, 0), r * 0.8, r, h, slot, 10)
            else:
                b.box((x - r, y - r, 0), (x + r, y + r, h), slot)


# -- seating ----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class SofaParams(PieceParams):
    category: ClassVar[str] = "sofa"
    seats: int
    cushion_w: float
    arm: float
    depth: float
    seat_h: float
    back_h: float
    arm_h: float
    leg_h: float
    back_t: float
    chamfer: float
    round_legs: bool
    pillows: bool
    fabric: Material  # frame and cushions
    legs: Material
    pillow_fabric: Material

    @property
    def width(self) -> float:
        return self.seats * self.cushion_w + 2 * self.arm

    def extent(self):
        w, d = self.width, self.depth
        top = max(self.back_h, self.seat_h + 0.38 if self.pillows else 0.0)
        return _box_extent((-w / 2, -d / 2, 0.0), (w / 2, d / 2, top))

    def draw(self) -> Drawing:
        w, d, arm, back_t = self.width, self.depth, self.arm, self.back_t
        seat_h, back_h, leg_h, ch = self.seat_h, self.back_h, self.leg_h, self.chamfer
        cw = self.cushion_w
        b = MeshBuilder()
        b.cushion((-w / 2, -d / 2, leg_h), (w / 2, d / 2, seat_h - 0.12), ch, 0)
        b.cushion((-w / 2 + arm, -d / 2, leg_h), (w / 2 - arm, -d / 2 + back_t, back_h), ch, 0)
        for sx in (-1, 1):
            x0 = sx * w / 2
            b.cushion((min(x0, x0 - sx * arm), -d / 2, leg_h), (max(x0, x0 - sx * arm), d / 2, self.arm_h),
                      ch, 0)
        seats = []
        for i in range(self.seats):
            x0 = -w / 2 + arm + i * cw
            b.cushion((x0 + 0.005, -d / 2 + back_t, seat_h - 0.13), (x0 + cw - 0.005, d / 2 - 0.01, seat_h),
                      0.04, 1)
            b.cushion((x0 + 0.01, -d / 2 + back_t - 0.02, seat_h),
                      (x0 + cw - 0.01, -d / 2 + back_t + 0.16, back_h - 0.03), 0.05, 1)
            seats.append(LocalSeat(x0 + cw / 2, (-d / 2 + back_t + 0.16 + d / 2) / 2, seat_h, 0.0,
                                   cw, d - back_t - 0.16))
        _legs(b, w, d, leg_h, 0.06, 0.025, 2, self.round_legs)
        if self.pillows:
            for sx in (-1, 1):
                x = sx * (w / 2 - arm - 0.2)
                b.cushion((x - 0.2, -d / 2 + back_t + 0.1, seat_h),
                          (x + 0.2, -d / 2 + back_t + 0.22, seat_h + 0.38), 0.05, 3)
        return Drawing(b, [self.fabric, self.fabric, self.legs, self.pillow_fabric], seats)

    def support_areas(self) -> tuple[Surface, ...]:
        # The seat cushions in front of the back cushions (and of the throw pillows), clear of
        # the cushions' rounded front edge: pillows and blankets lie there.
        # Nothing over the seams between cushions, where their rounded edges dip below the top.
        x = self.width / 2 - self.arm - 0.02
        y0, y1 = -self.depth / 2 + self.back_t + (0.23 if self.pillows else 0.17), self.depth / 2 - 0.06
        seams = (-self.width / 2 + self.arm + i * self.cushion_w for i in range(1, self.seats))
        keepout = tuple((s - 0.05, y0, s + 0.05, y1) for s in seams)
        return (Surface("sofa", -x, y0, x, y1, self.seat_h, 0.5, keepout),)


@dataclasses.dataclass(frozen=True)
class ArmchairParams(SofaParams):
    category: ClassVar[str] = "armchair"

    def support_areas(self) -> tuple[Surface, ...]:
        return ()  # its one seat stays free for a sitter


# Two- or three-seaters: three cushions (1.65-2.1 m) are long enough to lie on
# (people.seating.LIE_MIN_SOFA_M), two are not.
SOFA_SEATS_P = (0.3, 0.7)


def sample_sofa(rng, style: Style, seats: int | None = None,
                kind: type[SofaParams] = SofaParams) -> SofaParams:
    return kind(
        seats=int(rng.choice((2, 3), p=SOFA_SEATS_P)) if seats is None else seats,
        cushion_w=_u(rng, 0.55, 0.7), arm=_u(rng, 0.1, 0.25), depth=_u(rng, 0.82, 1.0),
        seat_h=_u(rng, 0.4, 0.47), back_h=_u(rng, 0.72, 0.92), arm_h=_u(rng, 0.52, 0.68),
        leg_h=_u(rng, 0.05, 0.16), back_t=_u(rng, 0.15, 0.25), chamfer=_u(rng, 0.02, 0.05),
        round_legs=_chance(rng, 0.5), pillows=_chance(rng, 0.6), fabric=style.fabric,
        legs=style.metal if _chance(rng, 0.5) else style.wood, pillow_fabric=pal.fabric(rng))


def sample_armchair(rng, style: Style) -> ArmchairParams:
    one_seat = sample_sofa(rng, style, 1, ArmchairParams)
    return dataclasses.replace(one_seat, fabric=style.fabric2 if _chance(rng, 0.6) else style.fabric)


@dataclasses.dataclass(frozen=True)
class ChairParams(PieceParams):
    """A dining chair: legs, a seat (upholstered or not), back posts with a panel or slats."""

    category: ClassVar[str] = "chair"
    seat_w: float
    seat_d: float
    seat_h: float
    back: float
    thickness: float
    post_r: float
    upholstered: bool
    round_legs: bool
    panel: bool
    slats: int
    frame: Material
    fabric: Material

    def extent(self):
        return _box_extent((-self.seat_w / 2, -self.seat_d / 2, 0.0),
                           (self.seat_w / 2, self.seat_d / 2, self.seat_h + self.back))

    def draw(self) -> Drawing:
        sw, sd, sh, back, t, r = (self.seat_w, self.seat_d, self.seat_h, self.back, self.thickness,
                                  self.post_r)
        b = MeshBuilder()
        _legs(b, sw, sd, sh - t, 0.03, r, 0, self.round_legs)
        if self.upholstered:
            b.cushion((-sw / 2, -sd / 2, sh - t - 0.02), (sw / 2, sd / 2, sh), 0.02, 1)
        else:
            b.box((-sw / 2, -sd / 2, sh - t), (sw / 2, sd / 2, sh), 0)
        for sx in (-1, 1):
            x = sx * (sw / 2 - 0.03)
            b.box((x - r, -sd / 2 + 0.01, sh), (x + r, -sd / 2 + 0.01 + 2 * r, sh + back), 0)
        if self.panel:
            b.box((-sw / 2 + 0.03, -sd / 2 + 0.005, sh + back * 0.45), (sw / 2 - 0.03, -sd / 2 + 0.03, sh + back),
                  1 if self.upholstered else 0)
        else:
            for k in range(self.slats):
                z = sh + back * (0.3 + 0.65 * k / 4)
                b.box((-sw / 2 + 0.03, -sd / 2 + 0.01, z), (sw / 2 - 0.03, -sd / 2 + 0.03, z + 0.04), 0)
        return Drawing(b, [self.frame, self.fabric], [LocalSeat(0.0, 0.02, sh, 0.0, sw, sd - 0.05)])

    def support_areas(self) -> tuple[Surface, ...]:
        # The seat in front of the back posts (a bag, a cushion), and the top of the back posts
        # (clothes hang over it).
        x = self.seat_w / 2 - 0.02
        back = -self.seat_d / 2 + 0.01
        seat = Surface("chair", -x, back + 2 * self.post_r + 0.01, x, self.seat_d / 2 - 0.02, self.seat_h, self.back)
        rail = Surface("chair", -x, back, x, back + 2 * self.post_r, self.seat_h + self.back, 0.3, hang=True)
        return seat, rail


def sample_chair(rng, style: Style) -> ChairParams:
    return ChairParams(
        seat_w=_u(rng, 0.42, 0.5), seat_d=_u(rng, 0.42, 0.5), seat_h=_u(rng, 0.43, 0.48),
        back=_u(rng, 0.35, 0.5), thickness=_u(rng, 0.025, 0.05), post_r=_u(rng, 0.015, 0.025),
        upholstered=_chance(rng, 0.4), round_legs=_chance(rng, 0.5), panel=_chance(rng, 0.5),
        slats=int(rng.integers(2, 5)), frame=style.wood if _chance(rng, 0.7) else style.metal,
        fabric=style.fabric2)


def _office_chair_base(b: MeshBuilder | Extent) -> None:
    """The five-star base on castors (the same for every office chair)."""
    for k in range(5):
        a = 2 * np.pi * k / 5
        tip = np.array([0.3 * np.cos(a), 0.3 * np.sin(a), 0.06])
        b.rod((0, 0, 0.08), tip, 0.018, 0, 6)
        b.ellipsoid((tip[0], tip[1], 0.03), (0.03, 0.03, 0.03), 0)


@functools.cache
def _office_chair_base_extent() -> tuple[np.ndarray, np.ndarray]:
    e = Extent()
    _office_chair_base(e)
    return e.bounds()


@dataclasses.dataclass(frozen=True)
class OfficeChairParams(PieceParams):
    category: ClassVar[str] = "chair"
    seat_h: float
    seat_w: float
    seat_d: float
    back: float
    arms: bool
    frame: Material
    fabric: Material

    def extent(self):
        sw, sd, sh = self.seat_w, self.seat_d, self.seat_h
        lo, hi = _office_chair_base_extent()
        e = Extent().points(np.array([lo, hi]))
        e.box((-sw / 2, -sd / 2 - 0.06, 0.06), (sw / 2, sd / 2, sh + self.back))
        if self.arms:
            e.box((-sw / 2 - 0.05, -0.15, sh - 0.05), (sw / 2 + 0.05, 0.12, sh + 0.21))
        return e.bounds()

    def draw(self) -> Drawing:
        sw, sd, sh, back = self.seat_w, self.seat_d, self.seat_h, self.back
        b = MeshBuilder()
        _office_chair_base(b)
        b.cylinder((0, 0, 0.06), 0.025, sh - 0.14, 0, 10)
        b.cushion((-sw / 2, -sd / 2, sh - 0.09), (sw / 2, sd / 2, sh), 0.03, 1)
        b.box((-0.03, -sd / 2 - 0.02, sh - 0.08), (0.03, -sd / 2 + 0.02, sh + 0.15), 0)
        b.cushion((-sw / 2 + 0.02, -sd / 2 - 0.06, sh + 0.1), (sw / 2 - 0.02, -sd / 2, sh + back), 0.03, 1)
        if self.arms:
            for sx in (-1, 1):
                x = sx * (sw / 2 + 0.02)
                b.box((x - 0.015, -0.05, sh - 0.05), (x + 0.015, 0.0, sh + 0.18), 0)
                b.box((x - 0.03, -0.15, sh + 0.18), (x + 0.03, 0.12, sh + 0.21), 0)
        return Drawing(b, [self.frame, self.fabric], [LocalSeat(0.0, 0.02, sh, 0.0, sw, sd - 0.05)])


def sample_office_chair(rng, style: Style) -> OfficeChairParams:
    return OfficeChairParams(
        seat_h=_u(rng, 0.45, 0.52), seat_w=_u(rng, 0.46, 0.52), seat_d=_u(rng, 0.44, 0.5),
        back=_u(rng, 0.45, 0.65), arms=_chance(rng, 0.6), frame=pal.metal(rng, ("black", "steel")),
        fabric=style.fabric2 if _chance(rng, 0.5)
        else pal.fabric(rng, "plain", ("black", "charcoal", "grey", "navy")))


# -- tables -----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class DiningTableParams(PieceParams):
    category: ClassVar[str] = "dining_table"
    length: float
    width: float  # = length for a round top
    round_top: bool
    height: float
    thickness: float
    leg_r: float
    round_legs: bool
    top_material: Material
    base: Material

    def extent(self):
        if self.round_top:
            e = Extent().cylinder((0, 0, self.height - self.thickness), self.length / 2, self.thickness,
                                  segments=28)
            return e.cylinder((0, 0, 0), self.length * 0.22, 0.03, segments=20).bounds()
        return _box_extent((-self.length / 2, -self.width / 2, 0.0),
                           (self.length / 2, self.width / 2, self.height))

    def surface(self) -> float:
        return self.height

    def support_areas(self) -> tuple[Surface, ...]:
        if self.round_top:  # the square inside the round top (0.707 r), less a rim
            side = self.length * 0.68
            return (_top("table", side, side, self.height, 0.0),)
        return (_top("table", self.length, self.width, self.height, 0.03),)

    def draw(self) -> Drawing:
        length, width, h, t = self.length, self.width, self.height, self.thickness
        b = MeshBuilder()
        if self.round_top:
            b.cylinder((0, 0, h - t), length / 2, t, 0, 28)
            b.cylinder((0, 0, 0), 0.05, h - t, 1, 12)
            b.cylinder((0, 0, 0), length * 0.22, 0.03, 1, 20)
        else:
            b.box((-length / 2, -width / 2, h - t), (length / 2, width / 2, h), 0)
            b.box((-length / 2 + 0.06, -width / 2 + 0.06, h - t - 0.08),
                  (length / 2 - 0.06, width / 2 - 0.06, h - t), 1)
            _legs(b, length, width, h - t, 0.07, self.leg_r, 1, self.round_legs)
        return Drawing(b, [self.top_material, self.base])


def sample_dining_table(rng, style: Style, length: float, width: float,
                        round_top: bool = False) -> DiningTableParams:
    return DiningTableParams(
        length=length, width=length if round_top else width, round_top=round_top,
        height=_u(rng, 0.73, 0.77), thickness=_u(rng, 0.025, 0.05), leg_r=_u(rng, 0.025, 0.045),
        round_legs=_chance(rng, 0.5), top_material=style.wood if _chance(rng, 0.7) else pal.marble(rng),
        base=style.wood if _chance(rng, 0.6) else style.metal)


@dataclasses.dataclass(frozen=True)
class CoffeeTableParams(PieceParams):
    category: ClassVar[str] = "coffee_table"
    width: float
    depth: float
    height: float
    shape: str  # "round", "round_legs" or "square_legs"
    shelf: bool
    top_material: Material
    base: Material

    def extent(self):
        if self.shape == "round":
            return Extent().cylinder((0, 0, self.height - 0.03), self.depth / 2, 0.03, segments=24) \
                .cylinder((0, 0, 0), self.depth * 0.3, self.height - 0.03, segments=16).bounds()
        return _box_extent((-self.width / 2, -self.depth / 2, 0.0),
                           (self.width / 2, self.depth / 2, self.height))

    def surface(self) -> float:
        return self.height

    def support_areas(self) -> tuple[Surface, ...]:
        if self.shape == "round":
            side = self.depth * 0.68
            return (_top("table", side, side, self.height, 0.0),)
        out = [_top("table", self.width, self.depth, self.height, 0.03)]
        if self.shelf:  # the lower shelf board (0.1-0.12 m), inside the legs
            w, d = self.width, self.depth
            out.append(Surface("shelf", -w / 2 + 0.07, -d / 2 + 0.07, w / 2 - 0.07, d / 2 - 0.07, 0.12,
                               self.height - 0.03 - 0.12))
        return tuple(out)

    def draw(self) -> Drawing:
        w, d, h = self.width, self.depth, self.height
        b = MeshBuilder()
        if self.shape == "round":
            b.cylinder((0, 0, h - 0.03), d / 2, 0.03, 0, 24)
            b.cylinder((0, 0, 0), d * 0.3, h - 0.03, 1, 16)
        else:
            b.box((-w / 2, -d / 2, h - 0.03), (w / 2, d / 2, h), 0)
            _legs(b, w, d, h - 0.03, 0.04, 0.02, 1, self.shape == "round_legs")
            if self.shelf:
                b.box((-w / 2 + 0.04, -d / 2 + 0.04, 0.1), (w / 2 - 0.04, d / 2 - 0.04, 0.12), 0)
        return Drawing(b, [self.top_material, self.base])


def sample_coffee_table(rng, style: Style) -> CoffeeTableParams:
    w, d, h = _u(rng, 0.8, 1.3), _u(rng, 0.45, 0.7), _u(rng, 0.32, 0.45)
    kind = rng.random()
    shape = "round" if kind < 0.3 else ("round_legs" if kind < 0.6 else "square_legs")
    top = int(rng.integers(3))
    top_material = style.wood if top == 0 else (pal.glass(rng, 0.05) if top == 1 else pal.marble(rng))
    return CoffeeTableParams(
        width=d if shape == "round" else w, depth=d, height=h, shape=shape, shelf=_chance(rng, 0.5),
        top_material=top_material, base=style.metal if _chance(rng, 0.5) else style.wood)


@dataclasses.dataclass(frozen=True)
class DeskParams(PieceParams):
    """A desk with side panels or legs, an optional drawer unit, a monitor and a keyboard."""

    category: ClassVar[str] = "desk"
    width: float
    depth: float
    height: float
    panels: bool
    drawers: bool
    monitor_w: float
    wood: Material
    metal: Material
    plastic: Material
    screen: Material

    def extent(self):
        return _box_extent((-self.width / 2, -self.depth / 2, 0.0),
                           (self.width / 2, self.depth / 2, self.height + 0.12 + self.monitor_w * 0.58))

    def surface(self) -> float:
        return self.height

    def support_areas(self) -> tuple[Surface, ...]:
        d, mw = self.depth, self.monitor_w
        monitor = (-mw / 2 - 0.02, -d / 2, mw / 2 + 0.02, -d / 2 + 0.27)
        keyboard = (-0.24, -0.02, 0.24, 0.16)
        return (_top("desk", self.width, d, self.height, 0.03, (monitor, keyboard)),)

    def draw(self) -> Drawing:
        w, d, h, mw = self.width, self.depth, self.height, self.monitor_w
        b = MeshBuilder()
        b.box((-w / 2, -d / 2, h - 0.03), (w / 2, d / 2, h), 0)
        if self.panels:
            b.box((-w / 2, -d / 2 + 0.02, 0), (-w / 2 + 0.025, d / 2 - 0.02, h - 0.03), 0)
            b.box((w / 2 - 0.025, -d / 2 + 0.02, 0), (w / 2, d / 2 - 0.02, h - 0.03), 0)
        else:
            _legs(b, w, d, h - 0.03, 0.04, 0.02, 1, False)
        if self.drawers:
            x0 = w / 2 - 0.45
            b.box((x0, -d / 2 + 0.05, 0.05), (x0 + 0.4, d / 2 - 0.05, h - 0.05), 0)
            for k in range(3):
                z = 0.08 + k * (h - 0.15) / 3
                b.box((x0 + 0.02, d / 2 - 0.05, z), (x0 + 0.38, d / 2 - 0.035, z + (h - 0.15) / 3 - 0.02), 0)
        # Monitor on its stand, keyboard.
        b.box((-0.1, -d / 2 + 0.1, h), (0.1, -d / 2 + 0.25, h + 0.015), 2)
        b.box((-0.02, -d / 2 + 0.12, h), (0.02, -d / 2 + 0.15, h + 0.2), 2)
        b.box((-mw / 2, -d / 2 + 0.1, h + 0.12), (mw / 2, -d / 2 + 0.125, h + 0.12 + mw * 0.58), 2)
        b.box((-mw / 2 + 0.01, -d / 2 + 0.125, h + 0.13), (mw / 2 - 0.01, -d / 2 + 0.128, h + 0.11 + mw * 0.58), 3)
        b.box((-0.22, 0.0, h), (0.22, 0.14, h + 0.02), 2)
        return Drawing(b, [self.wood, self.metal, self.plastic, self.screen])


def sample_desk(rng, style: Style) -> DeskParams:
    return DeskParams(
        width=_u(rng, 1.1, 1.6), depth=_u(rng, 0.6, 0.75), height=_u(rng, 0.72, 0.76),
        panels=_chance(rng, 0.5), drawers=_chance(rng, 0.5), monitor_w=_u(rng, 0.5, 0.7),
        wood=style.wood, metal=style.metal, plastic=pal.plastic(rng, (0.02, 0.02, 0.02)),
        screen=pal.screen(rng, _chance(rng, 0.5)))


# -- bedroom ----------------------------------------------------------------------------------

DUVET_RISE = 0.07  # the duvet's top over the mattress's


@dataclasses.dataclass(frozen=True)
class BedParams(PieceParams):
    category: ClassVar[str] = "bed"
    width: float
    length: float
    frame_h: float
    mattress_h: float
    head_h: float
    double: bool
    fabric_headboard: bool
    frame: Material
    sheet: Material
    duvet: Material
    headboard: Material

    def extent(self):
        w, half = self.width, self.length / 2
        top = self.frame_h + self.mattress_h
        return _box_extent((-w / 2 - 0.01, -half, 0.0), (w / 2 + 0.01, half, max(self.head_h, top + 0.15)))

    def draw(self) -> Drawing:
        w, length, frame_h, mat_h = self.width, self.length, self.frame_h, self.mattress_h
        b = MeshBuilder()
        b.box((-w / 2, -length / 2, 0.0), (w / 2, length / 2, frame_h), 0)
        b.box((-w / 2, -length / 2, 0.0), (w / 2, -length / 2 + 0.06, self.head_h),
              3 if self.fabric_headboard else 0)
        top = frame_h + mat_h
        b.cushion((-w / 2 + 0.03, -length / 2 + 0.06, frame_h), (w / 2 - 0.03, length / 2 - 0.03, top), 0.04, 1)
        # Duvet over most of the mattress, hanging over the sides.
        b.cushion((-w / 2 - 0.01, -length / 2 + 0.55, frame_h + mat_h * 0.5),
                  (w / 2 + 0.01, length / 2 - 0.02, top + DUVET_RISE), 0.035, 2)
        n_pillows = 2 if self.double else 1
        pw = (w - 0.15) / n_pillows
        for i in range(n_pillows):
            x0 = -w / 2 + 0.075 + i * pw
            b.cushion((x0 + 0.02, -length / 2 + 0.1, top), (x0 + pw - 0.02, -length / 2 + 0.45, top + 0.15),
                      0.06, 1)
        seat_depth = 0.45
        # A sitter on the bed's edge faces outwards: local yaw +-90 deg from the bed's front; it
        # sits on the duvet (over the mattress there), not in it.
        seats = [LocalSeat(sx * (w / 2 - seat_depth / 2), 0.25, top + DUVET_RISE, -sx * np.pi / 2, 0.8,
                           seat_depth) for sx in (-1, 1)]
        return Drawing(b, [self.frame, self.sheet, self.duvet, self.headboard], seats)

    def support_areas(self) -> tuple[Surface, ...]:
        # The flat top of the duvet at the foot end, clear of the sitters on the edges near
        # the pillows: folded blankets and cushions lie there.
        half, x = self.length / 2, self.width / 2 - 0.08
        return (Surface("bed", -x, max(half - 0.6, -half + 0.65), x, half - 0.08,
                        self.frame_h + self.mattress_h + 0.07, 0.5),)


def sample_bed(rng, style: Style, double: bool = True) -> BedParams:
    return BedParams(
        width=_u(rng, 1.4, 1.8) if double else _u(rng, 0.9, 1.1), length=_u(rng, 2.0, 2.15),
        frame_h=_u(rng, 0.2, 0.35), mattress_h=_u(rng, 0.18, 0.26), head_h=_u(rng, 0.85, 1.2),
        double=double, fabric_headboard=not _chance(rng, 0.5), frame=style.wood,
        sheet=pal.fabric(rng, "plain", ("white", "cream", "grey")), duvet=pal.fabric(rng),
        headboard=style.fabric)


@dataclasses.dataclass(frozen=True)
class CaseParams(PieceParams):
    """A case piece: a ``width`` x ``depth`` x ``height`` carcass from ``bottom()`` up, whose
    fronts (doors, drawers, handles) stand ``FRONT`` proud of its front face."""

    FRONT: ClassVar[float] = 0.0
    width: float
    depth: float
    height: float

    def bottom(self) -> float:
        return 0.0

    def extent(self):
        return _box_extent((-self.width / 2, -self.depth / 2, self.bottom()),
                           (self.width / 2, self.depth / 2 + self.FRONT, self.height))

    def carcass(self, base: float, leg_inset: float | None = None, leg_slot: int = 0) -> MeshBuilder:
        """A builder holding the carcass (slot 0) from ``base`` to the top, standing on four
        legs ``leg_inset`` in from the corners (slot ``leg_slot``), or on nothing if None."""
        w, d = self.width, self.depth
        b = MeshBuilder()
        b.box((-w / 2, -d / 2, base), (w / 2, d / 2, self.height), 0)
        if leg_inset is not None:
            _legs(b, w, d, base, leg_inset, 0.015, leg_slot, True)
        return b


@dataclasses.dataclass(frozen=True)
class TopCaseParams(CaseParams):
    """A :class:`CaseParams` whose top is a surface things stand on."""

    SUPPORT: ClassVar[str] = "storage_top"

    def surface(self) -> float:
        return self.height

    def support_areas(self) -> tuple[Surface, ...]:
        return (_top(self.SUPPORT, self.width, self.depth, self.height),)


@dataclasses.dataclass(frozen=True)
class NightstandParams(TopCaseParams):
    category: ClassVar[str] = "nightstand"
    SUPPORT: ClassVar[str] = "nightstand"
    FRONT: ClassVar[float] = 0.03
    drawers: int
    wood: Material
    metal: Material

    def draw(self) -> Drawing:
        w, d, h = self.width, self.depth, self.height
        b = self.carcass(0.05, 0.03, 1)
        for k in range(self.drawers):
            z0 = 0.08 + k * (h - 0.12) / 2
            b.box((-w / 2 + 0.02, d / 2, z0), (w / 2 - 0.02, d / 2 + 0.015, z0 + (h - 0.12) / 2 - 0.03), 0)
            b.box((-0.04, d / 2 + 0.015, z0 + 0.08), (0.04, d / 2 + 0.03, z0 + 0.1), 1)
        return Drawing(b, [self.wood, self.metal])


def sample_nightstand(rng, style: Style) -> NightstandParams:
    return NightstandParams(width=_u(rng, 0.4, 0.55), depth=_u(rng, 0.35, 0.45), height=_u(rng, 0.45, 0.6),
                            drawers=int(rng.integers(1, 3)), wood=style.wood, metal=style.metal)


def _handle_height(z0: float, z1: float) -> float:
    """Centre height of a door's 0.2 m handle: mid-height on tall doors, near the top else."""
    return z0 + 0.55 * (z1 - z0) if z1 - z0 > 1.2 else z1 - 0.08


def _doors(b: MeshBuilder, w: float, d: float, z0: float, z1: float, n: int, slot: int,
           handle_slot: int, drawers: bool = False) -> None:
    """``n`` door (or drawer) fronts with handles on the +y face of a w x d body; the fronts
    stand 0.018 m proud and the handles 0.035 m."""
    gap = 0.004
    for i in range(n):
        x0 = -w / 2 + i * w / n + gap
        x1 = -w / 2 + (i + 1) * w / n - gap
        if drawers:
            b.box((x0, d / 2, z0 + gap), (x1, d / 2 + 0.018, z1 - gap), slot)
            xc = (x0 + x1) / 2
            b.box((xc - 0.06, d / 2 + 0.018, (z0 + z1) / 2 - 0.008), (xc + 0.06, d / 2 + 0.035, (z0 + z1) / 2 + 0.008),
                  handle_slot)
        else:
            b.box((x0, d / 2, z0 + gap), (x1, d / 2 + 0.018, z1 - gap), slot)
            hx = x1 - 0.04 if i % 2 == 0 else x0 + 0.04
            zc = _handle_height(z0, z1)
            b.box((hx - 0.008, d / 2 + 0.018, zc - 0.1), (hx + 0.008, d / 2 + 0.035, zc + 0.1), handle_slot)


@dataclasses.dataclass(frozen=True)
class WardrobeParams(CaseParams):
    category: ClassVar[str] = "wardrobe"
    FRONT: ClassVar[float] = 0.035
    body: Material
    doors: Material
    handles: Material

    def draw(self) -> Drawing:
        w, d, h = self.width, self.depth, self.height
        b = self.carcass(0.0)
        _doors(b, w, d, 0.08, h - 0.02, max(2, round(w / 0.5)), 1, 2)
        return Drawing(b, [self.body, self.doors, self.handles])

    def support_areas(self) -> tuple[Surface, ...]:
        return (_top("storage_top", self.width, self.depth, self.height),)  # boxes up on top


def sample_wardrobe(rng, style: Style) -> WardrobeParams:
    return WardrobeParams(width=_u(rng, 0.9, 2.0), depth=_u(rng, 0.55, 0.62), height=_u(rng, 1.9, 2.25),
                          body=style.wood, doors=style.wood if _chance(rng, 0.5) else pal.paint(rng),
                          handles=style.metal)


# -- storage ----------------------------------------------------------------------------------

BOOK_COLOURS = 5


@dataclasses.dataclass(frozen=True)
class BookshelfParams(CaseParams):
    """Shelves filled with books: ``books`` rows (shelf, x, width, height, depth, colour)."""

    category: ClassVar[str] = "bookshelf"
    books: tuple[tuple[int, float, float, float, float, int], ...]
    wood: Material
    covers: tuple[Material, ...]  # BOOK_COLOURS of them

    THICKNESS: ClassVar[float] = 0.02

    @property
    def shelves(self) -> int:
        return max(3, int(self.height / 0.36))

    def support_areas(self) -> tuple[Surface, ...]:
        # Every shelf without its own books, with the height up to the next board; the top of
        # a low bookshelf.
        w, d, h, t = self.width, self.depth, self.height, self.THICKNESS
        gap = h / self.shelves
        full = {b[0] for b in self.books}
        out = [Surface("shelf", -w / 2 + t + 0.005, -d / 2 + 0.012, w / 2 - t - 0.005, d / 2 - 0.005,
                       k * gap + t, min((k + 1) * gap, h - t) - (k * gap + t))
               for k in range(self.shelves) if k not in full]
        if h <= 1.5:
            out.append(_top("storage_top", w, d, h))
        return tuple(out)

    def draw(self) -> Drawing:
        w, d, h, t = self.width, self.depth, self.height, self.THICKNESS
        b = MeshBuilder()
        b.box((-w / 2, -d / 2, 0), (-w / 2 + t, d / 2, h), 0)
        b.box((w / 2 - t, -d / 2, 0), (w / 2, d / 2, h), 0)
        b.box((-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.01, h), 0)
        gap = h / self.shelves
        for k in range(self.shelves + 1):
            z = min(k * gap, h - t)
            b.box((-w / 2 + t, -d / 2, z), (w / 2 - t, d / 2, z + t), 0)
        for shelf, x, bw, bh, bd, colour in self.books:
            z = shelf * gap + t
            b.box((x, d / 2 - 0.005 - bd, z), (x + bw, d / 2 - 0.005, z + bh), 1 + colour)
        return Drawing(b, [self.wood, *self.covers])


def sample_bookshelf(rng, style: Style, fill: float = 1.0) -> BookshelfParams:
    """A bookshelf whose shelves are each filled with books of its own with probability
    ``fill``; the others are left empty for the clutter (its :meth:`~BookshelfParams.supports`)."""
    w, d, h = _u(rng, 0.6, 1.6), _u(rng, 0.28, 0.38), _u(rng, 1.2, 2.1)
    t = BookshelfParams.THICKNESS
    shelves = max(3, int(h / 0.36))
    gap = h / shelves
    books = []
    for k in range(shelves):
        if fill < 1.0 and rng.random() >= fill:
            continue
        x = -w / 2 + t + 0.01
        end = w / 2 - t - 0.01
        while x < end - 0.03:
            if rng.random() < 0.12:  # a gap on the shelf
                x += _u(rng, 0.05, 0.2)
                continue
            bw = _u(rng, 0.018, 0.05)
            if x + bw > end:
                break
            bh = min(_u(rng, 0.6, 0.92) * (gap - t), gap - t - 0.01)
            bd = _u(rng, 0.6, 0.9) * (d - 0.02)
            books.append((k, x, bw, bh, bd, int(rng.integers(BOOK_COLOURS))))
            x += bw + 0.001
    covers = tuple(pal.fabric(rng, "plain") if rng.random() < 0.5 else pal.plastic(rng, glossy=False)
                   for _ in range(BOOK_COLOURS))
    return BookshelfParams(width=w, depth=d, height=h, books=tuple(books), wood=style.wood, covers=covers)


@dataclasses.dataclass(frozen=True)
class CabinetParams(TopCaseParams):
    """A cabinet / sideboard with doors or drawers, standing on legs or (almost) on the floor."""

    category: ClassVar[str] = "cabinet"
    FRONT: ClassVar[float] = 0.035
    leg: float
    drawers: bool
    body: Material
    fronts: Material
    handles: Material

    def has_legs(self) -> bool:
        return self.leg > 0.03

    def bottom(self) -> float:
        return 0.0 if self.has_legs() else self.leg

    def draw(self) -> Drawing:
        w, d, h, leg = self.width, self.depth, self.height, self.leg
        b = self.carcass(leg, 0.05 if self.has_legs() else None, 2)
        _doors(b, w, d, leg, h - 0.02, max(2, round(w / 0.45)), 1, 2, drawers=self.drawers)
        return Drawing(b, [self.body, self.fronts, self.handles])


def sample_cabinet(rng, style: Style) -> CabinetParams:
    return CabinetParams(width=_u(rng, 0.8, 1.8), depth=_u(rng, 0.4, 0.5), height=_u(rng, 0.65, 0.9),
                         leg=_u(rng, 0.0, 0.15), drawers=_chance(rng, 0.4), body=style.wood,
                         fronts=style.wood2 if _chance(rng, 0.5) else style.wood, handles=style.metal)


# -- kitchen ----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class KitchenCounterParams(PieceParams):
    """A run of base units under a worktop: one may hold the oven and cooktop, another the sink;
    the others doors or drawers, some small appliances on top; optional wall cabinets."""

    category: ClassVar[str] = "kitchen_counter"
    length: float
    depth: float
    height: float
    oven_unit: int  # -1: none
    sink_unit: int  # -1: none
    drawer_units: tuple[int, ...]
    appliances: tuple[tuple[int, bool], ...]  # (unit, microwave, else a kettle)
    uppers: bool
    upper_z0: float
    upper_depth: float
    carcass: Material
    fronts: Material
    handles: Material
    worktop: Material
    appliance_metal: Material
    black: Material
    basin: Material

    PLINTH: ClassVar[float] = 0.1

    @property
    def units(self) -> int:
        return max(1, round(self.length / 0.6))

    @property
    def upper_z1(self) -> float:
        return min(self.height + 1.3, 2.3)

    def surface(self) -> float:
        return self.height

    def support_areas(self) -> tuple[Surface, ...]:
        # The worktop less the hob's and the sink's units (with the tap) and the small
        # appliances' footprints; under wall cabinets, up to them.
        length, d = self.length, self.depth
        uw = length / self.units
        keepout = [(-length / 2 + i * uw, -d / 2, -length / 2 + (i + 1) * uw, d / 2)
                   for i in sorted({self.oven_unit, self.sink_unit}) if i >= 0]
        for unit, microwave in self.appliances:
            x0 = -length / 2 + unit * uw + uw / 2
            if microwave:
                mw = min(0.48, uw - 0.04)
                keepout.append((x0 - mw / 2 - 0.01, -d / 2, x0 + mw / 2 + 0.01, -d / 2 + 0.41))
            else:
                keepout.append((x0 - 0.1, -d / 2 + 0.1, x0 + 0.13, -d / 2 + 0.3))
        keepout = tuple(keepout)
        clear = self.upper_z0 - self.height - 0.03 if self.uppers else CLEAR_TOP
        return (Surface("counter", -length / 2 + 0.02, -d / 2 + 0.02, length / 2 - 0.02, d / 2 - 0.03,
                        self.height, clear, keepout),)

    def _tap(self, b: MeshBuilder | Extent, x0: float, uw: float) -> None:
        d, h = self.depth, self.height
        xc = x0 + uw / 2
        b.cylinder((xc, -d / 2 + 0.05, h), 0.02, 0.28, 2, 10)
        b.rod((xc, -d / 2 + 0.05, h + 0.28), (xc, -d / 2 + 0.25, h + 0.24), 0.012, 2, 8)

    def extent(self):
        length, d, h = self.length, self.depth, self.height
        uw = length / self.units
        front = d / 2 + (0.03 if self.oven_unit >= 0 else 0.015)
        cooktop = 0.008 if self.oven_unit >= 0 else 0.0
        e = Extent().box((-length / 2, -d / 2, 0.0), (length / 2, front, h + cooktop))
        if self.sink_unit >= 0:
            self._tap(e, -length / 2 + self.sink_unit * uw, uw)
        for unit, microwave in self.appliances:
            x0 = -length / 2 + unit * uw + uw / 2
            e.points([x0, 0.0, h + (0.28 if microwave else 0.2)])
        if self.uppers:
            e.points([0.0, 0.0, max(self.upper_z1, _handle_height(self.upper_z0, self.upper_z1) + 0.1)])
        return e.bounds()

    def draw(self) -> Drawing:
        length, d, h, plinth = self.length, self.depth, self.height, self.PLINTH
        b = MeshBuilder()
        b.box((-length / 2, -d / 2, 0), (length / 2, d / 2 - 0.06, plinth), 0)
        b.box((-length / 2, -d / 2, plinth), (length / 2, d / 2 - 0.02, h - 0.04), 0)
        b.box((-length / 2, -d / 2, h - 0.04), (length / 2, d / 2, h), 3)
        units = self.units
        uw = length / units
        for i in range(units):
            x0 = -length / 2 + i * uw
            sub = MeshBuilder()
            if i == self.oven_unit:
                sub.box((x0 + 0.01, d / 2 - 0.02, plinth + 0.12), (x0 + uw - 0.01, d / 2, h - 0.2), 4)
                sub.box((x0 + 0.06, d / 2, plinth + 0.2), (x0 + uw - 0.06, d / 2 + 0.005, h - 0.3), 5)
                sub.box((x0 + 0.08, d / 2 + 0.005, h - 0.27), (x0 + uw - 0.08, d / 2 + 0.03, h - 0.25), 2)
                # Cooktop: black glass with four burner rings.
                sub.box((x0 + 0.04, -d / 2 + 0.06, h), (x0 + uw - 0.04, d / 2 - 0.06, h + 0.006), 5)
                for bx in (0.3, 0.7):
                    for by in (0.3, 0.7):
                        sub.cylinder((x0 + bx * uw, -d / 2 + by * d, h + 0.006), 0.08 if bx < 0.5 else 0.06,
                                     0.002, 2, 16)
            else:
                if i in self.drawer_units:
                    for k in range(3):
                        z0 = plinth + k * (h - 0.04 - plinth) / 3
                        _doors(sub, uw, d - 0.02, z0, z0 + (h - 0.04 - plinth) / 3, 1, 1, 2, drawers=True)
                else:
                    _doors(sub, uw, d - 0.02, plinth, h - 0.04, 1 if uw < 0.5 else 2, 1, 2)
                v, f, s = sub.arrays()
                sub = MeshBuilder()
                sub.add(v + [x0 + uw / 2, -0.01, 0], f, s)
            if i == self.sink_unit:
                sx0 = x0 + 0.08
                sx1 = x0 + uw - 0.08
                y0, y1 = -d / 2 + 0.1, d / 2 - 0.08
                # A basin rim standing proud of the worktop and a tap.
                sub.box((sx0, y0, h), (sx1, y0 + 0.02, h + 0.01), 2)
                sub.box((sx0, y1 - 0.02, h), (sx1, y1, h + 0.01), 2)
                sub.box((sx0, y0, h), (sx0 + 0.02, y1, h + 0.01), 2)
                sub.box((sx1 - 0.02, y0, h), (sx1, y1, h + 0.01), 2)
                sub.box((sx0 + 0.02, y0 + 0.02, h + 0.001), (sx1 - 0.02, y1 - 0.02, h + 0.004), 6)
                self._tap(sub, x0, uw)
            b.extend(sub)
        # Small appliances on the worktop, on units without sink or hob.
        for i, microwave in self.appliances:
            x0 = -length / 2 + i * uw + uw / 2
            if microwave:
                mw, md, mh = min(0.48, uw - 0.04), 0.36, 0.28
                b.box((x0 - mw / 2, -d / 2 + 0.04, h), (x0 + mw / 2, -d / 2 + 0.04 + md, h + mh), 5)
                b.box((x0 - mw / 2 + 0.03, -d / 2 + 0.04 + md, h + 0.04),
                      (x0 + mw / 2 - 0.12, -d / 2 + 0.045 + md, h + mh - 0.04), 2)
            else:  # kettle
                b.frustum((x0, -d / 2 + 0.2, h), 0.09, 0.065, 0.2, 2, 16)
                b.rod((x0 + 0.07, -d / 2 + 0.2, h + 0.05), (x0 + 0.11, -d / 2 + 0.2, h + 0.17), 0.012, 5, 6)
        if self.uppers:
            z0, z1, ud = self.upper_z0, self.upper_z1, self.upper_depth
            b.box((-length / 2, -d / 2, z0), (length / 2, -d / 2 + ud, z1), 0)
            sub = MeshBuilder()
            _doors(sub, length, ud, z0, z1, max(1, round(length / 0.5)), 1, 2)
            v, f, s_ = sub.arrays()
            # _doors puts the fronts on a body centred at y = 0; move them to the uppers' front.
            b.add(v + [0.0, -d / 2 + ud / 2, 0.0], f, s_)
        return Drawing(b, [self.carcass, self.fronts, self.handles, self.worktop, self.appliance_metal,
                           self.black, self.basin])


def sample_kitchen_counter(rng, style: Style, length: float, sink: bool, cooktop: bool, uppers: bool,
                           counter: Material) -> KitchenCounterParams:
    d, h = _u(rng, 0.6, 0.65), _u(rng, 0.88, 0.92)
    units = max(1, round(length / 0.6))
    oven_unit = int(rng.integers(units)) if cooktop else -1
    sink_unit = (oven_unit + 1 + int(rng.integers(max(units - 1, 1)))) % units if sink and units > 1 else -1
    drawer_units = tuple(i for i in range(units) if i != oven_unit and rng.random() < 0.35)
    free_units = [i for i in range(units) if i not in (oven_unit, sink_unit)]
    rng.shuffle(free_units)
    uw = length / units
    appliances = tuple((i, bool(rng.random() < 0.5 and uw >= 0.5)) for i in free_units[:int(rng.integers(0, 3))])
    upper_z0, upper_depth = (h + _u(rng, 0.5, 0.6), _u(rng, 0.32, 0.36)) if uppers else (0.0, 0.0)
    return KitchenCounterParams(
        length=length, depth=d, height=h, oven_unit=oven_unit, sink_unit=sink_unit,
        drawer_units=drawer_units, appliances=appliances, uppers=uppers, upper_z0=upper_z0,
        upper_depth=upper_depth, carcass=pal.paint(rng),
        fronts=pal.paint(rng, accent=True) if _chance(rng, 0.5) else style.wood,
        handles=pal.metal(rng, ("steel", "chrome", "black", "brass")), worktop=counter,
        appliance_metal=pal.metal(rng, ("steel", "black")), black=pal.plastic(rng, (0.01, 0.01, 0.012)),
        basin=pal.metal(rng, ("steel", "chrome")))


@dataclasses.dataclass(frozen=True)
class FridgeParams(PieceParams):
    category: ClassVar[str] = "fridge"
    width: float
    depth: float
    height: float
    split: float  # height of the freezer/fridge door split
    body: Material
    handles: Material

    def extent(self):
        return _box_extent((-self.width / 2, -self.depth / 2, 0.01),
                           (self.width / 2, self.depth / 2 + 0.06, self.height))

    def draw(self) -> Drawing:
        w, d, h, split = self.width, self.depth, self.height, self.split
        b = MeshBuilder()
        b.cushion((-w / 2, -d / 2, 0.01), (w / 2, d / 2, h), 0.015, 0)
        b.box((-w / 2 + 0.005, d / 2, 0.05), (w / 2 - 0.005, d / 2 + 0.03, split - 0.005), 0)
        b.box((-w / 2 + 0.005, d / 2, split + 0.005), (w / 2 - 0.005, d / 2 + 0.03, h - 0.01), 0)
        hx = w / 2 - 0.06
        b.box((hx - 0.012, d / 2 + 0.03, split - 0.45), (hx + 0.012, d / 2 + 0.06, split - 0.1), 1)
        b.box((hx - 0.012, d / 2 + 0.03, split + 0.1), (hx + 0.012, d / 2 + 0.06, split + 0.4), 1)
        return Drawing(b, [self.body, self.handles])


def sample_fridge(rng, style: Style) -> FridgeParams:
    w, d, h = _u(rng, 0.6, 0.75), _u(rng, 0.62, 0.7), _u(rng, 1.75, 2.0)
    return FridgeParams(
        width=w, depth=d, height=h, split=h * _u(rng, 0.55, 0.68),
        body=pal.metal(rng, ("steel", "white", "black")) if _chance(rng, 0.6)
        else pal.plastic(rng, (0.8, 0.8, 0.8)), handles=pal.metal(rng, ("steel", "chrome")))


# -- living -----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class TvStandParams(TopCaseParams):
    category: ClassVar[str] = "tv_stand"
    FRONT: ClassVar[float] = 0.035
    drawers: bool
    body: Material
    fronts: Material
    metal: Material

    def draw(self) -> Drawing:
        w, d, h = self.width, self.depth, self.height
        b = self.carcass(0.06, 0.05, 2)
        _doors(b, w, d, 0.06, h - 0.02, max(2, round(w / 0.5)), 1, 2, drawers=self.drawers)
        return Drawing(b, [self.body, self.fronts, self.metal])


def sample_tv_stand(rng, style: Style) -> TvStandParams:
    return TvStandParams(width=_u(rng, 1.2, 2.0), depth=_u(rng, 0.35, 0.45), height=_u(rng, 0.4, 0.55),
                         drawers=_chance(rng, 0.5), body=style.wood, fronts=style.wood2, metal=style.metal)


@dataclasses.dataclass(frozen=True)
class TvParams(PieceParams):
    category: ClassVar[str] = "tv"
    screen_w: float
    body: Material
    screen: Material

    def extent(self):
        sw = self.screen_w
        return _box_extent((-max(sw / 2, 0.18), -0.1, 0.0), (max(sw / 2, 0.18), 0.06, 0.08 + sw * 9 / 16))

    def draw(self) -> Drawing:
        sw = self.screen_w
        sh = sw * 9 / 16
        b = MeshBuilder()
        b.box((-sw / 2, -0.03, 0.08), (sw / 2, 0.0, 0.08 + sh), 0)
        b.box((-sw / 2 + 0.01, 0.0, 0.09), (sw / 2 - 0.01, 0.003, 0.07 + sh), 1)
        b.box((-0.04, -0.04, 0.0), (0.04, -0.02, 0.1), 0)
        b.box((-0.18, -0.1, 0.0), (0.18, 0.06, 0.012), 0)
        return Drawing(b, [self.body, self.screen])


def sample_tv(rng, max_width: float) -> TvParams:
    return TvParams(screen_w=min(_u(rng, 0.9, 1.45), max_width),
                    body=pal.plastic(rng, (0.015, 0.015, 0.015)), screen=pal.screen(rng, _chance(rng, 0.4)))


LAMP_COLOUR_K = 2700.0


@dataclasses.dataclass(frozen=True)
class FloorLampParams(PieceParams):
    category: ClassVar[str] = "lamp"
    height: float
    shade_r0: float
    shade_r1: float
    shade_h: float
    base_r: float
    glow: float  # emission strength of the shade
    power: float  # watts of the bulb
    metal: Material

    def extent(self):
        h, sh = self.height, self.shade_h
        return Extent().cylinder((0, 0, 0), self.base_r, 0.025, segments=20) \
            .frustum((0, 0, h - sh), self.shade_r0, self.shade_r1, sh, segments=20).bounds()

    def draw(self) -> Drawing:
        h, sh = self.height, self.shade_h
        b = MeshBuilder()
        b.cylinder((0, 0, 0), self.base_r, 0.025, 0, 20)
        b.cylinder((0, 0, 0.025), 0.012, h - sh * 0.6, 0, 8)
        b.frustum((0, 0, h - sh), self.shade_r0, self.shade_r1, sh, 1, 20)
        shade = pal.emission(np.array(pal.kelvin_to_rgb(LAMP_COLOUR_K)) * 0.9, self.glow)
        return Drawing(b, [self.metal, shade], lights=[LocalLight(0, 0, h - sh * 0.5, self.power, 0.05)])


def sample_floor_lamp(rng, style: Style, lamp_power: float) -> FloorLampParams:
    return FloorLampParams(height=_u(rng, 1.4, 1.75), shade_r0=_u(rng, 0.16, 0.24), shade_r1=_u(rng, 0.1, 0.18),
                           shade_h=_u(rng, 0.22, 0.32), base_r=_u(rng, 0.13, 0.18), glow=_u(rng, 0.8, 2.0),
                           power=lamp_power, metal=style.metal)


@dataclasses.dataclass(frozen=True)
class TableLampParams(PieceParams):
    category: ClassVar[str] = "lamp"
    height: float
    shade_r0: float
    shade_r1: float
    shade_h: float
    round_foot: bool  # an ellipsoid foot, else a disc
    glow: float
    power: float  # watts of the bulb
    base: Material

    def _foot(self, b: MeshBuilder | Extent) -> None:
        z = (self.height - self.shade_h) * 0.45
        if self.round_foot:
            b.ellipsoid((0, 0, z), (0.07, 0.07, z), 0)
        else:
            b.cylinder((0, 0, 0), 0.06, 0.02, 0, 16)

    def extent(self):
        h, sh = self.height, self.shade_h
        e = Extent().frustum((0, 0, h - sh), self.shade_r0, self.shade_r1, sh, segments=20)
        self._foot(e)
        return e.bounds()

    def draw(self) -> Drawing:
        h, sh = self.height, self.shade_h
        b = MeshBuilder()
        self._foot(b)
        b.cylinder((0, 0, 0.02), 0.01, h - sh * 0.6, 0, 8)
        b.frustum((0, 0, h - sh), self.shade_r0, self.shade_r1, sh, 1, 20)
        shade = pal.emission(np.array(pal.kelvin_to_rgb(LAMP_COLOUR_K)) * 0.9, self.glow)
        return Drawing(b, [self.base, shade], lights=[LocalLight(0, 0, h - sh * 0.5, self.power * 0.5, 0.03)])


def sample_table_lamp(rng, style: Style, lamp_power: float) -> TableLampParams:
    return TableLampParams(height=_u(rng, 0.35, 0.55), shade_r0=_u(rng, 0.1, 0.16), shade_r1=_u(rng, 0.07, 0.12),
                           shade_h=_u(rng, 0.14, 0.2), round_foot=_chance(rng, 0.5), glow=_u(rng, 0.8, 2.0),
                           power=lamp_power, base=pal.ceramic(rng) if _chance(rng, 0.5) else style.metal)


# -- dressing furniture (placed with the clutter) ---------------------------------------------

@dataclasses.dataclass(frozen=True)
class SideTableParams(PieceParams):
    """A small table beside a sofa, armchair or bed: a round or square top on legs or on a
    central stem, sometimes with a lower shelf."""

    category: ClassVar[str] = "side_table"
    width: float
    height: float
    round_top: bool
    shelf: bool
    top_material: Material
    base: Material

    def extent(self):
        w = self.width
        return _box_extent((-w / 2, -w / 2, 0.0), (w / 2, w / 2, self.height))

    def surface(self) -> float:
        return self.height

    def support_areas(self) -> tuple[Surface, ...]:
        side = self.width * (0.68 if self.round_top else 1.0)
        out = [_top("table", side, side, self.height, 0.0 if self.round_top else 0.02)]
        if self.shelf and not self.round_top:
            w = self.width
            out.append(Surface("shelf", -w / 2 + 0.06, -w / 2 + 0.06, w / 2 - 0.06, w / 2 - 0.06, 0.14,
                               self.height - 0.03 - 0.14))
        return tuple(out)

    def draw(self) -> Drawing:
        w, h = self.width, self.height
        b = MeshBuilder()
        if self.round_top:
            b.cylinder((0, 0, h - 0.025), w / 2, 0.025, 0, 24)
            b.cylinder((0, 0, 0.02), 0.02, h - 0.045, 1, 10)
            b.cylinder((0, 0, 0), w * 0.3, 0.02, 1, 20)
        else:
            b.box((-w / 2, -w / 2, h - 0.025), (w / 2, w / 2, h), 0)
            _legs(b, w, w, h - 0.025, 0.03, 0.014, 1, True)
            if self.shelf:
                b.box((-w / 2 + 0.04, -w / 2 + 0.04, 0.12), (w / 2 - 0.04, w / 2 - 0.04, 0.14), 0)
        return Drawing(b, [self.top_material, self.base])


def sample_side_table(rng, style: Style) -> SideTableParams:
    round_top = _chance(rng, 0.45)
    return SideTableParams(width=_u(rng, 0.4, 0.55), height=_u(rng, 0.45, 0.62), round_top=round_top,
                           shelf=_chance(rng, 0.5), top_material=style.wood if _chance(rng, 0.6) else pal.marble(rng),
                           base=style.metal if _chance(rng, 0.5) else style.wood)


@dataclasses.dataclass(frozen=True)
class WallShelfParams(PieceParams):
    """Open shelves on a wall: ``tiers`` boards ``spacing`` apart between two side boards (or a
    single floating board), back at local -y against the wall."""

    category: ClassVar[str] = "wall_shelf"
    width: float
    depth: float
    tiers: int
    spacing: float
    wood: Material

    THICKNESS: ClassVar[float] = 0.022
    SIDE: ClassVar[float] = 0.016

    @property
    def height(self) -> float:
        return (self.tiers - 1) * self.spacing + self.THICKNESS

    def extent(self):
        w, d = self.width, self.depth
        return _box_extent((-w / 2, -d / 2, 0.0), (w / 2, d / 2, self.height))

    def support_areas(self) -> tuple[Surface, ...]:
        w, d, t = self.width, self.depth, self.THICKNESS
        x = w / 2 - (self.SIDE if self.tiers > 1 else 0.0) - 0.005
        out = []
        for k in range(self.tiers):
            top = k == self.tiers - 1
            clear = 0.3 if top else self.spacing - t
            out.append(Surface("shelf", -x, -d / 2 + 0.005, x, d / 2 - 0.005, k * self.spacing + t, clear))
        return tuple(out)

    def draw(self) -> Drawing:
        w, d, t, side = self.width, self.depth, self.THICKNESS, self.SIDE
        b = MeshBuilder()
        inner = w / 2 - (side if self.tiers > 1 else 0.0)
        for k in range(self.tiers):
            z = k * self.spacing
            b.box((-inner, -d / 2, z), (inner, d / 2, z + t), 0)
        if self.tiers > 1:
            for sx in (-1, 1):
                b.box((sx * w / 2 - (side if sx > 0 else 0.0), -d / 2, 0.0),
                      (sx * w / 2 + (side if sx < 0 else 0.0), d / 2, self.height), 0)
        return Drawing(b, [self.wood])


def sample_wall_shelf(rng, style: Style, max_height: float) -> WallShelfParams:
    spacing = _u(rng, 0.28, 0.38)
    tiers = int(np.clip(rng.integers(1, 4), 1, max(1, int((max_height - 0.022) / spacing) + 1)))
    return WallShelfParams(width=_u(rng, 0.6, 1.3), depth=_u(rng, 0.2, 0.26), tiers=tiers, spacing=spacing,
                           wood=style.wood if _chance(rng, 0.6) else style.wood2)


# -- decor ------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class PlantParams(PieceParams):
    """A pot with soil, an optional stem and ``leaves`` rows (angle, tilt, height fraction)."""

    category: ClassVar[str] = "plant"
    big: bool
    pot_r: float
    pot_h: float
    leaf_len: float
    stem_h: float  # may be negative where the height limit leaves no room for a stem
    leaves: tuple[tuple[float, float, float], ...]
    pot: Material
    soil: Material
    foliage: Material
    stem: Material

    def _leaf_frames(self):
        ph, stem = self.pot_h, max(self.stem_h, 0.0)
        for a, tilt, frac in self.leaves:
            rot = rotation_z(a) @ rotation_x(-tilt)
            centre = np.array([0, 0, ph + stem * frac]) + rot @ np.array([0, self.leaf_len / 2, 0])
            yield centre, rot

    def _leaf_radii(self) -> tuple[float, float, float]:
        return (self.leaf_len * 0.18, self.leaf_len / 2, 0.008)

    def extent(self):
        e = Extent().frustum((0, 0, 0), self.pot_r * 0.75, self.pot_r, self.pot_h, segments=18)
        if self.big:
            e.cylinder((0, 0, self.pot_h), 0.012, max(self.stem_h, 0.02), segments=6)
        for centre, rot in self._leaf_frames():
            e.ellipsoid(centre, self._leaf_radii(), rotation=rot)
        return e.bounds()

    def draw(self) -> Drawing:
        pr, ph = self.pot_r, self.pot_h
        b = MeshBuilder()
        b.frustum((0, 0, 0), pr * 0.75, pr, ph, 0, 18)
        b.cylinder((0, 0, ph - 0.03), pr * 0.95, 0.025, 1, 18)
        if self.big:
            b.cylinder((0, 0, ph), 0.012, max(self.stem_h, 0.02), 3, 6)
        for centre, rot in self._leaf_frames():
            b.ellipsoid(centre, self._leaf_radii(), 2, rot, subdivisions=1)
        return Drawing(b, [self.pot, self.soil, self.foliage, self.stem])


def sample_plant(rng, max_height: float = 1.6) -> PlantParams:
    big = _chance(rng, 0.6)
    pr = _u(rng, 0.14, 0.24) if big else _u(rng, 0.08, 0.13)
    ph = pr * _u(rng, 1.0, 1.8)
    leaf_len = _u(rng, 0.25, 0.5) if big else _u(rng, 0.1, 0.2)
    stem_h = min(_u(rng, 0.2, 0.8) if big else _u(rng, 0.02, 0.1), max_height - ph - leaf_len)
    n = int(rng.integers(7, 14))
    leaves = tuple((float(2 * np.pi * k / n + rng.uniform(-0.3, 0.3)), float(rng.uniform(0.4, 1.1)),
                    float(rng.uniform(0.5, 1.0))) for k in range(n))
    return PlantParams(big=big, pot_r=pr, pot_h=ph, leaf_len=leaf_len, stem_h=stem_h, leaves=leaves,
                       pot=pal.ceramic(rng), soil=pal.soil(rng), foliage=pal.foliage(rng), stem=pal.wood(rng))


@dataclasses.dataclass(frozen=True)
class RugParams(PieceParams):
    category: ClassVar[str] = "rug"
    collides: ClassVar[bool] = False
    width: float
    depth: float
    material: Material

    THICKNESS: ClassVar[float] = 0.012

    def extent(self):
        return _box_extent((-self.width / 2, -self.depth / 2, 0.0), (self.width / 2, self.depth / 2, self.THICKNESS))

    def draw(self) -> Drawing:
        b = MeshBuilder()
        b.cushion((-self.width / 2, -self.depth / 2, 0.0), (self.width / 2, self.depth / 2, self.THICKNESS),
                  self.THICKNESS / 3, 0)
        return Drawing(b, [self.material])


def sample_rug(rng, w: float, d: float) -> RugParams:
    mat = pal.carpet(rng) if rng.random() < 0.4 else \
        pal.fabric(rng, str(rng.choice(["stripes", "checks", "noise", "herringbone"])))
    return RugParams(width=w, depth=d, material=mat)


@dataclasses.dataclass(frozen=True)
class YogaMatParams(RugParams):
    THICKNESS: ClassVar[float] = 0.006


def sample_yoga_mat(rng) -> YogaMatParams:
    w, length = _u(rng, 0.6, 0.7), _u(rng, 1.75, 1.9)
    return YogaMatParams(width=w, depth=length, material=pal.plastic(rng, glossy=False))


@dataclasses.dataclass(frozen=True)
class FramedPanelParams(PieceParams):
    """A flat wall piece: a ``width`` x ``height`` frame ``BACK`` deep against the wall and a face
    (artwork, mirror glass) ``frame_w`` inside its edge, standing ``FACE`` proud of it."""

    collides: ClassVar[bool] = False
    BACK: ClassVar[float] = 0.015
    FACE: ClassVar[float] = 0.002
    width: float
    height: float
    frame_w: float
    frame: Material
    face: Material

    def extent(self):
        return _box_extent((-self.width / 2, -self.BACK, 0.0), (self.width / 2, self.FACE, self.height))

    def draw(self) -> Drawing:
        w, hgt, f = self.width, self.height, self.frame_w
        b = MeshBuilder()
        b.box((-w / 2, -self.BACK, 0), (w / 2, 0.0, hgt), 0)
        b.box((-w / 2 + f, 0.0, f), (w / 2 - f, self.FACE, hgt - f), 1)
        return Drawing(b, [self.frame, self.face])


@dataclasses.dataclass(frozen=True)
class PictureParams(FramedPanelParams):
    category: ClassVar[str] = "picture"


def sample_picture(rng, max_w: float) -> PictureParams:
    w = min(_u(rng, 0.35, 1.1), max_w)
    return PictureParams(width=w, height=w * _u(rng, 0.6, 1.4), frame_w=_u(rng, 0.02, 0.05),
                         frame=pal.wood(rng) if _chance(rng, 0.5) else pal.metal(rng, ("black", "brass", "white")),
                         face=pal.artwork(rng))


@dataclasses.dataclass(frozen=True)
class MirrorParams(FramedPanelParams):
    category: ClassVar[str] = "mirror"
    BACK: ClassVar[float] = 0.01
    FACE: ClassVar[float] = 0.003


def sample_mirror(rng, max_w: float) -> MirrorParams:
    return MirrorParams(width=min(_u(rng, 0.8, 2.0), max_w), height=_u(rng, 1.4, 1.9), frame_w=0.01,
                        frame=pal.metal(rng, ("black", "steel")),
                        face=dataclasses.replace(pal.metal(rng, ("chrome",)), roughness=0.02))


@dataclasses.dataclass(frozen=True)
class CurtainParams(PieceParams):
    """A pleated panel: a sine-profiled sheet with thickness, hanging from a rod."""

    category: ClassVar[str] = "curtain"
    collides: ClassVar[bool] = False
    width: float
    height: float
    amplitude: float
    fabric: Material

    THICKNESS: ClassVar[float] = 0.006

    def _profile(self) -> tuple[np.ndarray, np.ndarray, int]:
        folds = max(3, int(self.width / 0.12))
        n = folds * 6
        x = np.linspace(-self.width / 2, self.width / 2, n + 1)
        y = self.amplitude * np.sin(np.linspace(0, 2 * np.pi * folds, n + 1)) + self.amplitude + self.THICKNESS
        return x, y, n

    def extent(self):
        x, y, _ = self._profile()
        t = self.THICKNESS
        return _box_extent((x.min(), (y - t).min(), 0.01), (x.max(), (y + t).max(), self.height))

    def draw(self) -> Drawing:
        x, y, n = self._profile()
        t = self.THICKNESS
        prof = np.concatenate([np.stack([x, y + t], 1), np.stack([x[::-1], y[::-1] - t], 1)])
        m = len(prof)
        v = np.concatenate([np.c_[prof, np.full(m, 0.01)], np.c_[prof, np.full(m, self.height)]])
        i = np.arange(m)
        j = (i + 1) % m
        side = np.concatenate([np.stack([i, j, j + m], 1), np.stack([i, j + m, i + m], 1)])
        # Caps: the profile is a thin band, fan-free triangulation pairs front and back points.
        k = np.arange(n)
        front_a, front_b = k, k + 1
        back_a, back_b = 2 * n + 1 - k, 2 * n - k
        cap = np.concatenate([np.stack([front_a, back_a, front_b], 1), np.stack([front_b, back_a, back_b], 1)])
        faces = np.concatenate([side[:, ::-1], cap, cap[:, ::-1] + m])
        b = MeshBuilder()
        b.add(v, faces, 0)
        return Drawing(b, [self.fabric])


def sample_curtain(rng, width: float, height: float, fabric: Material) -> CurtainParams:
    return CurtainParams(width=width, height=height, amplitude=_u(rng, 0.025, 0.045), fabric=fabric)


CEILING_LIGHT_K = 3000.0


@dataclasses.dataclass(frozen=True)
class CeilingLightParams(PieceParams):
    """A pendant (canopy, cord, shade) or a flush disc, drawn hanging below z = 0."""

    category: ClassVar[str] = "ceiling_light"
    collides: ClassVar[bool] = False
    pendant: bool
    radius: float
    drop: float  # pendant only
    shade_h: float  # pendant only
    taper: float  # pendant only: top radius / bottom radius
    glow: float
    power: float
    metal: Material

    def extent(self):
        r = self.radius
        if self.pendant:
            e = Extent().cylinder((0, 0, -0.03), 0.06, 0.03, segments=12)
            return e.frustum((0, 0, -self.drop - self.shade_h * 0.6), r, r * self.taper, self.shade_h,
                             segments=24).bounds()
        return Extent().cylinder((0, 0, -0.06), r, 0.06, segments=28).bounds()

    def draw(self) -> Drawing:
        b = MeshBuilder()
        r = self.radius
        if self.pendant:
            drop, sh = self.drop, self.shade_h
            b.cylinder((0, 0, -0.03), 0.06, 0.03, 0, 12)
            b.cylinder((0, 0, -drop), 0.005, drop, 0, 6)
            b.frustum((0, 0, -drop - sh * 0.6), r, r * self.taper, sh, 1, 24)
            light = LocalLight(0, 0, -drop - sh * 0.5, self.power, 0.06)
        else:
            b.cylinder((0, 0, -0.06), r, 0.06, 1, 28)
            light = LocalLight(0, 0, -0.08, self.power, r * 0.8)
        glow = pal.emission(np.array(pal.kelvin_to_rgb(CEILING_LIGHT_K)) * 0.95, self.glow)
        return Drawing(b, [self.metal, glow], lights=[light])


def sample_ceiling_light(rng, pendant: bool, power: float) -> CeilingLightParams:
    drop, shade_h, taper = (_u(rng, 0.35, 0.7), _u(rng, 0.12, 0.25), _u(rng, 0.2, 0.5)) if pendant \
        else (0.0, 0.0, 1.0)
    return CeilingLightParams(pendant=pendant, radius=_u(rng, 0.15, 0.3), drop=drop, shade_h=shade_h,
                              taper=taper, glow=_u(rng, 1.5, 4.0), power=power,
                              metal=pal.metal(rng, ("white", "black", "brass")))


# -- gym --------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class BenchParams(PieceParams):
    """A padded bench on a metal frame (a weight bench, or in a hall a plain bench)."""

    category: ClassVar[str] = "bench"
    width: float
    length: float
    height: float
    frame: Material
    cushion: Material

    FOOT: ClassVar[float] = 0.25  # half-width of the feet

    def extent(self):
        half = max(self.FOOT, self.width / 2)
        return _box_extent((-half, -self.length / 2, 0.0), (half, self.length / 2, self.height))

    def draw(self) -> Drawing:
        w, length, h = self.width, self.length, self.height
        b = MeshBuilder()
        b.cushion((-w / 2, -length / 2, h - 0.07), (w / 2, length / 2, h), 0.02, 1)
        b.box((-0.03, -length / 2 + 0.1, 0.05), (0.03, length / 2 - 0.1, h - 0.07), 0)
        for sy in (-1, 1):
            y = sy * (length / 2 - 0.12)
            b.box((-self.FOOT, y - 0.03, 0), (self.FOOT, y + 0.03, 0.05), 0)
            b.box((-0.03, y - 0.03, 0.05), (0.03, y + 0.03, h - 0.07), 0)
        # Sitters sit across the pad, legs down one long side or the other (not astride: the
        # end frames are in the way of the feet).
        seats = [LocalSeat(0.0, 0.0, h, yaw, length - 0.35, w) for yaw in (-np.pi / 2, np.pi / 2)]
        return Drawing(b, [self.frame, self.cushion], seats)


def sample_weight_bench(rng, style: Style) -> BenchParams:
    return BenchParams(width=_u(rng, 0.28, 0.34), length=_u(rng, 1.1, 1.3), height=_u(rng, 0.42, 0.48),
                       frame=pal.metal(rng, ("black", "steel")), cushion=pal.leather(rng))


SEAT_PLACE_M = 0.55  # bench length per sitter


@dataclasses.dataclass(frozen=True)
class SeatBenchParams(PieceParams):
    """A bench to sit on side by side (along a hall's walls, at a bed's foot): a padded top
    along x on two end panels, sitters facing its front (+y), one place per
    :data:`SEAT_PLACE_M` of length."""

    category: ClassVar[str] = "bench"
    length: float
    depth: float
    height: float
    frame: Material
    cushion: Material

    def extent(self):
        return _box_extent((-self.length / 2, -self.depth / 2, 0.0),
                           (self.length / 2, self.depth / 2, self.height))

    def draw(self) -> Drawing:
        half, d, h = self.length / 2, self.depth, self.height
        b = MeshBuilder()
        b.cushion((-half, -d / 2, h - 0.06), (half, d / 2, h), 0.02, 1)
        for sx in (-1, 1):
            x = sx * (half - 0.05)
            b.box((x - 0.025, -d / 2 + 0.02, 0.0), (x + 0.025, d / 2 - 0.02, h - 0.06), 0)
        b.box((-half + 0.05, -0.02, 0.08), (half - 0.05, 0.02, 0.12), 0)  # the stretcher
        n = max(1, int(self.length // SEAT_PLACE_M))
        seats = [LocalSeat(-half + self.length * (k + 0.5) / n, 0.0, h, 0.0, self.length / n, d)
                 for k in range(n)]
        return Drawing(b, [self.frame, self.cushion], seats)


def sample_seat_bench(rng, style: Style, length: float | None = None) -> SeatBenchParams:
    return SeatBenchParams(length=_u(rng, 1.1, 1.7) if length is None else length,
                           depth=_u(rng, 0.36, 0.45), height=_u(rng, 0.43, 0.48), frame=style.wood,
                           cushion=style.fabric)


@dataclasses.dataclass(frozen=True)
class StoolParams(PieceParams):
    """A counter stool: a round padded seat on four splayed legs with a footrest ring; its
    sitter faces its front (+y), towards the counter it stands at."""

    category: ClassVar[str] = "stool"
    radius: float
    height: float
    frame: Material
    cushion: Material

    def extent(self):
        e = Extent()
        self._parts(e)
        return e.bounds()

    def _parts(self, b: MeshBuilder | Extent) -> None:
        r, h = self.radius, self.height
        b.cylinder((0.0, 0.0, h - 0.06), r, 0.06, 1, 20)
        foot = r + 0.03
        for k in range(4):
            a = np.pi / 4 + k * np.pi / 2
            b.rod((0.7 * r * np.cos(a), 0.7 * r * np.sin(a), h - 0.06),
                  (foot * np.cos(a), foot * np.sin(a), 0.0), 0.014, 0, 6)
        ring = 0.3
        rr = 0.7 * r + (foot - 0.7 * r) * (1 - ring / (h - 0.06))  # the legs' radius at the ring
        for k in range(4):
            a0, a1 = np.pi / 4 + k * np.pi / 2, np.pi / 4 + (k + 1) * np.pi / 2
            b.rod((rr * np.cos(a0), rr * np.sin(a0), ring), (rr * np.cos(a1), rr * np.sin(a1), ring),
                  0.01, 0, 6)

    def draw(self) -> Drawing:
        r, h = self.radius, self.height
        b = MeshBuilder()
        self._parts(b)
        return Drawing(b, [self.frame, self.cushion], [LocalSeat(0.0, 0.0, h, 0.0, 2 * r, 2 * r)])


def sample_stool(rng, style: Style) -> StoolParams:
    return StoolParams(radius=_u(rng, 0.17, 0.2), height=_u(rng, 0.6, 0.68),
                       frame=style.metal if _chance(rng, 0.6) else style.wood,
                       cushion=style.fabric2 if _chance(rng, 0.5) else pal.leather(rng))


@dataclasses.dataclass(frozen=True)
class DumbbellRackParams(PieceParams):
    category: ClassVar[str] = "dumbbell_rack"
    width: float
    height: float
    frame: Material
    bars: Material
    weights: Material

    DEPTH: ClassVar[float] = 0.45

    def extent(self):
        w, d = self.width, self.DEPTH
        return _box_extent((-w / 2 - 0.03, -d / 2, 0.0), (w / 2 + 0.03, d / 2, self.height))

    def draw(self) -> Drawing:
        w, d, h = self.width, self.DEPTH, self.height
        b = MeshBuilder()
        for sx in (-1, 1):
            b.box((sx * w / 2 - 0.03, -d / 2, 0), (sx * w / 2 + 0.03, d / 2, h), 0)
        for k, z in enumerate((0.35 * h, 0.75 * h)):
            y = -0.08 + 0.16 * k
            b.box((-w / 2, y - 0.08, z - 0.03), (w / 2, y + 0.08, z), 0)
            n = int(w / 0.2)
            for i in range(n):
                x = -w / 2 + 0.1 + i * (w - 0.2) / max(n - 1, 1)
                r = 0.04 + 0.012 * (i % 3) + 0.02 * (1 - k)
                b.rod((x - 0.005, y - 0.12, z + r), (x - 0.005, y + 0.12, z + r), 0.015, 1, 8)
                for sy in (-1, 1):
                    b.rod((x - 0.005, y + sy * 0.12, z + r), (x - 0.005, y + sy * 0.07, z + r), r, 2, 10)
        return Drawing(b, [self.frame, self.bars, self.weights])


def sample_dumbbell_rack(rng) -> DumbbellRackParams:
    return DumbbellRackParams(width=_u(rng, 1.0, 1.6), height=_u(rng, 0.7, 0.85),
                              frame=pal.metal(rng, ("black", "steel")), bars=pal.metal(rng, ("chrome",)),
                              weights=pal.plastic(rng, (0.02, 0.02, 0.02), glossy=False))


@dataclasses.dataclass(frozen=True)
class TreadmillParams(PieceParams):
    category: ClassVar[str] = "treadmill"
    width: float
    length: float
    body: Material
    belt: Material

    HEIGHT: ClassVar[float] = 1.32

    def extent(self):
        return _box_extent((-self.width / 2, -self.length / 2, 0.0), (self.width / 2, self.length / 2, self.HEIGHT))

    def draw(self) -> Drawing:
        w, length = self.width, self.length
        b = MeshBuilder()
        b.box((-w / 2, -length / 2, 0), (w / 2, length / 2, 0.18), 0)
        b.box((-w / 2 + 0.08, -length / 2 + 0.1, 0.18), (w / 2 - 0.08, length / 2 - 0.2, 0.19), 1)
        # Uprights and console at the back end (local -y is the wall side; the user faces -y).
        for sx in (-1, 1):
            b.rod((sx * (w / 2 - 0.04), -length / 2 + 0.3, 0.18), (sx * (w / 2 - 0.04), -length / 2 + 0.15, 1.25),
                  0.025, 0, 8)
        b.box((-w / 2 + 0.02, -length / 2 + 0.05, 1.2), (w / 2 - 0.02, -length / 2 + 0.35, self.HEIGHT), 0)
        return Drawing(b, [self.body, self.belt])


def sample_treadmill(rng) -> TreadmillParams:
    return TreadmillParams(width=_u(rng, 0.75, 0.9), length=_u(rng, 1.7, 2.0),
                           body=pal.plastic(rng, (0.03, 0.03, 0.035)), belt=pal.fabric(rng, "noise", ("black",)))


# -- tabletop items ---------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class VaseParams(PieceParams):
    """A vase, with ``flowers`` rows (angle, stem height above the rim) or none."""

    category: ClassVar[str] = "decor"
    radius: float
    height: float
    flowers: tuple[tuple[float, float], ...]
    glaze: Material
    petals: Material
    leaves: Material

    def _stems(self):
        for a, dz in self.flowers:
            yield np.array([0.08 * np.cos(a), 0.08 * np.sin(a), self.height + dz])

    def extent(self):
        r, h = self.radius, self.height
        e = Extent().frustum((0, 0, 0), r * 0.7, r, h * 0.6).frustum((0, 0, h * 0.6), r, r * 0.45, h * 0.4)
        for tip in self._stems():
            e.rod((0, 0, h * 0.8), tip, 0.003, segments=5).ellipsoid(tip, (0.025, 0.025, 0.02))
        return e.bounds()

    def draw(self) -> Drawing:
        r, h = self.radius, self.height
        b = MeshBuilder()
        b.frustum((0, 0, 0), r * 0.7, r, h * 0.6, 0, 16)
        b.frustum((0, 0, h * 0.6), r, r * 0.45, h * 0.4, 0, 16)
        for tip in self._stems():
            b.rod((0, 0, h * 0.8), tip, 0.003, 2, 5)
            b.ellipsoid(tip, (0.025, 0.025, 0.02), 1, subdivisions=1)
        return Drawing(b, [self.glaze, self.petals, self.leaves])


def sample_vase(rng) -> VaseParams:
    r, h = _u(rng, 0.04, 0.09), _u(rng, 0.15, 0.35)
    flowers = tuple((float(rng.uniform(0, 2 * np.pi)), _u(rng, 0.1, 0.25))
                    for _ in range(int(rng.integers(3, 7)))) if rng.random() < 0.5 else ()
    return VaseParams(radius=r, height=h, flowers=flowers, glaze=pal.ceramic(rng),
                      petals=pal.plastic(rng, glossy=False), leaves=pal.foliage(rng))


FRUIT_COLOURS = ((0.5, 0.05, 0.02), (0.6, 0.4, 0.02), (0.1, 0.35, 0.03))


@dataclasses.dataclass(frozen=True)
class BowlParams(PieceParams):
    """A bowl, with ``fruit`` angles of the fruit in it."""

    category: ClassVar[str] = "decor"
    radius: float
    fruit: tuple[float, ...]
    glaze: Material
    skin: Material

    def _fruit_centres(self):
        r = self.radius
        for a in self.fruit:
            yield (r * 0.4 * np.cos(a), r * 0.4 * np.sin(a), r * 0.5 + 0.03)

    def extent(self):
        r = self.radius
        e = Extent().frustum((0, 0, 0), r * 0.45, r, r * 0.5, segments=20)
        for c in self._fruit_centres():
            e.ellipsoid(c, (0.035,) * 3)
        return e.bounds()

    def draw(self) -> Drawing:
        r = self.radius
        b = MeshBuilder()
        b.frustum((0, 0, 0), r * 0.45, r, r * 0.5, 0, 20)
        for c in self._fruit_centres():
            b.ellipsoid(c, (0.035,) * 3, 1)
        return Drawing(b, [self.glaze, self.skin])


def sample_bowl(rng) -> BowlParams:
    r = _u(rng, 0.08, 0.16)
    fruit = tuple(float(2 * np.pi * k / 4 + rng.uniform(-0.3, 0.3))
                  for k in range(int(rng.integers(2, 5)))) if rng.random() < 0.6 else ()
    return BowlParams(radius=r, fruit=fruit, glaze=pal.ceramic(rng),
                      skin=pal.plastic(rng, FRUIT_COLOURS[int(rng.integers(len(FRUIT_COLOURS)))]))


@dataclasses.dataclass(frozen=True)
class BookStackParams(PieceParams):
    """A stack of books, ``books`` rows (width, depth, thickness, twist)."""

    category: ClassVar[str] = "decor"
    books: tuple[tuple[float, float, float, float], ...]
    covers: Material
    pages: Material
    covers2: Material

    def _boxes(self):
        z = 0.0
        for w, d, t, twist in self.books:
            yield (0, 0, z + t / 2), (w, d, t), rotation_z(twist)
            z += t

    def extent(self):
        e = Extent()
        for centre, size, rot in self._boxes():
            e.oriented_box(centre, size, rot)
        return e.bounds()

    def draw(self) -> Drawing:
        b = MeshBuilder()
        for k, (centre, size, rot) in enumerate(self._boxes()):
            b.oriented_box(centre, size, rot, k % 3)
        return Drawing(b, [self.covers, self.pages, self.covers2])


def sample_book_stack(rng) -> BookStackParams:
    books = tuple((_u(rng, 0.15, 0.24), _u(rng, 0.11, 0.17), _u(rng, 0.02, 0.045), float(rng.uniform(-0.25, 0.25)))
                  for _ in range(int(rng.integers(2, 5))))
    return BookStackParams(books=books, covers=pal.fabric(rng, "plain"), pages=pal.plastic(rng, glossy=False),
                           covers2=pal.fabric(rng, "plain"))


@dataclasses.dataclass(frozen=True)
class CupParams(PieceParams):
    category: ClassVar[str] = "decor"
    radius: float
    height: float
    glaze: Material

    def _handle(self):
        r, h = self.radius, self.height
        return [((r, 0, h * 0.3), (r + 0.025, 0, h * 0.5)), ((r + 0.025, 0, h * 0.5), (r, 0, h * 0.75))]

    def extent(self):
        e = Extent().frustum((0, 0, 0), self.radius * 0.85, self.radius, self.height, 16)
        for a, b in self._handle():
            e.rod(a, b, 0.007, segments=6)
        return e.bounds()

    def draw(self) -> Drawing:
        b = MeshBuilder()
        b.frustum((0, 0, 0), self.radius * 0.85, self.radius, self.height, 0, 16)
        for p, q in self._handle():
            b.rod(p, q, 0.007, 0, 6)
        return Drawing(b, [self.glaze])


def sample_cup(rng) -> CupParams:
    return CupParams(radius=_u(rng, 0.035, 0.045), height=_u(rng, 0.08, 0.11), glaze=pal.ceramic(rng))


@dataclasses.dataclass(frozen=True)
class CandlesParams(PieceParams):
    category: ClassVar[str] = "decor"
    heights: tuple[float, ...]
    wax: Material

    def extent(self):
        e = Extent()
        for k, h in enumerate(self.heights):
            e.cylinder(((k - 1) * 0.06, 0, 0), 0.025, h, segments=12)
        return e.bounds()

    def draw(self) -> Drawing:
        b = MeshBuilder()
        for k, h in enumerate(self.heights):
            b.cylinder(((k - 1) * 0.06, 0, 0), 0.025, h, 0, 12)
        return Drawing(b, [self.wax])


def sample_candles(rng) -> CandlesParams:
    return CandlesParams(heights=tuple(_u(rng, 0.06, 0.2) for _ in range(int(rng.integers(1, 4)))),
                         wax=pal.plastic(rng, (0.8, 0.78, 0.7), glossy=False))


@dataclasses.dataclass(frozen=True)
class BoxParams(PieceParams):
    """A lidded box."""

    category: ClassVar[str] = "decor"
    width: float
    depth: float
    height: float
    body: Material
    lid: Material

    def extent(self):
        w, d, h = self.width, self.depth, self.height
        return _box_extent((-w / 2 - 0.005, -d / 2 - 0.005, 0.0), (w / 2 + 0.005, d / 2 + 0.005, h + 0.005))

    def draw(self) -> Drawing:
        w, d, h = self.width, self.depth, self.height
        b = MeshBuilder()
        b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), 0)
        b.box((-w / 2 - 0.005, -d / 2 - 0.005, h - 0.015), (w / 2 + 0.005, d / 2 + 0.005, h + 0.005), 1)
        return Drawing(b, [self.body, self.lid])


def sample_box(rng, style: Style) -> BoxParams:
    return BoxParams(width=_u(rng, 0.1, 0.25), depth=_u(rng, 0.08, 0.18), height=_u(rng, 0.05, 0.12),
                     body=style.wood,
                     lid=style.wood2 if _chance(rng, 0.5) else pal.metal(rng, ("brass", "black")))


def sample_tabletop_item(rng, style: Style) -> PieceParams:
    """Small clutter for tables and cabinets: a vase, bowl, book stack, cup, candles or a box."""
    kind = int(rng.integers(6))
    if kind == 5:
        return sample_box(rng, style)
    return (sample_vase, sample_bowl, sample_book_stack, sample_cup, sample_candles)[kind](rng)


__all__ = ["Piece", "PieceParams", "Style", "build"]
