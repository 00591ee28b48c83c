"""Decor: vases (several silhouettes, sometimes with flowers), candles, a standing picture
frame, table and wall clocks, an abstract sculpture, a bird figurine and a serving tray."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.clutter.tableware import arc_path, vessel
from datagen.rooms.furniture import Style
from datagen.rooms.geometry import rotation_x, rotation_z
from datagen.rooms.shapes import circle, rectangle, rotation_y, rounded_rectangle
from datagen.spec import Material

# Outer silhouettes (radius, height) fractions of a vase's radius and height, foot to rim.
VASE_SHAPES = {
    "amphora": ((0.5, 0.0), (0.8, 0.15), (1.0, 0.4), (0.85, 0.65), (0.45, 0.85), (0.55, 1.0)),
    "bottle": ((0.75, 0.0), (1.0, 0.1), (1.0, 0.55), (0.6, 0.7), (0.3, 0.8), (0.3, 1.0)),
    "cylinder": ((0.95, 0.0), (1.0, 0.03), (1.0, 1.0)),
    "bulb": ((0.5, 0.0), (0.9, 0.2), (1.0, 0.45), (0.7, 0.8), (0.4, 0.92), (0.45, 1.0)),
    "flare": ((0.55, 0.0), (0.6, 0.3), (0.75, 0.7), (1.0, 1.0)),
}


@dataclasses.dataclass(frozen=True)
class VaseParams(ClutterParams):
    """A vase of one of :data:`VASE_SHAPES`, optionally holding ``stems`` rows (angle, lean,
    height above the rim) of flowers, each a stem, a leaf and a bloom."""

    category: ClassVar[str] = "vase"
    shape: str
    radius: float
    height: float
    stems: tuple[tuple[float, float, float], ...]
    glaze: Material
    bloom: Material
    leaf: Material

    def parts(self, s) -> None:
        r, h = self.radius, self.height
        outer = [(r * a, h * b) for a, b in VASE_SHAPES[self.shape]]
        s.lathe(vessel(outer, 0.004, 0.01), 0, 28)
        neck = min(a for a, _ in VASE_SHAPES[self.shape][-2:]) * r
        for a, lean, dz in self.stems:
            base = np.array([0.0, 0.0, h * 0.4])
            d = np.array([np.sin(lean) * np.cos(a), np.sin(lean) * np.sin(a), np.cos(lean)])
            length = (h * 0.6 + dz) / d[2]
            tip = base + d * length
            rim_pt = base + d * (h * 0.6 / d[2])
            if np.hypot(*rim_pt[:2]) > neck * 0.8:  # keep the stem inside the neck
                continue
            s.rod(base, tip, 0.0025, 2, 5)
            s.superellipsoid(tip + d * 0.01, (0.025, 0.025, 0.015), 1, 0.8, 1.0, 4, 10,
                             rotation=rotation_z(a) @ rotation_y(lean))

    def materials(self):
        return [self.glaze, self.bloom, self.leaf]


def sample_vase(rng: np.random.Generator, style: Style) -> VaseParams:
    shape = choose(rng, tuple(VASE_SHAPES))
    r, h = choose(rng, (0.05, 0.065, 0.08, 0.1)), choose(rng, (0.16, 0.22, 0.3, 0.4))
    stems = ()
    if chance(rng, 0.45):
        stems = tuple((float(2 * np.pi * k / 5 + rng.uniform(-0.4, 0.4)), choose(rng, (0.1, 0.2, 0.3)),
                       choose(rng, (0.12, 0.18, 0.24))) for k in range(int(rng.integers(3, 7))))
    return VaseParams(shape=shape, radius=r, height=h, stems=stems, glaze=mat.ceramic(rng),
                      bloom=mat.plastic(rng, ((0.7, 0.05, 0.1), (0.75, 0.7, 0.6), (0.7, 0.45, 0.02), (0.5, 0.2, 0.5)),
                                        glossy=False), leaf=mat.foliage(rng))


@dataclasses.dataclass(frozen=True)
class CandlesParams(ClutterParams):
    """Pillar candles of ``heights`` in a row, or tapers in a holder; a wick on each."""

    category: ClassVar[str] = "candles"
    heights: tuple[float, ...]
    radius: float
    taper: bool
    wax: Material
    holder: Material

    def parts(self, s) -> None:
        r = self.radius
        for k, h in enumerate(self.heights):
            x = (k - (len(self.heights) - 1) / 2) * (2 * r + 0.02)
            z0 = 0.0
            if self.taper:
                s.lathe([(0.0, 0.0), (0.04, 0.0), (0.04, 0.006), (0.012, 0.015), (0.01, 0.06), (0.02, 0.07),
                         (0.016, 0.08), (0.0, 0.08)], 1, 16, offset=(x, 0, 0))
                z0 = 0.075
            s.lathe([(0.0, 0.0), (r, 0.0), (r, h - 0.004), (r * 0.8, h), (0.0, h - 0.002)], 0, 20, offset=(x, 0, z0))
            s.cylinder((x, 0, z0 + h - 0.003), 0.0012, 0.012, 2, 5)

    def materials(self):
        return [self.wax, self.holder, mat.matte((0.02, 0.02, 0.02))]


def sample_candles(rng: np.random.Generator, style: Style) -> CandlesParams:
    taper = chance(rng, 0.35)
    n = int(rng.integers(1, 4))
    heights = tuple(choose(rng, (0.18, 0.22, 0.25)) if taper else choose(rng, (0.07, 0.1, 0.15, 0.2))
                    for _ in range(n))
    return CandlesParams(heights=heights, radius=0.011 if taper else choose(rng, (0.03, 0.035, 0.04)), taper=taper,
                         wax=mat.wax(rng), holder=mat.metal(rng))


@dataclasses.dataclass(frozen=True)
class PictureFrameParams(ClutterParams):
    """A framed photo standing on a surface: frame, photo and an easel leg behind."""

    category: ClassVar[str] = "picture_frame"
    width: float
    height: float
    border: float
    frame: Material
    photo: Material

    TILT: ClassVar[float] = 0.18  # lean back from vertical

    def parts(self, s) -> None:
        w, h, b, t = self.width, self.height, self.border, 0.014
        rot = rotation_x(self.TILT)  # top leans towards -y
        c = rot @ np.array([0.0, 0.0, h / 2])
        outline = rectangle(w / 2, h / 2)
        s.prism(outline, -t / 2, t / 2, 0, offset=c, rotation=rot @ rotation_x(-np.pi / 2))
        s.prism(rectangle(w / 2 - b, h / 2 - b), t / 2, t / 2 + 0.001, 1, offset=c, rotation=rot @ rotation_x(-np.pi / 2))
        s.rod(c + rot @ np.array([0.0, -t / 2, 0.0]), (0.0, -h * 0.45, 0.0), 0.004, 0, 6)

    def materials(self):
        return [self.frame, self.photo]


def sample_picture_frame(rng: np.random.Generator, style: Style) -> PictureFrameParams:
    w, h = choose(rng, ((0.13, 0.18), (0.18, 0.13), (0.15, 0.2), (0.2, 0.25), (0.25, 0.2)))
    return PictureFrameParams(width=w, height=h, border=choose(rng, (0.015, 0.025)),
                              frame=style.wood if chance(rng, 0.5) else mat.metal(rng),
                              photo=mat.picture(rng))


@dataclasses.dataclass(frozen=True)
class ClockParams(ClutterParams):
    """A clock face facing +y, with hour ticks and hands: on a wall (a flat disc whose back is
    at y = 0 against it) or standing on a surface (on two feet)."""

    category: ClassVar[str] = "wall_clock"
    radius: float
    hour: float
    case: Material
    face: Material

    def _centre(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.radius])

    def parts(self, s) -> None:
        r = self.radius
        c = self._centre()
        to_front = rotation_x(-np.pi / 2)  # lathe z -> +y
        depth = 0.035 if r > 0.1 else 0.04
        s.lathe([(0.0, 0.0), (r, 0.0), (r, depth), (r * 0.93, depth), (r * 0.93, depth - 0.008), (0.0, depth - 0.008)],
                0, 40, offset=c, rotation=to_front)
        s.lathe([(0.0, depth - 0.009), (r * 0.93, depth - 0.009), (r * 0.93, depth - 0.008), (0.0, depth - 0.0075)], 1, 40,
                offset=c, rotation=to_front)
        for k in range(12):
            a = 2 * np.pi * k / 12
            p = c + np.array([np.cos(a) * r * 0.8, depth - 0.0075, np.sin(a) * r * 0.8])
            s.oriented_box(p, (r * 0.1 if k % 3 == 0 else r * 0.05, 0.001, 0.004), rotation_y(-a), 2)
        for length, angle, width in ((0.5, self.hour, 0.008), (0.75, self.hour * 12 % (2 * np.pi), 0.005)):
            d = np.array([np.sin(angle), 0.0, np.cos(angle)])
            p = c + np.array([0.0, depth - 0.006, 0.0]) + d * r * length / 2
            s.oriented_box(p, (width, 0.0015, r * length), rotation_y(angle), 2)

    def materials(self):
        return [self.case, self.face, mat.matte((0.02, 0.02, 0.02))]


@dataclasses.dataclass(frozen=True)
class TableClockParams(ClockParams):
    category: ClassVar[str] = "table_clock"

    def _centre(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.radius + 0.012])

    def parts(self, s) -> None:
        super().parts(s)
        for sx in (-1, 1):
            s.box((sx * self.radius * 0.5 - 0.012, 0.0, 0.0), (sx * self.radius * 0.5 + 0.012, 0.03, 0.02), 0)


def sample_wall_clock(rng: np.random.Generator, style: Style) -> ClockParams:
    return ClockParams(radius=choose(rng, (0.13, 0.15, 0.18)), hour=choose(rng, tuple(np.linspace(0, 2 * np.pi, 12,
                                                                                               endpoint=False))),
                       case=style.wood if chance(rng, 0.3) else mat.metal(rng), face=mat.paper((0.8, 0.8, 0.78)))


def sample_table_clock(rng: np.random.Generator, style: Style) -> TableClockParams:
    return TableClockParams(radius=choose(rng, (0.05, 0.06, 0.075)),
                            hour=choose(rng, tuple(np.linspace(0, 2 * np.pi, 12, endpoint=False))),
                            case=mat.metal(rng) if chance(rng, 0.5) else mat.plastic(rng),
                            face=mat.paper((0.8, 0.8, 0.78)))


@dataclasses.dataclass(frozen=True)
class SculptureParams(ClutterParams):
    """An abstract sculpture on a plinth: stacked pebbles, a ring on a post, or a twisted
    column."""

    category: ClassVar[str] = "sculpture"
    form: str
    scale: float  # overall size in metres (``size`` is the box)
    stone: Material
    plinth: Material

    def parts(self, s) -> None:
        a = self.scale
        s.cushion((-a * 0.4, -a * 0.4, 0.0), (a * 0.4, a * 0.4, a * 0.12), 0.004, 1)
        z = a * 0.12
        if self.form == "pebbles":
            for k, f in enumerate((0.38, 0.3, 0.22, 0.15)):
                s.superellipsoid((0.01 * (k % 2), 0.0, z + f * a * 0.35), (f * a, f * a * 0.8, f * a * 0.35), 0, 0.8,
                                 0.9, 6, 16)
                z += f * a * 0.66
        elif self.form == "ring":
            s.rod((0, 0, z), (0, 0, z + a * 0.2), 0.008, 1, 8)
            ring = np.array([a * 0.3, 0.0]) + a * 0.05 * circle(10)
            s.lathe(ring, 0, 32, offset=(0, 0, z + a * 0.55), rotation=rotation_x(np.pi / 2), wrap=True)
        else:
            n = 8
            path = np.array([[0.0, 0.0, z + a * 1.0 * k / (n - 1)] for k in range(n)])
            sec = rounded_rectangle(a * 0.12, a * 0.05, a * 0.02, 2)
            sides = np.array([[np.cos(k * 0.35), np.sin(k * 0.35), 0.0] for k in range(n)])
            s.sweep(path, sec, 0, side=sides)

    def materials(self):
        return [self.stone, self.plinth]


def sample_sculpture(rng: np.random.Generator, style: Style) -> SculptureParams:
    return SculptureParams(form=choose(rng, ("pebbles", "ring", "twist")), scale=choose(rng, (0.2, 0.26, 0.32)),
                           stone=mat.ceramic(rng) if chance(rng, 0.5) else mat.metal(rng),
                           plinth=style.wood if chance(rng, 0.5) else mat.matte((0.05, 0.05, 0.05)))


@dataclasses.dataclass(frozen=True)
class FigurineParams(ClutterParams):
    """A bird figurine: body, head, beak and tail, facing +x."""

    category: ClassVar[str] = "figurine"
    length: float
    glaze: Material

    def parts(self, s) -> None:
        L = self.length
        s.superellipsoid((0, 0, L * 0.3), (L * 0.38, L * 0.25, L * 0.28), 0, 1.0, 1.0, 8, 16)
        s.superellipsoid((L * 0.3, 0, L * 0.62), (L * 0.15, L * 0.14, L * 0.15), 0, 1.0, 1.0, 6, 12)
        s.lathe([(0.0, 0.0), (L * 0.05, 0.0), (0.0, L * 0.14)], 0, 8, offset=(L * 0.42, 0, L * 0.63),
                rotation=rotation_y(np.pi / 2))
        s.sweep(arc_path((-L * 0.3, 0, L * 0.55), L * 0.25, L * 0.2, -np.pi * 0.55, -np.pi * 0.9, 4),
                rectangle(1.0, 1.0), 0, scale=np.array([[L * 0.1, L * 0.02], [L * 0.1, L * 0.02], [L * 0.12, L * 0.015],
                                                       [L * 0.13, L * 0.01]]), side=(0, 1, 0))
        s.cylinder((0, 0, 0.0), L * 0.12, L * 0.06, 0, 12)

    def materials(self):
        return [self.glaze]


def sample_figurine(rng: np.random.Generator, style: Style) -> FigurineParams:
    return FigurineParams(length=choose(rng, (0.1, 0.14, 0.18)), glaze=mat.ceramic(rng))


@dataclasses.dataclass(frozen=True)
class TrayParams(ClutterParams):
    """A serving tray: a flat base with a low rim and two cut-out-style handles."""

    category: ClassVar[str] = "tray"
    width: float
    depth: float
    body: Material

    def parts(self, s) -> None:
        w, d, rim, t = self.width, self.depth, 0.035, 0.008
        s.prism(rounded_rectangle(w / 2, d / 2, 0.03, 3), 0.0, t, 0)
        for sx in (-1, 1):
            s.box((sx * w / 2 - (t if sx > 0 else 0), -d / 2, t), (sx * w / 2 + (t if sx < 0 else 0), d / 2, rim + 0.015), 0)
        for sy in (-1, 1):
            s.box((-w / 2 + t, sy * d / 2 - (t if sy > 0 else 0), t), (w / 2 - t, sy * d / 2 + (t if sy < 0 else 0), rim), 0)

    def materials(self):
        return [self.body]


def sample_tray(rng: np.random.Generator, style: Style) -> TrayParams:
    w = choose(rng, (0.35, 0.42, 0.5))
    return TrayParams(width=w, depth=w * choose(rng, (0.6, 0.7)),
                      body=style.wood if chance(rng, 0.5) else mat.metal(rng) if chance(rng, 0.5) else mat.plastic(rng))
