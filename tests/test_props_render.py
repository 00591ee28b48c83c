"""A held box through Blender: its pixels have its own depth and belong to no person (instance
0, as COCO person masks leave held things out), and the body behind it is out of the body mask
and DensePose."""

import numpy as np
import pytest
import trimesh

from datagen.humans import body_model
from datagen.people import prior as pp
from datagen.people.person import build_local_person, sample_look
from datagen.recipe import PersonsRecipe
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import CameraSpec, Material, SceneSpec, intrinsics, look_at_cam2world

pytestmark = pytest.mark.blender
W, H = 64, 48
MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.2, 0.6)


def _box_holder():
    body = body_model()
    look = sample_look(Seeds(11).child("person", 1), body, PersonsRecipe(age_mix={"adult": 1.0}))
    for k in range(3000):
        motion = pp.prior_pose(np.random.default_rng(k), activity="standing")
        if motion.meta.get("arms") == "box":
            person = build_local_person(body, look, motion)
            if person.props:
                return person.placed(1, (0.0, 0.6), -np.pi / 2)  # facing the camera (-Y)
    pytest.fail("no box held in 3000 prior draws")


def test_a_held_box_has_its_own_depth_instance_zero_and_hides_the_body():
    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    person = _box_holder()
    box = next(m for m in person.meshes if m.name == "box")
    centre = 0.5 * (box.vertices.min(axis=0) + box.vertices.max(axis=0))
    eye = np.array([centre[0], -1.2, centre[2] + 0.2])
    cam = CameraSpec("v00", W, H, intrinsics(W, H, 60.0), look_at_cam2world(eye, centre))
    room = box_room((5.0, 5.0, 2.7), MAT, MAT, MAT, 150.0, (1.0, 1.0, 1.0))
    spec = SceneSpec(index=0, seed=0, room=room, persons=[person], cameras=[cam])
    view = BlenderRenderer(RenderSettings(rgb=False)).render(spec)[0]

    # Where a pixel's ray meets the box first (among the person's meshes), the render must say
    # so: the box's planar depth, instance 0, no body, no DensePose.
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    dirs = np.c_[u.ravel(), v.ravel(), np.ones(W * H)] @ np.linalg.inv(cam.K).T
    world = dirs @ cam.cam2world[:3, :3].T
    origins = np.broadcast_to(cam.cam2world[:3, 3], world.shape)

    def first_hit(meshes) -> np.ndarray:
        mesh = trimesh.util.concatenate([trimesh.Trimesh(m.vertices[:m.surface_vertex_count()],
                                                         m.faces, process=False) for m in meshes])
        t = np.full(W * H, np.inf)
        loc, ray, _ = mesh.ray.intersects_location(origins, world, multiple_hits=False)
        t[ray] = (loc - cam.cam2world[:3, 3]) @ cam.cam2world[:3, 2]
        return t.reshape(H, W)

    props = [m for m in person.meshes if m.role == "prop"]
    others = [m for m in person.meshes if m.role != "prop" and len(m.faces)]
    on_box = first_hit(props) < first_hit(others) - 0.01
    on_box &= np.isfinite(first_hit(props))
    assert on_box.sum() > 40, on_box.sum()
    assert (view.inst[on_box] == 0).all()
    assert (view.body[on_box] == 0).all()
    assert (view.dp[on_box][:, 5] == 0).all()
    assert np.allclose(view.depth[on_box], first_hit(props)[on_box], atol=0.02)
    assert (view.inst == 1).sum() > 100  # the holder is still there around it
