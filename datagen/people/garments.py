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
    MIN_CLEARANCE,
    BodyFrames,
    Obstacle,
    Pattern,
    Support,
    drape_pattern,
    region_pattern,
    ring_pattern,
    showing_through,
)
from datagen.people.regions import BodyRegions, BodySurface, vertex_normals
from datagen.people.shells import (
    COVER_DEPTH,
    DEPTH_LIMIT,
    SHELL_CLEARANCE,
    Witnesses,
    _neighbour_mean,
    boundary_neighbours,
    deep_inside,
    drape,
    edge_list,
    out_of_body,
    shell,
    smooth_normals,
)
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
    "add_collar",
    "build_garment",
    "build_shell",
    "cloth_region",
    "clothing_entry",
    "coat_fabric",
    "cover_torso",
    "coverage_mask",
    "dress",
    "dress_person",
    "ease_shell",
    "fabric",
    "fabric_use",
    "sample_cut",
    "sample_garment",
    "sample_outfit",
    "sample_shell",
    "shoe_material",
    "smooth_sleeves",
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
    ease: float = 0.0  # metres more off the chest and back (tops) or legs (bottoms): regular fit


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
    collar: str | None = None  # top: "stand" or "fold" (turned down), None: collarless
    collar_height: float = 0.0  # metres, up the neck (a fold: stand plus fall)
    lapel: float = 0.0  # metres, an open front's lapels at their widest (0: none)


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
        if self.shell is not None and (self.shell.thickness >= 0.01 or self.shell.ease >= 0.008):
            return "regular"
        return "tight"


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
    thickness = float(rng.uniform(*kind.thickness))
    ease = 0.0
    if kind.regular_chance > 0 and rng.random() < kind.regular_chance:
        ease = float(rng.uniform(*kind.ease))
    return ShellParams(name or kind.name, cut, thickness, kind.smoothing, ease)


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
        gap=kind.gap, **_sample_collar(rng, kind.collar, opened))


def _sample_collar(rng: np.random.Generator, chance: float, opened: bool) -> dict:
    """A collar's style and height, and lapels for an open front (none drawn at chance 0)."""
    if chance <= 0 or rng.random() >= chance:
        return {}
    style = "fold" if rng.random() < 0.7 else "stand"
    height = float(rng.uniform(0.06, 0.09) if style == "fold" else rng.uniform(0.03, 0.045))
    lapel = float(rng.uniform(0.05, 0.085)) if opened and style == "fold" else 0.0
    return {"collar": style, "collar_height": height, "lapel": lapel}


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
                clean_edges: bool = True, body: SurfaceDistance | None = None,
                frames: BodyFrames | None = None) -> MeshPart:
    """The tight piece on ``surface``; ``body``: the posed body's distance, given, the shell is
    pushed out of the body where a crease sank it in (:func:`~datagen.people.shells.shell`);
    ``frames``: given, tops and bottoms take their ease, bridge the body's hollows and stand
    off it at their hems (:func:`ease_shell`)."""
    mask = coverage_mask(surface.regions, params.cut)
    part = shell(params.name, surface.vertices, surface.normals, surface.regions, surface.face_uv,
                 mask, params.thickness, material, params.smoothing, clean_edges=clean_edges,
                 body=body)
    if frames is None or params.cut.coverage.region == "feet":
        return part
    return ease_shell(part, params, mask, surface, frames)


# Ease of a regular-fit top or bottom: how far out (m) the normal line of a shell vertex is
# probed for skin of another body segment (an arm against the torso, the other thigh, a bent
# elbow's forearm), and how much of that room, less the first step, the ease may take.
_ROOM_STEPS = (0.01, 0.025, 0.045)
_ROOM_SHARE = 0.3
# Hems and necklines stand off the body: metres more on the cut edge and the next two rings.
_HEM_STANDOFF = (0.004, 0.0025, 0.001)
# One-sided smoothing rounds that bridge hollows (between the breasts, the spine's groove, the
# small of the back) instead of following every dip, and the most any shell vertex may end up
# off its body vertex (the cover check looks 4 cm out).
_BRIDGE_ROUNDS = 12
# The most ease (m) of a top worn under an outer layer.
UNDER_EASE = 0.006
_MAX_OFFSET = 0.036




def _room(points: np.ndarray, normals: np.ndarray, segment: np.ndarray,
          frames: BodyFrames) -> np.ndarray:
    """(N,) how far (m) the normal lines of body ``points`` (N, 3) run before skin of another
    segment than ``segment`` (N,) comes nearer than 0.8 of that distance (inf: not within
    4.5 cm)."""
    body_segment = frames.surface.regions.segment
    same = np.isin(segment, ("torso", "head"))
    room = np.full(len(points), np.inf)
    for t in _ROOM_STEPS:
        dist, near = frames.tree.query(points + t * normals)
        other = body_segment[near]
        differs = (other != segment) & ~(same & np.isin(other, ("torso", "head")))
        room[(dist < 0.8 * t) & differs & np.isinf(room)] = t
    return room


def ease_shell(part: MeshPart, params: ShellParams, mask: np.ndarray, surface: BodySurface,
               frames: BodyFrames) -> MeshPart:
    """A top's or bottom's shell ``part`` with the ease of a regular fit (``params.ease`` off
    the chest and back, less on the sleeves; a dress's bodice fitted again at the waist;
    trousers from the hips growing down the legs), its hems and necklines standing off the
    body, and the body's hollows bridged (one-sided smoothing: a shell vertex only moves out,
    towards the mean of its neighbours, so the cloth spans a dip rather than follows it). All
    moves are outward along the smoothed posed normals and stop short of skin of another body
    segment (an arm by the torso, the other thigh), so nothing it covered comes out.
    ``mask`` (V,): the body vertices the shell covers (its vertices are theirs, in order)."""
    r = surface.regions
    used = np.unique(r.faces[r.faces_within(mask)])  # the shell's vertices (shells.shell)
    if len(used) != len(part.vertices):
        raise ValueError(f"{part.name}: the shell does not match its region")
    faces = part.faces.astype(np.int64)
    mean = _neighbour_mean(faces, len(used))
    normals = smooth_normals(np.asarray(surface.normals, dtype=float)[used], faces, 4)
    room = _room(np.asarray(surface.vertices, dtype=float)[used], normals, r.segment[used],
                 frames)
    upper = params.cut.coverage.region == "upper"
    fitted_waist = upper and params.cut.coverage.hem == "waist_z"
    z = r.pos[used, 2]
    waist = r.landmarks["waist_z"]
    ease = np.zeros(len(used))
    if upper:
        arm_s = r.arm_s[used]
        on_arm = ~np.isnan(arm_s)
        ease[:] = params.ease
        ease[on_arm] = params.ease * (0.7 - 0.3 * arm_s[on_arm])
        if fitted_waist:
            ease *= np.clip((z - waist) / 0.12, 0.0, 1.0)
    else:
        leg_s = r.leg_s[used]
        on_leg = ~np.isnan(leg_s)
        ease[on_leg] = params.ease * np.clip(leg_s[on_leg] / 0.35, 0.0, 1.0)
    edges, count = edge_list(faces, len(used))
    ring = np.zeros(len(used), dtype=bool)
    ring[edges[count == 1].ravel()] = True
    if not upper:  # the waistband stays under the top; the leg hems stand off
        ring &= ~np.isnan(r.leg_s[used])
    elif fitted_waist:  # the bodice's hem stays under the dress's skirt
        ring &= z > waist + 0.05
    bridge = np.clip((room - 0.02) / 0.025, 0.0, 1.0)
    bridge[ring] = 0.0
    seen = ring.copy()
    for standoff in _HEM_STANDOFF:
        ease[ring] += standoff
        ring = (mean @ ring.astype(float) > 0) & ~seen
        seen |= ring
    for _ in range(3):
        ease = mean @ ease
    ease = np.minimum(ease, _ROOM_SHARE * (room - _ROOM_STEPS[0]))
    start = part.vertices.astype(float)
    x = start + ease[:, None] * normals
    base = np.asarray(surface.vertices, dtype=float)[used]
    for _ in range(_BRIDGE_ROUNDS):
        out = np.einsum("ij,ij->i", mean @ x - x, normals)
        x += (bridge * np.maximum(out, 0.0))[:, None] * normals
    over = np.einsum("ij,ij->i", x - base, normals) - _MAX_OFFSET
    x -= np.maximum(over, 0.0)[:, None] * normals
    return dataclasses.replace(part, vertices=_keep_covered(
        start, x, base, np.asarray(surface.normals, dtype=float)[used], faces, edges, count,
        mean, frames).astype(np.float32))


def _keep_covered(start: np.ndarray, moved: np.ndarray, base: np.ndarray,
                  body_normals: np.ndarray, faces: np.ndarray, edges: np.ndarray,
                  count: np.ndarray, mean, frames: BodyFrames,
                  depth: tuple[float, float] = COVER_DEPTH,
                  clearance: float = SHELL_CLEARANCE) -> np.ndarray:
    """(N, 3) the shell moved from ``start`` towards ``moved`` (both (N, 3)) as far as it stays
    outside the body (``SHELL_CLEARANCE``: a move that sinks a vertex is undone round it) and
    keeps every body vertex ``base`` off the cut edge (and not in a crease) under it: a move
    that uncovers one is halved round it twice, then undone there. ``edges``/``count``: the shell's edges and how many faces share each;
    ``mean``: its neighbour-mean matrix; ``depth``: how far out (m) a line must cross it
    (:func:`~datagen.people.shells.uncovered`); ``clearance``: metres outside the body. A moved
    vertex the sink test did not see in its last place and more than ``shells.DEPTH_LIMIT``
    inside the body goes just outside it (:func:`~datagen.people.shells.out_of_body`)."""
    on_edge = np.zeros(len(start), dtype=bool)
    on_edge[edges[count == 1].ravel()] = True
    centres = np.flatnonzero(~on_edge)
    probe = float(np.median(np.linalg.norm(start - base, axis=1)))
    witnesses = Witnesses(faces, len(start))
    before = witnesses.uncovered(base, body_normals, start, centres, probe, depth)
    # Sunk into the body (on the way out: in a crease a move can cross into the skin it faces,
    # whose far side then reads as outside), or round a line the shell's own fit left in doubt:
    # not moved.
    far = np.flatnonzero(np.linalg.norm(moved - start, axis=1) > 0.001)
    path = np.concatenate([start[far] + f * (moved[far] - start[far]) for f in (0.5, 1.0)])
    sunk = np.zeros(len(start))
    sunk[far] = (frames.distance.signed(path)[0] < clearance).reshape(2, -1).any(axis=0)
    doubt = np.zeros(len(start))
    doubt[centres[before]] = 1.0
    for _ in range(3):  # its line may cross the shell a few rings off
        doubt = mean @ doubt
    share = np.where((mean @ sunk > 0) | (doubt > 0), 0.0, 1.0)
    share = np.minimum(share, np.where(mean @ (1.0 - share) > 0, 0.5, 1.0))
    crease = np.zeros(len(start), dtype=np.int8)
    still = centres[~before]  # lines the shell's own fit left open are not its moves' doing
    checked = np.zeros(len(start), dtype=bool)
    checked[far] = True
    for k in range(4):
        out = start + share[:, None] * (moved - start)
        bad = np.zeros(len(start))
        bad[showing_through(base, body_normals, out, faces, still, probe, depth, crease,
                            frames.distance, witnesses)] = 1.0
        if not bad.any():
            break
        for _ in range(2 + 2 * k):  # a slanted line crosses the shell rings away
            bad = mean @ bad
        share[bad > 0] *= 0.5 if k < 2 else 0.0
    out = start + share[:, None] * (moved - start)
    # Where the sink test above did not look (a move under a millimetre, a share between its
    # two probes), a move can still cross into the facing skin of a crease, whose closest side
    # flips with it (a sitter's hip): those go out of the body now (issue 16's 2 mm rule).
    unseen = (share > 0) & (~checked | ((share != 0.5) & (share != 1.0)))
    unseen &= np.any(out != start, axis=1)
    if unseen.any():
        out = out_of_body(out, frames.distance, faces=faces, among=unseen)[0]
    return out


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
                                 clean_edges=not params.simple, body=body,
                                 frames=None if params.simple else frames))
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
          support: Support | None = None, frames: BodyFrames | None = None,
          built: dict[int, list[MeshPart]] | None = None) -> tuple[list[MeshPart], list[dict]]:
    """The meshes of every garment, in order, each loose one outside the loose ones before it,
    and one scene-JSON clothing entry per garment (:func:`clothing_entry`). ``frames``: the
    body's :class:`~datagen.people.drape.BodyFrames` where the caller has them; ``built``: the
    meshes of garments (by index) the caller built already with :func:`build_garment` on
    ``surface`` and ``frames`` (a garment that no other changes: shoes, see
    :func:`stands_alone`)."""
    frames = frames or BodyFrames(surface)
    support = support or Support(float(surface.vertices[:, 2].min()))
    parts: list[MeshPart] = []
    entries: list[dict] = []
    under: list[Obstacle] = []
    layered = any(p.layer == "outer" for p in garments)
    for index, params in enumerate(garments):
        if built is not None and index in built:
            parts += built[index]
            entries.append(clothing_entry(params))
            continue
        eased_top = (params.shell is not None and params.shell.cut.coverage.region == "upper"
                     and not params.simple)
        if layered and eased_top and params.layer == "base" and params.shell.ease > UNDER_EASE:
            # Under a coat or jacket a top is worn closer (the coat hangs from the shoulders).
            params = dataclasses.replace(params, shell=dataclasses.replace(params.shell,
                                                                          ease=UNDER_EASE))
        mine = build_garment(params, surface, loose_ok, frames, support, tuple(under))
        parts += mine
        if params.cloth is not None or (layered and eased_top):
            for m in mine:
                n = vertex_normals(m.vertices.astype(float), m.faces)
                under.append(Obstacle(m.vertices.astype(float), n, 0.004))
        entries.append(clothing_entry(params))
    return parts, entries


def stands_alone(params: GarmentParams) -> bool:
    """Whether :func:`dress` builds the garment ``params`` as :func:`build_garment` does alone
    on the body and its frames: a garment with soles (shoes) and no cloth, which no garment
    before it changes (it neither stays outside them nor is eased under a coat) and which
    changes none after it."""
    return params.sole is not None and params.cloth is None and params.shell is not None and (
        params.shell.cut.coverage.region != "upper")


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
        pattern = region_pattern(frames, mask, ease, pinned, follows)
        x = drape_pattern(pattern, frames, c.gap, support, tuple(obstacles))
        x = smooth_sleeves(x, pattern, r, frames)
        cover_torso(x, pattern, r, frames, c.gap)
        part = _part(c.name, x, pattern, material)
        if c.collar is not None:
            neck, lapel = _collar_vertices(c, r, pattern.body_index)
            part = add_collar(part, neck, lapel, c.collar, c.collar_height, frames)
        parts.append(part)
    elif c.body == "trousers":
        legs = ~np.isnan(r.leg_s) & ~r.is_("foot")
        mask = cloth_region(c, r)
        s = np.nan_to_num(r.leg_s, nan=0.0)
        ease = 0.0045 + (c.ease - 0.0045) * np.clip((s - 0.05) / 0.9, 0.0, 1.0) ** 0.8
        pinned = (r.segment == "torso") & (r.pos[:, 2] > lm["hip_z"])
        follows = (r.segment == "torso") | legs
        pattern = region_pattern(frames, mask, ease, pinned, follows)
        x = drape_pattern(pattern, frames, c.gap, support, tuple(obstacles))
        parts.append(_part(c.name, x, pattern, material))
    return parts


# Sleeves smoothed across the elbow: the band along the arm (arm_s either side of the elbow at
# 0.5) and the Taubin rounds (a shrinking step, then an inflating one, so the sleeve keeps its
# girth while its flaps and jags go).
_ELBOW_BAND = 0.3
_SLEEVE_ROUNDS = 8
_TAUBIN = (0.5, -0.53)
_MIN_BEND = np.deg2rad(25.0)
# How far out (m) a sleeve's cloth must cross an arm's normal line to count as over it while
# smoothing: nearer than the drape's reach, so a line that meets only the far side of the
# sleeve (or the torso's cloth) is not taken for covered.
SLEEVE_REACH = 0.08


def _elbow_bend(regions: BodyRegions, frames: BodyFrames, side: str) -> float:
    """Radians the posed arm ``side`` bends at the elbow (0: straight): between the upper arm
    (its middle to the elbow) and the forearm (the elbow to its middle)."""
    s = regions.arm_s
    on = regions.is_(f"upper_arm.{side}", f"lower_arm.{side}")

    def centre(lo: float, hi: float) -> np.ndarray:
        return frames.posed[on & (s >= lo) & (s <= hi)].mean(axis=0)

    upper = centre(0.46, 0.54) - centre(0.2, 0.3)
    fore = centre(0.7, 0.8) - centre(0.46, 0.54)
    cos = np.dot(upper, fore) / max(np.linalg.norm(upper) * np.linalg.norm(fore), 1e-12)
    return float(np.arccos(np.clip(cos, -1.0, 1.0)))


def smooth_sleeves(x: np.ndarray, pattern: Pattern, regions: BodyRegions,
                   frames: BodyFrames) -> np.ndarray:
    """(N, 3) a draped top ``x`` with its sleeves smoothed across the elbow, where the bent arm
    buckles the cloth into flaps: Taubin smoothing weighted by the distance along the arm from
    the elbow, then pushed out of the body, and kept only as far as every body vertex stays
    covered (:func:`_keep_covered`, the drape's cover depth)."""
    b = pattern.body_index
    s = regions.arm_s[b] if (b >= 0).all() else np.full(len(x), np.nan)
    weight = np.clip(1.0 - np.abs(np.nan_to_num(s, nan=9.0) - 0.5) / _ELBOW_BAND, 0.0, 1.0)
    for side in ("L", "R"):  # a straight arm does not buckle its sleeve: left as it hangs
        if _elbow_bend(regions, frames, side) < _MIN_BEND:
            weight[regions.is_(f"upper_arm.{side}", f"lower_arm.{side}")[b]] = 0.0
    if not weight.any():
        return x
    faces = pattern.faces.astype(np.int64)
    mean = _neighbour_mean(faces, len(x))
    edges, count = edge_list(faces, len(x))
    on_edge = np.zeros(len(x), dtype=bool)
    on_edge[edges[count == 1].ravel()] = True
    weight[on_edge] = 0.0  # the cuff stays where the drape hung it
    moved = x.copy()
    for _ in range(_SLEEVE_ROUNDS):
        for step in _TAUBIN:
            moved += (step * weight)[:, None] * (mean @ moved - moved)
    frames.distance.push_out(moved, 2 * MIN_CLEARANCE, below=weight > 0)
    return _keep_covered(x, moved, frames.posed[b], frames.posed_normals[b], faces, edges,
                         count, mean, frames, depth=(0.0, SLEEVE_REACH),
                         clearance=MIN_CLEARANCE)


# A hanging top's cloth over the torso lies within this (m) of it: a torso line that crosses
# the top only further out meets the far side (through an armpit left open by a raised arm).
TORSO_REACH = 0.08


def cover_torso(x: np.ndarray, pattern: Pattern, regions: BodyRegions, frames: BodyFrames,
                gap: float, rounds: int = 3) -> None:
    """Where a torso vertex of a top's region (off the cut edge, not in a crease) has its
    normal line cross the top only beyond ``TORSO_REACH``, the garment vertices grown from it
    and two rings round them move, in place, onto the fitted position over it (its posed
    vertex plus ``gap``, at most 1.5 cm, along its normal), then out of the body."""
    b = pattern.body_index
    if not (b >= 0).all():
        return
    faces = pattern.faces.astype(np.int64)
    edges, count = edge_list(faces, len(x))
    on_edge = np.zeros(len(x), dtype=bool)
    on_edge[edges[count == 1].ravel()] = True
    centres = np.flatnonzero(~on_edge & (regions.segment[b] == "torso"))
    body_v, body_n = frames.posed[b], frames.posed_normals[b]
    mean = _neighbour_mean(faces, len(x))
    offset = min(gap, 0.015)
    crease = np.zeros(len(x), dtype=np.int8)
    witnesses = Witnesses(faces, len(x))
    for _ in range(rounds):
        bad = showing_through(body_v, body_n, x, faces, centres, offset, (-0.004, TORSO_REACH),
                              crease, frames.distance, witnesses)
        if not len(bad):
            return
        flag = np.zeros(len(x))
        flag[bad] = 1.0
        for _ in range(2):
            flag = mean @ flag
        moved = flag > 0
        x[moved] = body_v[moved] + offset * body_n[moved]
        frames.distance.push_out(x, MIN_CLEARANCE, below=moved)


# Collars and lapels: metres the cloth keeps outside the garment it folds over, and outside
# the body.
_FOLD_GAP = 0.005
_COLLAR_CLEARANCE = 0.003
_ROW_SMOOTHING = 12  # rounds along the edge


def _edge_frames(x: np.ndarray, faces: np.ndarray, outward: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For a garment mesh ``x`` (N, 3): its vertex normals turned to face ``outward`` (N, 3)
    on the whole, and at its cut edge the unit direction out over the edge (in the surface,
    across the edge, away from the cloth: up the neck at a neckline, towards the opening at a
    front edge), both smoothed along the edge; and the edge vertices with two edge neighbours
    (B,) and those neighbours (B, 2)."""
    n = vertex_normals(x, faces)
    if np.einsum("ij,ij->", n, outward) < 0:
        n = -n
    idx, nb = boundary_neighbours(faces, len(x))
    away = x - _neighbour_mean(faces, len(x)) @ x  # off the cloth, roughly
    out = np.zeros_like(x)
    ni = n[idx]
    for _ in range(8):
        ni = 0.5 * ni + 0.25 * (n[nb[:, 0]] + n[nb[:, 1]])
        n[idx] = ni / np.maximum(np.linalg.norm(ni, axis=1, keepdims=True), 1e-12)
    tangent = x[nb[:, 1]] - x[nb[:, 0]]
    across = np.cross(tangent, n[idx])
    across *= np.sign(np.einsum("ij,ij->i", across, away[idx]))[:, None]
    out[idx] = across
    for _ in range(8):
        out[idx] = 0.5 * out[idx] + 0.25 * (out[nb[:, 0]] + out[nb[:, 1]])
    out -= np.einsum("ij,ij->i", out, n)[:, None] * n
    out /= np.maximum(np.linalg.norm(out, axis=1, keepdims=True), 1e-12)
    return n, out, idx, nb


def add_collar(part: MeshPart, collar: np.ndarray, lapel: np.ndarray, style: str,
               height: float, frames: BodyFrames) -> MeshPart:
    """``part`` (a coat's or jacket's top piece) with a collar grown from its cut edge at the
    vertices ``collar`` (N,) bool (the neckline) and lapels folded back from it at ``lapel``
    (N,) metres wide (0: none; an open front's edges, widest at the top), all one mesh with
    the garment. ``style``: "stand" (a band rising ``height`` up the neck, leaning out) or
    "fold" (a stand of a third of ``height`` turned down over the garment for the rest); a
    lapel rolls over the edge and lies back on the cloth. Collar and lapel points are kept
    outside the body (``_COLLAR_CLEARANCE``)."""
    x = part.vertices.astype(float)
    faces = part.faces.astype(np.int64)
    _, body_near = frames.tree.query(x)
    n, out, edge_idx, nb = _edge_frames(x, faces, x - frames.posed[body_near])
    on_edge = np.zeros(len(x), dtype=bool)
    on_edge[edge_idx] = True
    collar = collar & on_edge
    lapel = np.where(on_edge & ~collar, lapel, 0.0)
    # Lapel widths smoothed along the edge, so the lapel's outline is a curve.
    for _ in range(6):
        lapel[edge_idx] = np.where(lapel[edge_idx] > 0, 0.5 * lapel[edge_idx] + 0.25 * (
            lapel[nb[:, 0]] + lapel[nb[:, 1]]), 0.0)
    idx = np.flatnonzero(collar | (lapel > 0))
    if not len(idx) or height <= 0:
        return part
    xi, ni, oi = x[idx], n[idx], out[idx]
    is_collar = collar[idx]
    w = np.where(is_collar, height, lapel[idx])[:, None]
    stand = np.where(is_collar, 1.0 if style == "stand" else 1.0 / 3.0, 0.0)[:, None]
    up, fall = stand * w, (1 - stand) * w
    lean = 0.15 * up + (1 - stand) * _FOLD_GAP  # a lapel rolls straight over its edge
    rows = [xi + 0.5 * up * oi + 0.5 * lean * ni + (1 - stand) * 0.004 * oi,
            xi + up * oi + lean * ni]
    # The fall, turned back over the cloth and lying a few millimetres off it.
    for f in (0.35, 0.7, 1.0):
        rows.append(xi + (up - f * fall) * oi + (lean + 0.002 * (1 - f)) * ni)
    # Each row smoothed along the edge (ends held): the draped edge waves in and out with the
    # cloth's folds, and a lapel or collar grown from it as it is would be pleated.
    where = np.full(len(x), -1)
    where[idx] = np.arange(len(idx))
    own = np.full((len(idx), 2), -1)
    for k in range(2):
        side = np.full(len(x), -1)
        side[edge_idx] = where[nb[:, k]]
        own[:, k] = side[idx]
    same = (own >= 0) & (is_collar[np.maximum(own, 0)] == is_collar[:, None])
    inner = same.all(axis=1)
    # The lapels' front edge itself too (an edge, never a covered vertex), or the roll over
    # it would be pleated at once.
    edge_rows = [xi.copy()] + rows
    for row in edge_rows:
        for _ in range(_ROW_SMOOTHING):
            row[inner] = 0.5 * row[inner] + 0.25 * (row[own[inner, 0]] + row[own[inner, 1]])
    lapel_edge = idx[inner & ~is_collar]
    x[lapel_edge] = frames.distance.push_out(edge_rows[0][inner & ~is_collar],
                                             _COLLAR_CLEARANCE)
    grown = np.concatenate(rows)
    frames.distance.push_out(grown, _COLLAR_CLEARANCE)
    index = np.full((len(rows) + 1, len(x)), -1, dtype=np.int64)
    index[0] = np.arange(len(x))
    for j in range(len(rows)):
        index[j + 1, idx] = len(x) + j * len(idx) + np.arange(len(idx))
    # A strip over every edge segment whose both ends grow the same piece (the notch between
    # a collar and a lapel stays open).
    edges, count = edge_list(faces, len(x))
    a, b = edges[count == 1, 0], edges[count == 1, 1]
    keep = (collar[a] & collar[b]) | ((lapel[a] > 0) & (lapel[b] > 0))
    a, b = a[keep], b[keep]
    # Wound as the garment is: its face along an open edge runs it one way, the strip the
    # other (edge_list gives the lower index first, and strips wound by that flipped every few
    # segments along the edge, which shaded the collar and lapels as dark pleats).
    n_vert = len(x)
    along = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    runs = np.isin(a * n_vert + b, along[:, 0] * n_vert + along[:, 1])
    a, b = np.where(runs, b, a), np.where(runs, a, b)
    new_faces = []
    for j in range(len(rows)):
        p, q, r_, t = index[j, a], index[j, b], index[j + 1, b], index[j + 1, a]
        new_faces += [np.stack([p, q, r_], 1), np.stack([p, r_, t], 1)]
    new_faces = np.concatenate(new_faces)
    if not len(new_faces):
        return part
    uv = np.zeros((len(new_faces), 3, 2), dtype=np.float32)
    return dataclasses.replace(
        part, vertices=np.concatenate([x, grown]).astype(np.float32),
        faces=np.concatenate([faces, new_faces]).astype(np.int32),
        uv=np.concatenate([part.uv, uv]).astype(np.float32))


def _collar_vertices(c: ClothParams, regions: BodyRegions, body_index: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The neckline (N,) bool and the lapel widths (N,) metres of a top piece's vertices
    grown from body vertices ``body_index`` (N,): lapels along an open front from the neckline
    down to the chest, widest at the top."""
    r, lm = regions, regions.landmarks
    pos = r.pos[body_index]
    torso = r.segment[body_index] == "torso"
    neck = torso & (r.head_weight[body_index] > 0.08) & (pos[:, 2] > lm["shoulder_z"] - 0.1)
    lapel = np.zeros(len(body_index))
    if c.open_half_width > 0 and c.lapel > 0:
        mid_y = float(np.median(r.pos[r.segment == "torso", 1]))
        front = torso & ~neck & (pos[:, 1] < mid_y) & (np.abs(pos[:, 0]) < c.open_half_width
                                                       + 0.04)
        top = lm["shoulder_z"] - 0.03
        bottom = lm["shoulder_z"] - 0.3
        share = np.clip((pos[:, 2] - bottom) / (top - bottom), 0.0, 1.0) ** 0.8
        lapel = np.where(front, c.lapel * share, 0.0)
    return neck, lapel


def _part(name: str, x: np.ndarray, pattern: Pattern, material: Material) -> MeshPart:
    return MeshPart(role="garment", vertices=x.astype(np.float32),
                    faces=pattern.faces.astype(np.int32), uv=pattern.uv.astype(np.float32),
                    material=material, name=name)


def _with_soles(shoes: MeshPart, sole: tuple[float, float], surface: BodySurface,
                frames: BodyFrames) -> MeshPart:
    """The shoe shell with a sole under each foot: the outline of the rest foot's underside
    (its convex hull from below, a few mm wider than the shoe), from inside the shoe down to
    ``sole`` (toe, heel) metres under the foot, carried onto the pose with the foot; what of it
    lies more than ``shells.DEPTH_LIMIT`` inside the body (the other foot) goes just outside
    (:func:`_sole_out_of_body`)."""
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
        verts.append(_sole_out_of_body(posed, m, frames))
        faces.append(f + offset)
        offset += len(v)
    n_sole = sum(len(f) for f in faces[1:])
    uv = np.concatenate([shoes.uv, np.zeros((n_sole, 3, 2), dtype=np.float32)])
    return dataclasses.replace(shoes, vertices=np.concatenate(verts).astype(np.float32),
                               faces=np.concatenate(faces).astype(np.int32), uv=uv)


# How far (m) a sole's rim point may draw in towards the sole's centre, in steps, to leave the
# other foot of a sitter whose feet touch (the rim stands 12 mm out of its own foot; feet that
# touch may overlap by more).
_SOLE_DRAW = (0.004, 0.008, 0.012, 0.018, 0.024, 0.03)


def _sole_out_of_body(sole: np.ndarray, m: int, frames: BodyFrames) -> np.ndarray:
    """(2m + 2, 3) a posed ``sole`` (its top rim, bottom rim, top and bottom centre) with what
    lies more than ``shells.DEPTH_LIMIT`` inside the body taken out: a sitter's feet may touch,
    and the rim, wider than the foot, then cuts into the other one. Such a rim point and the
    one above or below it draw in together towards their centre (``_SOLE_DRAW``, until both
    are less than half the limit inside; the next two rim points either side half and a
    quarter as far, at most half way to the centre), so the sole's side stays upright and its
    outline smooth; what no draw frees (a toe bent into its own sole) goes just outside
    (:func:`~datagen.people.shells.out_of_body`)."""
    deep = deep_inside(frames.distance, sole)
    if not deep.any():
        return sole
    ring = np.arange(m)
    columns = np.r_[ring, m + ring]
    centres = np.r_[np.full(m, 2 * m), np.full(m, 2 * m + 1)]
    inward = sole[centres] - sole[columns]
    room = np.linalg.norm(inward, axis=1).reshape(2, m).min(axis=0)
    inward /= np.maximum(np.linalg.norm(inward, axis=1), 1e-12)[:, None]
    draw = np.zeros(m)
    todo = deep[:m] | deep[m:2 * m]
    for step in _SOLE_DRAW:
        if not todo.any():
            break
        trial = np.where(todo, np.minimum(step, 0.5 * room), 0.0)
        moved = sole[columns] + np.r_[trial, trial][:, None] * inward
        freed = todo & ~deep_inside(frames.distance, moved, 0.5 * DEPTH_LIMIT).reshape(
            2, m).any(axis=0)
        draw[freed] = trial[freed]
        todo &= ~freed
    draw = np.max([draw, 0.5 * np.roll(draw, 1), 0.5 * np.roll(draw, -1),
                   0.25 * np.roll(draw, 2), 0.25 * np.roll(draw, -2)], axis=0)
    draw = np.minimum(draw, 0.5 * room)
    out = sole.copy()
    out[columns] += np.r_[draw, draw][:, None] * inward
    return out_of_body(out, frames.distance)[0]


def _resample_loop(ring: np.ndarray, count: int) -> np.ndarray:
    closed = np.vstack([ring, ring[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    t = np.linspace(0, s[-1], count, endpoint=False)
    return np.stack([np.interp(t, s, closed[:, 0]), np.interp(t, s, closed[:, 1])], 1)
