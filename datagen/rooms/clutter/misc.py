"""Boxes and bins (storage box, woven basket, waste bin), toys (blocks, ball, teddy bear),
shoes by the door (a pair of shoes or boots) and bags (backpack, handbag)."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.clutter.tableware import arc_path, vessel
from datagen.rooms.furniture import Style
from datagen.rooms.geometry import rotation_x, rotation_z
from datagen.rooms.shapes import circle, rounded_rectangle
from datagen.spec import Material


@dataclasses.dataclass(frozen=True)
class StorageBoxParams(ClutterParams):
    """A lidded storage box (card, plastic or fabric), with a label on the front."""

    category: ClassVar[str] = "storage_box"
    width: float
    depth: float
    height: float
    body: Material
    label: Material

    def parts(self, s) -> None:
        w, d, h = self.width, self.depth, self.height
        s.cushion((-w / 2, -d / 2, 0.0), (w / 2, d / 2, h - 0.03), 0.004, 0)
        s.cushion((-w / 2 - 0.005, -d / 2 - 0.005, h - 0.035), (w / 2 + 0.005, d / 2 + 0.005, h), 0.004, 0)
        s.box((-w * 0.2, d / 2, h * 0.35), (w * 0.2, d / 2 + 0.001, h * 0.6), 1)

    def materials(self):
        return [self.body, self.label]


def sample_storage_box(rng: np.random.Generator, style: Style) -> StorageBoxParams:
    w = choose(rng, (0.3, 0.38, 0.45))
    body = choose(rng, (mat.paper((0.55, 0.40, 0.25)), mat.paper((0.72, 0.70, 0.66)), mat.plastic(rng, mat.GLAZES),
                        mat.textile(rng, 0.0)))
    return StorageBoxParams(width=w, depth=w * choose(rng, (0.65, 0.75)), height=w * choose(rng, (0.5, 0.65)), body=body,
                            label=mat.paper((0.85, 0.83, 0.78)))


@dataclasses.dataclass(frozen=True)
class BasketParams(ClutterParams):
    """A woven basket: an oval flared tub with a thick rim and two handles at the ends."""

    category: ClassVar[str] = "basket"
    length: float
    width: float
    height: float
    weave: Material

    def parts(self, s) -> None:
        a, h = self.length / 2, self.height
        ratio = self.width / self.length
        s.lathe(vessel([(a * 0.85, 0.0), (a * 0.88, 0.01), (a, h)], 0.008, 0.012), 0, 28, scale_xy=(1.0, ratio))
        rim = np.array([a - 0.004, h]) + 0.008 * circle(6)
        s.lathe(rim, 0, 28, scale_xy=(1.0, ratio), wrap=True)
        for sx in (-1, 1):
            path = arc_path((0.0, 0.0, h), a * 0.35, 0.05, 0.0, np.pi, 7) @ rotation_z(np.pi / 2).T
            s.tube(path + np.array([sx * a * 0.98, 0.0, 0.0]), 0.007, 0, 6)

    def materials(self):
        return [self.weave]


def sample_basket(rng: np.random.Generator, style: Style) -> BasketParams:
    L = choose(rng, (0.3, 0.38, 0.45))
    tone = choose(rng, ((0.55, 0.40, 0.22), (0.40, 0.28, 0.14), (0.70, 0.62, 0.48), (0.2, 0.2, 0.2)))
    weave = Material(tone, tuple(c * 0.55 for c in tone), 0.012, 0.9, kind="fabric", pattern="checks",
                     params={"duty": 0.5, "angle_deg": 0.0})
    return BasketParams(length=L, width=L * choose(rng, (0.65, 0.8)), height=L * choose(rng, (0.45, 0.6)), weave=weave)


@dataclasses.dataclass(frozen=True)
class WasteBinParams(ClutterParams):
    """A waste bin: an open tub, round or square, with a thin rim."""

    category: ClassVar[str] = "waste_bin"
    radius: float
    height: float
    square: bool
    body: Material

    def parts(self, s) -> None:
        r, h = self.radius, self.height
        segments = 4 if self.square else 28
        rot = rotation_z(np.pi / 4) if self.square else None
        scale = np.sqrt(2) if self.square else 1.0
        s.lathe(vessel([(r * 0.85 * scale, 0.0), (r * scale, h)], 0.004, 0.008), 0, segments, rotation=rot)

    def materials(self):
        return [self.body]


def sample_waste_bin(rng: np.random.Generator, style: Style) -> WasteBinParams:
    return WasteBinParams(radius=choose(rng, (0.1, 0.12, 0.14)), height=choose(rng, (0.26, 0.3, 0.35)), square=chance(rng, 0.3),
                          body=mat.metal(rng) if chance(rng, 0.4) else mat.plastic(rng, mat.GLAZES))


@dataclasses.dataclass(frozen=True)
class BlocksParams(ClutterParams):
    """Toy blocks: ``blocks`` rows (x, y, z, edge, yaw, colour slot), a small tower and strays."""

    category: ClassVar[str] = "toy_blocks"
    blocks: tuple[tuple[float, float, float, float, float, int], ...]
    colours: tuple[Material, ...]

    def parts(self, s) -> None:
        for x, y, z, e, yaw, slot in self.blocks:
            s.oriented_box((x, y, z + e / 2), (e, e, e), rotation_z(yaw), slot)

    def materials(self):
        return list(self.colours)


def sample_toy_blocks(rng: np.random.Generator, style: Style) -> BlocksParams:
    e = choose(rng, (0.04, 0.05))
    colours = tuple(mat.plastic(rng, mat.BRIGHT[:5], glossy=False) for _ in range(3))
    blocks = []
    tower = int(rng.integers(1, 4))
    for k in range(tower):
        blocks.append((0.0, 0.0, k * e, e, choose(rng, (0.0, 0.2, -0.15)), k % 3))
    for k in range(int(rng.integers(1, 5))):
        a = 2 * np.pi * k / 4 + 0.5
        blocks.append((e * 1.8 * np.cos(a), e * 1.8 * np.sin(a), 0.0, e, choose(rng, (0.0, 0.4, 0.8)), (k + 1) % 3))
    return BlocksParams(blocks=tuple(blocks), colours=colours)


@dataclasses.dataclass(frozen=True)
class BallParams(ClutterParams):
    """A ball (play, football or beach) with two-tone panels."""

    category: ClassVar[str] = "ball"
    radius: float
    a: Material
    b: Material

    def parts(self, s) -> None:
        r = self.radius
        s.superellipsoid((0, 0, r), (r, r, r), 0, 1.0, 1.0, 10, 20)
        s.lathe(np.array([r * 1.002, 0.0]) + np.array([0.002, 0.01]) * circle(4),
                1, 20, offset=(0, 0, r), wrap=True)

    def materials(self):
        return [self.a, self.b]


def sample_ball(rng: np.random.Generator, style: Style) -> BallParams:
    return BallParams(radius=choose(rng, (0.07, 0.1, 0.11)), a=mat.plastic(rng), b=mat.plastic(rng))


SNOUT = Material((0.75, 0.70, 0.60), (0.52, 0.49, 0.42), 0.004, 1.0, kind="fabric", pattern="plain",
                 params={"duty": 0.5, "angle_deg": 0.0})


@dataclasses.dataclass(frozen=True)
class TeddyParams(ClutterParams):
    """A sitting teddy bear facing +y: body, head, snout, ears, arms and legs."""

    category: ClassVar[str] = "teddy_bear"
    height: float
    fur: Material

    def parts(self, s) -> None:
        h = self.height
        u = h / 0.3
        s.superellipsoid((0, 0, 0.075 * u), (0.065 * u, 0.055 * u, 0.08 * u), 0, 1.0, 1.0, 7, 14)
        s.superellipsoid((0, 0.005 * u, 0.2 * u), (0.055 * u, 0.05 * u, 0.05 * u), 0, 1.0, 1.0, 7, 14)
        s.superellipsoid((0, 0.05 * u, 0.19 * u), (0.022 * u, 0.02 * u, 0.016 * u), 1, 1.0, 1.0, 4, 10)
        for sx in (-1, 1):
            s.superellipsoid((sx * 0.04 * u, 0.0, 0.245 * u), (0.018 * u, 0.01 * u, 0.018 * u), 0, 1.0, 1.0, 4, 10)
            s.superellipsoid((sx * 0.065 * u, 0.02 * u, 0.1 * u), (0.022 * u, 0.022 * u, 0.05 * u), 0, 1.0, 1.0, 5, 10,
                             rotation=rotation_x(0.5))
            s.superellipsoid((sx * 0.035 * u, 0.06 * u, 0.025 * u), (0.025 * u, 0.05 * u, 0.025 * u), 0, 1.0, 1.0, 5, 10)
            s.ellipsoid((sx * 0.018 * u, 0.048 * u, 0.21 * u), (0.005 * u,) * 3, 2, subdivisions=0)

    def materials(self):
        return [self.fur, SNOUT, mat.glossy((0.01, 0.01, 0.01))]


def sample_teddy_bear(rng: np.random.Generator, style: Style) -> TeddyParams:
    tone = choose(rng, ((0.40, 0.25, 0.12), (0.60, 0.45, 0.28), (0.70, 0.68, 0.62), (0.25, 0.14, 0.07)))
    fur = Material(tone, tuple(c * 0.6 for c in tone), 0.004, 1.0, kind="carpet")
    return TeddyParams(height=choose(rng, (0.22, 0.3, 0.38)), fur=fur)


@dataclasses.dataclass(frozen=True)
class ShoesParams(ClutterParams):
    """A pair of shoes (or ankle boots) side by side, toes at +y, a little splayed."""

    category: ClassVar[str] = "shoes"
    length: float
    shaft: float  # boot shaft height above the shoe (0 for shoes)
    heel: float
    upper: Material
    sole: Material

    def parts(self, s) -> None:
        L = self.length
        w = L * 0.36
        for sx in (-1, 1):
            rot = rotation_z(-sx * 0.08)
            c = np.array([sx * w * 0.65, 0.0, 0.0])
            outline = rounded_rectangle(w / 2, L / 2, w * 0.45, 4)
            s.prism(outline, 0.0, 0.012, 1, offset=c, rotation=rot)
            s.oriented_box(c + rot @ np.array([0.0, -L / 2 + 0.035, self.heel / 2]), (w * 0.7, 0.06, self.heel), rot, 1)
            z0 = max(0.012, self.heel)
            s.superellipsoid(c + rot @ np.array([0.0, 0.02 * L, z0]), (w * 0.48, L * 0.47, L * 0.27), 0, 0.7, 0.8, 6, 16,
                             rotation=rot)
            if self.shaft > 0:
                s.frustum(c + rot @ np.array([0.0, -L * 0.25, z0]), w * 0.45, w * 0.42, self.shaft + L * 0.25, 0, 14)
            else:
                s.superellipsoid(c + rot @ np.array([0.0, -L * 0.12, z0 + L * 0.2]), (w * 0.32, L * 0.2, 0.008), 1, 1.0,
                                 1.0, 4, 12, rotation=rot)

    def materials(self):
        return [self.upper, self.sole]


def sample_shoes(rng: np.random.Generator, style: Style) -> ShoesParams:
    boots = chance(rng, 0.3)
    upper = mat.leather(rng) if chance(rng, 0.5) else mat.textile(rng, 0.0)
    return ShoesParams(length=choose(rng, (0.25, 0.27, 0.29)), shaft=choose(rng, (0.12, 0.2)) if boots else 0.0,
                       heel=choose(rng, (0.012, 0.025, 0.04)) if boots or chance(rng, 0.3) else 0.012, upper=upper,
                       sole=mat.matte(choose(rng, ((0.02, 0.02, 0.02), (0.75, 0.74, 0.7), (0.35, 0.2, 0.1)))))


@dataclasses.dataclass(frozen=True)
class BackpackParams(ClutterParams):
    """A backpack standing upright, straps at -y: a soft body, a front pocket, a top handle and
    shoulder straps."""

    category: ClassVar[str] = "backpack"
    width: float
    height: float
    depth: float
    body: Material
    trim: Material

    def parts(self, s) -> None:
        w, h, d = self.width, self.height, self.depth
        s.superellipsoid((0, 0, h / 2), (w / 2, d / 2, h / 2), 0, 0.45, 0.35, 8, 20)
        s.superellipsoid((0, d / 2 - 0.01, h * 0.32), (w * 0.38, 0.045, h * 0.2), 1, 0.4, 0.35, 6, 16)
        s.tube(arc_path((0, -d * 0.1, h * 0.98), 0.04, 0.03, 0.0, np.pi, 7), 0.008, 1, 6)
        for sx in (-1, 1):
            x = sx * w * 0.25
            s.sweep(np.array([[x, -d / 2 + 0.02, h * 0.9], [x, -d / 2 - 0.035, h * 0.7], [x * 1.1, -d / 2 - 0.04, h * 0.4],
                              [x * 1.2, -d / 2 + 0.005, h * 0.12]]), rounded_rectangle(0.03, 0.006, 0.004, 2), 1, side=(1, 0, 0))

    def materials(self):
        return [self.body, self.trim]


def sample_backpack(rng: np.random.Generator, style: Style) -> BackpackParams:
    w = choose(rng, (0.28, 0.32))
    return BackpackParams(width=w, height=w * choose(rng, (1.35, 1.5)), depth=choose(rng, (0.16, 0.2)),
                          body=mat.textile(rng, 0.15), trim=mat.matte((0.03, 0.03, 0.03)))


@dataclasses.dataclass(frozen=True)
class HandbagParams(ClutterParams):
    """A handbag: a trapezoid body wider at the base, a flap and two handles."""

    category: ClassVar[str] = "handbag"
    width: float
    height: float
    depth: float
    body: Material
    metal: Material

    def parts(self, s) -> None:
        w, h, d = self.width, self.height, self.depth
        outline = rounded_rectangle(w / 2, h / 2, 0.02, 3)
        outline = outline * np.c_[1.0 - 0.12 * (outline[:, 1] / (h / 2)), np.ones(len(outline))]
        s.prism(outline, -d / 2, d / 2, 0, offset=(0, 0, h / 2), rotation=rotation_x(np.pi / 2))
        for sy in (-1, 1):
            s.tube(arc_path((0.0, sy * d * 0.3, h), w * 0.28, h * 0.45, 0.0, np.pi, 9), 0.006, 0, 6)
        s.box((-0.012, d / 2, h * 0.6), (0.012, d / 2 + 0.004, h * 0.68), 1)

    def materials(self):
        return [self.body, self.metal]


def sample_handbag(rng: np.random.Generator, style: Style) -> HandbagParams:
    w = choose(rng, (0.28, 0.32, 0.36))
    return HandbagParams(width=w, height=w * choose(rng, (0.7, 0.8)), depth=choose(rng, (0.1, 0.13)),
                         body=mat.leather(rng), metal=mat.metal(rng, ((0.70, 0.50, 0.20), (0.85, 0.85, 0.86))))
