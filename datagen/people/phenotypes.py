"""Phenotype priors for Anny bodies and skin: who the people in the dataset are.

Anny's phenotype values are all in [0, 1]:

- ``gender``: 0 = male, 1 = female (Anny's blend anchors); we draw mostly near the ends (90%),
  sometimes in between.
- ``age``: anchors newborn/baby/child/young/old at -1/3, 0, 1/3, 2/3, 1, which MakeHuman (Anny's
  source) defines as 0 / 1 / 11 / 25 / 90 years; :func:`age_value` maps years -> value piecewise
  linearly. The age mix (recipe ``persons.age_mix``) picks a group: children 3-17 years,
  adults 18-69, elders 70-90.
- ``height``: not drawn directly. Anny's raw height range is huge (1.18-2.20 m at age 0.5, a 25-year
  old male at height 0.5 is 1.91 m), so we draw a real stature in metres and invert Anny's height
  (linear in the ``height`` value, tabulated by :class:`HeightTable`): adults N(1.75, 0.075) m male
  / N(1.62, 0.07) m female (European/world averages), children from a growth curve (WHO/CDC
  medians, sd 4.5%), elders 2 cm shorter.
- ``weight``, ``muscle``: N(0.5, 0.15) clipped to [0.1, 0.9] (children narrower);
  ``proportions`` N(0.5, 0.12) clipped to [0.2, 0.8].

Skin: tone interpolated between six Fitzpatrick-like linear-RGB albedos (I-VI, uniform over the
scale), roughness 0.35-0.6, subsurface weight 0.05-0.25 with radius scale 3-12 mm.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.spec import Material

AGE_GROUPS = ("child", "adult", "elder")
AGE_YEARS = {"child": (3.0, 17.0), "adult": (18.0, 69.0), "elder": (70.0, 90.0)}
# (value, years) anchors of Anny's age blend.
_AGE_ANCHORS = np.array([[0.0, 1.0], [1 / 3, 11.0], [2 / 3, 25.0], [1.0, 90.0]])
# Median stature (m) by age in years, sexes averaged (WHO/CDC growth charts, rounded).
_GROWTH = np.array([[2, 0.87], [4, 1.03], [6, 1.16], [8, 1.28], [10, 1.39], [12, 1.51],
                    [14, 1.63], [16, 1.70], [18, 1.70]])
ADULT_STATURE = {"male": (1.75, 0.075), "female": (1.62, 0.07)}

SKIN_TONES = np.array([  # linear RGB albedo, Fitzpatrick I..VI
    [0.72, 0.52, 0.43], [0.62, 0.43, 0.33], [0.50, 0.33, 0.23],
    [0.36, 0.22, 0.14], [0.21, 0.12, 0.07], [0.10, 0.055, 0.035],
])


def age_value(years: float) -> float:
    return float(np.interp(years, _AGE_ANCHORS[:, 1], _AGE_ANCHORS[:, 0]))


def age_years(value: float) -> float:
    return float(np.interp(value, _AGE_ANCHORS[:, 0], _AGE_ANCHORS[:, 1]))


def target_stature(rng: np.random.Generator, years: float, gender: float) -> float:
    """A realistic standing height (m) for a person of this age and gender value."""
    male, female = ADULT_STATURE["male"], ADULT_STATURE["female"]
    mean = (1 - gender) * male[0] + gender * female[0]
    sd = (1 - gender) * male[1] + gender * female[1]
    if years < 18:
        child_mean = float(np.interp(years, _GROWTH[:, 0], _GROWTH[:, 1]))
        # Blend towards the adult sex-specific mean through the teens.
        w = np.clip((years - 12.0) / 6.0, 0.0, 1.0)
        mean = (1 - w) * child_mean * (mean / 1.685) ** 0.3 + w * mean
        sd = 0.045 * mean
    elif years >= 70:
        mean -= 0.02
    return float(mean + sd * np.clip(rng.normal(), -2.5, 2.5))


class HeightTable:
    """Anny's rest height (m) as a function of (age, gender, height value): linear in the
    height value, tabulated over age x gender at the other phenotypes' middle (0.5)."""

    AGES = np.linspace(0.0, 1.0, 13)
    GENDERS = np.array([0.0, 0.5, 1.0])

    def __init__(self, rest_height) -> None:
        # rest_height(phenotype) -> metres; table[a, g, k] for height value k in {0, 1}.
        self.table = np.zeros((len(self.AGES), len(self.GENDERS), 2))
        for i, age in enumerate(self.AGES):
            for j, g in enumerate(self.GENDERS):
                for k in (0, 1):
                    self.table[i, j, k] = rest_height({"age": float(age), "gender": float(g),
                                                       "height": float(k)})

    def height_value(self, age: float, gender: float, stature: float) -> float:
        """The Anny height value giving ``stature`` metres (clipped to [0, 1])."""
        lo_hi = np.array([[np.interp(gender, self.GENDERS, self.table[i, :, k])
                           for k in (0, 1)] for i in range(len(self.AGES))])
        lo = float(np.interp(age, self.AGES, lo_hi[:, 0]))
        hi = float(np.interp(age, self.AGES, lo_hi[:, 1]))
        return float(np.clip((stature - lo) / (hi - lo), 0.0, 1.0))


@dataclasses.dataclass
class Phenotype:
    values: dict[str, float]  # Anny phenotype, every label in [0, 1]
    group: str  # "child", "adult" or "elder"
    years: float
    stature_m: float  # the drawn target height

    def to_json(self) -> dict:
        return {"group": self.group, "age_years": round(self.years, 2),
                "stature_m": round(self.stature_m, 4)}


def sample_phenotype(rng: np.random.Generator, heights: HeightTable,
                     age_mix: dict[str, float] | None = None) -> Phenotype:
    mix = age_mix or {"child": 0.12, "adult": 0.75, "elder": 0.13}
    names = [g for g in AGE_GROUPS if mix.get(g, 0.0) > 0]
    weights = np.array([mix[g] for g in names], dtype=float)
    group = names[int(rng.choice(len(names), p=weights / weights.sum()))]
    years = float(rng.uniform(*AGE_YEARS[group]))
    if rng.random() < 0.9:
        gender = float(rng.uniform(0.0, 0.2) if rng.random() < 0.5 else rng.uniform(0.8, 1.0))
    else:
        gender = float(rng.uniform(0.2, 0.8))
    age = age_value(years)
    stature = target_stature(rng, years, gender)
    spread = 0.1 if group == "child" else 0.15
    values = {
        "gender": gender,
        "age": age,
        "muscle": float(np.clip(rng.normal(0.5, spread), 0.1, 0.9)),
        "weight": float(np.clip(rng.normal(0.5, spread), 0.1, 0.9)),
        "height": heights.height_value(age, gender, stature),
        "proportions": float(np.clip(rng.normal(0.5, 0.12), 0.2, 0.8)),
    }
    return Phenotype(values, group, years, stature)


def sample_skin(rng: np.random.Generator) -> Material:
    """A skin material: tone, roughness and subsurface over a realistic range (module doc)."""
    t = rng.uniform(0.0, len(SKIN_TONES) - 1)
    i = min(int(t), len(SKIN_TONES) - 2)
    base = (1 - (t - i)) * SKIN_TONES[i] + (t - i) * SKIN_TONES[i + 1]
    base = np.clip(base * rng.uniform(0.92, 1.08, 3), 0.01, 0.95)
    blotch = np.clip(base * np.array([0.9, 0.8, 0.78]), 0.005, 0.95)  # redder, darker patches
    return Material(
        base_color=tuple(float(c) for c in base),
        noise_color=tuple(float(c) for c in blotch),
        noise_scale_m=float(rng.uniform(0.01, 0.04)),
        roughness=float(rng.uniform(0.35, 0.6)),
        kind="skin",
        params={"subsurface": float(rng.uniform(0.05, 0.25)),
                "subsurface_scale": float(rng.uniform(0.003, 0.012)),
                "tone": float(t),
                # How strongly the lips take their darker, redder tint (datagen/blender/skin.py).
                "lips": float(rng.uniform(0.5, 1.0))},
    )
