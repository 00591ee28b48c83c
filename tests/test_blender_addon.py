"""The Blender add-on, installed from its zip as a user would, driven through its operators."""

import numpy as np
import pytest

pytestmark = pytest.mark.blender


@pytest.fixture()
def addon(tmp_path):
    import bpy

    from blender_addons.build import build_zip
    from datagen.blender import bpy_helpers as bh

    bh.reset_scene()
    scripts = tmp_path / "scripts"
    scripts.mkdir()
    prefs = bpy.context.preferences
    directory = prefs.filepaths.script_directories.new()
    directory.name, directory.directory = "hamgen_test", str(scripts)
    archive = build_zip(tmp_path / "dist")
    assert bpy.ops.preferences.addon_install(filepath=str(archive), target="hamgen_test",
                                             overwrite=True) == {"FINISHED"}
    assert (scripts / "addons" / "hamgen_people" / "__init__.py").is_file()
    assert bpy.ops.preferences.addon_enable(module="hamgen_people") == {"FINISHED"}
    try:
        yield bpy
    finally:
        bpy.ops.preferences.addon_disable(module="hamgen_people")
        prefs.filepaths.script_directories.remove(directory)


def _amass_file(path, knee=1.2):
    from datagen.people import skeleton as sk
    from datagen.people.retarget import upright_root

    poses = np.zeros((3, 156))
    poses[:, :3] = upright_root(0.0)
    poses[:, 3 + 3 * (sk.BODY_JOINTS.index("left_knee") - 1)] = knee
    np.savez(path, poses=poses, trans=np.zeros((3, 3)), betas=np.zeros(16),
             gender=np.array("male"), mocap_framerate=np.array(60.0))
    return path


def addon_module():
    import sys

    return sys.modules["hamgen_people"]


def _person(bpy, pid):
    coll = next(c for c in bpy.data.collections if c.get("hamgen_person_id") == pid)
    return coll, {o["hamgen_role"]: o for o in coll.objects}, list(coll.objects)


def test_addon_adds_dresses_poses_and_sets_up_passes(addon, tmp_path):
    bpy = addon
    from datagen.humans import body_model

    body = body_model()
    s = bpy.context.scene.hamgen_person
    s.gender, s.age, s.height, s.seed = 1.0, 0.7, 0.3, 4
    s.top, s.bottom, s.shoes, s.hair = "jacket", "skirt", True, "ponytail"
    s.hat, s.glasses, s.expression, s.hand_pose = "NONE", "NONE", "smile", "fist"
    s.pose_source, s.family = "LIBRARY", "walking"
    bpy.context.scene.cursor.location = (1.0, 2.0, 0.0)
    assert bpy.ops.hamgen.add_person() == {"FINISHED"}
    coll, roles, objs = _person(bpy, 1)
    names = sorted(o.name for o in objs)
    # The pipeline's parts, one object each, two for a hair part with a mesh and strands.
    spec = addon_module().build_person(dict(coll["hamgen_settings"]), 1, (1.0, 2.0, 0.0))
    assert len(objs) == sum(1 + (m.strand_count > 0 and len(m.faces) > 0) for m in spec.meshes)
    assert {"jacket", "skirt", "shoes"} <= {m.name for m in spec.meshes}, names
    assert spec.hair == "ponytail" and spec.hand_pose == "fist"
    assert spec.expression["name"] == "smile"
    curves = [o for o in objs if o.type == "CURVES"]
    hair = [m for m in spec.meshes if m.role == "hair"]
    assert [len(o.data.curves) for o in curves if o["hamgen_role"] == "hair"] == [
        m.strand_count for m in hair] and all(m.strand_count > 1000 for m in hair[:1])
    assert "facial_hair" in roles, "brows"
    mesh = roles["body"].data
    assert len(mesh.vertices) == len(body.template)
    tpl = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["hg_template"].data.foreach_get("vector", tpl)
    np.testing.assert_allclose(tpl.reshape(-1, 3), body.template, atol=1e-6)
    uv_part = np.zeros(len(mesh.loops) * 3, dtype=np.float32)
    mesh.attributes["hg_uv_part"].data.foreach_get("vector", uv_part)
    uv_part = uv_part.reshape(len(mesh.polygons), 3, 3)
    np.testing.assert_array_equal(uv_part[..., 2], np.repeat(body.face_part[:, None], 3, axis=1))
    uv = np.zeros(len(mesh.loops) * 2, dtype=np.float32)
    mesh.uv_layers["UVMap"].data.foreach_get("uv", uv)
    np.testing.assert_array_equal(uv_part[..., :2].reshape(-1, 2), uv.reshape(-1, 2))
    assert all(o.pass_index == 1 for o in objs)
    assert roles["body"]["hg_body_id"] == 1.0
    assert all(o["hg_see_through"] == 1.0 for o in objs if o is not roles["body"])
    assert roles["body"]["anny_gender"] == pytest.approx(1.0)
    verts = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", verts)
    centre = verts.reshape(-1, 3)[:, :2].mean(axis=0)
    assert np.linalg.norm(centre - [1.0, 2.0]) < 0.25, "placed at the 3D cursor"

    # Apply an AMASS clip and re-dress the same person: same collection, new objects.
    s.pose_source, s.amass_path, s.amass_frame = "AMASS", str(_amass_file(tmp_path / "c.npz")), 1
    s.dress, s.hair, s.hat, s.glasses = True, "bald", "cap", "glasses"
    bpy.context.view_layer.objects.active = roles["body"]
    assert bpy.ops.hamgen.rebuild_person() == {"FINISHED"}
    coll, roles, objs = _person(bpy, 1)
    assert "hair" not in roles
    assert sum(o["hamgen_role"] == "accessory" for o in objs) >= 3  # cap, frames, lenses
    spec = addon_module().build_person(dict(coll["hamgen_settings"]), 1)
    assert {"cap", "glasses"} <= set(spec.accessories)
    assert len(objs) == sum(1 + (m.strand_count > 0 and len(m.faces) > 0) for m in spec.meshes)
    assert coll["hamgen_pose_source"] == "amass:c.npz#1"

    # A second person gets the next ID; a malformed AMASS file is refused with its name.
    bad = tmp_path / "bad.npz"
    np.savez(bad, poses=np.zeros((3, 10)))
    s.amass_path = str(bad)
    with pytest.raises(RuntimeError, match="bad.npz"):
        bpy.ops.hamgen.add_person()
    s.pose_source = "LIBRARY"
    assert bpy.ops.hamgen.add_person() == {"FINISHED"}
    _, roles2, _ = _person(bpy, 2)
    assert roles2["body"].pass_index == 2

    assert bpy.ops.hamgen.setup_passes() == {"FINISHED"}
    layer = bpy.context.scene.view_layers["hamgen_annotations"]
    assert layer.material_override.name == "hamgen_annotation_override"
    assert {a.name for a in layer.aovs} == {"hg_first", "hg_template", "hg_uv_part"}
    assert bpy.ops.mesh.hamgen_add_person(seed=3) == {"FINISHED"}
