"""Potted plants of several sizes: a succulent rosette, a leafy table plant, a snake plant of
upright blades and a tall floor plant with broad leaves on stems. Leaves are thin curved
cards (a spine swept with a flat section whose width follows the leaf's outline), not balls."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, choose
from datagen.rooms.clutter.tableware import vessel
from datagen.rooms.furniture import Style
from datagen.rooms.shapes import circle, rectangle
from datagen.spec import Material

LEAF_STATIONS = 7


def leaf_widths(width: float, stations: int = LEAF_STATIONS, blunt: float = 0.12) -> np.ndarray:
    """(stations, 2) section scales: a pointed oval outline of maximum ``width`` and a thin
    constant thickness."""
    t = np.linspace(0.0, 1.0, stations)
    w = width * np.maximum(np.sin(np.pi * (0.08 + 0.88 * t)) ** 0.8, blunt)
    return np.stack([w / 2, np.full(stations, 0.0012)], 1)


def pot_parts(s, radius: float, height: float, pot_slot: int, soil_slot: int) -> None:
    """A tapered pot with a rim, soil just below the rim."""
    r, h = radius, height
    s.lathe(vessel([(0.75 * r, 0.0), (0.78 * r, 0.005), (r * 0.95, h * 0.85), (r, h * 0.86), (r, h)], 0.006, 0.01),
            pot_slot, 24)
    s.cylinder((0, 0, h * 0.8), r * 0.93, h * 0.1, soil_slot, 20)


@dataclasses.dataclass(frozen=True)
class PlantParams(ClutterParams):
    """A potted plant: ``leaves`` rows (yaw, pitch, length, width, droop, height of the leaf's
    base above the soil) around the stem(s)."""

    category: ClassVar[str] = "potted_plant"
    LEAF_THICKNESS: ClassVar[float] = 0.0012  # half thickness of a leaf card
    pot_r: float
    pot_h: float
    leaves: tuple[tuple[float, float, float, float, float, float], ...]
    stem_h: float
    pot: Material
    foliage: Material

    def parts(self, s) -> None:
        pot_parts(s, self.pot_r, self.pot_h, 0, 2)
        soil = self.pot_h * 0.9
        if self.stem_h > 0:
            s.rod((0, 0, soil - 0.01), (0, 0, soil + self.stem_h), 0.008, 3, 6)
        leaves = np.asarray(self.leaves, float).reshape(-1, 6)
        yaw, pitch, length, width, droop, z = leaves.T
        bases = np.stack([0.02 * np.cos(yaw), 0.02 * np.sin(yaw), soil + z], 1)
        # All leaves in one batched sweep (one call per plant, not per leaf).
        t = np.linspace(0.0, 1.0, LEAF_STATIONS)
        horiz = np.stack([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch)], 1)
        spines = np.empty((len(leaves), LEAF_STATIONS, 3))
        spines[..., :2] = bases[:, None, :2] + (length[:, None, None] * t[None, :, None]) * horiz[:, None, :]
        spines[..., 2] = bases[:, None, 2] + length[:, None] * t * np.sin(pitch)[:, None] - droop[:, None] * t ** 2
        outline = leaf_widths(1.0)
        scales = np.stack([np.outer(width, outline[:, 0]),
                           np.broadcast_to(outline[:, 1] * self.LEAF_THICKNESS / outline[0, 1],
                                           (len(leaves), LEAF_STATIONS))], -1)
        sides = np.stack([-np.sin(yaw), np.cos(yaw), np.zeros(len(yaw))], 1)
        s.sweep_many(spines, rectangle(1.0, 1.0), 1, scales, sides)
        raised = z > 0.02
        if raised.any():
            stalks = np.stack([np.c_[np.zeros((raised.sum(), 2)), soil + z[raised] - 0.01], bases[raised]], 1)
            s.sweep_many(stalks, circle(4), 3, 0.003, sides[raised])

    def materials(self):
        return [self.pot, self.foliage, mat.soil(), mat.matte((0.12, 0.18, 0.05))]


def _leaves(rng, n: int, length: float, width: float, pitch: tuple[float, float], droop: float,
            spread: float) -> tuple:
    golden = np.pi * (3 - np.sqrt(5))
    out = []
    for k in range(n):
        f = k / max(n - 1, 1)
        out.append((float(k * golden + rng.uniform(-0.2, 0.2)), pitch[0] + (pitch[1] - pitch[0]) * f,
                    length * (0.8 + 0.3 * (1 - f)), width, droop * (1.2 - f), spread * f))
    return tuple(out)


def sample_potted_plant(rng: np.random.Generator, style: Style) -> PlantParams:
    """A table or shelf plant (15-45 cm)."""
    r = choose(rng, (0.06, 0.075, 0.09))
    length = choose(rng, (0.12, 0.16, 0.2))
    n = int(choose(rng, (8, 11, 14)))
    return PlantParams(pot_r=r, pot_h=r * 1.5, leaves=_leaves(rng, n, length, length * 0.45, (0.15, 1.0),
                                                             length * 0.35, 0.08),
                       stem_h=0.0, pot=mat.ceramic(rng), foliage=mat.foliage(rng))


@dataclasses.dataclass(frozen=True)
class SucculentParams(PlantParams):
    category: ClassVar[str] = "succulent"
    LEAF_THICKNESS: ClassVar[float] = 0.004  # fleshy leaves


def sample_succulent(rng: np.random.Generator, style: Style) -> SucculentParams:
    """A small rosette of thick pointed leaves in a little pot (shelf size, 6-12 cm)."""
    r = choose(rng, (0.035, 0.045, 0.055))
    length = r * 1.1
    n = int(choose(rng, (10, 14)))
    leaves = tuple((float(k * 2.4), 0.25 + 0.9 * k / n, length * (1 - 0.4 * k / n), length * 0.5, 0.0, 0.004 * k / n)
                   for k in range(n))
    return SucculentParams(pot_r=r, pot_h=r * 1.2, leaves=leaves, stem_h=0.0, pot=mat.ceramic(rng),
                           foliage=mat.foliage(rng))


@dataclasses.dataclass(frozen=True)
class SnakePlantParams(PlantParams):
    category: ClassVar[str] = "snake_plant"


def sample_snake_plant(rng: np.random.Generator, style: Style) -> SnakePlantParams:
    """Upright sword blades (40-90 cm) in a floor or counter pot."""
    r = choose(rng, (0.09, 0.12, 0.15))
    height = choose(rng, (0.4, 0.6, 0.8))
    n = int(choose(rng, (7, 10, 13)))
    leaves = tuple((float(k * 2.4), float(1.35 - 0.25 * (k % 3) / 2), height * (0.6 + 0.4 * ((k * 7) % 5) / 4),
                    r * 0.5, 0.02, 0.0) for k in range(n))
    return SnakePlantParams(pot_r=r, pot_h=r * 1.4, leaves=leaves, stem_h=0.0, pot=mat.ceramic(rng),
                            foliage=mat.foliage(rng))


@dataclasses.dataclass(frozen=True)
class FloorPlantParams(PlantParams):
    category: ClassVar[str] = "floor_plant"


def sample_floor_plant(rng: np.random.Generator, style: Style) -> FloorPlantParams:
    """A tall floor plant (0.9-1.6 m): a stem with broad drooping leaves up its length."""
    r = choose(rng, (0.15, 0.18, 0.22))
    stem = choose(rng, (0.6, 0.9, 1.2))
    length = choose(rng, (0.3, 0.38))
    n = int(choose(rng, (12, 16, 20)))
    golden = np.pi * (3 - np.sqrt(5))
    leaves = tuple((float(k * golden), float(0.1 + 0.6 * k / n), length, length * 0.55, length * 0.3,
                    stem * (0.3 + 0.7 * k / n)) for k in range(n))
    return FloorPlantParams(pot_r=r, pot_h=r * 1.3, leaves=leaves, stem_h=stem, pot=mat.ceramic(rng),
                            foliage=mat.foliage(rng))
