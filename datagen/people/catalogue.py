"""What people can wear and how they can pose: one record per garment kind, hair style and pose
family.

Plain data with no numpy and no bpy, so the Blender add-on builds its menus from the same lists
the generator samples from. The samplers and builders that read these records are in
:mod:`datagen.people.garments`, :mod:`datagen.people.hair` and :mod:`datagen.people.poses`;
ranges ``(lo, hi)`` are drawn uniformly there.
"""

from __future__ import annotations

import dataclasses

SLOTS = ("top", "bottom", "dress", "shoes")  # one garment per slot; a dress replaces top + bottom
REGIONS = ("upper", "lower", "feet")  # what a tight shell covers, see :class:`Coverage`


@dataclasses.dataclass(frozen=True)
class Coverage:
    """The body vertices a tight shell covers, and the ranges its cuts are drawn from.

    ``upper``: the torso below the neckline down to the hem line, plus sleeves; ``lower``: the
    torso below the waist plus both legs down to ``leg``; ``feet``: the feet plus the legs from
    ``leg`` down (the shoe's top edge)."""

    region: str  # one of REGIONS
    # upper: torso vertices whose neck/head skinning weight is below this stay inside the neckline.
    neckline: float = 0.18
    hem: str = "hip_z"  # upper: the landmark the hem line hangs below
    hem_drop: tuple[float, float] = (0.0, 0.04)  # upper: metres below ``hem``
    extra_length: tuple[float, float] = (0.0, 0.0)  # upper: metres more (a jacket's skirt)
    sleeve: tuple[float, float] | None = None  # upper: sleeve end along the arm (arm_s)
    sleeve_chance: float = 1.0  # upper: chance of having the sleeve at all
    leg: tuple[float, float] = (0.0, 0.0)  # lower: hem along the leg (leg_s); feet: top edge

    def __post_init__(self) -> None:
        if self.region not in REGIONS:
            raise ValueError(f"unknown coverage region {self.region!r} (have {', '.join(REGIONS)})")


@dataclasses.dataclass(frozen=True)
class ShellKind:
    """A tight garment piece: a shell offset from the body region it covers."""

    name: str  # the mesh's name
    coverage: Coverage
    thickness: tuple[float, float]  # metres; tops are thicker than bottoms where they overlap
    smoothing: int = 2  # normal smoothing iterations: thick or creased garments fold without it
    # A regular fit (drawn with ``regular_chance``) stands this much further off the chest and
    # back (tops; a dress's bodice, fitted again at the waist) or the legs (bottoms), metres.
    ease: tuple[float, float] = (0.0, 0.0)
    regular_chance: float = 0.0


@dataclasses.dataclass(frozen=True)
class DrapeKind:
    """A skirt hanging from the waist: rings round the hips and legs, flaring to the hem."""

    hem: tuple[float, float]  # along the leg (leg_s)
    thickness: tuple[float, float]  # metres outside the body outline
    flare: tuple[float, float]  # metres wider at the hem


@dataclasses.dataclass(frozen=True)
class GarmentKind:
    """One garment a person can wear.

    Its prior is ``prior + feminine * gender`` (gender 0 male, 1 female), scaled by the recipe's
    ``persons.garments`` weight: the relative frequency among the kinds of its slot for tops and
    bottoms, the chance of wearing one for dresses and shoes."""

    name: str
    slot: str  # one of SLOTS
    label: str  # as the add-on shows it
    prior: float
    feminine: float = 0.0
    shell: ShellKind | None = None  # the tight piece (a dress: its top)
    skirt: str | None = None  # the mesh name of a skirt hanging from the waist, if any
    denim: float = 0.0  # chance the fabric is denim
    material: str = "fabric"  # "fabric" (patterned cloth) or "shoe" (dark, plain, smoother)

    def __post_init__(self) -> None:
        if self.slot not in SLOTS:
            raise ValueError(f"garment {self.name!r}: unknown slot {self.slot!r}")


# A skirt is a drape on people who stand or walk, and this fitted shell on people who sit,
# crouch or lie (a hanging skirt would cut through the seat or the floor).
SKIRT_DRAPE = DrapeKind(hem=(0.3, 0.7), thickness=(0.006, 0.01), flare=(0.02, 0.12))
SKIRT_FITTED = ShellKind("skirt_fitted", Coverage("lower", leg=(0.3, 0.42)), (0.005, 0.006))

GARMENT_KINDS: tuple[GarmentKind, ...] = (
    GarmentKind("tshirt", "top", "T-shirt", 1.5, shell=ShellKind(
        "tshirt", Coverage("upper", sleeve=(0.15, 0.3)), (0.006, 0.008),
        ease=(0.008, 0.02), regular_chance=0.7)),
    GarmentKind("long_sleeve", "top", "Long sleeve", 1.2, shell=ShellKind(
        "long_sleeve", Coverage("upper", sleeve=(0.88, 0.96)), (0.006, 0.008),
        ease=(0.008, 0.018), regular_chance=0.6)),
    GarmentKind("tank", "top", "Tank top", 0.5, shell=ShellKind(
        "tank", Coverage("upper", neckline=0.08), (0.006, 0.007),
        ease=(0.005, 0.012), regular_chance=0.4)),
    GarmentKind("jacket", "top", "Jacket", 0.45, shell=ShellKind(
        "jacket", Coverage("upper", neckline=0.35, extra_length=(0.05, 0.1), sleeve=(0.92, 0.97)),
        (0.014, 0.022), smoothing=6)),
    GarmentKind("trousers", "bottom", "Trousers", 2.0, denim=0.5, shell=ShellKind(
        "trousers", Coverage("lower", leg=(0.9, 0.97)), (0.004, 0.005),
        ease=(0.006, 0.014), regular_chance=0.75)),
    GarmentKind("shorts", "bottom", "Shorts", 0.7, shell=ShellKind(
        "shorts", Coverage("lower", leg=(0.22, 0.42)), (0.004, 0.005),
        ease=(0.008, 0.016), regular_chance=0.8)),
    GarmentKind("skirt", "bottom", "Skirt", 0.2, feminine=1.0, skirt="skirt"),
    GarmentKind("dress", "dress", "Dress", 0.0, feminine=0.25, skirt="dress_skirt", shell=ShellKind(
        "dress_top", Coverage("upper", hem="waist_z", hem_drop=(0.03, 0.03), sleeve=(0.1, 0.25),
                              sleeve_chance=0.5), (0.006, 0.008),
        ease=(0.008, 0.016), regular_chance=1.0)),
    GarmentKind("shoes", "shoes", "Shoes", 0.9, material="shoe", shell=ShellKind(
        "shoes", Coverage("feet", leg=(0.93, 0.96)), (0.008, 0.014), smoothing=12)),
)
GARMENT_CATALOGUE = {g.name: g for g in GARMENT_KINDS}
GARMENTS = tuple(GARMENT_CATALOGUE)
TOPS = tuple(g.name for g in GARMENT_KINDS if g.slot == "top")
BOTTOMS = tuple(g.name for g in GARMENT_KINDS if g.slot == "bottom")
# Every tight piece a garment can put on the body (the fitted skirt included).
SHELL_KINDS = tuple(g.shell for g in GARMENT_KINDS if g.shell is not None) + (SKIRT_FITTED,)


@dataclasses.dataclass(frozen=True)
class HairCut:
    """One hair style. Its prior is ``prior + feminine * gender + masculine * (1 - gender)``,
    plus ``elder_masculine * (1 - gender)`` for elders, scaled by the recipe's ``persons.hair``
    weight. Plain data (the add-on lists these)."""

    name: str
    label: str
    prior: float
    feminine: float = 0.0
    masculine: float = 0.0
    elder_masculine: float = 0.0
    strands: int = 0  # scalp strands (0: bald, no hair at all)
    points: int = 8  # per scalp strand
    length: tuple[float, float] = (0.0, 0.0)  # metres, root to tip along the strand
    volume: tuple[float, float] = (0.0, 0.0)  # metres the hair stands off the head's ellipsoid
    radius: float = 0.0004  # metres at the root (a strand is a lock of hair: real ones are 0.04)
    flow: str = "back"  # comb direction: "back", "part" (away from a parting), "radial", "out",
    # "whorl" (away from the crown's whorl, the front swept aside)
    gravity: float = 0.0  # per metre of strand: 0 stiff, ~30 hangs at once
    curl: tuple[float, float] | None = None  # curl radius range, metres
    curl_period: tuple[float, float] = (0.02, 0.03)  # metres of strand per turn
    frizz: float = 0.0  # metres of random displacement per metre of strand
    clump: int = 0  # strands per lock following one curled guide (0: every strand alone)
    wander: float = 0.0  # metres a lock's guide bends smoothly off its path per metre of it
    gather: str | None = None  # "ponytail", "bun" or "braids": the tail's part
    cap: float = 0.003  # metres, the cap under the strands
    hat: bool = True  # a hat can go on it
    hairline: tuple[float, float] = (0.035, 0.055)  # metres above the eyes at the front


HAIR_STYLE_KINDS: tuple[HairCut, ...] = (
    # Short hair lies on the scalp under 4-9 mm of its own volume, combed from the crown's whorl
    # (combed straight back, the crown's strands stood up in a brush; a cropped cut is ``buzz``).
    HairCut("short", "Short", 0.7, masculine=1.5, strands=3500, points=6, length=(0.03, 0.07),
            volume=(0.004, 0.009), radius=0.00045, flow="whorl", gravity=8.0, frizz=0.015),
    HairCut("buzz", "Buzz cut", 0.05, masculine=0.35, strands=3000, points=3,
            length=(0.004, 0.008), radius=0.00025, flow="out", cap=0.0015),
    HairCut("bald", "Bald", 0.01, masculine=0.05, elder_masculine=0.5, hat=True),
    HairCut("long", "Long loose", 0.1, feminine=1.3, strands=4000, points=16,
            length=(0.25, 0.5), volume=(0.016, 0.03), flow="part", gravity=30.0, frizz=0.02),
    HairCut("bob", "Bob", 0.03, feminine=0.35, strands=3500, points=10, length=(0.13, 0.2),
            volume=(0.018, 0.03), flow="part", gravity=25.0, frizz=0.02),
    # Curly and afro hair grows in locks (ringlets, coils) that keep their shape at a pixel's
    # size; curves need about five points per turn.
    # Curly locks hang round the head (gravity 25, little wander): stiffer, wandering 12 cm per
    # metre and 2.5-4 cm off the scalp, they stood out in a ball that hid the head's shape.
    HairCut("curly", "Curly", 0.06, feminine=0.4, masculine=0.03, strands=3000, points=40,
            length=(0.1, 0.2), volume=(0.016, 0.026), flow="part", gravity=25.0,
            curl=(0.005, 0.008), curl_period=(0.024, 0.034), frizz=0.003, clump=6, wander=0.04,
            hat=False),
    HairCut("afro", "Afro", 0.04, feminine=0.08, masculine=0.06, strands=5400, points=20,
            length=(0.07, 0.12), radius=0.0005, flow="radial", gravity=1.0,
            curl=(0.003, 0.005), curl_period=(0.012, 0.02), frizz=0.02, clump=8, wander=0.04,
            hat=False, hairline=(0.02, 0.035)),
    HairCut("ponytail", "Ponytail", 0.05, feminine=0.6, strands=2500, points=10,
            length=(0.15, 0.32), volume=(0.003, 0.005), gravity=30.0, frizz=0.02,
            gather="ponytail", cap=0.002),
    HairCut("bun", "Bun", 0.03, feminine=0.35, strands=2500, points=10, length=(0.85, 1.2),
            volume=(0.003, 0.005), gather="bun", cap=0.002, hat=False),
    HairCut("braids", "Braids", 0.02, feminine=0.25, strands=2500, points=10,
            length=(0.2, 0.35), volume=(0.003, 0.005), gravity=30.0, gather="braids",
            cap=0.002),
)
HAIR_CATALOGUE = {h.name: h for h in HAIR_STYLE_KINDS}
HAIR_STYLES = tuple(HAIR_CATALOGUE)


@dataclasses.dataclass(frozen=True)
class PoseFamily:
    """One family of the built-in pose library (its angles: :func:`poses.family_angles`)."""

    name: str
    label: str
    upright: bool  # the feet carry the weight, so a skirt can hang as a drape
    seated: bool = False  # goes on a seat; every other family goes on free floor
    cycle_hz: float = 0.25  # clips: gait or wave cycles per second (else a slow sway)


POSE_FAMILIES: tuple[PoseFamily, ...] = (
    PoseFamily("standing", "Standing", upright=True),
    PoseFamily("walking", "Walking", upright=True, cycle_hz=0.9),
    PoseFamily("sitting", "Sitting", upright=False, seated=True),
    PoseFamily("crouching", "Crouching", upright=False),
    PoseFamily("reaching", "Reaching", upright=True),
    PoseFamily("waving", "Waving", upright=True, cycle_hz=1.5),
    PoseFamily("leaning", "Leaning", upright=True),
    PoseFamily("lying", "Lying", upright=False),
)
POSE_CATALOGUE = {f.name: f for f in POSE_FAMILIES}
FAMILIES = tuple(POSE_CATALOGUE)
STANDING_FAMILIES = tuple(f.name for f in POSE_FAMILIES if f.upright)


def _lookup(catalogue: dict, name: str, what: str):
    try:
        return catalogue[name]
    except KeyError:
        raise ValueError(f"unknown {what} {name!r} (have {', '.join(catalogue)})") from None


def garment_kind(name: str) -> GarmentKind:
    return _lookup(GARMENT_CATALOGUE, name, "garment")


def hair_cut(name: str) -> HairCut:
    return _lookup(HAIR_CATALOGUE, name, "hair style")


def pose_family(name: str) -> PoseFamily:
    return _lookup(POSE_CATALOGUE, name, "pose family")
