import numpy as np
import pytest
from scipy.spatial import cKDTree

from datagen.cameras import keypoints_in_frame
from datagen.humans import PART_NAMES, TEMPLATE_BOX, body_model
from datagen.recipe import recipe_from_dict
from datagen.scene import build_scene, scene_seed
from datagen.spec import intrinsics, look_at_cam2world

RECIPE = recipe_from_dict({"name": "t", "seed": 7, "scenes": 20,
                           "persons": {"count": [2, 4]}, "cameras": {"views": 4}})


def test_same_seed_same_scene_and_different_index_differs():
    a, b = build_scene(RECIPE, 3), build_scene(RECIPE, 3)
    assert a.to_json() == b.to_json()
    for pa, pb in zip(a.persons, b.persons):
        np.testing.assert_array_equal(pa.meshes[0].vertices, pb.meshes[0].vertices)
    assert build_scene(RECIPE, 4).to_json() != a.to_json()
    assert scene_seed(7, 3) == a.seed != scene_seed(8, 3)


@pytest.mark.parametrize("index", range(4))
def test_people_stand_in_the_room_apart_and_cameras_see_them(index):
    spec = build_scene(RECIPE, index)
    half = np.array(spec.room.meta["size"][:2]) / 2
    assert 2 <= len(spec.persons) <= 4
    for p in spec.persons:
        v = np.concatenate([m.vertices for m in p.meshes])
        lowest = v[:, 2].min()
        assert (lowest >= -1e-4) and (p.seat is not None or lowest < 1e-4), "feet on the floor"
        assert spec.room.contains(v[:, :2]).all(), "inside the walls"
        assert p.joints3d.shape == (23, 3)
        assert p.meshes[0].role == "body" and p.pose["family"] and p.clothing is not None
    for i, p in enumerate(spec.persons):
        for q in spec.persons[i + 1:]:
            if any(c["with"] == q.id for c in p.contacts):
                continue  # a declared touch (tests/test_people_interactions.py checks those)
            vq = np.concatenate([m.vertices for m in q.meshes])
            gap, _ = cKDTree(vq).query(np.concatenate([m.vertices for m in p.meshes]))
            assert gap.min() >= 0.02, "people keep apart at mesh level"
    for cam in spec.cameras:
        eye = cam.cam2world[:3, 3]
        assert (np.abs(eye[:2]) < half).all() and 0 < eye[2] < spec.room.height
        R = cam.cam2world[:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        assert np.isclose(np.linalg.det(R), 1.0)
        kind, _, pid = cam.aim.partition(":")
        if kind in ("face", "hand", "torso"):
            # A close view frames a part of one person, not the whole body.
            target = next(p for p in spec.persons if str(p.id) == pid)
            part = {"face": [0, 1, 2], "hand": [9, 10], "torso": [5, 6, 11, 12]}[kind]
            seen = keypoints_in_frame(cam, target.joints3d)[part]
            assert seen.any() if kind == "hand" else seen.mean() >= 0.5, cam.aim
        else:
            assert max(keypoints_in_frame(cam, p.joints3d).mean() for p in spec.persons) >= 0.6


def test_look_at_and_intrinsics_follow_opencv():
    c2w = look_at_cam2world(np.array([0.0, -2.0, 1.0]), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(c2w[:3, 2], [0, 1, 0], atol=1e-12)  # z forward
    np.testing.assert_allclose(c2w[:3, 1], [0, 0, -1], atol=1e-12)  # y down
    K = intrinsics(64, 48, 90.0)
    assert K[0, 2] == 31.5 and K[1, 2] == 23.5 and np.isclose(K[0, 0], 32.0)


def test_densepose_attributes_are_fixed_per_vertex():
    body = body_model()
    assert body.template.shape == (13718, 3)
    assert body.template.min() >= 0 and body.template.max() <= 1
    assert len(PART_NAMES) == 25
    parts = body.face_part
    assert parts.min() >= 1 and parts.max() <= 24 and len(np.unique(parts)) == 24
    lo, hi = np.array(TEMPLATE_BOX["min"]), np.array(TEMPLATE_BOX["max"])
    # The left hand (part 4) lies on the body's left (+x), the head's left half is part 24.
    centres = (body.template_rest[body.faces].mean(axis=1) - lo) / (hi - lo)
    assert centres[parts == 4, 0].mean() > 0.5 > centres[parts == 3, 0].mean()
    assert centres[parts == 24, 0].min() >= 0.5 - 1e-6
