"""Clutter generators (datagen/rooms/clutter): every category samples and builds, its box is
the built mesh's box, meshes are closed and outward without degenerate faces, sizes are real,
sampling is deterministic, keys identify parameters, and the registry names valid supports and
room types."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from datagen.rooms import shapes
from datagen.rooms.catalogue import ROOM_TYPES
from datagen.rooms.clutter import CLUTTER, SUPPORTS, ClutterParams, kinds_for
from datagen.rooms.furniture import Style
from datagen.spec import MATERIAL_KINDS

STYLE = Style.sample(np.random.default_rng(0))
SEEDS = range(8)

# (smallest, largest) extent in metres of the item's longest side: real objects' sizes.
LONGEST_SIDE = {
    "plates": (0.19, 0.3), "bowl": (0.11, 0.24), "mug": (0.1, 0.14), "teacup": (0.12, 0.16),
    "wine_glass": (0.15, 0.23), "water_glass": (0.09, 0.15), "bottle": (0.2, 0.33),
    "cutlery": (0.17, 0.23), "pot": (0.2, 0.36), "pan": (0.4, 0.55), "book_row": (0.13, 0.9),
    "book_stack": (0.15, 0.32), "magazines": (0.27, 0.4), "laptop": (0.3, 0.4), "monitor": (0.45, 0.65),
    "speakers": (0.2, 1.0), "phone": (0.14, 0.26), "remote": (0.16, 0.21), "desk_lamp": (0.35, 0.7),
    "kettle": (0.2, 0.32), "toaster": (0.25, 0.32), "jars": (0.08, 0.45), "fruit_bowl": (0.23, 0.36),
    "cutting_board": (0.35, 0.5), "oil_bottles": (0.22, 0.31), "pillow": (0.3, 0.72),
    "folded_blanket": (0.39, 0.52), "throw": (0.4, 0.6), "towels_folded": (0.24, 0.36),
    "towel_hanging": (0.3, 0.7), "clothes_draped": (0.3, 0.65), "toiletries": (0.06, 0.35),
    "vase": (0.15, 0.75), "candles": (0.06, 0.35), "picture_frame": (0.12, 0.26),
    "table_clock": (0.1, 0.2), "wall_clock": (0.25, 0.37), "sculpture": (0.15, 0.45),
    "figurine": (0.09, 0.2), "tray": (0.34, 0.52), "succulent": (0.06, 0.2), "potted_plant": (0.15, 0.6),
    "snake_plant": (0.3, 1.0), "floor_plant": (0.8, 1.8), "storage_box": (0.29, 0.47),
    "basket": (0.29, 0.47), "waste_bin": (0.2, 0.4), "toy_blocks": (0.039, 0.3), "ball": (0.13, 0.23),
    "teddy_bear": (0.18, 0.4), "shoes": (0.24, 0.45), "backpack": (0.37, 0.52), "handbag": (0.25, 0.45),
}
MAX_TRIANGLES = 2000


def _params(name: str, seed: int) -> ClutterParams:
    return CLUTTER[name].sample(np.random.default_rng([seed, sum(map(ord, name))]), STYLE)


def _signed_volume(v: np.ndarray, f: np.ndarray) -> float:
    t = v[f]
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6)


def test_at_least_45_categories_each_with_size_bounds():
    assert len(CLUTTER) >= 45
    assert set(LONGEST_SIDE) == set(CLUTTER)


def test_the_registry_names_valid_supports_and_rooms():
    for name, kind in CLUTTER.items():
        assert kind.name == name
        assert kind.supports and kind.supports <= SUPPORTS, name
        assert kind.rooms is None or (kind.rooms and kind.rooms <= set(ROOM_TYPES)), name
        assert _params(name, 0).category == name


def test_kinds_for_filters_by_support_and_room():
    for support in SUPPORTS:
        for room in ROOM_TYPES:
            got = kinds_for(support, room)
            assert all(support in k.supports and (k.rooms is None or room in k.rooms) for k in got)
            expected = {k.name for k in CLUTTER.values()
                        if support in k.supports and (k.rooms is None or room in k.rooms)}
            assert {k.name for k in got} == expected
    assert {"kettle", "toaster"} <= {k.name for k in kinds_for("counter", "kitchen")}
    assert "kettle" not in {k.name for k in kinds_for("counter", "bedroom")}
    assert {"pillow", "throw"} <= {k.name for k in kinds_for("sofa", "living")}
    with pytest.raises(ValueError, match="support 'ceiling'"):
        kinds_for("ceiling", "living")


def test_a_kind_with_an_unknown_support_or_room_is_refused():
    from datagen.rooms.clutter.base import kind

    with pytest.raises(ValueError, match="supports"):
        kind("x", "table roof", None, CLUTTER["mug"].sample)
    with pytest.raises(ValueError, match="rooms"):
        kind("x", "table", "bathroom", CLUTTER["mug"].sample)


@pytest.mark.parametrize("name", sorted(CLUTTER))
def test_size_is_the_built_mesh_box_and_the_mesh_is_sound(name):
    for seed in SEEDS:
        params = _params(name, seed)
        piece = params.build()
        v, f, s = piece.mesh.arrays()
        w, d, h = params.size
        where = f"{name} seed {seed}"
        # Centred in x and y, resting on z = 0 (contact with its support), as large as stated.
        np.testing.assert_allclose(v.min(axis=0), [-w / 2, -d / 2, 0.0], atol=1e-9, err_msg=where)
        np.testing.assert_allclose(v.max(axis=0), [w / 2, d / 2, h], atol=1e-9, err_msg=where)
        assert piece.size == params.size and piece.category == name
        assert 0 < len(f) <= MAX_TRIANGLES, f"{where}: {len(f)} triangles"
        assert s.min() >= 0 and s.max() < len(piece.materials), where
        assert all(m.kind in MATERIAL_KINDS for m in piece.materials), where
        assert f.min() >= 0 and f.max() < len(v), where
        # No degenerate faces: every triangle has area (0.01 mm^2 and up).
        e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
        area = np.linalg.norm(np.cross(e1, e2), axis=1) / 2
        assert area.min() > 1e-8, f"{where}: degenerate face of area {area.min():.2e} m^2"
        # Every part is closed (each edge shared by exactly two faces) and wound outwards,
        # so the whole mesh encloses positive volume.
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        assert (counts == 2).all(), f"{where}: {int((counts != 2).sum())} open or non-manifold edges"
        assert _signed_volume(v, f) > 0, where


@pytest.mark.parametrize("name", sorted(CLUTTER))
def test_sizes_are_real(name):
    for seed in SEEDS:
        size = _params(name, seed).size
        lo, hi = LONGEST_SIDE[name]
        assert lo <= max(size) <= hi, f"{name} seed {seed}: longest side {max(size):.3f} m not in [{lo}, {hi}]"
        assert min(size) > 0.001, f"{name} seed {seed}: flat {size}"


def test_known_objects_have_their_real_dimensions():
    for seed in SEEDS:
        mug = _params("mug", seed)
        assert 0.08 <= 2 * mug.radius <= 0.095 and 0.085 <= mug.size[2] <= 0.11
        plates = _params("plates", seed)
        assert 0.19 <= 2 * plates.radius <= 0.29
        laptop = _params("laptop", seed)
        assert 0.3 <= laptop.size[0] <= 0.37 and 0.2 <= laptop.depth <= 0.26
        assert 0.8 <= _params("floor_plant", seed).size[2] <= 1.8
        assert _params("succulent", seed).size[2] <= 0.15


@pytest.mark.parametrize("name", sorted(CLUTTER))
def test_sampling_is_deterministic_and_keys_follow_parameters(name):
    for seed in range(4):
        a, b = _params(name, seed), _params(name, seed)
        assert a == b and a.key() == b.key()
        va, fa, _ = a.build().mesh.arrays()
        vb, fb, _ = b.build().mesh.arrays()
        np.testing.assert_array_equal(va, vb)
        np.testing.assert_array_equal(fa, fb)
    keys = {_params(name, seed).key() for seed in range(12)}
    params = {repr(_params(name, seed)) for seed in range(12)}
    assert len(keys) == len(params), f"{name}: distinct parameters share a key"
    assert all(k.startswith(name + ":") for k in keys)


def test_parameters_are_discretised_so_prototypes_repeat():
    """Sizes and palettes come from short lists: drawing many mugs gives repeated keys."""
    keys = [_params("mug", seed).key() for seed in range(200)]
    assert len(set(keys)) < 150


def test_changing_one_parameter_changes_the_key():
    mug = _params("mug", 0)
    assert dataclasses.replace(mug, height=mug.height + 0.01).key() != mug.key()
    assert dataclasses.replace(mug, glaze=dataclasses.replace(mug.glaze, roughness=0.9)).key() != mug.key()


def test_mugs_have_a_handle_and_an_opening():
    mug = _params("mug", 1)
    v, _, _ = mug.build().mesh.arrays()
    # The handle sticks out at +x beyond the body's radius; the inside is hollow (points on the
    # axis only at the floor, not at mid-height).
    assert v[:, 0].max() - v[:, 0].min() > 2 * mug.radius + 0.02
    near_axis = np.hypot(v[:, 0], v[:, 1]) < 1e-6
    assert (v[near_axis, 2] < 0.02).all()


def test_plants_have_leaf_cards_not_balls():
    plant = _params("floor_plant", 0)
    _, _, s = plant.build().mesh.arrays()
    leaf_slot = plant.materials().index(plant.foliage)
    assert (s == leaf_slot).sum() >= 10 * 48


def test_lathe_profiles_close_at_the_axis_and_wrap():
    cup = shapes.Shapes()
    cup.lathe([(0, 0), (0.04, 0), (0.04, 0.09), (0.036, 0.09), (0.036, 0.005), (0, 0.005)], 0, 24)
    v, f, _ = cup.arrays()
    assert len(v) == 4 * 24 + 2 and _signed_volume(v, f) > 0
    ring = shapes.Shapes()
    ring.lathe(np.c_[0.1 + 0.02 * shapes.circle(8)[:, 0], 0.02 * shapes.circle(8)[:, 1]], 0, 16, wrap=True)
    v, f, _ = ring.arrays()
    # A torus of tube radius r about radius R: volume 2 pi^2 R r^2 (less the polygons' shortfall).
    assert 0.85 * 2 * np.pi**2 * 0.1 * 0.02**2 < _signed_volume(v, f) < 2 * np.pi**2 * 0.1 * 0.02**2


def test_extent_sink_matches_the_mesh_sink():
    a, e = shapes.Shapes(), shapes.ShapesExtent()
    for sink in (a, e):
        sink.sweep([(0, 0, 0), (0.1, 0.05, 0.1), (0.2, 0.0, 0.3)], shapes.rectangle(0.02, 0.003), 0, side=(0, 0, 1))
        sink.superellipsoid((0.3, 0, 0), (0.1, 0.2, 0.05), 0, 0.3, 0.4, 6, 12, rotation=shapes.rotation_y(0.4))
        sink.prism(shapes.rounded_rectangle(0.05, 0.1, 0.02), 0.0, 0.01, 0, offset=(0, 0.5, 0))
    v, _, _ = a.arrays()
    lo, hi = e.bounds()
    np.testing.assert_allclose(lo, v.min(axis=0))
    np.testing.assert_allclose(hi, v.max(axis=0))


def test_draped_clothes_state_where_they_rest():
    clothes = _params("clothes_draped", 0)
    v, _, _ = clothes.build().mesh.arrays()
    # The fold's apex rests at hang_height: the cloth passes over it, and none of it lies
    # between the two sides right below it (where the chair back goes).
    assert clothes.size[2] - 0.02 < clothes.hang_height < clothes.size[2]
    below = (np.abs(v[:, 1] - clothes.hang_y) < clothes.rail / 2 - 0.002) & (v[:, 2] < clothes.hang_height - 0.01) \
        & (np.abs(v[:, 0]) < clothes.width / 2)
    assert not below.any()


def test_boxes_drawn_together_are_the_boxes_drawn_one_by_one():
    """Books draw their covers, spine, pages and label as one part: the same corners, faces and
    slots, bit for bit, as each box on its own, turned as a stack's books are."""
    from datagen.rooms.geometry import Extent, MeshBuilder, rotation_z

    rng = np.random.default_rng(3)
    lying = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    for _ in range(50):
        rotation = rotation_z(rng.uniform(-np.pi, np.pi)) @ lying
        centres, sizes = rng.normal(size=(5, 3)), rng.uniform(0.001, 0.3, (5, 3))
        slots = rng.integers(0, 4, 5)
        one, together = MeshBuilder(), MeshBuilder()
        for c, s, k in zip(centres, sizes, slots):
            one.oriented_box(c, s, rotation, int(k))
        together.oriented_boxes(centres, sizes, rotation, slots)
        for a, b in zip(one.arrays(), together.arrays()):
            assert a.dtype == b.dtype and np.array_equal(a, b)
        box = Extent().oriented_boxes(centres, sizes, rotation, slots).bounds()
        assert all(np.array_equal(a, b) for a, b in zip(box, (one.arrays()[0].min(0),
                                                              one.arrays()[0].max(0))))


def test_a_shape_drawn_before_gives_its_box_to_the_same_shape_in_other_colours():
    """Boxes are drawn once per shape: an item equal but for its materials gets the box its own
    parts make, and so does one that differs by a number's type or a zero's sign."""
    from datagen.rooms.clutter import base
    from datagen.rooms.shapes import ShapesExtent

    def drawn(params):
        e = ShapesExtent()
        params.parts(e)
        return e.bounds()

    for name in sorted(CLUTTER):
        params = _params(name, SEEDS[0])
        first = params.extent()
        for a, b in zip(first, drawn(params)):
            assert np.array_equal(a, b), name
        mats = [f.name for f in dataclasses.fields(params)
                if isinstance(getattr(params, f.name), base.Material)]
        if mats:
            recoloured = dataclasses.replace(params, **{m: dataclasses.replace(
                getattr(params, m), base_color=(0.5, 0.1, 0.2)) for m in mats})
            assert base._shape_key(recoloured) == base._shape_key(params), name
            for a, b in zip(recoloured.extent(), drawn(recoloured)):
                assert np.array_equal(a, b), name
    assert base._shape_key((1, 0.0)) != base._shape_key((1.0, 0.0))
    assert base._shape_key((1, 0.0)) != base._shape_key((1, -0.0))
