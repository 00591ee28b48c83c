"""Soft things: pillows, folded blankets, a throw folded on a sofa, towels (folded, or hanging
on a wall rail), clothes draped over a chair back, and a set of toiletries.

Cloth is a thick sheet swept along its fold path (a profile in y-z, the width along x), so
folds and draped edges read. A draped item states ``hang_height``: the height above its own
z = 0 where it rests on the rail or chair back (the inside of the fold's apex) and
``hang_y``, the local y of that rail's centre line."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.furniture import Style
from datagen.rooms.geometry import rotation_x
from datagen.rooms.shapes import rectangle
from datagen.spec import Material


def _yz_path(points) -> np.ndarray:
    """(N, 3) path from (y, z) points (N, 2), at x = 0."""
    p = np.asarray(points, float)
    return np.c_[np.zeros(len(p)), p]


def drape_path(front: float, back: float, rail: float) -> np.ndarray:
    """(N, 2) (y, z) centre line of a cloth hanging over a rail of thickness ``rail`` at z = 0:
    down ``front`` metres on the +y side and ``back`` on the -y side."""
    r = rail / 2 + 0.006  # centre line: a 1 cm sheet's inside clears the rail by 1 mm
    a = np.linspace(0.0, np.pi, 9)
    top = np.stack([r * np.cos(a), r * np.sin(a)], 1)
    fy = np.linspace(r, r + 0.02, 5)[1:]
    fz = np.linspace(0.0, -front, 5)[1:]
    by = np.linspace(-r, -r - 0.015, 5)[1:]
    bz = np.linspace(0.0, -back, 5)[1:]
    return np.concatenate([np.stack([fy, fz], 1)[::-1], top, np.stack([by, bz], 1)])


@dataclasses.dataclass(frozen=True)
class PillowParams(ClutterParams):
    """A throw or bed pillow: a superellipsoid with pinched corners, lying flat or ``upright``
    (leaning back against a sofa back or headboard, top towards -y)."""

    category: ClassVar[str] = "pillow"
    width: float
    height: float
    thickness: float
    upright: bool
    fabric: Material

    def parts(self, s) -> None:
        w, h, t = self.width, self.height, self.thickness
        rot = rotation_x(-1.25) if self.upright else None  # the top end up and back
        s.superellipsoid((0, 0, 0), (w / 2, h / 2, t / 2), 0, 0.55, 0.35, 8, 24, rotation=rot)

    def materials(self):
        return [self.fabric]


def sample_pillow(rng: np.random.Generator, style: Style) -> PillowParams:
    bed = chance(rng, 0.3)
    w, h = (0.7, 0.48) if bed else (choose(rng, (0.4, 0.45, 0.5)), choose(rng, (0.3, 0.4, 0.45)))
    return PillowParams(width=w, height=min(w, h) if not bed else h, thickness=choose(rng, (0.12, 0.15)),
                        upright=not bed and chance(rng, 0.7),
                        fabric=style.fabric2 if chance(rng, 0.3) else mat.textile(rng, 0.45))


@dataclasses.dataclass(frozen=True)
class FoldedParams(ClutterParams):
    """A stack of folded cloth (blankets or towels): ``layers`` rows (width, depth, thickness,
    material slot), each a soft slab with a rounded fold at +y."""

    category: ClassVar[str] = "folded_blanket"
    layers: tuple[tuple[float, float, float, int], ...]
    fabrics: tuple[Material, ...]

    def parts(self, s) -> None:
        z = 0.0
        for w, d, t, slot in self.layers:
            s.superellipsoid((0, 0, z + t / 2), (w / 2, d / 2, t / 2), slot, 0.2, 0.12, 6, 20)
            z += t * 0.96

    def materials(self):
        return list(self.fabrics)


def sample_folded_blanket(rng: np.random.Generator, style: Style) -> FoldedParams:
    n = int(rng.integers(1, 4))
    fabrics = tuple(mat.textile(rng, 0.5) for _ in range(min(n, 2)))
    w = choose(rng, (0.4, 0.45, 0.5))
    layers = tuple((w, w * 0.7, choose(rng, (0.05, 0.07)), k % len(fabrics)) for k in range(n))
    return FoldedParams(layers=layers, fabrics=fabrics)


@dataclasses.dataclass(frozen=True)
class FoldedTowelsParams(FoldedParams):
    category: ClassVar[str] = "towels_folded"


TERRY = ((0.74, 0.74, 0.72), (0.75, 0.70, 0.60), (0.28, 0.28, 0.29), (0.10, 0.20, 0.50), (0.03, 0.22, 0.24),
         (0.70, 0.30, 0.35))


def _terry(rng: np.random.Generator) -> Material:
    rgb = choose(rng, TERRY)
    return Material(rgb, tuple(c * 0.7 for c in rgb), 0.003, 1.0, kind="fabric", pattern="noise")


def sample_towels_folded(rng: np.random.Generator, style: Style) -> FoldedTowelsParams:
    n = int(rng.integers(1, 5))
    fabrics = tuple(_terry(rng) for _ in range(min(n, 2)))
    w = choose(rng, (0.25, 0.3, 0.35))
    return FoldedTowelsParams(layers=tuple((w, w * 0.75, 0.04, k % len(fabrics)) for k in range(n)), fabrics=fabrics)


@dataclasses.dataclass(frozen=True)
class ThrowParams(ClutterParams):
    """A throw blanket folded loosely on a sofa seat: two layers joined by a rounded fold at
    the back, the top layer a little shorter, with a soft sag."""

    category: ClassVar[str] = "throw"
    width: float
    length: float
    layers: int
    fabric: Material

    def parts(self, s) -> None:
        w, L, t = self.width, self.length, 0.008
        pts: list = []
        z = t / 2
        for k in range(self.layers):
            y0, y1 = (L / 2, -L / 2) if k % 2 == 0 else (-L / 2, L / 2 - 0.04 * k)
            ys = np.linspace(y0, y1, 6)
            zs = z + 0.006 * np.sin(np.linspace(0, np.pi, 6))
            pts.extend(zip(ys, zs, strict=True))
            if k < self.layers - 1:
                r = 0.012
                a = np.linspace(-np.pi / 2, np.pi / 2, 6)[1:-1]
                side = 1 if k % 2 else -1
                pts.extend((y1 + side * r * np.cos(x), z + r + r * np.sin(x)) for x in a)
                z += 2 * r
        s.sweep(_yz_path(pts), rectangle(w / 2, t / 2), 0, side=(1, 0, 0))

    def materials(self):
        return [self.fabric]


def sample_throw(rng: np.random.Generator, style: Style) -> ThrowParams:
    return ThrowParams(width=choose(rng, (0.45, 0.55)), length=choose(rng, (0.4, 0.5)),
                       layers=int(choose(rng, (2, 3, 4))), fabric=mat.textile(rng, 0.6))


@dataclasses.dataclass(frozen=True)
class HangingTowelParams(ClutterParams):
    """A towel over a wall rail: brackets and bar against the wall (-y), the towel draped over
    the bar. ``collides`` stays True (it stands proud of the wall)."""

    category: ClassVar[str] = "towel_hanging"
    width: float
    front: float
    back: float
    towel: Material
    rail: Material

    BAR_Y: ClassVar[float] = 0.07  # bar centre in front of the wall

    def parts(self, s) -> None:
        w = self.width
        top = max(self.front, self.back) + 0.02
        bar = 0.009
        s.rod((-w / 2 - 0.05, self.BAR_Y, top), (w / 2 + 0.05, self.BAR_Y, top), bar, 1, 10)
        for sx in (-1, 1):
            s.rod((sx * (w / 2 + 0.05), 0.0, top), (sx * (w / 2 + 0.05), self.BAR_Y, top), 0.007, 1, 8)
            s.cylinder((sx * (w / 2 + 0.05), -0.0, top - 0.025), 0.012, 0.05, 1, 10)
        path = drape_path(self.front, self.back, 2 * bar)
        s.sweep(np.c_[np.zeros(len(path)), path[:, 0] + self.BAR_Y, path[:, 1] + top], rectangle(w / 2, 0.004), 0,
                side=(1, 0, 0))

    def materials(self):
        return [self.towel, self.rail]


def sample_towel_hanging(rng: np.random.Generator, style: Style) -> HangingTowelParams:
    front = choose(rng, (0.3, 0.4, 0.5))
    return HangingTowelParams(width=choose(rng, (0.35, 0.5)), front=front, back=front * choose(rng, (0.8, 1.0)),
                              towel=_terry(rng), rail=mat.metal(rng))


@dataclasses.dataclass(frozen=True)
class DrapedClothesParams(ClutterParams):
    """A sweater or shirt hung over a chair back of thickness ``rail``: the body draped front
    (+y) and back, the sleeves hanging down the front."""

    category: ClassVar[str] = "clothes_draped"
    width: float
    front: float
    back: float
    rail: float
    sleeves: bool
    fabric: Material

    @property
    def hang_height(self) -> float:
        """Height above the item's z = 0 of the inside of the fold's apex, where the top of the
        chair back (``rail`` thick) goes."""
        return max(self.front, self.back) + self.rail / 2 + 0.001 + float(self.offset[2])

    @property
    def hang_y(self) -> float:
        """Local y of the chair back's centre line under the fold (the item is not symmetric:
        the sleeves hang in front)."""
        return float(self.offset[1])

    def parts(self, s) -> None:
        w = self.width
        top = max(self.front, self.back)
        path = drape_path(self.front, self.back, self.rail)
        # Full width over the back, the hems a little narrower (the cloth gathers as it hangs).
        ends = np.abs(path[:, 1]) / max(self.front, self.back)
        scale = np.stack([1.0 - 0.1 * ends, np.ones(len(path))], 1)
        s.sweep(np.c_[np.zeros(len(path)), path[:, 0], path[:, 1] + top], rectangle(w / 2, 0.005), 0, scale=scale,
                side=(1, 0, 0))
        if self.sleeves:
            y = self.rail / 2 + 0.042  # in front of the draped body
            for sx in (-1, 1):
                x = sx * (w / 2 + 0.02)
                s.tube([(x - sx * 0.05, y, top - 0.035), (x, y, top - 0.09), (x + sx * 0.01, y + 0.005, top - self.front * 1.1),
                        (x + sx * 0.012, y + 0.008, top - self.front * 1.2)], 0.035, 0, 10)

    def materials(self):
        return [self.fabric]


def sample_clothes_draped(rng: np.random.Generator, style: Style) -> DrapedClothesParams:
    front = choose(rng, (0.25, 0.32, 0.4))
    return DrapedClothesParams(width=choose(rng, (0.38, 0.44)), front=front, back=front * choose(rng, (0.7, 1.0)),
                               rail=0.04, sleeves=chance(rng, 0.8), fabric=mat.textile(rng, 0.35))


@dataclasses.dataclass(frozen=True)
class ToiletriesParams(ClutterParams):
    """A bathroom set in a row: a pump bottle, a flattened shampoo bottle and a cup with
    toothbrushes; ``items`` says which are there."""

    category: ClassVar[str] = "toiletries"
    items: tuple[str, ...]
    colours: tuple[Material, ...]

    def parts(self, s) -> None:
        x = 0.0
        for k, item in enumerate(self.items):
            slot = k % len(self.colours)
            if item == "pump":
                s.lathe([(0.0, 0.0), (0.03, 0.0), (0.032, 0.006), (0.032, 0.12), (0.018, 0.14), (0.0, 0.14)], slot, 20,
                        offset=(x + 0.032, 0, 0))
                s.cylinder((x + 0.032, 0, 0.14), 0.006, 0.03, len(self.colours), 8)
                s.box((x + 0.026, -0.006, 0.165), (x + 0.032 + 0.03, 0.006, 0.176), len(self.colours))
                x += 0.064 + 0.03
            elif item == "shampoo":
                s.lathe([(0.0, 0.0), (0.03, 0.0), (0.036, 0.03), (0.034, 0.15), (0.012, 0.18), (0.0, 0.18)], slot, 20,
                        offset=(x + 0.036, 0, 0), scale_xy=(1.0, 0.55))
                s.cylinder((x + 0.036, 0, 0.175), 0.013, 0.02, len(self.colours), 12)
                x += 0.072 + 0.015
            else:
                cx = x + 0.035
                s.lathe([(0.0, 0.0), (0.03, 0.0), (0.035, 0.1), (0.032, 0.1), (0.027, 0.006), (0.0, 0.006)], slot, 20,
                        offset=(cx, 0, 0))
                for j, lean in enumerate((-0.25, 0.2)):
                    base = np.array([cx + 0.008 * (2 * j - 1), 0.0, 0.01])
                    tip = base + 0.18 * np.array([np.sin(lean), 0.1 * (2 * j - 1), np.cos(lean)])
                    s.tube([base, tip], 0.005, len(self.colours) + 1, 6)
                x += 0.075

    def materials(self):
        return [*self.colours, mat.matte((0.85, 0.85, 0.85)), mat.glossy((0.1, 0.4, 0.7))]


def sample_toiletries(rng: np.random.Generator, style: Style) -> ToiletriesParams:
    pool = ("pump", "shampoo", "cup")
    items = tuple(p for p in pool if chance(rng, 0.7)) or ("pump",)
    return ToiletriesParams(items=items, colours=tuple(mat.plastic(rng, mat.GLAZES) for _ in range(2)))


__all__ = ["drape_path"]
