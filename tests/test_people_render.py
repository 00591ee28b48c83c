"""Dressed people through Blender: body mask inside the instance mask, smaller where clothes
or hair cover the body; keypoint visibility from the rendered depth."""

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import garments as gm
from datagen.people.keypoints import keypoint_visibility
from datagen.people.person import build_local_person, look_of, sample_look
from datagen.people.poses import library_pose
from datagen.recipe import PersonsRecipe
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import CameraSpec, Material, SceneSpec, intrinsics, look_at_cam2world

pytestmark = pytest.mark.blender
W, H = 64, 48
MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.2, 0.6)


def _scene(outfit, hair, xs=(0.0,)):
    body = body_model()
    persons = []
    for pid, x in enumerate(xs, start=1):
        seeds = Seeds(5).child("person", pid)
        look = look_of(seeds, sample_look(seeds, body, PersonsRecipe()).phenotype, outfit, hair)
        local = build_local_person(body, look, library_pose("standing", seeds.rng("pose")))
        persons.append(local.placed(pid, (x, 0.6), -np.pi / 2))  # facing the camera (-Y)
    eye = np.array([0.0, -1.6, 1.0])
    cam = CameraSpec("v00", W, H, intrinsics(W, H, 65.0),
                     look_at_cam2world(eye, np.array([0.0, 0.6, 0.9])))
    room = box_room((5.0, 5.0, 2.7), MAT, MAT, MAT, 150.0, (1.0, 1.0, 1.0))
    return SceneSpec(index=0, seed=0, room=room, persons=persons, cameras=[cam])


def _render(spec):
    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    return BlenderRenderer(RenderSettings(rgb=False)).render(spec)[0]


@pytest.mark.parametrize("outfit,hair,looser", [
    (gm.Outfit("jacket", "skirt", False, True), "long", True),
    (gm.Outfit(None, None, True, False), "bun", True),
    (gm.Outfit(None, None, False, False), "bald", False),
])
def test_body_mask_inside_instance_mask_and_smaller_when_covered(outfit, hair, looser):
    view = _render(_scene(outfit, hair))
    inst, body = view.inst == 1, view.body == 1
    assert inst.sum() > 150
    assert not (body & ~inst).any(), "body mask must lie inside the instance mask"
    if looser:
        # The body pass renders the body with all garments and hair hidden: its silhouette is
        # smaller by the clothes' thickness, the skirt's flare and the hair.
        assert body.sum() < 0.95 * inst.sum(), "clothes and hair extend the person"
    else:
        assert body.sum() >= 0.99 * inst.sum()  # nothing but the body
    parts = view.dp[..., 5]
    assert ((parts > 0) == body).all(), "DensePose only on visible bare body"


def test_keypoint_visibility_from_rendered_depth():
    spec = _scene(gm.Outfit("tshirt", "trousers", False, True), "short", xs=(0.0, 0.9))
    view = _render(spec)
    cam = spec.cameras[0]
    _, vis = keypoint_visibility(cam, spec.persons[0].joints3d, view.depth)
    names = body_model().joint_names
    front = [names.index(n) for n in ("nose", "left_shoulder", "right_shoulder", "left_hip")]
    assert (vis[front] == 2).all(), vis
    # Hide person 1 behind a wall right in front of the camera: everything occluded.
    wall = np.full_like(view.depth, 0.5)
    _, vis = keypoint_visibility(cam, spec.persons[0].joints3d, wall)
    assert set(vis.tolist()) <= {0, 1} and (vis == 1).sum() >= 15
