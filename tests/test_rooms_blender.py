"""Rooms through Blender: every material kind builds (an unknown one raises), daylight passes
the window glass, a furnished room renders with sane exposure, repeated prototype meshes render
as linked duplicates with the same depth and IDs as separate meshes (64x48, draft preset)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from datagen.recipe import RoomRecipe
from datagen.rooms import build_room
from datagen.rooms import palettes as pal
from datagen.rooms.lighting import clipped_share
from datagen.seeds import Seeds
from datagen.spec import (
    MATERIAL_KINDS,
    CameraSpec,
    Material,
    SceneSpec,
    intrinsics,
    look_at_cam2world,
)

pytestmark = pytest.mark.blender
W, H = 64, 48


def _renderer():
    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.render_presets import preset

    return BlenderRenderer(RenderSettings(preset=preset("draft"), device="cpu"))


def _day_room():
    cfg = dataclasses.replace(RoomRecipe(), types={"bedroom": 1.0}, apartment_prob=0.0,
                              l_shape_prob=0.0, daylight_prob=1.0, curtain_prob=0.0,
                              sun_elevation_deg=(25.0, 35.0))
    for seed in range(20):
        room = build_room(cfg, Seeds(seed))
        if any(op["kind"] == "window" for op in room.meta["openings"]):
            return room
    raise AssertionError("no bedroom with a window in 20 seeds")


def _camera_facing_window(room) -> CameraSpec:
    window = next(op for op in room.meta["openings"] if op["kind"] == "window")
    a, b, n = np.array(window["a"]), np.array(window["b"]), np.array(window["normal"])
    centre = (a + b) / 2
    eye = np.array([*(centre + n * 1.6), 1.5])
    target = np.array([*(centre + n * 0.2), 0.3])
    return CameraSpec("v00", W, H, intrinsics(W, H, 80.0), look_at_cam2world(eye, target))


def test_every_material_kind_builds_and_equal_specs_share():
    import bpy

    from datagen.blender import bpy_helpers as bh
    from datagen.blender.materials import build_material

    bh.reset_scene()
    rng = np.random.default_rng(0)
    specs = [pal.wood(rng, "floor"), pal.wood(rng), pal.tiles(rng), pal.paint(rng), pal.carpet(rng),
             pal.metal(rng), pal.glass(rng), pal.marble(rng), pal.plastic(rng),
             pal.emission((1.0, 0.9, 0.8), 2.0), pal.screen(rng, True),
             Material((0.7, 0.5, 0.4), (0.6, 0.4, 0.3), 0.01, 0.5, kind="skin")]
    specs += [pal.fabric(rng, p) for p in pal.FABRIC_PATTERNS[1:]]
    specs += [dataclasses.replace(pal.artwork(rng), pattern="waves")]
    specs += [pal.leather(rng), pal.ceramic(rng), pal.paper(rng), pal.paper(rng, "print"),
              pal.book_spines(rng), pal.foliage(rng)]
    assert {s.kind for s in specs} == set(MATERIAL_KINDS)
    for k, spec in enumerate(specs):
        mat = build_material(f"m{k}", spec)
        out = mat.node_tree.nodes["Material Output"]
        assert out.inputs["Surface"].is_linked, spec.kind
        if spec.kind not in ("glass", "emission"):
            assert len(mat.node_tree.nodes) > 3, f"{spec.kind}: no texture nodes"
    a = build_material("x", specs[0], shared=True)
    b = build_material("y", dataclasses.replace(specs[0]), shared=True)
    c = build_material("z", specs[1], shared=True)
    assert a == b != c
    assert len(bpy.data.materials) == len(specs) + 2
    # A kind without a shader family is an error, not a silent plaster (set past Material's
    # own check), and leaves no half-made material behind.
    odd = dataclasses.replace(specs[0])
    odd.kind = "velvet"
    with pytest.raises(ValueError, match="'velvet'"):
        build_material("odd", odd)
    assert len(bpy.data.materials) == len(specs) + 2


def test_daylight_comes_in_through_the_glass():
    room = _day_room()
    cam = _camera_facing_window(room)
    # Only the sun and the sky: no lamps, window fills or glowing shades and screens.
    room.lights = [light for light in room.lights if light.kind == "SUN"]
    wall = pal.paint(np.random.default_rng(1))
    for m in room.meshes:
        m.materials = [wall if mat.kind == "emission" else mat for mat in m.materials]
    renderer = _renderer()
    lit = renderer.render(SceneSpec(0, 0, room, [], [cam]))[0]
    for m in room.meshes:
        if m.category == "glass":
            m.materials = [wall]
    shut = renderer.render(SceneSpec(0, 0, room, [], [cam]))[0]
    assert lit.rgb.mean() > 5 * shut.rgb.mean() + 1, (lit.rgb.mean(), shut.rgb.mean())


def test_furnished_room_renders_with_sane_exposure():
    room = build_room(RoomRecipe(), Seeds(2))
    c = np.asarray(room.meta["rooms"][0]["rects"][0])
    centre = np.array([(c[0] + c[2]) / 2, (c[1] + c[3]) / 2])
    eye = np.array([*(centre - (centre - c[:2]) * 0.7), 1.6])
    cam = CameraSpec("v00", W, H, intrinsics(W, H, 80.0),
                     look_at_cam2world(eye, np.array([*centre, 0.8])))
    view = _renderer().render(SceneSpec(0, 0, room, [], [cam]))[0]
    assert 20 < view.rgb.mean() < 235
    assert clipped_share(view.rgb) < 0.15
    assert (view.depth > 0).all(), "a closed shell: every ray hits something"
    assert view.rgb.std() > 10, "texture and shading, not a flat image"


def _repeated_cups(room, linked: bool) -> list:
    """Seven copies of one two-material cup with a glass lid (a prototype split in two by the
    renderer), each turned and placed on the floor in front of the camera used below; the last
    one in other colours. ``linked``: as prototype meshes, else as separate meshes."""
    from datagen.rooms.geometry import MeshBuilder
    from datagen.spec import StaticMesh

    cup = MeshBuilder()
    cup.frustum((0.0, 0.0, 0.0), 0.12, 0.16, 0.3, 0, segments=12)
    cup.box((0.16, -0.03, 0.1), (0.22, 0.03, 0.22), 1)
    cup.box((-0.1, -0.1, 0.3), (0.1, 0.1, 0.32), 2)
    v, f, s = cup.arrays()
    rng = np.random.default_rng(3)
    mats = [pal.plastic(rng), pal.metal(rng), pal.glass(rng)]
    c = np.asarray(room.meta["rooms"][0]["rects"][0])
    centre = np.array([(c[0] + c[2]) / 2, (c[1] + c[3]) / 2])
    meshes = []
    for k in range(7):
        yaw = 0.9 * k
        rot = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1.0]])
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = (centre[0] - 0.9 + 0.3 * k, centre[1] + 0.1 * (k % 3), 0.0)
        world = (v @ rot.T + m[:3, 3]).astype(np.float32)
        colours = mats if k < 6 else [pal.plastic(rng), mats[1], mats[2]]
        meshes.append(StaticMesh(f"testmug{k}", "cup", world, f, list(colours), s.copy(),
                                 prototype="hg_test_mug" if linked else "", local_to_world=m if linked else None))
    return meshes


def test_linked_duplicates_render_like_separate_meshes():
    import bpy

    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.render_presets import preset

    room = build_room(dataclasses.replace(RoomRecipe(), types={"bedroom": 1.0}, apartment_prob=0.0), Seeds(4))
    c = np.asarray(room.meta["rooms"][0]["rects"][0])
    centre = np.array([(c[0] + c[2]) / 2, (c[1] + c[3]) / 2])
    eye = np.array([centre[0], centre[1] - 1.4, 1.0])
    cam = CameraSpec("v00", W, H, intrinsics(W, H, 80.0), look_at_cam2world(eye, np.array([*centre, 0.1])))
    shell = list(room.meshes)
    views = {}
    renderer = BlenderRenderer(RenderSettings(preset=preset("draft"), device="cpu", rgb=False))
    for linked in (False, True):
        room.meshes = shell + _repeated_cups(room, linked)
        views[linked] = renderer.render(SceneSpec(0, 0, room, [], [cam]))[0]
        users = {m.name: m.users for m in bpy.data.meshes if m.name.startswith("proto_hg_test_mug")}
        if linked:
            # The opaque part and the glass lid: one datablock each, linked by all seven cups.
            assert sorted(users.values()) == [7, 7], users
            cups = [o for o in bpy.data.objects if o.name.startswith("testmug")]
            assert len(cups) == 14 and all(o.data.name.startswith("proto_hg_test_mug") for o in cups)
            odd = bpy.data.objects["testmug6"]
            assert odd.material_slots[0].link == "OBJECT"
            assert odd.material_slots[0].material != bpy.data.objects["testmug5"].material_slots[0].material
        else:
            assert users == {}
    separate, linked = views[False], views[True]
    cup_pixels = (separate.depth > 0) & (separate.depth < 1.6)
    assert cup_pixels.sum() > 50, "the cups should fill part of the view"
    np.testing.assert_allclose(linked.depth, separate.depth, rtol=0, atol=2e-5)
    np.testing.assert_array_equal(linked.inst, separate.inst)
