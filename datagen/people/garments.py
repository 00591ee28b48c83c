"""Clothing as separate meshes grown from the posed body, in two steps.

:func:`sample_outfit` picks which garments a person wears (one per slot of the catalogue,
:mod:`datagen.people.catalogue`). Then per garment :func:`sample_garment` draws everything random
about it (fabric, cut positions, thickness, a skirt's hem and flare) into a
:class:`GarmentParams`, and :func:`build_garment` turns those parameters and one posed body into
meshes, drawing nothing: the same parameters dress every pose of the person the same way.

Tight garments (t-shirt, long sleeve, tank, jacket, trousers, shorts, shoes, a dress's top, the
fitted variant of skirts) are offset shells of the body region they cover, refitted so that no
covered body vertex is outside them (:mod:`datagen.people.shells`). Skirts and dress skirts on
people who stand are drapes hanging from the waist; on people who sit, crouch or lie they are the
fitted shell (both are drawn, the pose picks).

Layering: tops (6-8 mm) are thicker than bottoms (4-5 mm) where they overlap at the waist, the
jacket is 14-22 mm; shoes 8-14 mm.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from datagen.people.catalogue import (
    BOTTOMS,
    GARMENT_CATALOGUE,
    GARMENTS,
    SKIRT_DRAPE,
    SKIRT_FITTED,
    TOPS,
    Coverage,
    ShellKind,
    garment_kind,
)
from datagen.people.regions import BodyRegions, BodySurface
from datagen.people.shells import drape, shell
from datagen.spec import Material, MeshPart

__all__ = [  # GARMENTS, TOPS, BOTTOMS: the catalogue's names, importable from here too
    "BOTTOMS", "DENIM", "FABRIC_PATTERNS", "GARMENTS", "PALETTE", "TOPS", "Cut", "DrapeParams",
    "GarmentParams", "Outfit", "ShellParams", "build_garment", "build_shell", "coverage_mask",
    "dress_person", "fabric", "sample_cut", "sample_garment", "sample_outfit", "sample_shell",
    "shoe_material",
]

# Patterns of the fabric shader (datagen/blender/materials.py) used for clothes.
FABRIC_PATTERNS = ("plain", "stripes", "checks", "noise", "waves")

# Linear-RGB clothing colours: neutrals, denim, muted and saturated hues.
PALETTE = np.array([
    [0.02, 0.02, 0.02], [0.8, 0.8, 0.78], [0.3, 0.3, 0.3], [0.1, 0.1, 0.12], [0.55, 0.45, 0.32],
    [0.03, 0.05, 0.15], [0.06, 0.12, 0.3], [0.12, 0.2, 0.06], [0.3, 0.03, 0.04], [0.6, 0.05, 0.04],
    [0.7, 0.45, 0.05], [0.05, 0.25, 0.2], [0.7, 0.3, 0.4], [0.25, 0.45, 0.7], [0.4, 0.1, 0.4],
    [0.15, 0.08, 0.04], [0.9, 0.6, 0.35],
])
DENIM = np.array([[0.04, 0.07, 0.16], [0.08, 0.13, 0.26], [0.15, 0.22, 0.35]])


@dataclasses.dataclass(frozen=True)
class Outfit:
    """Which garments a person wears (catalogue names)."""

    top: str | None  # one of TOPS; None with a dress
    bottom: str | None  # one of BOTTOMS; None with a dress
    dress: bool
    shoes: bool

    def names(self) -> list[str]:
        out = [n for n in (self.top, self.bottom) if n]
        return out + (["dress"] if self.dress else []) + (["shoes"] if self.shoes else [])


def sample_outfit(rng: np.random.Generator, gender: float, weights: dict[str, float],
                  ) -> Outfit:
    """``weights`` (recipe ``persons.garments``) scales each garment's catalogue prior."""
    def prior(name: str) -> float:
        kind = GARMENT_CATALOGUE[name]
        return weights.get(name, 1.0) * (kind.prior + kind.feminine * gender)

    def pick(options: tuple[str, ...]) -> str:
        w = np.array([prior(o) for o in options], dtype=float)
        if w.sum() <= 0:
            w = np.ones(len(options))
        return options[int(rng.choice(len(options), p=w / w.sum()))]

    shoes = bool(rng.random() < prior("shoes"))
    if rng.random() < prior("dress"):
        return Outfit(top=None, bottom=None, dress=True, shoes=shoes)
    return Outfit(top=pick(TOPS), bottom=pick(BOTTOMS), dress=False, shoes=shoes)


def fabric(rng: np.random.Generator, denim: bool = False) -> Material:
    base = DENIM[rng.integers(len(DENIM))] if denim else PALETTE[rng.integers(len(PALETTE))]
    base = np.clip(base * rng.uniform(0.8, 1.2, 3), 0.005, 0.95)
    pattern = "plain" if denim else str(rng.choice(FABRIC_PATTERNS,
                                                    p=[0.5, 0.2, 0.14, 0.1, 0.06]))
    if pattern == "plain":
        second = np.clip(base * rng.uniform(0.7, 0.9), 0.003, 0.95)  # weave shading
    else:
        second = np.clip(PALETTE[rng.integers(len(PALETTE))] * rng.uniform(0.8, 1.2, 3), 0.005, 0.95)
    return Material(base_color=tuple(float(c) for c in base),
                    noise_color=tuple(float(c) for c in second),
                    noise_scale_m=float(rng.uniform(0.008, 0.05) if pattern != "plain"
                                        else rng.uniform(0.002, 0.006)),
                    roughness=float(rng.uniform(0.6, 0.95)), kind="fabric", pattern=pattern,
                    params={"angle_deg": float(rng.choice([0.0, 90.0, 45.0])),
                            "duty": float(rng.uniform(0.3, 0.6))})


def shoe_material(rng: np.random.Generator) -> Material:
    """Dark, plain and smoother than cloth: a darkened neutral of the palette."""
    return Material(base_color=tuple(float(c) for c in PALETTE[rng.integers(5)] * 0.6),
                    noise_color=(0.02, 0.02, 0.02), noise_scale_m=0.003,
                    roughness=float(rng.uniform(0.3, 0.7)), kind="fabric", pattern="plain")


@dataclasses.dataclass(frozen=True)
class Cut:
    """The drawn cut positions of one tight shell (ranges: :class:`Coverage`)."""

    coverage: Coverage
    hem_below: float = 0.0  # upper: metres below the coverage's hem landmark
    sleeve: float | None = None  # upper: arm_s where the sleeve ends; None: sleeveless
    leg: float = 0.0  # lower: leg_s of the hem; feet: leg_s of the shoe's top edge


@dataclasses.dataclass(frozen=True)
class ShellParams:
    name: str  # the mesh's name
    cut: Cut
    thickness: float  # metres
    smoothing: int  # normal smoothing iterations


@dataclasses.dataclass(frozen=True)
class DrapeParams:
    name: str  # the mesh's name
    hem_s: float  # hem along the leg (leg_s)
    thickness: float  # metres
    flare: float  # metres wider at the hem than the body outline


@dataclasses.dataclass(frozen=True)
class GarmentParams:
    """Everything drawn about one garment; :func:`build_garment` makes its meshes."""

    kind: str  # catalogue name
    material: Material  # shared by all its pieces
    shell: ShellParams | None  # the tight piece (a dress: its top)
    drape: DrapeParams | None  # its skirt on people who stand
    fitted: ShellParams | None  # the same skirt on people who sit, crouch or lie


def sample_cut(rng: np.random.Generator, coverage: Coverage) -> Cut:
    if coverage.region != "upper":
        return Cut(coverage, leg=float(rng.uniform(*coverage.leg)))
    below = float(rng.uniform(*coverage.hem_drop) + rng.uniform(*coverage.extra_length))
    sleeve = None
    if coverage.sleeve is not None and rng.random() < coverage.sleeve_chance:
        sleeve = float(rng.uniform(*coverage.sleeve))
    return Cut(coverage, hem_below=below, sleeve=sleeve)


def sample_shell(rng: np.random.Generator, kind: ShellKind, name: str | None = None,
                 ) -> ShellParams:
    """Cuts and thickness of a tight piece, named ``name`` (default: the kind's name)."""
    cut = sample_cut(rng, kind.coverage)
    return ShellParams(name or kind.name, cut, float(rng.uniform(*kind.thickness)),
                       kind.smoothing)


def sample_garment(rng: np.random.Generator, name: str) -> GarmentParams:
    """Step one: the fabric, cuts and sizes of one garment of the catalogue."""
    kind = garment_kind(name)
    if kind.material == "shoe":
        material = shoe_material(rng)
    else:
        material = fabric(rng, denim=bool(rng.random() < kind.denim))
    piece = sample_shell(rng, kind.shell) if kind.shell is not None else None
    hanging = fitted = None
    if kind.skirt is not None:
        d = SKIRT_DRAPE
        hanging = DrapeParams(kind.skirt, float(rng.uniform(*d.hem)),
                              float(rng.uniform(*d.thickness)), float(rng.uniform(*d.flare)))
        fitted = sample_shell(rng, SKIRT_FITTED, kind.skirt)
    return GarmentParams(kind.name, material, piece, hanging, fitted)


def coverage_mask(regions: BodyRegions, cut: Cut) -> np.ndarray:
    """(V,) bool: the body vertices a tight shell with these cuts covers."""
    r, lm, c = regions, regions.landmarks, cut.coverage
    z = r.pos[:, 2]
    torso = r.segment == "torso"
    leg = ~np.isnan(r.leg_s) & ~r.is_("foot")
    if c.region == "upper":
        covered = torso & (r.head_weight < c.neckline) & (z >= lm[c.hem] - cut.hem_below)
        if cut.sleeve is None:
            return covered & (r.upper_arm_weight < 0.2)
        arm = ~np.isnan(r.arm_s)
        return covered | (arm & (r.arm_s <= cut.sleeve) & ~r.is_("hand"))
    if c.region == "lower":
        return (torso & (z <= lm["waist_z"])) | (leg & (r.leg_s <= cut.leg))
    return r.is_("foot") | (leg & (r.leg_s >= cut.leg))


def build_shell(params: ShellParams, material: Material, surface: BodySurface) -> MeshPart:
    return shell(params.name, surface.vertices, surface.normals, surface.regions, surface.face_uv,
                 coverage_mask(surface.regions, params.cut), params.thickness, material,
                 params.smoothing)


def build_garment(params: GarmentParams, surface: BodySurface, loose_ok: bool,
                  ) -> list[MeshPart]:
    """Step two: the meshes of one garment on one posed body; ``loose_ok``: the pose lets a
    skirt hang (upright families), else skirts are fitted."""
    parts = []
    if params.shell is not None:
        parts.append(build_shell(params.shell, params.material, surface))
    if params.drape is not None and loose_ok:
        d = params.drape
        parts.append(drape(d.name, surface.vertices, surface.regions, hem_s=d.hem_s,
                           thickness=d.thickness, flare=d.flare, material=params.material))
    elif params.fitted is not None:
        parts.append(build_shell(params.fitted, params.material, surface))
    return parts


def dress_person(garments: Sequence[GarmentParams], surface: BodySurface, loose_ok: bool,
                 ) -> list[MeshPart]:
    """The meshes of every garment, in order (see :func:`build_garment`)."""
    return [part for params in garments for part in build_garment(params, surface, loose_ok)]
