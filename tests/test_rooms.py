"""The rooms engine: checks on the final spec's meshes (not the placer's bookkeeping)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, MultiPoint, Polygon

from datagen.recipe import RoomRecipe
from datagen.rooms import build_room
from datagen.seeds import Seeds
from datagen.spec import MATERIAL_KINDS

SHELL = {"floor", "ceiling", "wall", "skirting", "door_frame", "door", "window", "glass",
         "ground"}
SEEDS = range(200)


@functools.cache
def _default_room(seed: int):
    return build_room(RoomRecipe(), Seeds(seed))


def room(seed: int, **overrides):
    if not overrides:
        return _default_room(seed)
    return build_room(dataclasses.replace(RoomRecipe(), **overrides), Seeds(seed))


def hull(mesh) -> Polygon:
    return MultiPoint(np.asarray(mesh.vertices)[:, :2].astype(float)).convex_hull


def door_zones(spec, depth: float = 0.8) -> list[Polygon]:
    """Floor in front of each door from the spec's openings, on both sides of the wall."""
    zones = []
    for op in spec.meta["openings"]:
        if op["kind"] == "window":
            continue
        a, b, n = np.array(op["a"]), np.array(op["b"]), np.array(op["normal"])
        d = (b - a) / np.linalg.norm(b - a)
        a, b = a - 0.1 * d, b + 0.1 * d
        zones.append(Polygon([a, b, b + depth * n, a + depth * n]))
        if op["kind"] == "door":  # the far side of an interior wall
            far = -n * op["thickness"]
            zones.append(Polygon([a + far, b + far, b + far - depth * n, a + far - depth * n]))
    return zones


def test_same_seed_same_spec_and_seeds_differ():
    a = build_room(RoomRecipe(), Seeds(11))
    b = build_room(RoomRecipe(), Seeds(11))
    assert a.to_json() == b.to_json()
    assert len(a.meshes) == len(b.meshes)
    for ma, mb in zip(a.meshes, b.meshes):
        assert ma.name == mb.name and ma.materials == mb.materials
        np.testing.assert_array_equal(ma.vertices, mb.vertices)
        np.testing.assert_array_equal(ma.faces, mb.faces)
    np.testing.assert_array_equal(a.free_floor.free, b.free_floor.free)
    c = build_room(RoomRecipe(), Seeds(12))
    assert c.to_json() != a.to_json()


@pytest.mark.parametrize("chunk", range(4))
def test_objects_do_not_overlap_cross_walls_or_block_doors(chunk):
    for seed in SEEDS[chunk::4]:
        spec = room(seed)
        outline = Polygon(spec.outline).buffer(1e-3, join_style="mitre")
        walls = [hull(m) for m in spec.meshes if m.category == "wall"]
        wall_tree = shapely.STRtree(walls)
        zones = door_zones(spec)
        objects = [m for m in spec.meshes if m.category not in SHELL]
        assert objects, f"seed {seed}: an empty room"
        hulls = [hull(m) for m in objects]
        zr = [(float(m.vertices[:, 2].min()), float(m.vertices[:, 2].max())) for m in objects]
        assert sum(len(m.faces) for m in spec.meshes) < 150_000
        for m, h, (z0, z1) in zip(objects, hulls, zr):
            assert outline.contains(h), f"seed {seed}: {m.name} leaves the floor outline"
            assert 0.0 <= z0 and z1 <= spec.height + 1e-6, f"seed {seed}: {m.name} z {z0}..{z1}"
            for k in wall_tree.query(h):
                assert h.intersection(walls[k]).area < 1e-5, f"seed {seed}: {m.name} in a wall"
            if z0 < 2.0:
                for zone in zones:
                    assert h.intersection(zone).area < 1e-5, f"seed {seed}: {m.name} blocks a door"
        # Rugs lie under furniture by design, and an item stands on its support (inside the
        # support's box where that rises above the surface: a shelf, a desk under its monitor);
        # everything else keeps its own volume.
        assert len(spec.instances) == len(objects)
        support = [i["support"] for i in spec.instances]
        solid = [i for i, m in enumerate(objects) if m.category != "rug"]
        tree = shapely.STRtree([hulls[i] for i in solid])
        for a_pos, i in enumerate(solid):
            for b_pos in tree.query(hulls[i]):
                j = solid[b_pos]
                if j <= i or zr[i][1] <= zr[j][0] + 1e-4 or zr[j][1] <= zr[i][0] + 1e-4:
                    continue
                if support[i] == j or support[j] == i:
                    continue
                area = hulls[i].intersection(hulls[j]).area
                assert area < 1e-4, (f"seed {seed}: {objects[i].name} and {objects[j].name} "
                                     f"overlap by {area:.4f} m^2")


@pytest.mark.parametrize("chunk", range(2))
def test_free_floor_is_inside_and_clear(chunk):
    for seed in SEEDS[chunk::8]:
        spec = room(seed)
        grid = spec.free_floor
        assert grid.free_area_m2() > 1.0, f"seed {seed}: no free floor"
        j, i = np.nonzero(grid.free)
        centres = np.asarray(grid.origin) + (np.stack([i, j], 1) + 0.5) * grid.cell
        assert spec.contains(centres, margin=0.1).all()
        assert grid.free_at(centres).all()
        blocked = shapely.union_all([hull(m) for m in spec.meshes
                                     if m.collides and m.category not in SHELL | {"ceiling_light"}]
                                    + door_zones(spec, 0.85))
        hit = shapely.contains_xy(blocked, centres[:, 0], centres[:, 1])
        assert not hit.any(), f"seed {seed}: free cells under furniture or in a doorway"


def test_seats_are_on_their_objects():
    n = 0
    for seed in SEEDS[::5]:
        spec = room(seed)
        meshes = {m.name: m for m in spec.meshes}
        for seat in spec.seats:
            m = meshes[seat.object]
            assert m.category == seat.category
            assert hull(m).buffer(1e-3).contains(shapely.Point(seat.position[:2]))
            zmin, zmax = float(m.vertices[:, 2].min()), float(m.vertices[:, 2].max())
            assert zmin + 0.25 < seat.position[2] < zmax + 1e-6
            assert 0.2 < seat.width < 1.0 and 0.2 < seat.depth < 1.0
            n += 1
    assert n > 40


@pytest.mark.parametrize("room_type, expected", [
    ("living", {"sofa", "coffee_table", "tv_stand", "armchair"}),
    ("bedroom", {"bed", "wardrobe", "nightstand", "bench"}),
    ("kitchen", {"kitchen_counter", "fridge", "stool"}),
    ("dining", {"dining_table", "chair"}),
    ("office", {"desk", "chair", "bookshelf"}),
    ("gym", {"treadmill", "dumbbell_rack", "bench"}),
    ("studio", {"kitchen_counter", "sofa", "dining_table"}),
    ("hall", {"bench", "plant", "picture"}),
])
def test_room_types_get_their_furniture(room_type, expected):
    # Some pieces are occasional (a kitchen gets its fridge only where one fits beside the
    # first counter run, about one in four): look at rooms until all have shown up, up to 24.
    seen: set[str] = set()
    for seed in range(24):
        spec = room(seed, types={room_type: 1.0}, apartment_prob=0.0)
        assert spec.room_type == room_type
        seen |= {m.category for m in spec.meshes}
        if expected <= seen:
            break
    assert expected <= seen, f"{room_type}: missing {expected - seen}"


def test_layouts_sizes_and_materials_vary():
    shapes, kinds, counts, heights = set(), set(), set(), []
    for seed in SEEDS[::2]:
        spec = room(seed)
        shapes.add(len(spec.outline))
        counts.add(len(spec.meta["rooms"]))
        heights.append(spec.height)
        kinds |= {mat.kind for m in spec.meshes for mat in m.materials}
        for r in spec.meta["rooms"]:
            assert r["area_m2"] >= 6.5
        assert Polygon(spec.outline).is_valid and Polygon(spec.outline).exterior.is_ccw
        box = np.array(spec.meta["size"][:2]) / 2
        assert np.allclose(spec.outline.min(0), -box) and np.allclose(spec.outline.max(0), box)
    assert {4, 6} <= shapes, "rectangular and L-shaped outlines"
    assert {1, 2, 3} <= counts, "single rooms and 2-3 room apartments"
    assert 2.4 <= min(heights) and max(heights) <= 3.2 and np.ptp(heights) > 0.5
    assert set(MATERIAL_KINDS) - {"skin"} <= kinds


def test_windows_and_doors_are_holes_with_frames():
    import trimesh

    for seed in SEEDS[:24]:
        spec = room(seed)
        walls = [m for m in spec.meshes if m.category == "wall"]
        wall_mesh = trimesh.Trimesh(np.concatenate([m.vertices for m in walls]).astype(float),
                                    np.concatenate([m.faces + sum(len(w.vertices) for w in walls[:k])
                                                    for k, m in enumerate(walls)]), process=False)
        frames = [hull(m) for m in spec.meshes if m.category in ("window", "door_frame")]
        openings = spec.meta["openings"]
        assert sum(op["kind"] == "window" for op in openings) == \
            sum(m.category == "glass" for m in spec.meshes)
        assert sum(op["kind"] == "entry" for op in openings) <= 1
        for op in openings:
            a, b, n = np.array(op["a"]), np.array(op["b"]), np.array(op["normal"])
            centre = (a + b) / 2
            z = (op["z"][0] + op["z"][1]) / 2
            # A ray from the room through the opening's middle crosses no wall triangle
            # within the wall's thickness.
            origin = np.array([[*(centre + 0.3 * n), z]])
            hits = wall_mesh.ray.intersects_location(origin, np.array([[*(-n), 0.0]]))[0].reshape(-1, 3)
            near = np.linalg.norm(hits[:, :2] - origin[:, :2], axis=1) < 0.3 + op["thickness"] + 0.02
            assert not near.any(), f"seed {seed}: a wall closes a {op['kind']}"
            # ...and a ray just beside the opening does hit the wall.
            d = (b - a) / np.linalg.norm(b - a)
            beside = np.array([[*(b + 0.12 * d + 0.3 * n), z]])
            hits = wall_mesh.ray.intersects_location(beside, np.array([[*(-n), 0.0]]))[0].reshape(-1, 3)
            assert len(hits), f"seed {seed}: no wall beside a {op['kind']}"
            assert any(f.intersects(LineString([a, b]).buffer(0.05)) for f in frames)


def test_recipe_controls_take_effect():
    cfg = {"types": {"bedroom": 1.0}, "apartment_prob": 0.0, "l_shape_prob": 0.0,
           "area_m2": {"bedroom": (9.0, 9.5)}, "height": (2.5, 2.5), "daylight_prob": 0.0}
    for seed in range(5):
        spec = build_room(dataclasses.replace(RoomRecipe(), **cfg), Seeds(seed))
        assert len(spec.outline) == 4 and spec.height == 2.5
        # Rooms keep a 2.6 m minimum width, which can enlarge the smallest ones a little.
        assert 9.0 - 1e-6 <= spec.meta["rooms"][0]["area_m2"] <= 10.5
        assert not spec.meta["daylight"] and all(light.kind != "SUN" for light in spec.lights)
    busy = sum(len(room(s, clutter=(2.0, 2.0)).meshes) for s in range(6))
    bare = sum(len(room(s, clutter=(0.0, 0.0)).meshes) for s in range(6))
    assert busy > bare
