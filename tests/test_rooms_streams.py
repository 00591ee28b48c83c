"""The rooms engine's stages draw from streams of their own: one extra random draw in one stage
changes that stage's output and nothing else (with one shared generator, every later stage
would shift)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from datagen.recipe import RoomRecipe
from datagen.rooms import build as rooms_build
from datagen.rooms import build_room, programs
from datagen.rooms.clutter import CLUTTER
from datagen.seeds import Seeds

APARTMENT_SEED = 0  # a three-room apartment of the default recipe (checked below)
DRESSING_FURNITURE = {"wall_shelf", "side_table"}  # placed by the dressing stage with the clutter


def _build(seed: int = APARTMENT_SEED):
    return build_room(RoomRecipe(), Seeds(seed))


def _meshes(spec) -> dict[str, tuple]:
    return {m.name: (m.category, m.vertices.tobytes(), m.faces.tobytes(), m.materials,
                     None if m.face_material is None else m.face_material.tobytes())
            for m in spec.meshes}


def _furniture(spec, room: int) -> dict[str, tuple]:
    return {k: v for k, v in _meshes(spec).items() if k.startswith(f"r{room}_")}


def _shell(spec) -> dict[str, tuple]:
    return {k: v for k, v in _meshes(spec).items() if not k.startswith("r")}


def _plan(spec) -> tuple:
    return (spec.outline.tobytes(), spec.height, spec.meta["rooms"], spec.meta["openings"])


def _lighting(spec) -> tuple:
    return (spec.sky, spec.meta["daylight"], spec.meta["color_temp_k"],
            [light for light in spec.lights if light.kind == "SUN"])


def _assert_identical(a, b) -> None:
    assert a.to_json() == b.to_json()
    assert _meshes(a) == _meshes(b)
    assert a.lights == b.lights and a.seats == b.seats and a.sky == b.sky
    np.testing.assert_array_equal(a.free_floor.free, b.free_floor.free)


def _one_more_draw_after(function, rng_of):
    """``function`` that, after doing its work, draws one more number from its generator."""
    def wrapped(*args, **kwargs):
        out = function(*args, **kwargs)
        rng_of(*args).random()
        return out
    return wrapped


def test_the_reference_scene_is_an_apartment_with_windows():
    spec = _build()
    assert len(spec.meta["rooms"]) == 3
    assert any(op["kind"] == "window" for op in spec.meta["openings"])


@pytest.mark.parametrize("stage", ["layout", "shell", "curtains", "dressing"])
def test_a_draw_after_a_stage_changes_nothing(stage, monkeypatch):
    reference = _build()
    if stage == "layout":
        monkeypatch.setattr(rooms_build, "sample_plan", _one_more_draw_after(rooms_build.sample_plan,
                                                                             lambda rng, *_: rng))
    elif stage == "shell":
        monkeypatch.setattr(rooms_build, "_shell_materials",
                            _one_more_draw_after(rooms_build._shell_materials, lambda rng, *_: rng))
    elif stage == "curtains":
        monkeypatch.setattr(rooms_build, "_curtains", _one_more_draw_after(rooms_build._curtains,
                                                                           lambda ctx, *_: ctx.rng))
    else:
        monkeypatch.setattr(rooms_build, "dress_room",
                            _one_more_draw_after(rooms_build.dress_room, lambda placer, *_: placer.rng))
    _assert_identical(_build(), reference)


def test_a_draw_before_the_dressing_changes_only_the_clutter(monkeypatch):
    """The clutter has its own streams per room (``room/k/dressing``): drawing there moves the
    clutter and nothing placed before it (furniture, decor, curtains, lights)."""
    reference = _build()
    dress_room = rooms_build.dress_room

    def draws_first(placer, *args):
        placer.rng.random()
        return dress_room(placer, *args)

    monkeypatch.setattr(rooms_build, "dress_room", draws_first)
    changed = _build()
    dressed = set(CLUTTER) | DRESSING_FURNITURE
    assert not dressed & {r["category"] for r in _build_bare().instances}
    before = {k: v for k, v in _meshes(reference).items() if v[0] not in dressed}
    assert before and {k: v for k, v in _meshes(changed).items() if v[0] not in dressed} == before
    assert _meshes(changed) != _meshes(reference), "the extra draw moved no clutter"
    assert changed.lights == reference.lights and changed.seats == reference.seats


def _build_bare(seed: int = APARTMENT_SEED):
    return build_room(dataclasses.replace(RoomRecipe(), dressing=False), Seeds(seed))


def test_a_draw_before_one_rooms_furniture_changes_only_that_room(monkeypatch):
    reference = _build()

    def first_room_draws_first(furnish):
        def wrapped(ctx):
            if ctx.occupancy.prefix == "r0_":
                ctx.rng.random()
            return furnish(ctx)
        return wrapped

    monkeypatch.setattr(programs, "PROGRAMS", {
        name: dataclasses.replace(p, furnish=first_room_draws_first(p.furnish)) for name, p in programs.PROGRAMS.items()})
    monkeypatch.setattr(rooms_build, "PROGRAMS", programs.PROGRAMS)
    changed = _build()
    assert _furniture(changed, 0) != _furniture(reference, 0), "the extra draw moved room 0's furniture"
    for room in (1, 2):
        assert _furniture(changed, room) == _furniture(reference, room)
        assert _furniture(reference, room)
    assert _plan(changed) == _plan(reference)
    assert _lighting(changed) == _lighting(reference)
    assert _shell(changed) == _shell(reference)


def test_a_draw_before_the_lighting_changes_no_geometry(monkeypatch):
    reference = _build()
    sample_lighting = rooms_build.sample_lighting

    def draws_first(rng, *args):
        rng.random()
        return sample_lighting(rng, *args)

    monkeypatch.setattr(rooms_build, "sample_lighting", draws_first)
    changed = _build()
    assert _lighting(changed) != _lighting(reference)
    assert _plan(changed) == _plan(reference) and _shell(changed) == _shell(reference)
    # Furniture stays where it was and as it was (lamp shades may go dark when the lamps are
    # off, so compare the geometry).
    geometry = {k: v[:3] for k, v in _meshes(changed).items()}
    assert geometry == {k: v[:3] for k, v in _meshes(reference).items()}
