import numpy as np
import pytest

pytestmark = pytest.mark.blender


def test_addon_registers_and_adds_a_person_with_densepose_attributes():
    import bpy

    from blender_addons import hamgen_people
    from datagen.blender import bpy_helpers as bh
    from datagen.humans import body_model

    bh.reset_scene()
    bpy.context.scene.cursor.location = (1.0, 2.0, 0.0)
    hamgen_people.register()
    try:
        assert bpy.ops.mesh.hamgen_add_person(seed=3) == {"FINISHED"}
        obj = bpy.context.view_layer.objects.active
        mesh = obj.data
        body = body_model()
        assert len(mesh.vertices) == len(body.template) and len(mesh.polygons) == len(body.faces)
        tpl = np.zeros(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.attributes["hg_template"].data.foreach_get("vector", tpl)
        np.testing.assert_allclose(tpl.reshape(-1, 3), body.template, atol=1e-6)
        part = np.zeros(len(mesh.polygons), dtype=np.float32)
        mesh.attributes["hg_part"].data.foreach_get("value", part)
        np.testing.assert_array_equal(part, body.face_part)
        assert tuple(obj.location) == pytest.approx((1.0, 2.0, 0.0))
        assert 0.0 <= obj["anny_age"] <= 1.0
    finally:
        hamgen_people.unregister()
