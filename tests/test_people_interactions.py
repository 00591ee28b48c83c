"""People touching people: a hand on a shoulder, holding hands; conversation partners face
each other. A contact is a touch (< 1 cm) with nothing deeper than 1 cm inside the other."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people.placement import place_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)


def _touching_pair(kind: str, seeds=range(6)):
    """The first seeded pair whose partner touched; the attempt fails on some seeds (the IK
    misses, or the touch would go deeper than 1 cm), never on all."""
    for seed in seeds:
        a, b = _pair(kind, seed)
        if b.contacts:
            return a, b
    raise AssertionError(f"no {kind} contact in seeds {list(seeds)}")


def _pair(kind: str, seed: int):
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    recipe = recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 1.0,
        "pair_kinds": {kind: 1.0}, "motion": {"library": 1.0, "prior": 0.0},
        "pose_families": {"standing": 1.0}}})
    return place_persons(recipe, room, Seeds(seed).child("persons"), body_model(), count=2)


# Seeds from which a touch comes soon (measured); fewer tries keep the test short.
@pytest.mark.parametrize("kind, part, first", [
    ("hand_on_shoulder", "shoulder", 6),
    ("holding_hands", "_hand", 5)])
def test_a_touch_is_a_mesh_level_contact_without_interpenetration(kind, part, first):
    a, b = _touching_pair(kind, range(first, first + 4))
    assert b.contacts and b.contacts[0]["with"] == a.id and b.contacts[0]["kind"] == kind
    assert a.contacts[0]["with"] == b.id and a.contacts[0]["part"].endswith(part)
    side = b.contacts[0]["part"].split("_")[0]
    # The touch, measured on the raw vertices: some hand vertex of b within 1 cm of a vertex of
    # a, and (along the nearest surface's normal) nothing of either more than 1 cm inside.
    hand = ia.hand_vertices(b, side)
    everything_a = np.concatenate([m.vertices for m in a.meshes]).astype(float)
    assert cKDTree(everything_a).query(hand)[0].min() <= ia.CONTACT_M
    gap, deepest = ia.contact(b, a, side)
    assert gap <= ia.CONTACT_M and deepest <= ia.MAX_DEPTH_M
    if kind == "hand_on_shoulder":  # on the shoulder: not the neck or the head
        palm = ia.palm_centre(b.joints3d, side)
        near = min((5, 6), key=lambda j: np.linalg.norm(a.joints3d[j] - palm))
        # Below the ear on that side, however the head tilts (COCO: ears 3, 4; shoulders 5, 6).
        assert np.linalg.norm(palm - a.joints3d[near]) < 0.15
        assert palm[2] < a.joints3d[near - 2, 2]
    # Everything else keeps apart: beyond the touching hand and arm, the two stay > 2 cm apart.
    body_b = np.asarray(b.meshes[0].vertices, float)
    wrist = b.joints3d[ia.WRIST[side]]
    far = body_b[np.linalg.norm(body_b - wrist, axis=1) > 0.45]
    assert cKDTree(everything_a).query(far)[0].min() > 0.02


def test_conversation_partners_face_each_other():
    a, b = _pair("conversation", 2)
    d = np.asarray(a.position) - np.asarray(b.position)
    assert 0.75 <= np.linalg.norm(d) <= 1.35
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw)])
    assert facing_b @ (d / np.linalg.norm(d)) > 0.6  # b faces a ...
    assert np.array([np.cos(a.yaw), np.sin(a.yaw)]) @ facing_b < -0.5  # ... and a faces b
    assert not a.contacts and not b.contacts


def test_the_arms_rigid_chain_jacobian_matches_the_posed_palm_and_reach_gets_there():
    """``interactions.reach`` steps with the arm's rigid-chain Jacobian: within 20 % of the
    posed body's own finite differences (the keypoints blend bones), and a reachable target
    (a point the arm's palm was posed at) is reached to 2 mm from another pose."""
    from scipy.spatial.transform import Rotation

    from datagen.people import motions
    from datagen.people import skeleton as sk
    from datagen.people.poses import library_pose
    from datagen.people.retarget import Motion, smpl_world_rotations

    body = body_model()
    poser = motions.BodyPoser(body, {k: 0.5 for k in body.phenotype_labels})
    motion = library_pose("sitting", np.random.default_rng(3))
    side = "left"
    shoulder = sk.BODY_JOINTS.index("left_shoulder") - 1
    elbow_z = Rotation.from_rotvec(motion.body[0, shoulder + 2]).as_euler("xyz", degrees=True)

    def palm(x):
        b = motion.body.copy()
        b[0, shoulder] = Rotation.from_euler("xyz", x[:3], degrees=True).as_rotvec()
        b[0, shoulder + 2] = Rotation.from_euler(
            "xyz", [elbow_z[0], x[3], elbow_z[2]], degrees=True).as_rotvec()
        m = Motion(motion.root_orient, b, motion.trans, motion.fps, motion.hands, motion.source,
                   motion.meta)
        return poser.joints(m), m

    x = np.r_[Rotation.from_rotvec(motion.body[0, shoulder]).as_euler("xyz", degrees=True),
              elbow_z[1]]
    numeric = np.stack([(ia.palm_centre(palm(x + 0.01 * e)[0], side)
                         - ia.palm_centre(palm(x - 0.01 * e)[0], side)) / 0.02
                        for e in np.eye(4)], axis=1)
    collar = smpl_world_rotations(motion)[0, sk.ALL_PARENTS[shoulder + 1]]
    chain = ia._arm_jacobian(palm(x)[0], side, collar, x[:3], elbow_z[2])
    assert np.linalg.norm(chain - numeric) < 0.2 * np.linalg.norm(numeric)
    joints = palm(x + np.array([-10.0, 8.0, 6.0, -15.0]))[0]
    target = ia.palm_centre(joints, side)
    pose = motions.PoseWithJoints(poser, poser.joints)
    _, miss = ia.reach(motion, side, target, pose, np.zeros(3), max_evals=30)
    assert miss < 0.002
