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
    "seat_bench": lambda rng: fu.sample_seat_bench(rng, STYLE),
    "stool": lambda rng: fu.sample_stool(rng, STYLE),
    "dumbbell_rack": fu.sample_dumbbell_rack,
    "treadmill": fu.sample_treadmill,
    "tabletop_item": lambda rng: fu.sample_tabletop_item(rng, STYLE),
    "side_table": lambda rng: fu.sample_side_table(rng, STYLE),
    "wall_shelf": lambda rng: fu.sample_wall_shelf(rng, STYLE, float(rng.uniform(0.3, 1.2))),
    "bookshelf_for_clutter": lambda rng: fu.sample_bookshelf(rng, STYLE, 0.3),
}
CATEGORIES = {"sofa", "armchair", "chair", "dining_table", "coffee_table", "desk", "bed", "nightstand",
              "wardrobe", "bookshelf", "cabinet", "kitchen_counter", "fridge", "tv_stand", "tv", "lamp",
              "plant", "rug", "picture", "mirror", "curtain", "ceiling_light", "bench", "dumbbell_rack",
              "treadmill", "decor", "side_table", "wall_shelf", "stool"}
DRAWS = 40


def _params(name: str, seed: int) -> fu.PieceParams:
    return SAMPLERS[name](np.random.default_rng([seed, sum(map(ord, name))]))


def test_the_samplers_cover_the_29_categories():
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


def _up_faces_at(v: np.ndarray, f: np.ndarray, z: float):
    """Upward-facing triangles (K, 3, 3) of a mesh lying at height ``z`` (within 1 mm)."""
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    up = (norm > 1e-12) & (n[:, 2] > 0.999 * norm) & (np.abs(tri[:, :, 2] - z).max(axis=1) < 1e-3)
    return tri[up]


def _covered(tri: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) whether each 2D point lies in one of the triangles (K, 3, 3)' xy projections."""
    a, b, c = tri[:, 0, :2], tri[:, 1, :2], tri[:, 2, :2]
    p = points[:, None, :]

    def cross(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])

    d1, d2, d3 = cross(a, b, p), cross(b, c, p), cross(c, a, p)
    inside = ((d1 >= -1e-9) & (d2 >= -1e-9) & (d3 >= -1e-9)) | ((d1 <= 1e-9) & (d2 <= 1e-9) & (d3 <= 1e-9))
    return inside.any(axis=1)


@pytest.mark.parametrize("name", sorted(SAMPLERS))
def test_support_surfaces_lie_on_the_mesh(name):
    """Every support surface is inside the piece's box and, apart from its keep-out areas,
    on an upward face of the built mesh at its height, with its clear height free of the
    piece's own parts (a rail is the top of a chair's back)."""
    surfaces = 0
    for seed in range(DRAWS // 2):
        params = _params(name, seed)
        v, f, _ = fu.build(params).mesh.arrays()
        w, d, h = params.size
        for s in params.supports:
            surfaces += 1
            assert -w / 2 - 1e-9 <= s.x0 < s.x1 <= w / 2 + 1e-9 and -d / 2 - 1e-9 <= s.y0 < s.y1 <= d / 2 + 1e-9
            assert 0.0 < s.z <= h + 1e-9 and s.clear > 0.0
            tri = _up_faces_at(v, f, s.z)
            gx, gy = np.meshgrid(np.linspace(s.x0 + 1e-3, s.x1 - 1e-3, 9), np.linspace(s.y0 + 1e-3, s.y1 - 1e-3, 9))
            points = np.stack([gx.ravel(), gy.ravel()], 1)
            free = ~np.array([any(k[0] < x < k[2] and k[1] < y < k[3] for k in s.keepout) for x, y in points])
            if not free.any():  # a one-unit worktop that is all hob or sink
                continue
            on = _covered(tri, points[free]) if len(tri) else np.zeros(free.sum(), bool)
            if s.hang:  # the top of a chair's back: its posts (and panel) end there
                assert on.any(), f"{name} seed {seed}: nothing ends at the rail's height {s.z:.3f}"
                continue
            # A sofa's seat is several cushions with rounded edges between them.
            assert on.mean() > (0.6 if params.category == "sofa" else 0.97), \
                f"{name} seed {seed}: {s.kind} at z {s.z:.3f} is {on.mean():.0%} on the mesh"
            # Nothing of the piece inside the clear space above the free part of the surface.
            above = (v[:, 2] > s.z + 2e-3) & (v[:, 2] < s.z + s.clear - 2e-3)
            inside = (v[:, 0] > s.x0 + 2e-3) & (v[:, 0] < s.x1 - 2e-3) & (v[:, 1] > s.y0 + 2e-3) & (v[:, 1] < s.y1 - 2e-3)
            blocked = v[above & inside]
            if len(blocked):
                in_keepout = np.array([any(k[0] - 1e-3 <= x <= k[2] + 1e-3 and k[1] - 1e-3 <= y <= k[3] + 1e-3
                                           for k in s.keepout) for x, y in blocked[:, :2]])
                assert in_keepout.all(), f"{name} seed {seed}: parts above the {s.kind} at {blocked[~in_keepout][0]}"
    if name in {"dining_table", "coffee_table", "desk", "bed", "nightstand", "bookshelf_for_clutter", "cabinet",
                "kitchen_counter", "tv_stand", "sofa", "chair", "side_table", "wall_shelf", "wardrobe"}:
        assert surfaces > 0, f"{name} has no support surface"
