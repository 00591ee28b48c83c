"""Discrete material palettes for clutter: a fixed list of tones per use (no jitter), so that
items drawn apart can still share parameters, prototypes and Blender materials.

Kinds are ``datagen.spec.MATERIAL_KINDS``: ceramic glazes, paper (pages, card, printed labels),
leather, foliage, glass, metal, fabric, plastic.
"""

from __future__ import annotations

import numpy as np

from datagen.rooms.clutter.base import choose
from datagen.spec import Material

GLAZES = ((0.78, 0.77, 0.74), (0.70, 0.68, 0.62), (0.08, 0.09, 0.10), (0.12, 0.22, 0.40),
          (0.45, 0.16, 0.08), (0.30, 0.42, 0.33), (0.62, 0.50, 0.30), (0.55, 0.55, 0.56),
          (0.70, 0.52, 0.45), (0.20, 0.30, 0.32))
BRIGHT = ((0.60, 0.05, 0.04), (0.05, 0.20, 0.55), (0.70, 0.50, 0.02), (0.05, 0.35, 0.10),
          (0.55, 0.20, 0.40), (0.05, 0.05, 0.05), (0.75, 0.75, 0.73), (0.70, 0.25, 0.04))
COVERS = ((0.35, 0.04, 0.04), (0.04, 0.08, 0.25), (0.05, 0.18, 0.08), (0.55, 0.45, 0.30),
          (0.05, 0.05, 0.05), (0.70, 0.68, 0.62), (0.60, 0.30, 0.05), (0.20, 0.10, 0.20),
          (0.10, 0.30, 0.35), (0.65, 0.12, 0.08), (0.40, 0.40, 0.42), (0.70, 0.55, 0.10))
TEXTILES = ((0.74, 0.74, 0.72), (0.55, 0.45, 0.32), (0.28, 0.28, 0.29), (0.03, 0.05, 0.14),
            (0.03, 0.22, 0.24), (0.60, 0.38, 0.04), (0.40, 0.10, 0.03), (0.70, 0.30, 0.35),
            (0.10, 0.20, 0.50), (0.75, 0.70, 0.60), (0.10, 0.22, 0.08), (0.06, 0.06, 0.065))
LEAVES = ((0.04, 0.16, 0.03), (0.06, 0.20, 0.05), (0.10, 0.20, 0.05), (0.03, 0.10, 0.03),
          (0.12, 0.22, 0.10))
FRUIT = ((0.50, 0.05, 0.02), (0.62, 0.42, 0.02), (0.12, 0.35, 0.03), (0.70, 0.28, 0.02),
         (0.65, 0.55, 0.08))


def _shade(rgb, factor: float) -> tuple[float, float, float]:
    return tuple(float(c) for c in np.clip(np.asarray(rgb) * factor, 0.003, 0.95))


def ceramic(rng: np.random.Generator, tones=GLAZES) -> Material:
    rgb = choose(rng, tones)
    return Material(rgb, _shade(rgb, 0.92), 0.02, 0.15, kind="ceramic",
                    params={"glaze": 0.7})


def plastic(rng: np.random.Generator, tones=BRIGHT, glossy: bool = True) -> Material:
    rgb = choose(rng, tones)
    return Material(rgb, _shade(rgb, 0.9), 0.05, 0.25 if glossy else 0.6, kind="plastic")


def matte(rgb) -> Material:
    """A fixed matte plastic of colour ``rgb`` (rubber, soot, housings)."""
    return Material(tuple(rgb), _shade(rgb, 0.9), 0.05, 0.6, kind="plastic")


def glossy(rgb) -> Material:
    return Material(tuple(rgb), _shade(rgb, 0.9), 0.05, 0.15, kind="plastic")


def metal(rng: np.random.Generator, tones=((0.62, 0.62, 0.64), (0.85, 0.85, 0.86), (0.05, 0.05, 0.05),
                                           (0.70, 0.50, 0.20))) -> Material:
    rgb = choose(rng, tones)
    return Material(rgb, _shade(rgb, 0.85), 0.02, 0.25, kind="metal", metallic=1.0)


def steel() -> Material:
    return Material((0.62, 0.62, 0.64), (0.55, 0.55, 0.57), 0.02, 0.22, kind="metal", metallic=1.0)


def glass(tint=(0.9, 0.93, 0.92)) -> Material:
    return Material(tuple(tint), tuple(tint), 1.0, 0.02, kind="glass", transmission=1.0)


def paper(rgb=(0.78, 0.75, 0.66)) -> Material:
    """Plain paper or card (pages, cardboard)."""
    return Material(tuple(rgb), _shade(rgb, 0.9), 0.002, 0.85, kind="paper")


def printed(rng: np.random.Generator, tones=BRIGHT) -> Material:
    """Printed card or label: a coloured block and text-like marks (the paper kind's "print")."""
    return Material((0.78, 0.76, 0.70), choose(rng, tones), 0.08, 0.6, kind="paper", pattern="print")


def picture(rng: np.random.Generator) -> Material:
    """A photo or print in a frame: two tones in broad mottled or wavy shapes."""
    a, b = choose(rng, COVERS + TEXTILES), choose(rng, LEAVES + GLAZES + BRIGHT)
    return Material(a, b, choose(rng, (0.03, 0.05, 0.08)), 0.5, kind="fabric", pattern=choose(rng, ("noise", "waves")),
                    params={"duty": 0.5, "angle_deg": 30.0})


def cover(rng: np.random.Generator) -> Material:
    """A book cover: cloth, card or (rarely) leather, in a discrete tone."""
    rgb = choose(rng, COVERS)
    if rng.random() < 0.15:
        return leather_of(rgb)
    return Material(rgb, _shade(rgb, 0.8), 0.004, 0.7, kind="paper")


def leather_of(rgb) -> Material:
    return Material(tuple(rgb), _shade(rgb, 0.7), 0.006, 0.45, kind="leather")


def leather(rng: np.random.Generator) -> Material:
    return leather_of(choose(rng, ((0.02, 0.02, 0.02), (0.25, 0.10, 0.04), (0.40, 0.10, 0.03),
                                   (0.55, 0.42, 0.28), (0.22, 0.02, 0.04))))


def textile(rng: np.random.Generator, patterned: float = 0.3, tones=TEXTILES) -> Material:
    """Cloth: plain weave, or stripes / checks in two tones."""
    rgb = choose(rng, tones)
    if rng.random() < patterned:
        second = choose(rng, tones)
        pattern = choose(rng, ("stripes", "checks"))
        return Material(rgb, second, choose(rng, (0.02, 0.04, 0.08)), 0.9, kind="fabric", pattern=pattern,
                        params={"duty": 0.5, "angle_deg": 0.0})
    return Material(rgb, _shade(rgb, 0.7), 0.004, 0.9, kind="fabric", pattern="plain",
                    params={"duty": 0.5, "angle_deg": 0.0})


def wood_of(rng: np.random.Generator) -> Material:
    rgb = choose(rng, ((0.45, 0.28, 0.13), (0.16, 0.08, 0.04), (0.62, 0.50, 0.34), (0.60, 0.40, 0.18)))
    return Material(rgb, _shade(rgb, 0.7), 0.04, 0.5, kind="wood", pattern="grain")


def foliage(rng: np.random.Generator) -> Material:
    rgb = choose(rng, LEAVES)
    return Material(rgb, _shade(rgb, 1.6), 0.02, 0.5, kind="foliage",
                    params={"translucency": 0.3, "subsurface": 0.1})


def soil() -> Material:
    return Material((0.06, 0.035, 0.02), (0.04, 0.02, 0.012), 0.01, 1.0, kind="plaster")


def fruit(rng: np.random.Generator) -> Material:
    return glossy(choose(rng, FRUIT))


def screen_off() -> Material:
    return Material((0.01, 0.01, 0.012), (0.01, 0.01, 0.012), 1.0, 0.08, kind="plastic")


def screen_on(rng: np.random.Generator) -> Material:
    rgb = choose(rng, ((0.2, 0.3, 0.5), (0.4, 0.3, 0.2), (0.2, 0.4, 0.3), (0.45, 0.45, 0.5)))
    return Material(rgb, _shade(rgb, 0.3), 0.1, 0.1, kind="emission", emission_strength=0.8, pattern="noise")


def wax(rng: np.random.Generator) -> Material:
    rgb = choose(rng, ((0.80, 0.78, 0.70), (0.75, 0.70, 0.55), (0.55, 0.10, 0.08), (0.60, 0.62, 0.60)))
    return Material(rgb, _shade(rgb, 0.95), 0.05, 0.5, kind="plastic", params={"subsurface": 0.2})
