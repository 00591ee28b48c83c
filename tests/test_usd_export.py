"""USD export: the stage re-opens with usd-core with the scene's prims, geometry and transforms."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdLux, UsdShade

from datagen.export.usd import _safe, export_recipe, export_usd
from datagen.recipe import RoomRecipe, recipe_from_dict
from datagen.rooms import build_room
from datagen.seeds import Seeds
from datagen.spec import (
    CameraSpec,
    MeshPart,
    PersonSpec,
    SceneSpec,
    intrinsics,
    look_at_cam2world,
)


def _scene() -> SceneSpec:
    room = build_room(RoomRecipe(), Seeds(5))
    cam = CameraSpec("v00", 160, 120, intrinsics(160, 120, 65.0, cx=83.2, cy=57.9),
                     look_at_cam2world(np.array([0.3, -0.8, 1.5]), np.array([0.5, 1.0, 0.9])))
    tri = MeshPart(role="body", vertices=np.array([[0, 0, 0], [0.3, 0, 0], [0, 0, 1.7]], np.float32),
                   faces=np.array([[0, 1, 2]]), part=np.array([7]))
    person = PersonSpec(id=1, phenotype={}, pose_source="test", position=(0.0, 0.0), yaw=0.0,
                        joints3d=np.zeros((23, 3)), meshes=[tri], skin_color=(0.6, 0.4, 0.3),
                        footprint_radius=0.3)
    return SceneSpec(index=3, seed=99, room=room, persons=[person], cameras=[cam])


def _world_matrix(prim) -> np.ndarray:
    m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    return np.array(m, dtype=float).T  # back to column-vector convention


@pytest.mark.parametrize("suffix", [".usdc", ".usda"])
def test_stage_reopens_with_meshes_materials_lights_people_and_cameras(tmp_path, suffix):
    spec = _scene()
    path = export_usd(spec, tmp_path / f"scene{suffix}")
    assert path.exists() and not list(tmp_path.glob(".*tmp*"))
    stage = Usd.Stage.Open(str(path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetPath() == "/World"
    for m in spec.room.meshes:
        prim = stage.GetPrimAtPath(f"/World/Room/Meshes/{_safe(m.name)}")
        assert prim.IsValid() and prim.IsA(UsdGeom.Mesh), m.name
        mesh = UsdGeom.Mesh(prim)
        np.testing.assert_array_equal(np.array(mesh.GetPointsAttr().Get()), m.vertices)
        np.testing.assert_array_equal(np.array(mesh.GetFaceVertexIndicesAttr().Get()),
                                      np.asarray(m.faces).ravel())
        assert prim.GetAttribute("hamgen:category").Get() == m.category
        assert prim.GetAttribute("hamgen:collides").Get() == m.collides
        np.testing.assert_allclose(_world_matrix(prim), np.eye(4))
        if m.face_material is not None and len(m.materials) > 1:
            subsets = UsdGeom.Subset.GetAllGeomSubsets(mesh)
            covered = np.concatenate([np.array(s.GetIndicesAttr().Get()) for s in subsets])
            assert sorted(covered.tolist()) == list(range(len(m.faces)))
            for s in subsets:
                k = int(s.GetPrim().GetName().removeprefix("slot"))
                mat, _ = UsdShade.MaterialBindingAPI(s.GetPrim()).ComputeBoundMaterial()
                assert mat.GetPrim().GetAttribute("hamgen:kind").Get() == m.materials[k].kind
        else:
            mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
            assert mat.GetPrim().GetAttribute("hamgen:kind").Get() == m.materials[0].kind
    for light in spec.room.lights:
        prim = stage.GetPrimAtPath(f"/World/Room/Lights/{_safe(light.name)}")
        assert prim.IsValid()
        assert prim.GetAttribute("hamgen:energy_w").Get() == pytest.approx(light.energy)
        m = _world_matrix(prim)
        np.testing.assert_allclose(m[:3, 3], light.location, atol=1e-6)
        np.testing.assert_allclose(-m[:3, 2], light.direction, atol=1e-6)  # lights shine along -Z
        if light.kind == "SUN":
            assert prim.IsA(UsdLux.DistantLight)
    body = stage.GetPrimAtPath("/World/People/person_01/body_0")
    assert body.IsValid() and body.GetAttribute("hamgen:role").Get() == "body"
    assert list(UsdGeom.PrimvarsAPI(body).GetPrimvar("hamgen_part").Get()) == [7]

    cam_spec = spec.cameras[0]
    prim = stage.GetPrimAtPath("/World/Cameras/v00")
    cam = UsdGeom.Camera(prim)
    np.testing.assert_allclose(np.array(prim.GetAttribute("hamgen:K").Get()), cam_spec.K)
    # A world point projects to the same pixel through the USD camera as through K, cam2world.
    world = np.array([0.7, 1.4, 1.1])
    uv_cv, _ = cam_spec.project(world[None])
    c2w = _world_matrix(prim)
    p = np.linalg.inv(c2w) @ np.append(world, 1.0)  # USD camera: looks down -Z, +Y up
    gf = cam.GetCamera(Usd.TimeCode.Default())
    f, ha = gf.focalLength, gf.horizontalAperture
    ox, oy = gf.horizontalApertureOffset, gf.verticalApertureOffset
    scale = cam_spec.width / ha  # pixels per mm
    u = (cam_spec.width - 1) / 2 + (f * p[0] / -p[2] + ox) * scale
    v = (cam_spec.height - 1) / 2 - (f * p[1] / -p[2] + oy) * scale
    np.testing.assert_allclose([u, v], uv_cv[0], atol=1e-4)


def test_export_recipe_refuses_out_of_range_scenes(tmp_path):
    recipe = recipe_from_dict({"name": "u", "scenes": 2})
    with pytest.raises(ValueError, match="outside the recipe"):
        export_recipe(recipe, tmp_path, range(1, 5))
    with pytest.raises(ValueError, match="end in .usd"):
        export_usd(_scene(), tmp_path / "x.obj")
    assert not list(tmp_path.iterdir())
