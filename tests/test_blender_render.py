"""End-to-end: hand-made scenes rendered through bpy, checked against geometry computed here."""

import numpy as np
import pytest
import trimesh

from datagen.humans import body_model
from datagen.scene import box_room
from datagen.spec import (
    CameraSpec,
    Material,
    MeshPart,
    PersonSpec,
    SceneSpec,
    intrinsics,
    look_at_cam2world,
)

pytestmark = pytest.mark.blender
W, H = 64, 48
ROOM = (4.0, 4.0, 2.8)
EYE = np.array([0.0, -1.5, 1.0])
WALL_Y = ROOM[1] / 2


def _material(c):
    return Material(base_color=(c, c, c), noise_color=(c / 2, c / 2, c / 2), noise_scale_m=0.2,
                    roughness=0.6)


def make_spec(with_garment: bool) -> SceneSpec:
    body = body_model()
    verts, joints = body.standing({k: 0.5 for k in body.phenotype_labels}, 35.0, 10.0)
    # Yaw pi: the body (facing -Y in Anny's frame) turns to face... +Y; yaw 0 faces the camera.
    shift = np.array([0.0, 0.5, 0.0])
    verts, joints = verts + shift, joints + shift
    meshes = [MeshPart("body", verts.astype(np.float32), body.faces, body.template,
                       body.face_uv, body.face_part)]
    if with_garment:
        hips = verts[(verts[:, 2] > 0.8) & (verts[:, 2] < 1.05)]
        centre = hips[:, :2].mean(axis=0)
        radius = np.linalg.norm(hips[:, :2] - centre, axis=1).max() + 0.02
        tube = trimesh.creation.cylinder(radius=radius, height=0.3, sections=48)
        tube.apply_translation([centre[0], centre[1], 0.95])
        meshes.append(MeshPart("garment", tube.vertices.astype(np.float32),
                               tube.faces.astype(np.int32)))
    person = PersonSpec(id=1, phenotype={}, pose_source="test", position=(0.0, 0.5), yaw=0.0,
                        joints3d=joints, meshes=meshes, skin_color=(0.8, 0.6, 0.5),
                        footprint_radius=0.3)
    cam = CameraSpec("v00", W, H, intrinsics(W, H, 70.0, cx=31.0, cy=24.2),
                     look_at_cam2world(EYE, EYE + np.array([0.0, 1.0, 0.0])))
    room = box_room(ROOM, floor=_material(0.4), walls=_material(0.7), ceiling=_material(0.8),
                    light_power_w=120.0, light_color=(1.0, 0.95, 0.9))
    return SceneSpec(index=0, seed=0, room=room, persons=[person], cameras=[cam])


@pytest.fixture(scope="module")
def rendered():
    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.render_presets import preset

    renderer = BlenderRenderer(RenderSettings(preset=preset("draft"), device="cpu"))
    out = {}
    for garment in (False, True):
        spec = make_spec(garment)
        out[garment] = (spec, renderer.render(spec)[0])
    return out


def pixel_rays(cam: CameraSpec) -> np.ndarray:
    """World directions (H, W, 3) through pixel centres, scaled so camera z = 1."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    pix = np.stack([u, v, np.ones_like(u)], axis=-1)
    d_cam = pix @ np.linalg.inv(cam.K).T
    return d_cam @ cam.cam2world[:3, :3].T


def test_wall_depth_is_planar_z_at_known_distance(rendered):
    spec, view = rendered[False]
    rays = pixel_rays(spec.cameras[0])
    t = (WALL_Y - EYE[1]) / rays[..., 1]
    hit = EYE + t[..., None] * rays
    on_wall = (np.abs(hit[..., 0]) < ROOM[0] / 2 - 0.02) & (hit[..., 2] > 0.02) \
        & (hit[..., 2] < ROOM[2] - 0.02) & (view.inst == 0)
    assert on_wall.sum() > 0.3 * W * H
    # Planar depth is the same 3.5 m on the whole wall (ray length would grow off-axis).
    np.testing.assert_allclose(view.depth[on_wall], WALL_Y - EYE[1], rtol=1e-4)
    assert (view.depth > 0).all(), "a closed room: every ray hits something"


def test_ids_are_exact_integers_and_masks_nest(rendered):
    for _spec, view in rendered.values():
        assert view.inst.dtype == np.uint16 and view.body.dtype == np.uint16
        assert set(np.unique(view.inst)) == {0, 1}
        assert set(np.unique(view.body)) == {0, 1}
        assert not ((view.body > 0) & (view.inst == 0)).any(), "body within instance"
    bare, dressed = rendered[False][1], rendered[True][1]
    np.testing.assert_array_equal(bare.body, bare.inst)
    assert dressed.body.sum() < dressed.inst.sum(), "the garment widens the instance mask"
    # Hidden garment: the body pass sees the hips through it, as without the garment.
    np.testing.assert_array_equal(dressed.body, bare.body)


def test_densepose_values_on_body_and_zero_elsewhere(rendered):
    for _, view in rendered.values():
        on = view.body > 0
        tpl, part = view.dp[..., :3], view.dp[..., 5]
        assert on.sum() > 50
        assert tpl[on].min() >= 0.0 and tpl[on].max() <= 1.0
        assert (view.dp[~on] == 0).all()
        assert np.all(part[on] == np.rint(part[on])) and part[on].min() >= 1 and part[on].max() <= 24
        assert len(np.unique(part[on])) >= 6


def test_unprojected_pixels_lie_on_the_body_with_its_template_coordinates(rendered):
    spec, view = rendered[False]
    cam, part = spec.cameras[0], spec.persons[0].meshes[0]
    on = view.inst == 1
    pts = EYE + view.depth[on][:, None] * pixel_rays(cam)[on]
    mesh = trimesh.Trimesh(part.vertices.astype(float), part.faces, process=False)
    closest, dist, tri = trimesh.proximity.closest_point(mesh, pts)
    assert np.percentile(dist, 99) < 1e-3 and dist.max() < 5e-3
    bary = trimesh.triangles.points_to_barycentric(mesh.triangles[tri], closest)
    expected = np.einsum("nk,nkc->nc", bary, part.template[part.faces[tri]])
    got = view.dp[on][:, :3]
    good = dist < 1e-3
    assert np.percentile(np.abs(got - expected)[good], 99) < 2e-3
    np.testing.assert_array_equal(view.dp[on][:, 5][good], part.part[tri][good])


def test_a_known_point_projects_onto_its_rendered_pixel(rendered):
    spec, view = rendered[False]
    cam, verts = spec.cameras[0], spec.persons[0].meshes[0].vertices.astype(float)
    top = verts[np.argmax(verts[:, 2])]
    uv, z = cam.project(top[None])
    u, v = uv[0]
    column = view.inst[:, int(np.rint(u))]
    first_row = np.argmax(column > 0)
    assert abs(first_row - v) <= 1.0, (first_row, v)
    # The front-torso point nearest the camera faces it: its pixel shows it at its own depth.
    body = spec.persons[0].meshes[0]
    torso = np.unique(body.faces[body.part == 2])
    uv, z = cam.project(verts[torso])
    u, v = np.rint(uv[np.argmin(z)]).astype(int)
    assert view.inst[v, u] == 1 and view.dp[v, u, 5] == 2
    assert abs(view.depth[v, u] - z.min()) < 0.01
