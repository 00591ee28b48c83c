"""Loose garments, soles and bags: one record per kind, plain data like
:mod:`datagen.people.catalogue` (whose tight garments they join in
:data:`datagen.people.garments.GARMENTS`).

A loose garment hangs (:mod:`datagen.people.drape`): a ``body`` piece grown from a body region
with an ease (``"top"``: torso and sleeves; ``"trousers"``: hips and legs) and/or a ``tail``
hanging from the waist in rings (a skirt, a coat's skirt). Ranges ``(lo, hi)`` are drawn
uniformly by :func:`datagen.people.garments.sample_garment`.
"""

from __future__ import annotations

import dataclasses

LOOSE_SLOTS = ("top", "bottom", "dress", "outer")  # "outer" goes over a top (layered)
FITS = ("tight", "regular", "loose")


@dataclasses.dataclass(frozen=True)
class LooseKind:
    """One garment that hangs. Its prior is ``prior + feminine * gender``, relative to the other
    kinds of its slot (for "outer": ``OUTER_CHANCE`` decides whether one is worn at all)."""

    name: str
    slot: str  # one of LOOSE_SLOTS
    label: str
    prior: float
    feminine: float = 0.0
    fit: str = "loose"  # one of FITS, as the scene JSON reports it
    body: str | None = None  # "top" or "trousers": a region piece; None: tail only
    tail: bool = False  # rings from the waist to ``hem``
    hem: tuple[float, float] = (0.4, 0.6)  # tail hem along the leg (leg_s)
    ease: tuple[float, float] = (0.02, 0.03)  # metres off the body (trousers: at the hem)
    flare: tuple[float, float] = (0.0, 0.0)  # tail: metres wider at the hem
    sleeve: tuple[float, float] | None = None  # top: sleeve end along the arm (arm_s)
    top_hem: tuple[float, float] = (0.0, 0.05)  # top without a tail: metres below the hips
    leg: tuple[float, float] = (0.93, 0.98)  # trousers: hem along the leg
    open_chance: float = 0.0  # chance the front hangs open
    hood: bool = False  # a lowered hood on the upper back
    gap: float = 0.01  # metres the collision keeps it outside the body
    denim: float = 0.0
    collar: float = 0.0  # top: chance of a collar (stand or turned down; lapels if open)

    def __post_init__(self) -> None:
        if self.slot not in LOOSE_SLOTS:
            raise ValueError(f"loose garment {self.name!r}: unknown slot {self.slot!r}")
        if self.fit not in FITS:
            raise ValueError(f"loose garment {self.name!r}: unknown fit {self.fit!r}")


LOOSE_KINDS: tuple[LooseKind, ...] = (
    # Outer layers, as worn indoors: a cardigan or an open jacket far more often than a coat.
    LooseKind("coat", "outer", "Coat", 0.35, body="top", tail=True, hem=(0.3, 0.75),
              ease=(0.022, 0.035), flare=(0.04, 0.12), sleeve=(0.9, 0.98), open_chance=0.45,
              gap=0.02, collar=1.0),
    LooseKind("open_jacket", "outer", "Open jacket", 0.8, body="top", ease=(0.018, 0.03),
              sleeve=(0.9, 0.97), top_hem=(0.04, 0.12), open_chance=1.0, gap=0.018,
              collar=0.9),
    LooseKind("cardigan", "outer", "Cardigan", 0.8, feminine=0.5, fit="regular", body="top",
              ease=(0.015, 0.025), sleeve=(0.9, 0.97), top_hem=(0.04, 0.14), open_chance=1.0,
              gap=0.016),
    LooseKind("hoodie", "top", "Hoodie", 0.7, fit="regular", body="top", ease=(0.015, 0.025),
              sleeve=(0.9, 0.98), top_hem=(0.02, 0.08), hood=True, gap=0.012),
    # A woven shirt or blouse, untucked, hangs 1-3 cm off the chest and back; its sleeves run
    # from rolled to the elbow to the wrist.
    LooseKind("shirt", "top", "Shirt", 1.3, fit="regular", body="top", ease=(0.014, 0.028),
              sleeve=(0.45, 0.97), top_hem=(0.03, 0.1), gap=0.01),
    LooseKind("jumper", "top", "Jumper", 1.0, fit="regular", body="top", ease=(0.018, 0.03),
              sleeve=(0.9, 0.97), top_hem=(0.0, 0.06), gap=0.012),
    # Kept 1.6 cm off the body: closer, a sitter's lap crease traps cloth inside the thighs.
    LooseKind("straight_trousers", "bottom", "Straight trousers", 1.8, fit="regular",
              body="trousers", ease=(0.045, 0.06), leg=(0.94, 0.99), gap=0.016, denim=0.35),
    LooseKind("wide_trousers", "bottom", "Wide trousers", 0.7, feminine=0.4, body="trousers",
              ease=(0.07, 0.11), leg=(0.95, 1.0), gap=0.006, denim=0.25),
    # The catalogue's skirt and dress hang as cloth too (the dress keeps its fitted top).
    # Hems stop above the ankle (leg_s 1): a longer one would pool on the floor like a plinth.
    LooseKind("skirt", "bottom", "Skirt", 0.0, tail=True, hem=(0.3, 0.86), ease=(0.004, 0.006),
              flare=(0.03, 0.16), gap=0.005),
    LooseKind("dress", "dress", "Dress", 0.0, tail=True, hem=(0.45, 0.86), ease=(0.006, 0.008),
              flare=(0.04, 0.18), gap=0.006),
)
LOOSE_CATALOGUE = {k.name: k for k in LOOSE_KINDS}
OUTERS = tuple(k.name for k in LOOSE_KINDS if k.slot == "outer")
# Chance of a layer over the top, by age group; only over the thin tops.
OUTER_CHANCE = {"child": 0.25, "adult": 0.5, "elder": 0.6}
UNDER_OUTER = ("tshirt", "long_sleeve", "tank")

# Soles: metres under the foot at the toes and at the heel.
SOLE_TOE = (0.008, 0.014)
SOLE_HEEL = (0.012, 0.035)

BAGS = ("shoulder_bag", "backpack", "handbag")
BAG_CHANCE = 0.25  # of adults and elders; children carry a backpack half as often
BAG_PRIOR = {"shoulder_bag": 1.0, "backpack": 1.0, "handbag": 0.3}
BAG_FEMININE = {"shoulder_bag": 0.5, "backpack": 0.0, "handbag": 1.2}
