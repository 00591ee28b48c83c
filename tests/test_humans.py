"""The fast posing paths against Anny's own: the float64 sparse skinning of ``BodyModel.pose``,
the joints-only ``BodyModel.pose_joints`` / ``BodyPoser.joints``."""

import numpy as np
import pytest
import torch

from datagen.humans import body_model
from datagen.people.motions import BodyPoser
from datagen.people.prior import prior_pose
from datagen.people.retarget import anny_world_rotations


@pytest.fixture(scope="module")
def posing():
    """A random phenotype with an expression, two prior poses with fingers, a root offset."""
    body = body_model()
    rng = np.random.default_rng(3)
    rest = body.with_expression(
        body.rest({k: float(rng.uniform(0.2, 0.8)) for k in body.phenotype_labels}),
        {"jawOpen": 0.6})
    motions = [prior_pose(rng) for _ in range(2)]
    for m in motions:
        m.hands = rng.normal(scale=0.3, size=(1, 30, 3))
    rotations = np.concatenate([anny_world_rotations(m, body.bone_labels, body.bone_parents,
                                                     rest.bone_poses) for m in motions])
    return body, rest, motions, rotations, rng.normal(scale=0.1, size=(2, 3))


def _anny_pose(body, rest, world_rotations, root_offset):
    """Anny's own torch world-orient kinematics and dense skinning, as posing once did."""
    rest_poses = torch.as_tensor(np.array(rest.bone_poses))[None]  # a copy: cached rests are read-only
    delta = torch.zeros((len(world_rotations), len(body.bone_labels), 4, 4), dtype=torch.float64)
    delta[..., :3, :3] = torch.as_tensor(world_rotations) @ rest_poses[..., :3, :3]
    delta[..., 3, 3] = 1.0
    delta[:, 0, :3, 3] = rest_poses[:, 0, :3, 3] + torch.as_tensor(root_offset)
    with torch.no_grad():
        transforms, poses = body.model.get_bone_transforms(
            delta, rest.torch_rest["rest_bone_poses"], pose_parameterization="world-orient")
        verts = body.model.get_skinned_vertices(
            rest.torch_rest["rest_vertices"].expand(len(world_rotations), -1, -1), transforms)
        joints = body.keypoints({"vertices": verts})
    return verts.numpy(), joints.numpy(), poses.numpy()


def test_pose_equals_annys_skinning(posing):
    body, rest, _, rotations, offset = posing
    verts, joints, poses = _anny_pose(body, rest, rotations, offset)
    out = body.pose(rest, rotations, offset)
    assert out.vertices.shape == verts.shape and out.joints.shape == (2, 23, 3)
    assert np.abs(out.vertices - verts).max() < 1e-9
    assert np.abs(out.joints - joints).max() < 1e-9
    assert np.abs(out.bone_poses - poses).max() < 1e-9
    # Not a pose that leaves the body at rest: the check above compares real motion.
    assert np.abs(verts - rest.vertices).max() > 0.05


def test_joints_only_path_equals_the_full_one(posing):
    body, rest, motions, rotations, offset = posing
    full = body.pose(rest, rotations, offset).joints
    assert np.abs(body.pose_joints(rest, rotations, offset) - full).max() < 1e-6
    poser = BodyPoser(body, rest.phenotype)
    joints, _ = poser(motions[1])
    assert np.abs(poser.joints(motions[1]) - joints).max() < 1e-6
