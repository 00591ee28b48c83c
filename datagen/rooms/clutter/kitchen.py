"""Kitchen items: kettle (spout, handle, lid), toaster, storage jars, a fruit bowl with fruit,
a cutting board and bottles of oil."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.clutter.tableware import arc_path, bottle_profile, vessel
from datagen.rooms.furniture import Style
from datagen.rooms.geometry import rotation_x
from datagen.rooms.shapes import circle, rounded_rectangle
from datagen.spec import Material


@dataclasses.dataclass(frozen=True)
class KettleParams(ClutterParams):
    """A kettle: a stove-top kettle (squat body, bow handle over the lid) or an electric jug on
    its base (side handle at -x); the spout points to +x."""

    category: ClassVar[str] = "kettle"
    radius: float
    height: float
    electric: bool
    body: Material
    trim: Material

    def parts(self, s) -> None:
        r, h = self.radius, self.height
        if self.electric:
            s.cylinder((0, 0, 0), r * 1.05, 0.02, 1, 24)
            z0 = 0.02
            prof = [(0.0, z0), (r * 0.92, z0), (r, z0 + 0.01), (r * 0.96, z0 + h * 0.6), (r * 0.82, z0 + h),
                    (0.0, z0 + h)]
        else:
            z0 = 0.0
            prof = [(0.0, 0.0), (r * 0.9, 0.0), (r, 0.02), (r, h * 0.4), (r * 0.8, h * 0.68),
                    (r * 0.45, h * 0.82), (0.0, h * 0.82)]
        s.lathe(prof, 0, 28)
        top = max(z for _, z in prof)
        s.lathe([(0.0, top), (r * 0.42, top), (r * 0.3, top + 0.02), (0.012, top + 0.025), (0.014, top + 0.04),
                 (0.0, top + 0.042)], 1, 20)
        spout = np.array([[r * 0.7, 0.0, z0 + h * 0.25], [r + 0.03, 0.0, z0 + h * 0.45],
                          [r + 0.06, 0.0, z0 + h * 0.72]])
        s.sweep(spout, circle(10), 0,
                scale=np.array([0.018, 0.013, 0.009]))
        if self.electric:
            s.tube(arc_path((-r * 0.9, 0.0, z0 + h * 0.5), 0.05, h * 0.4, np.pi / 2, 3 * np.pi / 2, 9), 0.011, 1, 8)
        else:
            s.tube(arc_path((0.0, 0.0, top + 0.01), r * 0.75, h * 0.35, 0.0, np.pi, 11), 0.008, 1, 8)

    def materials(self):
        return [self.body, self.trim]


def sample_kettle(rng: np.random.Generator, style: Style) -> KettleParams:
    electric = chance(rng, 0.6)
    return KettleParams(radius=choose(rng, (0.08, 0.09)), height=choose(rng, (0.2, 0.22)) if electric else 0.2,
                        electric=electric,
                        body=mat.metal(rng) if chance(rng, 0.5) else mat.plastic(rng, mat.BRIGHT[4:]),
                        trim=mat.matte((0.03, 0.03, 0.03)))


@dataclasses.dataclass(frozen=True)
class ToasterParams(ClutterParams):
    """A two- or four-slot toaster: rounded body, slots on top, a lever and a dial at the front."""

    category: ClassVar[str] = "toaster"
    width: float
    slots: int
    body: Material

    def parts(self, s) -> None:
        w, d, h = self.width, 0.17, 0.19
        s.superellipsoid((0, 0, h / 2), (w / 2, d / 2, h / 2), 0, 0.25, 0.3, 8, 20)
        rows = 1 if self.slots == 2 else 2
        for i in range(self.slots // rows):
            for j in range(rows):
                x = -w / 2 + w * (i + 0.5) / (self.slots // rows)
                y = (j - (rows - 1) / 2) * 0.06
                s.box((x - 0.013, y - 0.06, h - 0.001), (x + 0.013, y + 0.06, h + 0.0008), 1)
        s.box((w * 0.25, d / 2, h * 0.55), (w * 0.35, d / 2 + 0.02, h * 0.62), 1)

    def materials(self):
        return [self.body, mat.matte((0.02, 0.02, 0.02))]


def sample_toaster(rng: np.random.Generator, style: Style) -> ToasterParams:
    four = chance(rng, 0.3)
    return ToasterParams(width=0.3 if four else choose(rng, (0.26, 0.28)), slots=4 if four else 2,
                         body=mat.metal(rng) if chance(rng, 0.5) else mat.plastic(rng))


@dataclasses.dataclass(frozen=True)
class JarsParams(ClutterParams):
    """A row of storage jars (glass or ceramic) with lids, ``jars`` rows (radius, height)."""

    category: ClassVar[str] = "jars"
    jars: tuple[tuple[float, float], ...]
    body: Material
    lid: Material
    contents: Material
    see_through: bool

    def parts(self, s) -> None:
        x = 0.0
        for r, h in self.jars:
            cx = x + r
            s.lathe(vessel([(r - 0.003, 0.0), (r, 0.004), (r, h * 0.9), (r * 0.85, h * 0.95)], 0.003, 0.006),
                    0, 24, offset=(cx, 0, 0))
            s.cylinder((cx, 0, h * 0.93), r * 0.9, h * 0.07, 1, 24)
            if self.see_through:
                s.cylinder((cx, 0, 0.006), r - 0.0035, h * 0.5, 2, 20)
            x += 2 * r + 0.01

    def materials(self):
        return [self.body, self.lid, self.contents]


def sample_jars(rng: np.random.Generator, style: Style) -> JarsParams:
    n = int(rng.integers(1, 4))
    r, h = choose(rng, (0.045, 0.055, 0.065)), choose(rng, (0.12, 0.16, 0.2))
    graded = chance(rng, 0.5)
    jars = tuple((r, h * (1 - 0.2 * k) if graded else h) for k in range(n))
    glass = chance(rng, 0.6)
    return JarsParams(jars=jars, body=mat.glass() if glass else mat.ceramic(rng), lid=style.wood if chance(rng, 0.5)
                      else mat.metal(rng), contents=mat.matte(choose(rng, ((0.7, 0.6, 0.4), (0.25, 0.12, 0.05),
                                                                          (0.85, 0.83, 0.78), (0.5, 0.3, 0.1)))),
                      see_through=glass)


@dataclasses.dataclass(frozen=True)
class FruitBowlParams(ClutterParams):
    """A wide bowl holding fruit: ``fruit`` rows (x, y, z, radius, kind) with kind 0 = apple or
    orange (sphere), 1 = pear, 2 = banana."""

    category: ClassVar[str] = "fruit_bowl"
    radius: float
    fruit: tuple[tuple[float, float, float, float, int], ...]
    bowl: Material
    skins: tuple[Material, ...]

    def parts(self, s) -> None:
        r = self.radius
        a = np.linspace(0.0, np.pi / 2, 6)
        outer = [(0.45 * r, 0.0), (0.45 * r, 0.008)] + [(0.45 * r + 0.55 * r * np.sin(t), 0.008 + 0.4 * r * (1 - np.cos(t)))
                                                      for t in a[1:]]
        s.lathe(vessel(outer, 0.005, 0.014), 0, 32)
        for k, (x, y, z, fr, kind) in enumerate(self.fruit):
            slot = 1 + k % len(self.skins)
            if kind == 2:
                path = arc_path((x, y, z + fr * 2.2), fr * 3.2, fr * 2.2, -np.pi * 0.85, -np.pi * 0.15, 7)
                s.sweep(path, circle(8),
                        len(self.skins) + 1, scale=fr * np.array([0.35, 0.7, 0.9, 1.0, 0.9, 0.7, 0.35]))
            elif kind == 1:
                s.lathe([(0.0, 0.0), (fr * 0.8, fr * 0.25), (fr, fr * 0.8), (fr * 0.6, fr * 1.5), (fr * 0.35, fr * 1.9),
                         (0.0, fr * 2.0)], slot, 14, offset=(x, y, z))
            else:
                s.superellipsoid((x, y, z + fr), (fr, fr, fr * 0.92), slot, 1.0, 1.0, 6, 14)

    def materials(self):
        return [self.bowl, *self.skins, mat.glossy((0.7, 0.55, 0.05))]


def sample_fruit_bowl(rng: np.random.Generator, style: Style) -> FruitBowlParams:
    r = choose(rng, (0.12, 0.14, 0.16))
    n = int(rng.integers(3, 7))
    fruit = []
    for k in range(n):
        kind = int(choose(rng, (0, 0, 0, 1, 2)))
        fr = 0.036 if kind != 2 else 0.018
        ring = 0.0 if k == 0 else r * 0.45
        a = 2 * np.pi * k / max(n - 1, 1)
        fruit.append((ring * np.cos(a), ring * np.sin(a), 0.014 + (0.0 if k == 0 else 0.01), fr, kind))
    return FruitBowlParams(radius=r, fruit=tuple(fruit), bowl=mat.ceramic(rng) if chance(rng, 0.6) else style.wood,
                           skins=tuple(mat.fruit(rng) for _ in range(2)))


@dataclasses.dataclass(frozen=True)
class CuttingBoardParams(ClutterParams):
    """A wooden cutting board with a handle, lying flat or leaning against the wall behind."""

    category: ClassVar[str] = "cutting_board"
    width: float
    length: float
    leaning: bool
    wood: Material

    def parts(self, s) -> None:
        w, L, t = self.width, self.length, 0.02
        outline = rounded_rectangle(w / 2, L / 2, 0.02, 3)
        handle = rounded_rectangle(0.03, 0.04, 0.015, 3) + np.array([0.0, L / 2 + 0.03])
        if self.leaning:
            rot = rotation_x(np.pi / 2 + 0.2)  # standing, its top leaning back on the wall
            s.prism(outline, 0.0, t, 0, rotation=rot)
            s.prism(handle, 0.0, t, 0, rotation=rot)
        else:
            s.prism(outline, 0.0, t, 0)
            s.prism(handle, 0.0, t, 0)

    def materials(self):
        return [self.wood]


def sample_cutting_board(rng: np.random.Generator, style: Style) -> CuttingBoardParams:
    return CuttingBoardParams(width=choose(rng, (0.22, 0.25, 0.3)), length=choose(rng, (0.32, 0.38)),
                              leaning=chance(rng, 0.4), wood=mat.wood_of(rng))


@dataclasses.dataclass(frozen=True)
class OilBottlesParams(ClutterParams):
    """One to three tall bottles of oil or vinegar side by side, with coloured contents."""

    category: ClassVar[str] = "oil_bottles"
    bottles: tuple[tuple[float, float], ...]
    glass: Material
    oil: Material
    cap: Material

    def parts(self, s) -> None:
        x = 0.0
        for r, h in self.bottles:
            cx = x + r
            s.lathe(bottle_profile(r, h, 0.011, 0.7, 0.06), 0, 20, offset=(cx, 0, 0))
            s.cylinder((cx, 0, 0.004), r - 0.002, h * 0.55, 1, 20)
            s.cylinder((cx, 0, h - 0.025), 0.013, 0.026, 2, 12)
            x += 2 * r + 0.012

    def materials(self):
        return [self.glass, self.oil, self.cap]


def sample_oil_bottles(rng: np.random.Generator, style: Style) -> OilBottlesParams:
    n = int(rng.integers(1, 4))
    bottles = tuple((choose(rng, (0.028, 0.032)), choose(rng, (0.24, 0.28, 0.3))) for _ in range(n))
    return OilBottlesParams(bottles=bottles, glass=mat.glass(), cap=mat.metal(rng),
                            oil=mat.glossy(choose(rng, ((0.55, 0.40, 0.03), (0.30, 0.30, 0.02), (0.15, 0.03, 0.02)))))
