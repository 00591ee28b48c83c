"""Faces and hands: expressions move the face and nothing else, the DensePose attributes stay
the rest template's, finger poses stay within their joint limits and differ, most people have
one, the eyes sit inside the head, watches sit on the wrist, and each new draw has its own
stream."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial import Delaunay, cKDTree

from datagen.humans import body_model
from datagen.people import face as fc
from datagen.people import hands as hd
from datagen.people import skeleton as sk
from datagen.people.person import build_local_person, sample_look
from datagen.people.poses import library_pose
from datagen.people.regions import body_regions
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds


@pytest.fixture(scope="module")
def body():
    return body_model()


@pytest.fixture(scope="module")
def look(body):
    base = sample_look(Seeds(3).child("person", 1), body, PersonsRecipe())
    return dataclasses.replace(base, expression=fc.NEUTRAL, hands=None, watch=None)


@pytest.fixture(scope="module")
def standing():
    return library_pose("standing", np.random.default_rng(0))


def _body_part(person):
    return next(m for m in person.meshes if m.role == "body")


@pytest.mark.parametrize("name", ["smile", "talking", "surprised", "blink"])
def test_an_expression_moves_the_face_and_nothing_else(body, look, standing, name):
    expression = fc.sample_expression(np.random.default_rng(1), name)
    plain = _body_part(build_local_person(body, look, standing))
    moved = _body_part(build_local_person(
        body, dataclasses.replace(look, expression=expression), standing))
    head = body_regions(body).segment == "head"
    # The frame follows the lowest point of any mesh (hair strands may reach lower with the
    # face): apart from that one translation, nothing off the head moves.
    delta = moved.vertices - plain.vertices
    delta -= np.median(delta[~head], axis=0)
    shift = np.linalg.norm(delta, axis=1)
    assert shift[~head].max() < 1e-5
    assert shift[head].max() > 0.003, f"{name} hardly moves the face"
    # The DensePose attributes are the rest template's, whatever the face does.
    assert moved.template is plain.template is body.template
    assert np.array_equal(moved.part, plain.part) and np.array_equal(moved.uv, plain.uv)


def test_expression_weights_are_face_units_within_range():
    labels, _ = body_model().face_units
    for name in fc.EXPRESSIONS:
        for seed in range(5):
            weights = fc.sample_expression(np.random.default_rng(seed), name).weights
            assert set(weights) <= set(labels)
            assert all(0.0 <= w <= 1.0 for w in weights.values())
    with pytest.raises(ValueError, match="unknown face units"):
        body_model().with_expression(body_model().rest({}), {"grimace": 1.0})


def test_finger_poses_stay_within_joint_limits_and_differ():
    means = {}
    for name in hd.HAND_POSES:
        draws = [hd.pose_angles(name, np.random.default_rng(seed)) for seed in range(40)]
        for angles in draws:
            assert set(angles) == {f"{f}{k}" for f in (*hd.FINGERS, "thumb") for k in (1, 2, 3)}
            for joint, xyz in angles.items():
                key = f"thumb{joint[-1]}" if joint.startswith("thumb") else f"finger{joint[-1]}"
                lo, hi = np.array(hd.FINGER_LIMITS[key]).T
                assert (xyz >= lo).all() and (xyz <= hi).all(), (name, joint, xyz)
        means[name] = np.concatenate([np.mean([a[j] for a in draws], axis=0)
                                      for j in sorted(draws[0])])
    names = list(means)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert np.abs(means[a] - means[b]).max() > 20.0, f"{a} and {b} look alike"


def test_finger_poses_curl_the_fingers_in_the_posed_mesh(body, look, standing):
    regions = body_regions(body)
    tips = {}
    for name in ("open", "relaxed", "fist"):
        hands = hd.HandPose(name, name, name, hd.hands_axis_angle(name, name, None))
        person = build_local_person(body, dataclasses.replace(look, hands=hands), standing)
        verts = _body_part(person).vertices
        joints = dict(zip(body.joint_names, person.joints))
        hand = regions.is_("hand.L")
        tips[name] = np.linalg.norm(verts[hand] - joints["left_wrist"], axis=1).max()
        assert person.hand_pose == name
    assert tips["open"] > tips["relaxed"] > tips["fist"] + 0.03


def test_hand_pose_rotations_are_smpl_h_hand_joints():
    rng = np.random.default_rng(0)
    left = hd.hand_pose_rotations("holding", None, "left")
    right = hd.hand_pose_rotations("holding", None, "right")
    assert set(left) | set(right) == set(sk.HAND_JOINTS)
    for joint, rotvec in left.items():
        mirrored = right[joint.replace("left_", "right_")]
        assert np.allclose(mirrored, rotvec * [1.0, -1.0, -1.0])
    assert hd.sample_hand_pose(rng, "pointing").axis_angle.shape == (30, 3)
    with pytest.raises(ValueError, match="unknown hand pose"):
        hd.hand_pose_rotations("claw", None)


def test_most_people_have_a_finger_pose(body):
    looks = [sample_look(Seeds(11).child("person", pid), body, PersonsRecipe())
             for pid in range(1, 81)]
    posed = [lk.hands is not None and lk.hands.name != "" for lk in looks]
    assert np.mean(posed) >= 0.5
    assert len({lk.hands.name for lk in looks}) >= 5
    assert 0 < sum(lk.watch is not None for lk in looks) < 40


def test_the_eyes_sit_inside_the_head(body, look):
    expression = fc.sample_expression(np.random.default_rng(2), "surprised")
    person = build_local_person(body, dataclasses.replace(look, expression=expression),
                                library_pose("walking", np.random.default_rng(4)))
    part = _body_part(person)
    on_eye = part.eye[:, 2] > 0.5
    assert on_eye.sum() == 144  # Anny's two eyeballs
    # They are body: in the body mask, with DensePose head parts and template coordinates.
    assert part.role == "body"
    eye_faces = on_eye[part.faces].all(axis=1)
    assert eye_faces.sum() == 280 and set(np.unique(part.part[eye_faces])) == {23, 24}
    assert ((part.template[on_eye] > 0.0) & (part.template[on_eye] < 1.0)).all()
    head = (body_regions(body).segment == "head") & ~on_eye
    hull = Delaunay(part.vertices[head])
    assert (hull.find_simplex(part.vertices[on_eye]) >= 0).all()
    joints = dict(zip(body.joint_names, person.joints))
    for side in ("L", "R"):
        bone = body.bone_labels.index(f"eye.{side}")
        own = (body.vertex_bone_indices == bone).any(axis=1) & on_eye
        centre = part.vertices[own].mean(axis=0)
        keypoint = joints["left_eye" if side == "L" else "right_eye"]
        assert np.linalg.norm(centre - keypoint) < 0.025
    # The iris (eye coordinates near 0) faces forward, out of the face (-Y in Anny's frame).
    front = on_eye & (np.hypot(part.eye[:, 0], part.eye[:, 1]) < 0.3)
    assert front.sum() >= 8


def test_a_watch_sits_on_the_wrist_off_the_skin(body, look, standing):
    watch = hd.sample_watch(np.random.default_rng(0), "elder")
    for seed in range(1, 20):
        if watch is not None:
            break
        watch = hd.sample_watch(np.random.default_rng(seed), "elder")
    person = build_local_person(body, dataclasses.replace(look, watch=watch), standing)
    band, case = (m for m in person.meshes if m.name.startswith("watch"))
    assert band.role == case.role == "accessory"
    skin = _body_part(person).vertices
    gap, _ = cKDTree(skin).query(band.vertices)
    assert gap.min() > 0.0008
    side = "left" if watch.side == "L" else "right"
    wrist = dict(zip(body.joint_names, person.joints))[f"{side}_wrist"]
    assert np.linalg.norm(band.vertices - wrist, axis=1).max() < 0.08
    spec = person.placed(1, (0.0, 0.0), 0.0).to_json()
    assert "watch" in spec["accessories"]
    assert spec["expression"] == {"name": "neutral", "weights": {}}


def test_the_watch_draws_from_its_own_stream(body, monkeypatch):
    people = [Seeds(31).child("person", pid) for pid in range(1, 9)]
    before = [sample_look(s, body, PersonsRecipe()) for s in people]

    def extra(rng, *args):
        rng.random()
        return sampler(rng, *args)
    sampler = hd.sample_watch
    monkeypatch.setattr(hd, "sample_watch", extra)
    after = [sample_look(s, body, PersonsRecipe()) for s in people]
    for old, new in zip(before, after):
        assert dataclasses.replace(new, watch=None) == dataclasses.replace(old, watch=None)
