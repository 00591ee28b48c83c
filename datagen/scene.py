"""Recipe + scene index -> :class:`SceneSpec`, a pure function (no bpy, no global RNG)."""

from __future__ import annotations

import numpy as np

from datagen.cameras import CameraPlacementError, place_cameras
from datagen.humans import body_model
from datagen.people.animation import animate_persons
from datagen.people.placement import PlacementError, place_persons
from datagen.recipe import Recipe
from datagen.seeds import Seeds
from datagen.spec import (
    FloorGrid,
    LightSpec,
    Material,
    PersonSpec,
    RoomSpec,
    SceneSpec,
    StaticMesh,
)

ATTEMPTS = 8  # a scene whose constraints cannot be met is redrawn from a derived seed


class SceneError(RuntimeError):
    """A scene that cannot satisfy its recipe (e.g. people do not fit in the room)."""


def scene_seed(recipe_seed: int, index: int) -> int:
    """The 63-bit seed of one scene, derived from the recipe seed and the global scene index."""
    state = np.random.SeedSequence([recipe_seed, index]).generate_state(2, np.uint32)
    return int((int(state[0]) << 31) ^ int(state[1])) & ((1 << 63) - 1)


def build_scene(recipe: Recipe, index: int) -> SceneSpec:
    """The scene of global index ``index``: room, then people, then cameras.

    Every stage draws from its own stream of :class:`~datagen.seeds.Seeds` (``room``,
    ``persons``, ``cameras``, ``render``), so a change to one stage's draws leaves the others
    bit-identical. When a draw cannot satisfy its constraints (people do not fit, no camera sees
    anyone), the scene is drawn again below ``attempt/N``: still a pure function of the recipe
    and the index.
    """
    seed = scene_seed(recipe.seed, index)
    failures = []
    for attempt in range(ATTEMPTS):
        seeds = Seeds(seed) if attempt == 0 else Seeds(seed).child("attempt", attempt)
        try:
            room = _sample_room(recipe, seeds.child("room"))
            persons = _place_persons(recipe, room, seeds.child("persons"))
            rig, cameras = place_cameras(recipe.cameras, room, persons, seeds.rng("cameras"))
            # Video views: each person plays a clip over the frames (datagen/people/animation.py).
            persons = animate_persons(recipe, room, persons, cameras, seeds.child("persons"),
                                      body_model())
        except (SceneError, CameraPlacementError) as exc:
            failures.append(str(exc))
            continue
        return SceneSpec(index=index, seed=seed, room=room, persons=persons, cameras=cameras,
                         rig=rig, attempt=attempt, render_seed=seeds.integer("render"))
    raise SceneError(f"scene {index} (seed {seed}): no valid draw in {ATTEMPTS} attempts; "
                     f"last: {failures[-1]}")


def _uniform(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1])) if r[1] > r[0] else float(r[0])


def _sample_material(rng: np.random.Generator, value: tuple[float, float],
                     scale: tuple[float, float]) -> Material:
    hue_shift = rng.uniform(-0.15, 0.15, size=3)
    base = np.clip(_uniform(rng, value) + hue_shift, 0.02, 0.95)
    noise = np.clip(base * rng.uniform(0.5, 0.85), 0.01, 0.95)
    return Material(
        base_color=tuple(float(c) for c in base),
        noise_color=tuple(float(c) for c in noise),
        noise_scale_m=_uniform(rng, scale),
        roughness=float(rng.uniform(0.4, 0.9)),
    )


def _sample_room(recipe: Recipe, seeds: Seeds) -> RoomSpec:
    """A furnished room or small apartment from the rooms engine (``datagen/rooms``); its
    bounding box is centred on the origin and ``meta["size"]`` is that box's size."""
    from datagen.rooms import build_room

    return build_room(recipe.room, seeds)


def box_room(size: tuple[float, float, float], floor: Material, walls: Material,
             ceiling: Material, light_power_w: float,
             light_color: tuple[float, float, float]) -> RoomSpec:
    """An empty axis-aligned box room centred on the origin, lit by one ceiling panel."""
    hx, hy, h = size[0] / 2.0, size[1] / 2.0, size[2]
    quad = np.array([[0, 1, 2], [0, 2, 3]])
    # Wound so normals face into the room.
    surfaces = {
        "floor": ("floor", [(-hx, -hy, 0), (hx, -hy, 0), (hx, hy, 0), (-hx, hy, 0)], floor),
        "ceiling": ("ceiling", [(-hx, -hy, h), (-hx, hy, h), (hx, hy, h), (hx, -hy, h)], ceiling),
        "wall_south": ("wall", [(-hx, -hy, 0), (-hx, -hy, h), (hx, -hy, h), (hx, -hy, 0)], walls),
        "wall_north": ("wall", [(-hx, hy, 0), (hx, hy, 0), (hx, hy, h), (-hx, hy, h)], walls),
        "wall_west": ("wall", [(-hx, -hy, 0), (-hx, hy, 0), (-hx, hy, h), (-hx, -hy, h)], walls),
        "wall_east": ("wall", [(hx, -hy, 0), (hx, -hy, h), (hx, hy, h), (hx, hy, 0)], walls),
    }
    meshes = [StaticMesh(name=name, category=cat, vertices=np.array(corners, dtype=np.float32),
                         faces=quad, materials=[mat])
              for name, (cat, corners, mat) in surfaces.items()]
    light = LightSpec(name="ceiling_light", kind="AREA", location=(0.0, 0.0, h - 0.02),
                      direction=(0.0, 0.0, -1.0), energy=light_power_w, color=light_color,
                      size=size[0] / 3.0, size_y=size[1] / 3.0)
    cell = 0.1
    nx, ny = int(np.ceil(size[0] / cell)), int(np.ceil(size[1] / cell))
    grid = FloorGrid(origin=(-hx, -hy), cell=cell, free=np.ones((ny, nx), dtype=bool))
    outline = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return RoomSpec(room_type="box", outline=outline, height=h, meshes=meshes, lights=[light],
                    free_floor=grid, meta={"size": [float(x) for x in size]})


def _place_persons(recipe: Recipe, room: RoomSpec, seeds: Seeds) -> list[PersonSpec]:
    """Dressed, posed people on the room's free floor and seats (datagen/people/placement.py)."""
    try:
        return place_persons(recipe, room, seeds, body_model())
    except PlacementError as exc:
        raise SceneError(str(exc)) from None
