"""Tableware: plates, bowls, mugs, cups with saucers, wine and water glasses, bottles, cutlery,
cooking pots and frying pans. Round things are lathes of a (radius, z) half-section with real
wall thickness, so rims and openings read from a metre or two."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.furniture import Style
from datagen.rooms.shapes import rounded_rectangle
from datagen.spec import Material


def vessel(outer, wall: float, floor: float) -> list[tuple[float, float]]:
    """Half-section (radius, z) of an open vessel: the axis at the bottom, ``outer`` (radius, z)
    points from the foot up to the rim, then the inner wall ``wall`` inside them down to a floor
    ``floor`` thick."""
    outer = [(float(r), float(z)) for r, z in outer]
    inner = [(max(r - wall, wall), max(z, floor)) for r, z in outer[1:]]
    return [(0.0, 0.0), *outer, *inner[::-1], (0.0, floor)]


def arc_path(centre, radius_x: float, radius_z: float, a0: float, a1: float, n: int = 9) -> np.ndarray:
    """(n, 3) points on an ellipse arc in the x-z plane about ``centre`` (3,), angles in radians
    from +x towards +z."""
    a = np.linspace(a0, a1, n)
    c = np.asarray(centre, float)
    return np.stack([c[0] + radius_x * np.cos(a), np.full(n, c[1]), c[2] + radius_z * np.sin(a)], 1)


def handle_path(x_wall: float, z_low: float, z_high: float, reach: float, n: int = 9) -> np.ndarray:
    """(n, 3) a C-shaped mug handle from the wall at ``z_high`` out ``reach`` and back at ``z_low``."""
    zc, rz = (z_low + z_high) / 2, (z_high - z_low) / 2
    return arc_path((x_wall, 0.0, zc), reach, rz, np.pi / 2, -np.pi / 2, n)


@dataclasses.dataclass(frozen=True)
class PlatesParams(ClutterParams):
    """A stack of ``count`` plates of ``radius``; the rim rises ``rim_h`` above the well."""

    category: ClassVar[str] = "plates"
    radius: float
    rim_h: float
    count: int
    glaze: Material

    PITCH: ClassVar[float] = 0.011  # nested plates' vertical spacing

    def profile(self):
        r, h = self.radius, self.rim_h
        return [(0.0, 0.0), (0.5 * r, 0.0), (0.62 * r, 0.006), (r, h), (0.97 * r, h + 0.003),
                (0.64 * r, 0.009), (0.0, 0.009)]

    def parts(self, s) -> None:
        for k in range(self.count):
            s.lathe(self.profile(), 0, 32, offset=(0, 0, k * self.PITCH))

    def materials(self):
        return [self.glaze]


def sample_plates(rng: np.random.Generator, style: Style) -> PlatesParams:
    radius = choose(rng, (0.10, 0.105, 0.13, 0.135, 0.14))
    return PlatesParams(radius=radius, rim_h=0.018 if radius > 0.12 else 0.014,
                        count=int(choose(rng, (1, 1, 2, 3, 4, 6))), glaze=mat.ceramic(rng))


@dataclasses.dataclass(frozen=True)
class BowlParams(ClutterParams):
    """An empty bowl (cereal, soup, serving), a rounded lathe with a foot ring; optionally a
    stack of ``count``."""

    category: ClassVar[str] = "bowl"
    radius: float
    height: float
    count: int
    glaze: Material

    def profile(self):
        r, h = self.radius, self.height
        a = np.linspace(0.0, np.pi / 2, 5)
        outer = [(0.42 * r, 0.0), (0.42 * r, 0.006)] + [
            (0.42 * r + 0.58 * r * np.sin(t), 0.006 + (h - 0.006) * (1 - np.cos(t))) for t in a[1:]]
        return vessel(outer, 0.004, 0.01)

    def parts(self, s) -> None:
        for k in range(self.count):
            s.lathe(self.profile(), 0, 28, offset=(0, 0, k * self.height * 0.45))

    def materials(self):
        return [self.glaze]


def sample_bowl(rng: np.random.Generator, style: Style) -> BowlParams:
    radius = choose(rng, (0.06, 0.075, 0.09, 0.11))
    return BowlParams(radius=radius, height=radius * choose(rng, (0.6, 0.75)),
                      count=int(choose(rng, (1, 1, 1, 2, 3))), glaze=mat.ceramic(rng))


@dataclasses.dataclass(frozen=True)
class MugParams(ClutterParams):
    """A mug: straight or slightly tapered wall, a C handle at +x, optionally coffee inside."""

    category: ClassVar[str] = "mug"
    radius: float
    height: float
    taper: float  # bottom radius / top radius
    filled: bool
    glaze: Material

    def parts(self, s) -> None:
        r, h, rb = self.radius, self.height, self.radius * self.taper
        s.lathe(vessel([(rb - 0.003, 0.0), (rb, 0.003), (r, h)], 0.004, 0.008), 0, 28)
        mid = (rb + r) / 2
        s.tube(handle_path(mid - 0.002, h * 0.22, h * 0.8, 0.028), 0.005, 0, 8)
        if self.filled:
            s.cylinder((0, 0, h * 0.5), r - 0.0045, h * 0.32, 1, 28)

    def materials(self):
        return [self.glaze, mat.glossy((0.05, 0.025, 0.01))]


def sample_mug(rng: np.random.Generator, style: Style) -> MugParams:
    return MugParams(radius=choose(rng, (0.04, 0.042, 0.045)), height=choose(rng, (0.09, 0.095, 0.105)),
                     taper=choose(rng, (1.0, 1.0, 0.85)), filled=chance(rng, 0.25), glaze=mat.ceramic(rng))


@dataclasses.dataclass(frozen=True)
class TeacupParams(ClutterParams):
    """A cup on its saucer."""

    category: ClassVar[str] = "teacup"
    saucer_r: float
    cup_r: float
    cup_h: float
    glaze: Material

    def parts(self, s) -> None:
        sr, cr, ch = self.saucer_r, self.cup_r, self.cup_h
        s.lathe([(0.0, 0.0), (0.45 * sr, 0.0), (0.55 * sr, 0.004), (sr, 0.016), (0.96 * sr, 0.018),
                 (0.5 * sr, 0.008), (0.0, 0.008)], 0, 32)
        a = np.linspace(0.0, np.pi / 2, 5)
        outer = [(0.5 * cr, 0.0)] + [(0.5 * cr + 0.5 * cr * np.sin(t), ch * (1 - np.cos(t)) * 0.9 + 0.004)
                                      for t in a[1:]] + [(cr * 1.02, ch)]
        s.lathe(vessel(outer, 0.003, 0.006), 0, 28, offset=(0, 0, 0.008))
        s.tube(handle_path(cr * 0.9, 0.008 + ch * 0.35, 0.008 + ch * 0.85, 0.02), 0.004, 0, 8)

    def materials(self):
        return [self.glaze]


def sample_teacup(rng: np.random.Generator, style: Style) -> TeacupParams:
    return TeacupParams(saucer_r=choose(rng, (0.065, 0.075)), cup_r=choose(rng, (0.04, 0.045)),
                        cup_h=choose(rng, (0.055, 0.065)), glaze=mat.ceramic(rng, mat.GLAZES[:3]))


@dataclasses.dataclass(frozen=True)
class WineGlassParams(ClutterParams):
    """A stemmed glass: foot, stem, an egg-shaped bowl with a thin wall; ``wine`` fills part."""

    category: ClassVar[str] = "wine_glass"
    bowl_r: float
    bowl_h: float
    stem_h: float
    wine: bool
    glass: Material

    def parts(self, s) -> None:
        br, bh, sh = self.bowl_r, self.bowl_h, self.stem_h
        t = np.linspace(0.15, np.pi * 0.62, 8)
        outer = [(br * np.sin(a) / np.sin(np.pi / 2), sh + bh * (1 - np.cos(a)) / (1 - np.cos(np.pi * 0.62)))
                 for a in t]
        rim = outer[-1]
        inner = [(max(r - 0.0015, 0.001), z + 0.002) for r, z in outer[2:]][::-1]
        profile = [(0.0, 0.0), (0.034, 0.0), (0.034, 0.002), (0.006, 0.005), (0.0035, 0.012),
                   (0.0035, sh - 0.005), *outer, (rim[0] - 0.0015, rim[1]), *inner, (0.0, outer[2][1] + 0.002)]
        s.lathe(profile, 0, 24)
        if self.wine:
            r_top, z_top = outer[4]
            s.lathe([(0.0, outer[1][1] + 0.003), (outer[2][0] - 0.002, outer[2][1] + 0.003),
                     (outer[3][0] - 0.002, outer[3][1] + 0.002), (r_top - 0.002, z_top), (0.0, z_top)], 1, 24)

    def materials(self):
        return [self.glass, mat.glossy((0.18, 0.01, 0.02))]


def sample_wine_glass(rng: np.random.Generator, style: Style) -> WineGlassParams:
    return WineGlassParams(bowl_r=choose(rng, (0.038, 0.043)), bowl_h=choose(rng, (0.09, 0.11)),
                           stem_h=choose(rng, (0.07, 0.09)), wine=chance(rng, 0.3), glass=mat.glass())


@dataclasses.dataclass(frozen=True)
class TumblerParams(ClutterParams):
    """A water glass with a heavy base, optionally with water."""

    category: ClassVar[str] = "water_glass"
    radius: float
    height: float
    taper: float
    water: bool
    glass: Material

    def parts(self, s) -> None:
        r, h, rb = self.radius, self.height, self.radius * self.taper
        s.lathe(vessel([(rb, 0.0), (r, h)], 0.002, 0.012), 0, 24)
        if self.water:
            fill = 0.6 * h
            rf = rb + (r - rb) * fill / h
            s.frustum((0, 0, 0.012), rb - 0.0025, rf - 0.0025, fill - 0.012, 1, 24)

    def materials(self):
        return [self.glass, mat.glass((0.85, 0.9, 0.92))]


def sample_water_glass(rng: np.random.Generator, style: Style) -> TumblerParams:
    return TumblerParams(radius=choose(rng, (0.035, 0.04)), height=choose(rng, (0.1, 0.12, 0.14)),
                         taper=choose(rng, (0.8, 0.9, 1.0)), water=chance(rng, 0.4), glass=mat.glass())


def bottle_profile(radius: float, height: float, neck_r: float, shoulder: float, neck: float) -> list:
    """Closed (radius, z) half-section of a bottle: body to ``shoulder`` of the height, a rounded
    shoulder, the neck ``neck`` long and a lip."""
    r, h = radius, height
    zs = h * shoulder
    a = np.linspace(0.0, np.pi / 2, 5)[1:]
    top_of_shoulder = h - neck
    sh = [(neck_r + (r - neck_r) * np.cos(t), zs + (top_of_shoulder - zs) * np.sin(t)) for t in a]
    return [(0.0, 0.0), (r * 0.96, 0.0), (r, 0.005), (r, zs), *sh, (neck_r, h - 0.012),
            (neck_r * 1.15, h - 0.01), (neck_r * 1.15, h), (0.0, h)]


@dataclasses.dataclass(frozen=True)
class BottleParams(ClutterParams):
    """A wine or water bottle with a label band and a cap."""

    category: ClassVar[str] = "bottle"
    radius: float
    height: float
    neck_r: float
    shoulder: float
    neck: float
    label: bool
    body: Material
    cap: Material
    label_print: Material

    def parts(self, s) -> None:
        r, h = self.radius, self.height
        s.lathe(bottle_profile(r, h, self.neck_r, self.shoulder, self.neck), 0, 24)
        s.cylinder((0, 0, h - 0.03), self.neck_r * 1.2, 0.031, 1, 16)
        if self.label:
            s.cylinder((0, 0, h * self.shoulder * 0.3), r + 0.0008, h * self.shoulder * 0.5, 2, 24)

    def materials(self):
        return [self.body, self.cap, self.label_print]


def sample_bottle(rng: np.random.Generator, style: Style) -> BottleParams:
    wine = chance(rng, 0.6)
    tint = choose(rng, ((0.10, 0.25, 0.08), (0.25, 0.12, 0.03), (0.05, 0.08, 0.05))) if wine else \
        choose(rng, ((0.85, 0.9, 0.92), (0.55, 0.75, 0.85)))
    return BottleParams(radius=0.037 if wine else choose(rng, (0.032, 0.04)),
                        height=choose(rng, (0.3, 0.32)) if wine else choose(rng, (0.22, 0.26, 0.3)),
                        neck_r=0.014, shoulder=choose(rng, (0.6, 0.68)), neck=0.08 if wine else 0.05,
                        label=chance(rng, 0.85), body=mat.glass(tint),
                        cap=mat.metal(rng) if wine else mat.plastic(rng), label_print=mat.printed(rng))


@dataclasses.dataclass(frozen=True)
class CutleryParams(ClutterParams):
    """A place setting lying flat: fork, knife and spoon side by side along x, handles at -y."""

    category: ClassVar[str] = "cutlery"
    length: float
    gap: float
    steel: Material

    def parts(self, s) -> None:
        L, t = self.length, 0.003
        handle = 0.55 * L
        y0 = -L / 2
        for k, piece in enumerate(("fork", "knife", "spoon")):
            x = (1 - k) * self.gap  # the fork on the diner's left (+x seen from the front)
            s.prism(rounded_rectangle(0.0055, handle / 2, 0.004), 0.0, t, 0, offset=(x, y0 + handle / 2, 0))
            head0 = y0 + handle
            if piece == "fork":
                s.box((x - 0.011, head0, 0.0), (x + 0.011, head0 + 0.02, t), 0)
                for i in range(4):
                    tx = x - 0.0095 + i * 0.0063
                    s.box((tx - 0.0012, head0 + 0.02, 0.0), (tx + 0.0012, y0 + L * 0.98, t), 0)
            elif piece == "knife":
                s.prism([(0.0, 0.0), (0.009, 0.0), (0.009, 0.3), (0.006, 0.8), (0.0, 1.0), (-0.004, 0.5),
                         (-0.004, 0.0)] * np.array([1.0, 0.45 * L]), 0.0, t * 0.7, 0,
                        offset=(x - 0.002, head0, 0))
            else:
                s.superellipsoid((x, head0 + 0.028, 0.005), (0.018, 0.03, 0.005), 0, 1.0, 1.0, 5, 14)

    def materials(self):
        return [self.steel]


def sample_cutlery(rng: np.random.Generator, style: Style) -> CutleryParams:
    return CutleryParams(length=choose(rng, (0.19, 0.2, 0.21)), gap=choose(rng, (0.03, 0.04)),
                         steel=mat.metal(rng, ((0.62, 0.62, 0.64), (0.70, 0.50, 0.20), (0.05, 0.05, 0.05))))


@dataclasses.dataclass(frozen=True)
class PotParams(ClutterParams):
    """A cooking pot with a lid and knob and two loop handles."""

    category: ClassVar[str] = "pot"
    radius: float
    height: float
    body: Material
    handles: Material

    def parts(self, s) -> None:
        r, h = self.radius, self.height
        s.lathe(vessel([(r - 0.004, 0.0), (r, 0.004), (r, h)], 0.003, 0.005), 0, 32)
        s.lathe([(0.0, h - 0.004), (r + 0.004, h - 0.004), (r + 0.004, h + 0.002), (r * 0.6, h + 0.022),
                 (0.0, h + 0.026)], 0, 32)
        s.lathe([(0.0, h + 0.025), (0.008, h + 0.025), (0.012, h + 0.045), (0.014, h + 0.05), (0.0, h + 0.052)],
                1, 12)
        for sx in (-1, 1):
            path = np.array([[sx * (r - 0.002), -0.03, h * 0.8], [sx * (r + 0.03), -0.025, h * 0.82],
                             [sx * (r + 0.035), 0.0, h * 0.84], [sx * (r + 0.03), 0.025, h * 0.82],
                             [sx * (r - 0.002), 0.03, h * 0.8]])
            s.tube(path, 0.006, 1, 8)

    def materials(self):
        return [self.body, self.handles]


def sample_pot(rng: np.random.Generator, style: Style) -> PotParams:
    r = choose(rng, (0.09, 0.1, 0.12))
    return PotParams(radius=r, height=r * choose(rng, (0.8, 1.0)), body=mat.metal(rng, ((0.62, 0.62, 0.64), (0.85, 0.85, 0.86), (0.05, 0.05, 0.05))),
                     handles=mat.matte((0.03, 0.03, 0.03)))


@dataclasses.dataclass(frozen=True)
class PanParams(ClutterParams):
    """A frying pan: a shallow flared lathe and a long flat handle towards +x."""

    category: ClassVar[str] = "pan"
    radius: float
    handle_len: float
    body: Material
    handle: Material

    def parts(self, s) -> None:
        r = self.radius
        s.lathe(vessel([(0.75 * r, 0.0), (0.8 * r, 0.003), (0.93 * r, 0.02), (r, 0.048)], 0.004, 0.005), 0, 36)
        path = np.array([[r - 0.01, 0.0, 0.038], [r + 0.03, 0.0, 0.045],
                         [r + self.handle_len * 0.6, 0.0, 0.058], [r + self.handle_len, 0.0, 0.064]])
        s.sweep(path, rounded_rectangle(0.007, 0.013, 0.005, 2), 1, side=(0, 0, 1))

    def materials(self):
        return [self.body, self.handle]


def sample_pan(rng: np.random.Generator, style: Style) -> PanParams:
    return PanParams(radius=choose(rng, (0.12, 0.14)), handle_len=choose(rng, (0.18, 0.2)),
                     body=mat.metal(rng, ((0.05, 0.05, 0.05), (0.62, 0.62, 0.64), (0.15, 0.15, 0.16))),
                     handle=mat.matte((0.03, 0.03, 0.03)) if chance(rng, 0.7) else style.wood)


__all__ = ["arc_path", "bottle_profile", "handle_path", "vessel"]
