"""Furniture generators in two steps: sampling draws every random choice into parameters,
building is a pure function of them, and the parameters' box is the built mesh's box."""

from __future__ import annotations

import random

import numpy as np
import pytest

from datagen.rooms import furniture as fu

STYLE = fu.Style.sample(np.random.default_rng(0))

# One sampler per generator, with the context arguments the programs give it.
SAMPLERS = {
    "sofa": lambda rng: fu.sample_sofa(rng, STYLE),
    "armchair": lambda rng: fu.sample_armchair(rng, STYLE),
    "chair": lambda rng: fu.sample_chair(rng, STYLE),
    "office_chair": lambda rng: fu.sample_office_chair(rng, STYLE),
    "dining_table": lambda rng: fu.sample_dining_table(rng, STYLE, float(rng.uniform(0.75, 2.4)),
                                                       float(rng.uniform(0.75, 1.0)), rng.random() < 0.3),
    "coffee_table": lambda rng: fu.sample_coffee_table(rng, STYLE),
    "desk": lambda rng: fu.sample_desk(rng, STYLE),
    "bed": lambda rng: fu.sample_bed(rng, STYLE, rng.random() < 0.5),
    "nightstand": lambda rng: fu.sample_nightstand(rng, STYLE),
    "wardrobe": lambda rng: fu.sample_wardrobe(rng, STYLE),
    "bookshelf": lambda rng: fu.sample_bookshelf(rng, STYLE),
    "cabinet": lambda rng: fu.sample_cabinet(rng, STYLE),
    "kitchen_counter": lambda rng: fu.sample_kitchen_counter(
        rng, STYLE, float(rng.uniform(0.54, 4.0)), rng.random() < 0.7, rng.random() < 0.7,
        rng.random() < 0.6, STYLE.wood2),
    "fridge": lambda rng: fu.sample_fridge(rng, STYLE),
    "tv_stand": lambda rng: fu.sample_tv_stand(rng, STYLE),
    "tv": lambda rng: fu.sample_tv(rng, float(rng.uniform(0.3, 1.9))),
    "floor_lamp": lambda rng: fu.sample_floor_lamp(rng, STYLE, 30.0),
    "table_lamp": lambda rng: fu.sample_table_lamp(rng, STYLE, 30.0),
    "plant": lambda rng: fu.sample_plant(rng, float(rng.uniform(0.8, 1.8))),
    "rug": lambda rng: fu.sample_rug(rng, float(rng.uniform(0.6, 3.5)), float(rng.uniform(0.6, 2.5))),
    "yoga_mat": fu.sample_yoga_mat,
    "picture": lambda rng: fu.sample_picture(rng, 1.2),
    "mirror": lambda rng: fu.sample_mirror(rng, 2.0),
    "curtain": lambda rng: fu.sample_curtain(rng, float(rng.uniform(0.25, 0.45)), 2.5, STYLE.fabric),
    "ceiling_light": lambda rng: fu.sample_ceiling_light(rng, rng.random() < 0.5, 40.0),
    "weight_bench": lambda rng: fu.sample_weight_bench(rng, STYLE),
    "dumbbell_rack": fu.sample_dumbbell_rack,
    "treadmill": fu.sample_treadmill,
    "tabletop_item": lambda rng: fu.sample_tabletop_item(rng, STYLE),
}
CATEGORIES = {"sofa", "armchair", "chair", "dining_table", "coffee_table", "desk", "bed", "nightstand",
              "wardrobe", "bookshelf", "cabinet", "kitchen_counter", "fridge", "tv_stand", "tv", "lamp",
              "plant", "rug", "picture", "mirror", "curtain", "ceiling_light", "bench", "dumbbell_rack",
              "treadmill", "decor"}
DRAWS = 40


def _params(name: str, seed: int) -> fu.PieceParams:
    return SAMPLERS[name](np.random.default_rng([seed, sum(map(ord, name))]))


def test_the_samplers_cover_the_26_categories():
    seen = {_params(name, seed).category for name in SAMPLERS for seed in range(DRAWS)}
    assert seen == CATEGORIES


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_params_box_is_the_built_mesh_box(name):
    for seed in range(DRAWS):
        params = _params(name, seed)
        piece = fu.build(params)
        v, _, _ = piece.mesh.arrays()
        lo, hi = v.min(axis=0), v.max(axis=0)
        w, d, h = params.size
        # Centred in x and y, standing on (or above) z = 0, as large as the parameters say.
        np.testing.assert_allclose(lo[:2], [-w / 2, -d / 2], atol=1e-9, err_msg=f"{name} seed {seed}")
        np.testing.assert_allclose(hi, [w / 2, d / 2, h], atol=1e-9, err_msg=f"{name} seed {seed}")
        assert -1e-9 <= lo[2] <= 0.05, f"{name} seed {seed}: floats {lo[2]} m"
        assert piece.size == params.size and piece.category == params.category
        assert piece.collides == params.collides and piece.top == params.top


def _arrays(piece: fu.Piece):
    v, f, s = piece.mesh.arrays()
    return v, f, s, [(x.x, x.y, x.z) for x in piece.seats], [(x.x, x.y, x.z, x.energy) for x in piece.lights]


def _global_random_state():
    name, keys, *rest = np.random.get_state()
    return name, keys.tobytes(), rest, random.getstate()


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_build_is_deterministic_and_draws_nothing(name, monkeypatch):
    params = [_params(name, seed) for seed in range(8)]
    first = [_arrays(fu.build(p)) for p in params]

    def no_rng(*args, **kwargs):
        raise AssertionError("build made a random generator")

    # No new generator, and neither numpy's nor Python's global random state moves.
    monkeypatch.setattr(np.random, "default_rng", no_rng)
    before = _global_random_state()
    for p, ref in zip(params, first):
        again = _arrays(fu.build(p))
        for a, b in zip(ref[:3], again[:3]):
            np.testing.assert_array_equal(a, b)
        assert ref[3:] == again[3:]
    assert _global_random_state() == before
