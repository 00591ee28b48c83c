"""Dataset recipes: YAML in, validated frozen dataclasses out.

A recipe is the whole description of a dataset. Every key is known: an unknown key, a value of the
wrong type or out of range is one :class:`RecipeError` that names the key path, so a typo never
silently falls back to a default (the coercion: :func:`datagen.schema.build`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from datagen.rooms.catalogue import ROOM_TYPES
from datagen.schema import SchemaError, build, read_yaml_file


class RecipeError(SchemaError):
    """A recipe that cannot be used; the message names the offending key."""


Range = tuple[float, float]
"""An inclusive ``[low, high]`` interval that values are drawn from uniformly."""




def _default_room_types() -> dict[str, float]:
    return {"living": 1.0, "bedroom": 1.0, "kitchen": 0.8, "dining": 0.6, "office": 0.7,
            "gym": 0.35, "studio": 0.35, "hall": 0.2}


def _default_room_areas() -> dict[str, tuple[float, float]]:
    return {"living": (15.0, 40.0), "bedroom": (9.0, 20.0), "kitchen": (8.0, 18.0),
            "dining": (10.0, 24.0), "office": (8.0, 18.0), "gym": (30.0, 60.0),
            "studio": (35.0, 60.0), "hall": (30.0, 60.0)}


@dataclasses.dataclass(frozen=True)
class RoomRecipe:
    """The procedural rooms engine (``datagen/rooms``): see docs/rooms.md."""

    # Weights of the main room type; apartments add rooms of the five domestic types.
    types: dict[str, float] = dataclasses.field(default_factory=_default_room_types)
    # Floor area range (m^2) per room type.
    area_m2: dict[str, tuple[float, float]] = dataclasses.field(default_factory=_default_room_areas)
    height: Range = (2.4, 3.2)
    apartment_prob: float = 0.35  # a 2-3 room apartment instead of a single room
    apartment_rooms: tuple[int, int] = (2, 3)
    l_shape_prob: float = 0.3  # single rooms of >= 14 m^2 that are L-shaped
    clutter: Range = (0.6, 1.4)  # scales how many optional pieces (decor, extra shelves) are tried
    min_free_fraction: float = 0.3  # optional pieces stop before free floor drops below this
    curtain_prob: float = 0.7
    # Clutter on the furniture's surfaces, the floor and the walls (datagen/rooms/dressing.py);
    # false gives the undressed rooms (the baseline of the render-cost comparison).
    dressing: bool = True
    daylight_prob: float = 0.7  # sun + sky through the windows, else night (lamps on)
    light_intensity: Range = (0.7, 1.4)  # scales ceiling-fixture and lamp power
    color_temp_k: Range = (2700.0, 5500.0)  # ceiling fixtures' colour temperature
    sun_elevation_deg: Range = (8.0, 60.0)

    def check(self, path: str) -> None:
        if not self.types:
            raise RecipeError(f"{path}.types: give at least one room type")
        check_weights(self.types, f"{path}.types", ROOM_TYPES)
        for name, rng in self.area_m2.items():
            if name not in ROOM_TYPES:
                raise RecipeError(f"{path}.area_m2.{name}: unknown room type "
                                  f"(allowed: {', '.join(ROOM_TYPES)})")
            check_range(rng, f"{path}.area_m2.{name}", 6.0, 200.0)
        missing = [k for k, w in self.types.items() if w > 0 and k not in self.area_m2]
        if missing:
            raise RecipeError(f"{path}.area_m2: no area range for room type {missing[0]}")
        check_range(self.height, f"{path}.height", 2.2, 6.0)
        lo, hi = self.apartment_rooms
        if not 2 <= lo <= hi <= 3:
            raise RecipeError(f"{path}.apartment_rooms: need 2 <= low <= high <= 3, "
                              f"got {list(self.apartment_rooms)}")
        for key in ("apartment_prob", "l_shape_prob", "curtain_prob", "daylight_prob"):
            value = getattr(self, key)
            if not 0.0 <= value <= 1.0:
                raise RecipeError(f"{path}.{key}: must be in [0, 1], got {value}")
        if not 0.0 <= self.min_free_fraction <= 0.8:
            raise RecipeError(f"{path}.min_free_fraction: must be in [0, 0.8], "
                              f"got {self.min_free_fraction}")
        check_range(self.clutter, f"{path}.clutter", 0.0, 3.0)
        check_range(self.light_intensity, f"{path}.light_intensity", 0.05, 10.0)
        check_range(self.color_temp_k, f"{path}.color_temp_k", 1500.0, 12000.0)
        check_range(self.sun_elevation_deg, f"{path}.sun_elevation_deg", 1.0, 90.0)


def _default_age_mix() -> dict[str, float]:
    return {"child": 0.12, "adult": 0.75, "elder": 0.13}


def _default_pose_families() -> dict[str, float]:
    return {"standing": 3.0, "walking": 2.0, "reaching": 1.0, "waving": 0.7, "leaning": 1.0,
            "crouching": 0.5, "lying": 0.15}


@dataclasses.dataclass(frozen=True)
class AmassMotions:
    """AMASS clips a recipe poses people with (datagen/people/motions.py); the files are the
    user's own copy: AMASS may not be redistributed."""

    path: str  # a folder (searched recursively for *.npz), one file, or a glob
    weight: float = 1.0
    fps: float = 30.0  # clips are resampled to this rate ...
    stride: int = 1  # ... and every stride-th of those frames is offered

    def check(self, path: str) -> None:
        from datagen.people.motions import MotionSourceError, amass_files

        if not 0.0 <= self.weight <= 1000.0:
            raise RecipeError(f"{path}.weight: must be in [0, 1000], got {self.weight}")
        if not 0.1 <= self.fps <= 1000.0:
            raise RecipeError(f"{path}.fps: must be in [0.1, 1000], got {self.fps}")
        if not 1 <= self.stride <= 100000:
            raise RecipeError(f"{path}.stride: must be in [1, 100000], got {self.stride}")
        try:
            amass_files(self.path)
        except MotionSourceError as exc:
            raise RecipeError(str(exc).replace("persons.motion.amass.path", f"{path}.path")) from None


@dataclasses.dataclass(frozen=True)
class MotionRecipe:
    """Where standing people's poses come from, as relative weights (datagen/people/motions.py):
    the library families, the parametric prior, and AMASS clips (off unless ``amass`` is set)."""

    # The prior is the more varied source (bench/pose_diversity.py): it poses most people.
    library: float = 0.15
    prior: float = 1.0
    amass: AmassMotions | None = None

    def check(self, path: str) -> None:
        for key in ("library", "prior"):
            value = getattr(self, key)
            if not 0.0 <= value <= 1000.0:
                raise RecipeError(f"{path}.{key}: must be in [0, 1000], got {value}")
        total = self.library + self.prior + (self.amass.weight if self.amass else 0.0)
        if total <= 0:
            raise RecipeError(f"{path}: give at least one source a weight above 0")


@dataclasses.dataclass(frozen=True)
class PersonsRecipe:
    """People (datagen/people, docs/people.md): how many, who, what they wear, how they pose."""

    count: tuple[int, int] = (1, 8)
    count_mode: float = 5.0  # counts are drawn around this (Gaussian, sd 1.8) within ``count``
    # Minimum gap between two people's meshes, metres.
    spacing: float = 0.05
    # Which age groups people are drawn from (child 3-17, adult 18-69, elder 70-90 years).
    age_mix: dict[str, float] = dataclasses.field(default_factory=_default_age_mix)
    # Relative frequency of each garment / hair style (1 = the built-in prior).
    garments: dict[str, float] = dataclasses.field(default_factory=dict)
    hair: dict[str, float] = dataclasses.field(default_factory=dict)
    # Pose families of the people who do not sit (built-in pose library).
    pose_families: dict[str, float] = dataclasses.field(default_factory=_default_pose_families)
    sitting_prob: float = 0.55  # chance a person sits, when the room has a free seat
    lying_prob: float = 0.35  # chance a person lies on a bed or long sofa, when there is one
    # Chance a standing person stands at furniture (a counter, desk, table, shelf) facing it, or
    # leans back against a wall (datagen/people/furniture_contact.py).
    near_furniture_prob: float = 0.35
    # Chance a person joins one already standing: a hand on their shoulder, holding hands, a
    # child holding an adult's hand, a handshake, an arm round their shoulders (side_hug,
    # datagen/people/hugs.py), in conversation or side by side (datagen/people/pairs.py).
    pair_prob: float = 0.35
    # Chance a scene seeks a touching pair: until two people touch, whoever would stand or sit
    # first tries to join someone with a touch kind of pair_kinds (datagen/people/placement.py).
    touch_pair_prob: float = 0.9
    pair_kinds: dict[str, float] = dataclasses.field(default_factory=lambda: {
        "hand_on_shoulder": 1.0, "holding_hands": 1.0, "holding_child_hand": 0.5,
        "handshake": 1.0, "side_hug": 0.5, "conversation": 1.0, "side_by_side": 0.5})
    # Sources of standing poses: library families, the parametric prior, AMASS clips.
    motion: MotionRecipe = dataclasses.field(default_factory=MotionRecipe)
    # The baseline look (bench/people.py compares against it): tight shell garments, skirts that
    # hang only on people who stand, no layers, soles or bags (docs/people.md).
    simple_look: bool = False

    def check(self, path: str) -> None:
        from datagen.people.garments import GARMENTS
        from datagen.people.hair import HAIR_STYLES
        from datagen.people.phenotypes import AGE_GROUPS
        from datagen.people.poses import FAMILIES

        lo, hi = self.count
        if not 1 <= lo <= hi <= 12:
            raise RecipeError(f"{path}.count: need 1 <= low <= high <= 12, got {list(self.count)}")
        if not 0.0 <= self.count_mode <= 12.0:
            raise RecipeError(f"{path}.count_mode: must be in [0, 12], got {self.count_mode}")
        if not 0.0 <= self.spacing <= 2.0:
            raise RecipeError(f"{path}.spacing: must be in [0, 2] metres, got {self.spacing}")
        check_weights(self.age_mix, f"{path}.age_mix", AGE_GROUPS)
        check_weights(self.garments, f"{path}.garments", GARMENTS)
        check_weights(self.hair, f"{path}.hair", HAIR_STYLES)
        check_weights(self.pose_families, f"{path}.pose_families",
                      tuple(f for f in FAMILIES if f != "sitting"))
        if not self.pose_families or not self.age_mix:
            raise RecipeError(f"{path}.pose_families/age_mix: need at least one entry")
        if not 0.0 <= self.sitting_prob <= 1.0:
            raise RecipeError(f"{path}.sitting_prob: must be in [0, 1], got {self.sitting_prob}")
        if not 0.0 <= self.pair_prob <= 1.0:
            raise RecipeError(f"{path}.pair_prob: must be in [0, 1], got {self.pair_prob}")
        if not 0.0 <= self.touch_pair_prob <= 1.0:
            raise RecipeError(f"{path}.touch_pair_prob: must be in [0, 1], "
                              f"got {self.touch_pair_prob}")
        check_weights(self.pair_kinds, f"{path}.pair_kinds",
                      ("hand_on_shoulder", "holding_hands", "holding_child_hand", "handshake",
                       "side_hug", "conversation", "side_by_side"))
        if not 0.0 <= self.near_furniture_prob <= 1.0:
            raise RecipeError(f"{path}.near_furniture_prob: must be in [0, 1], "
                              f"got {self.near_furniture_prob}")
        if not 0.0 <= self.lying_prob <= 1.0:
            raise RecipeError(f"{path}.lying_prob: must be in [0, 1], got {self.lying_prob}")


CAMERA_RIGS = ("arc", "ring", "free", "video")


@dataclasses.dataclass(frozen=True)
class CamerasRecipe:
    # Cameras per scene for the arc, ring and free rigs (a video rig has video_frames instead).
    views: int = 4
    width: int = 224
    height: int = 168
    # Each scene draws one rig with these weights: "arc" (views spread over arc_deg around the
    # people), "ring" (all around), "free" (anywhere in free space, each aimed at a person),
    # "video" (a smooth trajectory of closely spaced frames).
    rigs: dict[str, float] = dataclasses.field(
        default_factory=lambda: {"arc": 0.4, "ring": 0.2, "free": 0.3, "video": 0.1})
    hfov_deg: Range = (40.0, 90.0)
    # Standard deviation of the principal point from the image centre, fraction of the size.
    principal_jitter: float = 0.01
    distance: Range = (1.8, 4.0)  # horizontal distance to the people looked at (arc, ring)
    height_m: Range = (0.8, 2.2)
    arc_deg: float = 120.0
    video_frames: tuple[int, int] = (8, 16)
    video_speed_mps: Range = (0.4, 1.2)  # at 30 frames per second
    # Cameras keep this far from walls, furniture boxes, floor and ceiling (metres).
    clearance_m: float = 0.25
    min_keypoints_in_frame: float = 0.6
    # Close views of the free rig (datagen/cameras.py): their share, distance to the person and
    # what they aim at; a face- or torso-aimed close view keeps the head in frame unless it is
    # one of the face_cut_prob share that tolerates a cut.
    close_prob: float = 0.35
    close_distance: Range = (0.8, 1.5)
    close_aims: dict[str, float] = dataclasses.field(
        default_factory=lambda: {"face": 0.45, "hand": 0.2, "torso": 0.35})
    face_cut_prob: float = 0.1
    # Split each scene's views over every rig by weight (the paper's ~52 images per scene mix
    # orbits, free views and video) instead of drawing one rig per scene.
    mix_rigs: bool = False

    def check(self, path: str) -> None:
        if not 1 <= self.views <= 64:
            raise RecipeError(f"{path}.views: must be in [1, 64], got {self.views}")
        for key in ("width", "height"):
            value = getattr(self, key)
            if not 16 <= value <= 4096:
                raise RecipeError(f"{path}.{key}: must be in [16, 4096] pixels, got {value}")
        check_weights(self.rigs, f"{path}.rigs", CAMERA_RIGS)
        if not self.rigs:
            raise RecipeError(f"{path}.rigs: give at least one rig ({', '.join(CAMERA_RIGS)})")
        check_range(self.hfov_deg, f"{path}.hfov_deg", 10.0, 120.0)
        if not 0.0 <= self.principal_jitter <= 0.1:
            raise RecipeError(f"{path}.principal_jitter: must be in [0, 0.1], "
                              f"got {self.principal_jitter}")
        check_range(self.distance, f"{path}.distance", 0.5, 20.0)
        check_range(self.height_m, f"{path}.height_m", 0.2, 5.0)
        if not 0.0 <= self.arc_deg <= 360.0:
            raise RecipeError(f"{path}.arc_deg: must be in [0, 360], got {self.arc_deg}")
        lo, hi = self.video_frames
        if not 2 <= lo <= hi <= 300:
            raise RecipeError(f"{path}.video_frames: need 2 <= low <= high <= 300, "
                              f"got {list(self.video_frames)}")
        check_range(self.video_speed_mps, f"{path}.video_speed_mps", 0.0, 5.0)
        if not 0.0 <= self.clearance_m <= 2.0:
            raise RecipeError(f"{path}.clearance_m: must be in [0, 2], got {self.clearance_m}")
        if not 0.0 < self.min_keypoints_in_frame <= 1.0:
            raise RecipeError(f"{path}.min_keypoints_in_frame: must be in (0, 1], "
                              f"got {self.min_keypoints_in_frame}")
        for key in ("close_prob", "face_cut_prob"):
            value = getattr(self, key)
            if not 0.0 <= value <= 1.0:
                raise RecipeError(f"{path}.{key}: must be in [0, 1], got {value}")
        check_range(self.close_distance, f"{path}.close_distance", 0.3, 5.0)
        check_weights(self.close_aims, f"{path}.close_aims", ("face", "hand", "torso"))
        if not any(w > 0 for w in self.close_aims.values()):
            raise RecipeError(f"{path}.close_aims: give at least one aim a weight above 0")


@dataclasses.dataclass(frozen=True)
class RenderRecipe:
    # Named Cycles settings of the RGB render (datagen/render_presets.py); samples > 0 and
    # denoise override the preset's.
    preset: str = "default"
    samples: int = 0
    denoise: bool = True
    # "auto": the first GPU Cycles finds (OptiX, CUDA, HIP, oneAPI), else the CPU.
    device: str = "auto"
    # png8: the sRGB 8-bit PNG only (Standard view transform); exr: also the same render as
    # linear scene-referred RGB (member rgb.exr), for HDR or custom tone mapping.
    rgb_format: str = "png8"

    def check(self, path: str) -> None:
        from datagen.render_presets import DEVICES, PRESETS, RGB_FORMATS

        if self.preset not in PRESETS:
            raise RecipeError(f"{path}.preset: unknown preset {self.preset!r} "
                              f"(allowed: {', '.join(PRESETS)})")
        if not 0 <= self.samples <= 65536:
            raise RecipeError(f"{path}.samples: must be in [0, 65536] (0 = the preset's), "
                              f"got {self.samples}")
        if self.device not in DEVICES:
            raise RecipeError(f"{path}.device: must be one of {', '.join(DEVICES)}, "
                              f"got {self.device!r}")
        if self.rgb_format not in RGB_FORMATS:
            raise RecipeError(f"{path}.rgb_format: must be one of {', '.join(RGB_FORMATS)}, "
                              f"got {self.rgb_format!r}")


@dataclasses.dataclass(frozen=True)
class WorkersRecipe:
    """How shards are rendered, not what they hold: left out of :meth:`Recipe.sha256`, so
    changing it neither changes the data nor locks a half-rendered folder."""

    # A Blender worker process is replaced after the shard in which it reaches this many scenes
    # (Blender's memory grows over long sessions).
    recycle_after: int = 20
    # A shard whose worker crashed is rendered again up to this many times.
    retries: int = 2
    # Resources each shard task asks of Ray (``--executor ray``).
    cpus_per_task: float = 1.0
    gpus_per_task: float = 0.0

    def check(self, path: str) -> None:
        if self.recycle_after < 1:
            raise RecipeError(f"{path}.recycle_after: must be >= 1, got {self.recycle_after}")
        if not 0 <= self.retries <= 10:
            raise RecipeError(f"{path}.retries: must be in [0, 10], got {self.retries}")
        if not 0.0 < self.cpus_per_task <= 1024:
            raise RecipeError(f"{path}.cpus_per_task: must be in (0, 1024], "
                              f"got {self.cpus_per_task}")
        if not 0.0 <= self.gpus_per_task <= 64:
            raise RecipeError(f"{path}.gpus_per_task: must be in [0, 64], "
                              f"got {self.gpus_per_task}")


@dataclasses.dataclass(frozen=True)
class Recipe:
    name: str = "dataset"
    seed: int = 0
    scenes: int = 4
    scenes_per_shard: int = 2
    room: RoomRecipe = RoomRecipe()
    persons: PersonsRecipe = PersonsRecipe()
    cameras: CamerasRecipe = CamerasRecipe()
    render: RenderRecipe = RenderRecipe()
    workers: WorkersRecipe = WorkersRecipe()

    def check(self, path: str = "recipe") -> None:
        if not self.name or not self.name.replace("-", "").replace("_", "").isalnum():
            raise RecipeError(f"{path}.name: use letters, digits, '-' and '_', got {self.name!r}")
        if not 0 <= self.seed < 2**63:
            raise RecipeError(f"{path}.seed: must be in [0, 2**63), got {self.seed}")
        if not 1 <= self.scenes <= 10_000_000:
            raise RecipeError(f"{path}.scenes: must be in [1, 10_000_000], got {self.scenes}")
        if self.scenes_per_shard < 1:
            raise RecipeError(f"{path}.scenes_per_shard: must be >= 1, got {self.scenes_per_shard}")

    @property
    def num_shards(self) -> int:
        return -(-self.scenes // self.scenes_per_shard)

    def to_dict(self) -> dict[str, Any]:
        """The resolved recipe (every default filled in) as plain JSON types."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    def sha256(self) -> str:
        """Hash of what the data depends on: every section but ``workers``."""
        content = {k: v for k, v in self.to_dict().items() if k != "workers"}
        canonical = json.dumps(content, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(canonical.encode()).hexdigest()


def load_recipe(path: str | Path) -> Recipe:
    """Read and validate a recipe YAML file (UTF-8, not empty, no key given twice: each problem
    is one :class:`RecipeError` naming the file)."""
    path = Path(path)
    data = read_yaml_file(path, RecipeError, "recipe", "recipe")
    try:
        return recipe_from_dict(data)
    except RecipeError as exc:
        raise RecipeError(f"{path}: {exc}") from None


def recipe_from_dict(data: Any) -> Recipe:
    """A recipe from plain data (a parsed YAML mapping), validated."""
    return build(Recipe, data, "recipe", RecipeError)


def check_weights(weights: dict[str, float], path: str, allowed: tuple[str, ...]) -> None:
    """A mix such as ``{living: 2, bedroom: 1}``: known names, weights >= 0, not all zero."""
    for name, w in weights.items():
        if name not in allowed:
            raise RecipeError(f"{path}.{name}: unknown name (allowed: {', '.join(allowed)})")
        if w < 0:
            raise RecipeError(f"{path}.{name}: weight must be >= 0, got {w}")
    if weights and sum(weights.values()) <= 0:
        raise RecipeError(f"{path}: at least one weight must be > 0")


def check_range(value: Range, path: str, lo: float, hi: float) -> None:
    a, b = value
    if not lo <= a <= b <= hi:
        raise RecipeError(f"{path}: need {lo} <= low <= high <= {hi}, got {list(value)}")
