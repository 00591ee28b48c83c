"""The dressing stage (datagen/rooms/dressing.py): clutter rests on its supports, stays inside
them and apart, keeps doors and the free floor, and is recorded in ``room.instances``; curtains
hang beside windows; repeated clutter shares prototypes. Checks run on the final spec's meshes."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
import shapely
from shapely.geometry import MultiPoint, Polygon

from datagen.recipe import RoomRecipe
from datagen.rooms import build_room
from datagen.rooms.clutter import CLUTTER
from datagen.seeds import Seeds

SHELL = {"floor", "ceiling", "wall", "skirting", "door_frame", "door", "window", "glass",
         "ground"}
SEEDS = range(0, 120, 3)
HANGING = {"clothes_draped"}  # hung over a chair's back, not standing on a surface


@functools.cache
def _room(seed: int, dressing: bool = True):
    return build_room(dataclasses.replace(RoomRecipe(), dressing=dressing), Seeds(seed))


def _objects(spec):
    return [m for m in spec.meshes if m.category not in SHELL]


def _hull(mesh) -> Polygon:
    return MultiPoint(np.asarray(mesh.vertices)[:, :2].astype(float)).convex_hull


def _up_faces_at(mesh, z: float, tol: float = 1e-3) -> Polygon:
    """The union of the mesh's upward-facing triangles lying at height ``z``."""
    v = np.asarray(mesh.vertices, float)
    tri = v[np.asarray(mesh.faces)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1)
    up = (norm > 1e-12) & (n[:, 2] > 0.999 * norm) & (np.abs(tri[:, :, 2] - z).max(axis=1) < tol)
    return shapely.union_all([Polygon(t[:, :2]) for t in tri[up]]) if up.any() else Polygon()


def test_instances_record_every_placed_object():
    for seed in SEEDS[:12]:
        spec = _room(seed)
        objects = _objects(spec)
        assert len(spec.instances) == len(objects)
        for k, (record, mesh) in enumerate(zip(spec.instances, objects)):
            assert set(record) == {"category", "support", "size_m"}
            assert record["category"] == mesh.category
            support = record["support"]
            assert support in ("floor", "wall", "ceiling") or (isinstance(support, int) and 0 <= support < k)
            assert len(record["size_m"]) == 3 and min(record["size_m"]) > 0
        counts = spec.to_json()["objects"]
        assert sum(counts.get(c, 0) for c in {r["category"] for r in spec.instances}) == len(spec.instances)
        assert spec.to_json()["instances"] == spec.instances
        supports = {r["support"] for r in spec.instances}
        assert "ceiling" in supports and "floor" in supports


@pytest.mark.parametrize("chunk", range(2))
def test_clutter_rests_on_its_support_and_stays_inside(chunk):
    checked = 0
    for seed in SEEDS[chunk::2]:
        spec = _room(seed)
        objects = _objects(spec)
        on = {}
        for k, record in enumerate(spec.instances):
            if not isinstance(record["support"], int):
                continue
            item, support = objects[k], objects[record["support"]]
            on.setdefault(record["support"], []).append(k)
            bottom = float(item.vertices[:, 2].min())
            hull = _hull(item)
            if item.category in HANGING:
                # Over the back: the chair's top lies inside the item's height, below its top.
                top = float(support.vertices[:, 2].max())
                assert bottom < top < float(item.vertices[:, 2].max()), f"seed {seed}: {item.name}"
                continue
            faces = _up_faces_at(support, bottom)
            assert faces.intersection(hull).area > 0.2 * hull.area, \
                f"seed {seed}: {item.name} does not rest on {support.name} (bottom z {bottom:.4f})"
            assert _hull(support).buffer(2e-3).contains(hull), f"seed {seed}: {item.name} leaves {support.name}"
            checked += 1
        # Items on one support do not overlap (footprints, where their heights meet).
        for items in on.values():
            for i in items:
                for j in items:
                    a, b = objects[i], objects[j]
                    if j <= i or a.category in HANGING or b.category in HANGING:
                        continue
                    if a.vertices[:, 2].max() <= b.vertices[:, 2].min() or b.vertices[:, 2].max() <= a.vertices[:, 2].min():
                        continue
                    assert _hull(a).intersection(_hull(b)).area < 1e-6, f"seed {seed}: {a.name} and {b.name}"
    assert checked > 300


def test_non_colliding_clutter_is_inside_what_already_blocks():
    """Clutter people and cameras may ignore lies wholly inside its support's box (which they
    avoid anyway); everything that rises above its support collides."""
    free_items = 0
    for seed in SEEDS[:20]:
        spec = _room(seed)
        objects = _objects(spec)
        for k, record in enumerate(spec.instances):
            item = objects[k]
            if item.category not in CLUTTER:
                continue
            if not item.collides:
                assert isinstance(record["support"], int), f"seed {seed}: {item.name} on {record['support']}"
                support = objects[record["support"]]
                assert support.collides
                lo, hi = item.bounds()
                slo, shi = support.bounds()
                assert np.all(lo >= slo - 1e-3) and np.all(hi <= shi + 1e-3), f"seed {seed}: {item.name}"
                free_items += 1
    assert free_items > 20


def test_clutter_meshes_are_prototypes():
    keys = clutter_meshes = 0
    for seed in SEEDS[:10]:
        spec = _room(seed)
        by_key = {}
        for mesh in _objects(spec):
            if mesh.category not in CLUTTER:
                assert not mesh.prototype
                continue
            assert mesh.prototype and mesh.local_to_world is not None
            m = mesh.local_to_world
            assert m.shape == (4, 4) and np.allclose(m[3], [0, 0, 0, 1])
            assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-9)
            local = (np.asarray(mesh.vertices, float) - m[:3, 3]) @ m[:3, :3]
            assert abs(local[:, 2].min()) < 1e-4, "a prototype stands on its local z = 0"
            if mesh.prototype in by_key:
                other, other_local = by_key[mesh.prototype]
                np.testing.assert_array_equal(mesh.faces, other.faces)
                np.testing.assert_allclose(local, other_local, atol=1e-4)
                assert mesh.materials == other.materials
            else:
                by_key[mesh.prototype] = (mesh, local)
        keys += len(by_key)
        clutter_meshes += sum(m.category in CLUTTER for m in spec.meshes)
    assert keys < 0.9 * clutter_meshes, "equal items share a prototype"


def test_clutter_keeps_the_free_floor():
    """The free floor with the clutter keeps most of the undressed room's (floor items stand
    against the walls; side tables take a little)."""
    for seed in SEEDS[:20]:
        dressed, bare = _room(seed), _room(seed, False)
        assert dressed.free_floor.free_area_m2() >= 0.8 * bare.free_floor.free_area_m2() - 1e-9, \
            f"seed {seed}"
        assert dressed.free_floor.free_area_m2() > 1.0


def test_undressed_rooms_have_the_same_layout():
    """``room.dressing: false`` is the baseline: the same furniture in the same places."""
    for seed in SEEDS[:8]:
        dressed = {m.name: m for m in _room(seed).meshes}
        bare = _room(seed, False)
        assert not any(m.category in CLUTTER for m in bare.meshes)
        assert len(bare.instances) < len(_room(seed).instances)
        for mesh in bare.meshes:
            if mesh.category in ("decor", "bookshelf"):  # the undressed rooms' own tabletop items and books
                continue
            np.testing.assert_array_equal(mesh.vertices, dressed[mesh.name].vertices)


def _window_rooms(spec) -> list[tuple[int, dict]]:
    out = []
    for op in spec.meta["openings"]:
        if op["kind"] != "window":
            continue
        p = (np.array(op["a"]) + np.array(op["b"])) / 2 + 0.05 * np.array(op["normal"])
        for k, r in enumerate(spec.meta["rooms"]):
            if any(x0 <= p[0] <= x1 and y0 <= p[1] <= y1 for x0, y0, x1, y1 in r["rects"]):
                out.append((k, op))
    return out


def test_curtains_hang_beside_windows():
    eligible = with_curtains = 0
    for seed in range(0, 160, 2):
        spec = _room(seed)
        windows = _window_rooms(spec)
        curtains = [m for m in spec.meshes if m.category == "curtain"]
        for k in {k for k, _ in windows}:
            if spec.meta["rooms"][k]["type"] in ("kitchen", "gym"):
                continue
            eligible += 1
            with_curtains += any(m.name.startswith(f"r{k}_") for m in curtains)
        for m in curtains:
            hull = _hull(m)
            # Beside a window of its room: close to the window's span along its wall, within
            # 0.2 m of the wall, reaching at most 0.15 m over the opening.
            near = [op for k, op in windows if m.name.startswith(f"r{k}_")
                    and shapely.LineString([op["a"], op["b"]]).distance(hull) < 0.2]
            assert near, f"seed {seed}: {m.name} is beside no window"
            op = min(near, key=lambda o: shapely.LineString([o["a"], o["b"]]).distance(hull))
            a, b = np.array(op["a"]), np.array(op["b"])
            width = float(np.linalg.norm(b - a))
            along = (np.asarray(hull.exterior.coords) - a) @ ((b - a) / width)
            covered = max(0.0, min(along.max(), width) - max(along.min(), 0.0))
            assert covered <= 0.125, f"seed {seed}: {m.name} covers {covered:.2f} m of the window"
            assert not m.collides
    assert eligible > 40
    assert with_curtains / eligible >= 0.5, f"{with_curtains} of {eligible} rooms with windows have curtains"


def test_dressing_is_deterministic_and_full():
    a = build_room(RoomRecipe(), Seeds(5))
    b = build_room(RoomRecipe(), Seeds(5))
    assert a.instances == b.instances
    assert [m.prototype for m in a.meshes] == [m.prototype for m in b.meshes]
    counts = [len(_room(seed).instances) for seed in SEEDS[:20]]
    bare = [len(_room(seed, False).instances) for seed in SEEDS[:20]]
    assert np.median(counts) > 2 * np.median(bare)
    categories = {r["category"] for seed in SEEDS[:20] for r in _room(seed).instances}
    assert len(categories & set(CLUTTER)) >= 30


def test_pick_draws_what_generator_choice_draws():
    """The dressing's kind draw: numpy's ``choice`` with shares, index for index and stream
    state for stream state, for share vectors with zeros, ties and one kind."""
    from datagen.rooms.dressing import choice_cdf, pick

    shares = np.random.default_rng(0)
    for k in (1, 2, 5, 17, 40):
        w = shares.random(k) * (shares.random(k) > 0.2)
        w[shares.integers(k)] += 0.5
        p = w / w.sum()
        cdf = choice_cdf(p)
        ours, theirs = np.random.default_rng(k), np.random.default_rng(k)
        drawn = [pick(ours, cdf) for _ in range(500)]
        assert drawn == [int(theirs.choice(k, p=p)) for _ in range(500)]
        assert ours.random() == theirs.random()
        assert all(p[i] > 0 for i in drawn)
