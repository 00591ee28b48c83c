"""Clothing as separate meshes grown from the posed body, in two steps.

:func:`sample_outfit` picks which garments a person wears (one per slot of the catalogue,
:mod:`datagen.people.catalogue`). Then per garment :func:`sample_garment` draws everything random
about it (fabric, cut positions, thickness, a skirt's hem and flare) into a
:class:`GarmentParams`, and :func:`build_garment` turns those parameters and one posed body into
meshes, drawing nothing: the same parameters dress every pose of the person the same way.

Tight garments (t-shirt, long sleeve, tank, jacket, trousers, shorts, shoes, a dress's top, the
fitted variant of skirts) are offset shells of the body region they cover, refitted so that no
covered body vertex is outside them (:mod:`datagen.people.shells`), and pushed out of the body
where a crease sank them (:mod:`datagen.people.surface_distance`). Skirts and dress skirts on
people who stand are drapes hanging from the waist; on people who sit, crouch or lie they are the
fitted shell (both are drawn, the pose picks).

Layering: tops (6-8 mm) are thicker than bottoms (4-5 mm) where they overlap at the waist, the
jacket is 14-22 mm; shoes 8-14 mm.

Loose garments (:mod:`datagen.people.wardrobe`: coats, open jackets, hoodies, wide trousers, and
the catalogue's skirt and dress skirt) hang as cloth (:mod:`datagen.people.drape`) in every pose;
an "outer" garment goes over a thin top, and each loose piece collides with the loose pieces
built before it. Shoes stand on soles. With ``simple`` (recipe ``persons.simple_look``) outfits
and garments are the catalogue's tight shells and standing-only drapes, without soles or layers:
the baseline the bench compares against.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from datagen.people.catalogue import (
    BOTTOMS,
    GARMENT_CATALOGUE,
    SKIRT_DRAPE,
    SKIRT_FITTED,
    TOPS,
    Coverage,
    ShellKind,
    garment_kind,
)
from datagen.people.catalogue import GARMENTS as TIGHT_GARMENTS
from datagen.people.drape import (
    BodyFrames,
    Obstacle,
    Pattern,
    Support,
    drape_pattern,
    region_pattern,
    ring_pattern,
)
from datagen.people.regions import BodyRegions, BodySurface, vertex_normals
from datagen.people.shells import drape, shell
from datagen.people.surface_distance import SurfaceDistance
from datagen.people.wardrobe import (
    LOOSE_CATALOGUE,
    LOOSE_KINDS,
    OUTER_CHANCE,
    OUTERS,
    SOLE_HEEL,
    SOLE_TOE,
    UNDER_OUTER,
    LooseKind,
)
from datagen.spec import Material, MeshPart

__all__ = [  # TOPS, BOTTOMS: the catalogue's tight names, importable from here too
    "ALL_BOTTOMS",
    "ALL_TOPS",
    "BOTTOMS",
    "BOTTOM_COLOURS",
    "DENIM",
    "FABRIC_PATTERNS",
    "FABRIC_USES",
    "GARMENTS",
    "OUTERS",
    "PALETTE",
    "TOPS",
    "ClothParams",
    "Cut",
    "DrapeParams",
    "GarmentParams",
    "Outfit",
    "ShellParams",
    "Support",
    "build_garment",
    "build_shell",
    "cloth_region",
    "clothing_entry",
    "coat_fabric",
    "coverage_mask",
    "dress",
    "dress_person",
    "fabric",
    "fabric_use",
    "sample_cut",
    "sample_garment",
    "sample_outfit",
    "sample_shell",
    "shoe_material",
]

# Every garment name a recipe may weight: the catalogue's and the loose ones.
GARMENTS = tuple(dict.fromkeys(TIGHT_GARMENTS + tuple(k.name for k in LOOSE_KINDS)))
ALL_TOPS = TOPS + tuple(k.name for k in LOOSE_KINDS if k.slot == "top")
ALL_BOTTOMS = tuple(dict.fromkeys(BOTTOMS + tuple(k.name for k in LOOSE_KINDS
                                                  if k.slot == "bottom")))

# Patterns of the fabric shader (datagen/blender/materials.py) used for clothes. "stripes" at
# 45 degrees and a few millimetres is a twill's diagonal rib; "noise" in two close tones is a
# heathered knit; "floral" and "geometric" are prints. No "waves": its blotches read as camouflage.
FABRIC_PATTERNS = ("plain", "stripes", "checks", "noise", "floral", "geometric")

# Linear-RGB clothing colours: neutrals, denim, muted and saturated hues.
PALETTE = np.array([
    [0.02, 0.02, 0.02], [0.8, 0.8, 0.78], [0.3, 0.3, 0.3], [0.1, 0.1, 0.12], [0.55, 0.45, 0.32],
    [0.03, 0.05, 0.15], [0.06, 0.12, 0.3], [0.12, 0.2, 0.06], [0.3, 0.03, 0.04], [0.6, 0.05, 0.04],
    [0.7, 0.45, 0.05], [0.05, 0.25, 0.2], [0.7, 0.3, 0.4], [0.25, 0.45, 0.7], [0.4, 0.1, 0.4],
    [0.15, 0.08, 0.04], [0.9, 0.6, 0.35],
])
DENIM = np.array([[0.04, 0.07, 0.16], [0.08, 0.13, 0.26], [0.15, 0.22, 0.35]])
# Trousers, shorts and skirts indoors: black, charcoal, grey, navy, khaki, stone, brown, olive.
BOTTOM_COLOURS = np.array([
    [0.02, 0.02, 0.02], [0.06, 0.06, 0.065], [0.2, 0.2, 0.2], [0.03, 0.04, 0.1],
    [0.4, 0.32, 0.2], [0.55, 0.5, 0.42], [0.12, 0.07, 0.04], [0.1, 0.12, 0.06],
])
# What a garment's cloth can be, by use: (pattern, weight) pairs. Bottoms are plain, twill
# or a tonal check; knit tops plain, striped or heathered; shirts, dresses and skirts
# also carry checks and the prints.
FABRIC_USES = {
    "bottom": (("plain", 0.72), ("twill", 0.18), ("checks", 0.1)),
    "top": (("plain", 0.6), ("stripes", 0.22), ("noise", 0.12), ("checks", 0.06)),
    "print": (("plain", 0.38), ("stripes", 0.16), ("checks", 0.18), ("floral", 0.16),
              ("geometric", 0.06), ("twill", 0.06)),
}
# Garment kinds by use (the rest are knit tops).
BOTTOM_USE = ("trousers", "shorts", "straight_trousers", "wide_trousers")
PRINT_USE = ("shirt", "dress", "skirt")


@dataclasses.dataclass(frozen=True)
class Outfit:
    """Which garments a person wears (catalogue names)."""

    top: str | None  # one of ALL_TOPS; None with a dress
    bottom: str | None  # one of ALL_BOTTOMS; None with a dress
    dress: bool
    shoes: bool
    outer: str | None = None  # one of OUTERS, worn over the top or dress

    def names(self) -> list[str]:
        out = [n for n in (self.top, self.bottom) if n]
        out += (["dress"] if self.dress else []) + ([self.outer] if self.outer else [])
        return out + (["shoes"] if self.shoes else [])


def sample_outfit(rng: np.random.Generator, gender: float, weights: dict[str, float],
                  group: str = "adult", simple: bool = False) -> Outfit:
    """``weights`` (recipe ``persons.garments``) scales each garment's prior; ``group``: the age
    group (how often an outer layer is worn); ``simple``: the catalogue's tight garments only,
    no layers."""
    def prior(name: str) -> float:
        kind = GARMENT_CATALOGUE.get(name) or LOOSE_CATALOGUE[name]
        return weights.get(name, 1.0) * (kind.prior + kind.feminine * gender)

    def pick(options: tuple[str, ...]) -> str:
        w = np.array([prior(o) for o in options], dtype=float)
        if w.sum() <= 0:
            w = np.ones(len(options))
        return options[int(rng.choice(len(options), p=w / w.sum()))]

    shoes = bool(rng.random() < prior("shoes"))
    if simple:
        if rng.random() < prior("dress"):
            return Outfit(top=None, bottom=None, dress=True, shoes=shoes)
        return Outfit(top=pick(TOPS), bottom=pick(BOTTOMS), dress=False, shoes=shoes)
    dressed = bool(rng.random() < prior("dress"))
    top = None if dressed else pick(ALL_TOPS)
    bottom = None if dressed else pick(ALL_BOTTOMS)
    outer = None
    layered = rng.random() < OUTER_CHANCE.get(group, 0.3)
    if layered and (dressed or top in UNDER_OUTER):
        outer = pick(OUTERS)
    return Outfit(top=top, bottom=bottom, dress=dressed, shoes=shoes, outer=outer)


def fabric_use(kind: str) -> str:
    """Which of :data:`FABRIC_USES` the cloth of garment ``kind`` is drawn from."""
    return "bottom" if kind in BOTTOM_USE else "print" if kind in PRINT_USE else "top"


def _colour(rng: np.random.Generator, rows: np.ndarray, spread: float = 0.2) -> np.ndarray:
    return np.clip(rows[rng.integers(len(rows))] * rng.uniform(1 - spread, 1 + spread, 3),
                   0.005, 0.95)


def fabric(rng: np.random.Generator, denim: bool = False, use: str = "top") -> Material:
    """Cloth of one garment: denim, or a pattern of ``FABRIC_USES[use]`` in colours of its
    palette (bottoms: :data:`BOTTOM_COLOURS`; tops: :data:`PALETTE`). Twills and checks on
    bottoms are tonal (the second colour a shade of the first); stripes, checks and prints on
    tops take a second palette colour."""
    if use not in FABRIC_USES:
        raise ValueError(f"unknown fabric use {use!r} (have {', '.join(FABRIC_USES)})")
    names, weights = zip(*FABRIC_USES[use], strict=True)
    pattern = "plain" if denim else str(rng.choice(names, p=np.array(weights) / sum(weights)))
    base = _colour(rng, DENIM if denim else BOTTOM_COLOURS if use == "bottom" else PALETTE)
    params = {"angle_deg": float(rng.choice([0.0, 90.0])), "duty": float(rng.uniform(0.3, 0.6))}
    if pattern in ("plain", "twill", "noise") or use == "bottom":
        second = np.clip(base * rng.uniform(0.6, 0.85), 0.003, 0.95)  # a shade: weave, heather
    else:
        second = _colour(rng, PALETTE)
    if pattern == "plain":
        scale = rng.uniform(0.002, 0.006)
    elif pattern == "twill":
        pattern, scale = "stripes", rng.uniform(0.0015, 0.003)
        params.update(angle_deg=45.0, duty=0.5)
    elif pattern == "noise":
        scale = rng.uniform(0.004, 0.01)
        second = np.clip(base * rng.uniform(0.8, 0.92), 0.003, 0.95)  # heathered: close tones
    elif pattern in ("floral", "geometric"):
        scale = rng.uniform(0.04, 0.1)
        third = _colour(rng, PALETTE)
        params.update(third_r=float(third[0]), third_g=float(third[1]), third_b=float(third[2]),
                      seed=float(rng.integers(1000)))
    else:  # stripes, checks
        scale = rng.uniform(0.008, 0.04)
    return Material(base_color=tuple(float(c) for c in base),
                    noise_color=tuple(float(c) for c in second), noise_scale_m=float(scale),
                    roughness=float(rng.uniform(0.6, 0.95)), kind="fabric", pattern=pattern,
                    params=params)


# Coats and jackets: dark and muted cloth (palette rows: neutrals, navy, olive, brown, camel).
COAT_COLOURS = (0, 2, 3, 4, 5, 7, 8, 15, 16)


def coat_fabric(rng: np.random.Generator) -> Material:
    """Wool or cotton of a coat: a muted palette colour, plain (weave shading) or a fine noise
    (tweed), never the loud patterns of shirts."""
    base = PALETTE[COAT_COLOURS[int(rng.integers(len(COAT_COLOURS)))]]
    base = np.clip(base * rng.uniform(0.75, 1.1, 3), 0.01, 0.8)
    tweed = bool(rng.random() < 0.3)
    second = np.clip(base * rng.uniform(0.6, 0.85), 0.005, 0.8)
    return Material(base_color=tuple(float(c) for c in base),
                    noise_color=tuple(float(c) for c in second),
                    noise_scale_m=float(rng.uniform(0.002, 0.005)),
                    roughness=float(rng.uniform(0.75, 0.95)), kind="fabric",
                    pattern="noise" if tweed else "plain")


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
class ClothParams:
    """The drawn cut of a loose garment (ranges: :class:`~datagen.people.wardrobe.LooseKind`)."""

    name: str  # the body piece's mesh name; the tail is ``name + "_skirt"`` ("skirt" alone)
    body: str | None  # "top", "trousers" or None
    tail: bool
    hem_s: float  # tail hem along the leg
    ease: float  # metres (trousers: at the hem)
    flare: float  # tail: metres wider at the hem
    folds: int  # tail: flutes round the hem
    fold_depth: float  # metres
    fold_phase: float  # radians
    sleeve: float | None  # top: arm_s of the sleeve end
    hem_below: float  # top without a tail: metres below the hips
    leg: float  # trousers: leg_s of the hem
    open_half_width: float  # metres either side of the front middle left open (0: closed)
    hood: bool
    gap: float  # metres kept outside the body


@dataclasses.dataclass(frozen=True)
class GarmentParams:
    """Everything drawn about one garment; :func:`build_garment` makes its meshes."""

    kind: str  # catalogue or wardrobe name
    material: Material  # shared by all its pieces
    shell: ShellParams | None  # the tight piece (a dress: its top)
    drape: DrapeParams | None  # simple look: its skirt on people who stand
    fitted: ShellParams | None  # simple look: the same skirt on people who sit, crouch or lie
    cloth: ClothParams | None = None  # the loose piece(s) that hang in every pose
    sole: tuple[float, float] | None = None  # shoes: sole thickness at the toes and heel, m
    layer: str = "base"  # "base" or "outer"
    simple: bool = False  # the baseline look: cut edges left as the mesh has them

    @property
    def fit(self) -> str:
        if self.kind in LOOSE_CATALOGUE and self.cloth is not None:
            return LOOSE_CATALOGUE[self.kind].fit
        if self.drape is not None:
            return "loose"
        return "regular" if self.shell is not None and self.shell.thickness >= 0.01 else "tight"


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


def sample_cloth(rng: np.random.Generator, kind: LooseKind) -> ClothParams:
    sleeve = float(rng.uniform(*kind.sleeve)) if kind.sleeve is not None else None
    opened = bool(rng.random() < kind.open_chance)
    return ClothParams(
        name=kind.name, body=kind.body, tail=kind.tail, hem_s=float(rng.uniform(*kind.hem)),
        ease=float(rng.uniform(*kind.ease)), flare=float(rng.uniform(*kind.flare)),
        folds=int(rng.integers(5, 11)), fold_depth=float(rng.uniform(0.01, 0.035)),
        fold_phase=float(rng.uniform(0, 2 * np.pi)), sleeve=sleeve,
        hem_below=float(rng.uniform(*kind.top_hem)), leg=float(rng.uniform(*kind.leg)),
        open_half_width=float(rng.uniform(0.03, 0.07)) if opened else 0.0, hood=kind.hood,
        gap=kind.gap)


def sample_garment(rng: np.random.Generator, name: str, simple: bool = False) -> GarmentParams:
    """Step one: the fabric, cuts and sizes of one garment; ``simple``: the catalogue's
    tight-shell and standing-drape version (no cloth, no sole)."""
    if not simple and name in LOOSE_CATALOGUE:
        loose = LOOSE_CATALOGUE[name]
        if loose.slot == "outer":
            material = coat_fabric(rng)
        else:
            material = fabric(rng, denim=bool(rng.random() < loose.denim), use=fabric_use(name))
        cloth = sample_cloth(rng, loose)
        piece = None
        if name in GARMENT_CATALOGUE and garment_kind(name).shell is not None:
            piece = sample_shell(rng, garment_kind(name).shell)  # a dress's fitted top
        return GarmentParams(name, material, piece, None, None, cloth=cloth,
                             layer="outer" if loose.slot == "outer" else "base")
    kind = garment_kind(name)
    if kind.material == "shoe":
        material = shoe_material(rng)
    else:
        material = fabric(rng, denim=bool(rng.random() < kind.denim), use=fabric_use(name))
    piece = sample_shell(rng, kind.shell) if kind.shell is not None else None
    hanging = fitted = None
    if kind.skirt is not None:
        d = SKIRT_DRAPE
        hanging = DrapeParams(kind.skirt, float(rng.uniform(*d.hem)),
                              float(rng.uniform(*d.thickness)), float(rng.uniform(*d.flare)))
        fitted = sample_shell(rng, SKIRT_FITTED, kind.skirt)
    sole = None
    if kind.material == "shoe" and not simple:
        sole = (float(rng.uniform(*SOLE_TOE)), float(rng.uniform(*SOLE_HEEL)))
    return GarmentParams(kind.name, material, piece, hanging, fitted, sole=sole, simple=simple)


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


def build_shell(params: ShellParams, material: Material, surface: BodySurface,
                clean_edges: bool = True, body: SurfaceDistance | None = None) -> MeshPart:
    """The tight piece on ``surface``; ``body``: the posed body's distance, given, the shell is
    pushed out of the body where a crease sank it in (:func:`~datagen.people.shells.shell`)."""
    return shell(params.name, surface.vertices, surface.normals, surface.regions, surface.face_uv,
                 coverage_mask(surface.regions, params.cut), params.thickness, material,
                 params.smoothing, clean_edges=clean_edges, body=body)


def build_garment(params: GarmentParams, surface: BodySurface, loose_ok: bool,
                  frames: BodyFrames | None = None, support: Support | None = None,
                  under: tuple[Obstacle, ...] = ()) -> list[MeshPart]:
    """Step two: the meshes of one garment on one posed body; ``loose_ok``: the pose lets a
    simple skirt hang (upright families), else simple skirts are fitted (cloth garments hang
    in every pose). ``frames``: the body's :class:`~datagen.people.drape.BodyFrames` (made
    here if not given); ``support``: the floor or seat (default: the floor under the lowest
    body point); ``under``: loose meshes already worn, which the cloth stays outside."""
    parts = []
    # The baseline (simple) look keeps its shells as they were.
    if not params.simple:
        frames = frames or BodyFrames(surface)
    body = None if params.simple or frames is None else frames.distance
    if params.shell is not None:
        parts.append(build_shell(params.shell, params.material, surface,
                                 clean_edges=not params.simple, body=body))
    if params.cloth is not None:
        frames = frames or BodyFrames(surface)
        support = support or Support(float(surface.vertices[:, 2].min()))
        parts += build_cloth(params.cloth, params.material, surface, frames, support,
                             under)
        return parts
    if params.sole is not None and parts:
        parts[-1] = _with_soles(parts[-1], params.sole, surface, frames or BodyFrames(surface))
    if params.drape is not None and loose_ok:
        d = params.drape
        parts.append(drape(d.name, surface.vertices, surface.regions, hem_s=d.hem_s,
                           thickness=d.thickness, flare=d.flare, material=params.material))
    elif params.fitted is not None:
        parts.append(build_shell(params.fitted, params.material, surface,
                                 clean_edges=not params.simple, body=body))
    return parts


def dress_person(garments: Sequence[GarmentParams], surface: BodySurface, loose_ok: bool,
                 support: Support | None = None) -> list[MeshPart]:
    """The meshes of every garment, in order (see :func:`build_garment`)."""
    return dress(garments, surface, loose_ok, support)[0]


def dress(garments: Sequence[GarmentParams], surface: BodySurface, loose_ok: bool,
          support: Support | None = None) -> tuple[list[MeshPart], list[dict]]:
    """The meshes of every garment, in order, each loose one outside the loose ones before it,
    and one scene-JSON clothing entry per garment (:func:`clothing_entry`)."""
    frames = BodyFrames(surface)
    support = support or Support(float(surface.vertices[:, 2].min()))
    parts: list[MeshPart] = []
    entries: list[dict] = []
    under: list[Obstacle] = []
    for params in garments:
        mine = build_garment(params, surface, loose_ok, frames, support, tuple(under))
        parts += mine
        if params.cloth is not None:
            for m in mine:
                n = vertex_normals(m.vertices.astype(float), m.faces)
                under.append(Obstacle(m.vertices.astype(float), n, 0.004))
        entries.append(clothing_entry(params))
    return parts, entries


def clothing_entry(params: GarmentParams) -> dict:
    """The scene JSON's record of one garment: ``type``, ``fit``, ``layer`` and, for coats and
    jackets, ``open``."""
    entry = {"type": params.kind, "fit": params.fit, "layer": params.layer}
    if params.cloth is not None and params.cloth.body == "top":
        entry["open"] = params.cloth.open_half_width > 0
    return entry


def cloth_region(c: ClothParams, regions: BodyRegions) -> np.ndarray:
    """(V,) bool: the body vertices a loose garment's body piece is grown from (none for a
    tail-only garment)."""
    r, lm = regions, regions.landmarks
    if c.body == "top":
        hem_z = lm["hip_z"] - (0.08 if c.tail else c.hem_below)  # a tail: overlap it well
        neck = 0.5 if c.hood else 0.3
        mask = (r.segment == "torso") & (r.head_weight < neck) & (r.pos[:, 2] >= hem_z)
        mask |= ~np.isnan(r.arm_s) & (r.arm_s <= (c.sleeve or 0.0)) & ~r.is_("hand")
        if c.open_half_width > 0:
            mask &= ~_front_open(r, c.open_half_width)
        return mask
    if c.body == "trousers":
        legs = ~np.isnan(r.leg_s) & ~r.is_("foot")
        return ((r.segment == "torso") & (r.pos[:, 2] <= lm["waist_z"])) | (
            legs & (r.leg_s <= c.leg))
    return np.zeros(len(r.segment), dtype=bool)


def _front_open(regions: BodyRegions, half_width: float) -> np.ndarray:
    """(V,) bool: torso vertices at the front within ``half_width`` of the middle."""
    torso = regions.segment == "torso"
    mid_y = float(np.median(regions.pos[torso, 1]))
    return torso & (np.abs(regions.pos[:, 0]) < half_width) & (regions.pos[:, 1] < mid_y)


def _tail_top(surface: BodySurface) -> float:
    r = surface.regions
    band = (r.segment == "torso") & (np.abs(r.pos[:, 2] - r.landmarks["waist_z"]) < 0.015)
    return float(surface.rest_vertices[band, 2].mean())


def build_cloth(c: ClothParams, material: Material, surface: BodySurface, frames: BodyFrames,
                support: Support, under: tuple[Obstacle, ...]) -> list[MeshPart]:
    """The hanging pieces of one loose garment: its tail (rings from the waist) first, then its
    body piece, which stays outside the tail."""
    r, lm = surface.regions, surface.regions.landmarks
    parts: list[MeshPart] = []
    obstacles = list(under)
    if c.tail:
        top_z = _tail_top(surface) + (0.0 if c.body is None else 0.04)
        half = 0.0
        if c.open_half_width > 0:
            half = float(np.arctan2(c.open_half_width, 0.15))
        pattern = ring_pattern(surface.rest_vertices, r, top_z, c.hem_s, c.ease, c.flare,
                               c.folds, c.fold_depth, c.fold_phase, open_half_angle=half)
        name = "skirt" if c.name == "skirt" else ("dress_skirt" if c.name == "dress"
                                                    else f"{c.name}_skirt")
        x = drape_pattern(pattern, frames, c.gap if c.body is None else c.gap * 0.6, support,
                          tuple(obstacles))
        part = _part(name, x, pattern, material)
        parts.append(part)
        obstacles.append(Obstacle(x, vertex_normals(x, pattern.faces), 0.004))
    if c.body == "top":
        torso = r.segment == "torso"
        mask = cloth_region(c, r)
        ease = np.full(len(mask), c.ease)
        # Sleeves hang looser than skin but far closer than the body of a coat: half the ease
        # at the shoulder, a third at the cuff (wider reads as a gown's bell sleeves).
        arm_s = np.nan_to_num(r.arm_s, nan=0.0)
        on_arm = ~np.isnan(r.arm_s)
        ease[on_arm] = c.ease * (0.5 - 0.17 * arm_s[on_arm])
        if c.hood:  # a lowered hood: a bulge on the upper back, behind the neck
            back = r.pos[:, 1] - float(np.median(r.pos[torso, 1]))
            around = np.clip(1 - np.abs(r.pos[:, 0]) / 0.13, 0, 1) * np.clip(
                1 - np.abs(r.pos[:, 2] - (lm["shoulder_z"] + 0.02)) / 0.12, 0, 1)
            ease += 0.045 * around * (back > 0)
        pinned = torso & (r.pos[:, 2] > lm["shoulder_z"] - 0.06)
        follows = (torso | ~np.isnan(r.arm_s)) & ~r.is_("hand")
        pattern = region_pattern(surface, mask, ease, pinned, follows)
        x = drape_pattern(pattern, frames, c.gap, support, tuple(obstacles))
        parts.append(_part(c.name, x, pattern, material))
    elif c.body == "trousers":
        legs = ~np.isnan(r.leg_s) & ~r.is_("foot")
        mask = cloth_region(c, r)
        s = np.nan_to_num(r.leg_s, nan=0.0)
        ease = 0.0045 + (c.ease - 0.0045) * np.clip((s - 0.05) / 0.9, 0.0, 1.0) ** 0.8
        pinned = (r.segment == "torso") & (r.pos[:, 2] > lm["hip_z"])
        follows = (r.segment == "torso") | legs
        pattern = region_pattern(surface, mask, ease, pinned, follows)
        x = drape_pattern(pattern, frames, c.gap, support, tuple(obstacles))
        parts.append(_part(c.name, x, pattern, material))
    return parts


def _part(name: str, x: np.ndarray, pattern: Pattern, material: Material) -> MeshPart:
    return MeshPart(role="garment", vertices=x.astype(np.float32),
                    faces=pattern.faces.astype(np.int32), uv=pattern.uv.astype(np.float32),
                    material=material, name=name)


def _with_soles(shoes: MeshPart, sole: tuple[float, float], surface: BodySurface,
                frames: BodyFrames) -> MeshPart:
    """The shoe shell with a sole under each foot: the outline of the rest foot's underside
    (its convex hull from below, a few mm wider than the shoe), from inside the shoe down to
    ``sole`` (toe, heel) metres under the foot, carried onto the pose with the foot."""
    from scipy.spatial import ConvexHull

    r = surface.regions
    rest = np.asarray(surface.rest_vertices, dtype=float)
    verts, faces = [shoes.vertices.astype(float)], [shoes.faces]
    offset = len(verts[0])
    toe, heel = sole
    for side in ("L", "R"):
        foot = r.is_(f"foot.{side}") | r.is_(f"toes.{side}")
        foot &= ~np.isnan(r.leg_s) | r.is_("foot")
        pts = rest[foot]
        if len(pts) < 10:
            continue
        low = float(pts[:, 2].min())
        under = pts[pts[:, 2] < low + 0.035]
        hull = ConvexHull(under[:, :2])
        ring = under[hull.vertices, :2]
        centre = ring.mean(axis=0)
        out = ring - centre
        ring = centre + out * (1 + 0.012 / np.maximum(np.linalg.norm(out, axis=1), 1e-6))[:, None]
        # Denser outline (a smooth rim) by resampling the hull at 40 points.
        ring = _resample_loop(ring, 40)
        y = ring[:, 1]
        along = np.clip((y - y.min()) / max(np.ptp(y), 1e-6), 0, 1)  # 0 toes (-Y), 1 heel
        bottom = low - (toe + (heel - toe) * along ** 2)
        top = np.full(len(ring), low + 0.004)
        m = len(ring)
        v = np.concatenate([np.c_[ring, top], np.c_[ring, bottom],
                            [[*centre, low + 0.004]], [[*centre, float(bottom.mean())]]])
        k = np.arange(m)
        k1 = (k + 1) % m
        f = np.concatenate([np.stack([k, k1, m + k1], 1), np.stack([k, m + k1, m + k], 1),
                            np.stack([np.full(m, 2 * m), k1, k], 1),
                            np.stack([np.full(m, 2 * m + 1), m + k, m + k1], 1)])
        if np.cross(ring[1] - ring[0], ring[2] - ring[1]) < 0:  # clockwise hull: flip
            f = f[:, ::-1]
        posed = frames.carry(v, r.is_(f"foot.{side}") | r.is_(f"toes.{side}"))
        verts.append(posed)
        faces.append(f + offset)
        offset += len(v)
    n_sole = sum(len(f) for f in faces[1:])
    uv = np.concatenate([shoes.uv, np.zeros((n_sole, 3, 2), dtype=np.float32)])
    return dataclasses.replace(shoes, vertices=np.concatenate(verts).astype(np.float32),
                               faces=np.concatenate(faces).astype(np.int32), uv=uv)


def _resample_loop(ring: np.ndarray, count: int) -> np.ndarray:
    closed = np.vstack([ring, ring[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    t = np.linspace(0, s[-1], count, endpoint=False)
    return np.stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])], 1)
