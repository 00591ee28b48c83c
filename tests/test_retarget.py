"""Retargeting SMPL-family rotations onto Anny: answers known without any SMPL model file."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from datagen.humans import body_model
from datagen.people import skeleton as sk
from datagen.people.retarget import Motion, anny_world_rotations, upright_root


@pytest.fixture(scope="module")
def posed():
    body = body_model()
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})

    def run(root=None, **joint_rotvecs):
        m = Motion(root_orient=(upright_root(0.0) if root is None else root)[None],
                   body=np.zeros((1, 21, 3)), trans=np.zeros((1, 3)), fps=30.0)
        for name, rv in joint_rotvecs.items():
            m.body[0, sk.BODY_JOINTS.index(name) - 1] = rv
        rot = anny_world_rotations(m, body.bone_labels, body.bone_parents, rest.bone_poses)
        out = body.pose(rest, rot)
        heads = {b: out.bone_poses[0, i, :3, 3] for i, b in enumerate(body.bone_labels)}
        return heads, out
    return run


def _unit(v):
    return v / np.linalg.norm(v)


def test_zero_pose_is_a_t_pose_with_horizontal_arms(posed):
    heads, _out = posed()
    for side, sign in (("L", 1.0), ("R", -1.0)):
        upper = _unit(heads[f"lowerarm01.{side}"] - heads[f"upperarm01.{side}"])
        fore = _unit(heads[f"wrist.{side}"] - heads[f"lowerarm01.{side}"])
        for d in (upper, fore):
            assert abs(d[2]) < 0.03 and d[0] * sign > 0.99, f"{side} arm not horizontal: {d}"
        leg = _unit(heads[f"foot.{side}"] - heads[f"upperleg01.{side}"])
        assert leg[2] < -0.99
    # Anny's own rest is an A-pose: the retargeting really moved the arms up.
    body = body_model()
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})
    i, j = body.bone_labels.index("upperarm01.L"), body.bone_labels.index("wrist.L")
    assert _unit(rest.bone_poses[j, :3, 3] - rest.bone_poses[i, :3, 3])[2] < -0.5


@pytest.mark.parametrize("side,sign", [("left", -1.0), ("right", 1.0)])
def test_ninety_degree_elbow_flexion_puts_the_forearm_at_ninety_degrees(posed, side, sign):
    heads, _ = posed(**{f"{side}_elbow": np.array([0.0, sign * np.pi / 2, 0.0])})
    s = side[0].upper()
    upper = _unit(heads[f"lowerarm01.{s}"] - heads[f"upperarm01.{s}"])
    fore = _unit(heads[f"wrist.{s}"] - heads[f"lowerarm01.{s}"])
    angle = np.degrees(np.arccos(np.clip(upper @ fore, -1, 1)))
    assert abs(angle - 90.0) < 3.0
    assert fore[1] < -0.97, "flexes forward (Anny faces -Y)"


def test_hip_flexion_and_knee_flexion(posed):
    heads, _ = posed(left_hip=np.array([-np.pi / 2, 0, 0]), left_knee=np.array([np.pi / 2, 0, 0]))
    thigh = _unit(heads["lowerleg01.L"] - heads["upperleg01.L"])
    shin = _unit(heads["foot.L"] - heads["lowerleg01.L"])
    assert thigh[1] < -0.97, "thigh forward"
    assert shin[2] < -0.97, "shin down"


@pytest.mark.parametrize("yaw", [0.7, -2.0])
def test_root_yaw_turns_the_whole_body(posed, yaw):
    _, straight = posed(left_elbow=np.array([0, -1.0, 0]), right_hip=np.array([-0.5, 0, 0]))
    _, turned = posed(root=upright_root(yaw), left_elbow=np.array([0, -1.0, 0]),
                      right_hip=np.array([-0.5, 0, 0]))
    rz = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
    pivot = straight.bone_poses[0, 0, :3, 3]
    expect = (straight.vertices[0] - pivot) @ rz.T + pivot
    np.testing.assert_allclose(turned.vertices[0], expect, atol=1e-6)
    np.testing.assert_allclose(turned.joints[0], (straight.joints[0] - pivot) @ rz.T + pivot,
                               atol=1e-6)


def test_lying_root_puts_the_body_horizontal(posed):
    _, lying = posed(root=np.zeros(3))  # SMPL canonical in a Z-up world: on its back
    v = lying.vertices[0]
    extent = v.max(axis=0) - v.min(axis=0)
    assert extent[1] > 1.4 and extent[2] < 0.45


def test_hand_rotations_move_the_fingers():
    body = body_model()
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})
    m = Motion(root_orient=upright_root(0.0)[None], body=np.zeros((1, 21, 3)),
               trans=np.zeros((1, 3)), fps=30.0, hands=np.zeros((1, 30, 3)))
    flat = body.pose(rest, anny_world_rotations(m, body.bone_labels, body.bone_parents,
                                                rest.bone_poses))
    m.hands[0, sk.HAND_JOINTS.index("left_index1") - 0] = [0.0, 0.0, -1.2]
    bent = body.pose(rest, anny_world_rotations(m, body.bone_labels, body.bone_parents,
                                                rest.bone_poses))
    tip = body.bone_labels.index("finger2-3.L")
    other = body.bone_labels.index("finger3-3.L")
    moved = np.linalg.norm(bent.bone_poses[0, tip, :3, 3] - flat.bone_poses[0, tip, :3, 3])
    assert moved > 0.02
    np.testing.assert_allclose(bent.bone_poses[0, other], flat.bone_poses[0, other], atol=1e-9)


@pytest.mark.parametrize("part,value", [("body", 1e300), ("body", np.nan), ("root_orient", 1e300),
                                        ("hands", np.inf)])
def test_absurd_rotations_are_refused_not_turned_into_nan(part, value):
    body = body_model()
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})
    m = Motion(root_orient=upright_root(0.0)[None], body=np.zeros((1, 21, 3)), trans=np.zeros((1, 3)),
               fps=30.0, hands=np.zeros((1, 30, 3)), source="clip.npz")
    getattr(m, part)[0, ..., 0] = value
    with np.errstate(all="raise"), pytest.raises(ValueError, match=f"clip.npz: {part} has a joint angle"):
        anny_world_rotations(m, body.bone_labels, body.bone_parents, rest.bone_poses)
