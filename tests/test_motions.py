"""Standing poses from the recipe's motion sources: AMASS clips (files in AMASS layout the tests
write themselves: AMASS may not be redistributed), the parametric prior, the library."""

from __future__ import annotations

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import motions
from datagen.people.placement import place_persons
from datagen.people.pose_stats import canonical_joints, nearest_neighbour_mpjpe
from datagen.people.poses import JOINT_LIMITS, library_motion, library_pose
from datagen.people.prior import (
    balanced,
    balanced_in_stride,
    centre_of_mass,
    holds_up,
    lean_to_balance,
    prior_pose,
    sample_prior_angles,
    support_polygon,
)
from datagen.recipe import RecipeError, recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)


def _write_smplh(path, frames=90, fps=120.0, heading=0.7):
    """A walking cycle as an AMASS SMPL-H file: the library's walk, its root turned to some
    capture-volume heading."""
    from scipy.spatial.transform import Rotation

    walk = library_motion("walking", np.random.default_rng(3), frames=frames, fps=fps)
    root = (Rotation.from_rotvec([0.0, 0.0, heading]) * Rotation.from_rotvec(walk.root_orient))
    poses = np.zeros((frames, 156))
    poses[:, :3] = root.as_rotvec()
    poses[:, 3:66] = walk.body.reshape(frames, 63)
    np.savez(path, poses=poses, trans=np.zeros((frames, 3)), betas=np.zeros(16),
             gender=np.array("neutral"), mocap_framerate=np.array(fps))


def _write_smplx(path, frames=40, fps=60.0):
    walk = library_motion("walking", np.random.default_rng(5), frames=frames, fps=fps)
    np.savez(path, root_orient=walk.root_orient, pose_body=walk.body.reshape(frames, 63),
             trans=np.zeros((frames, 3)), mocap_frame_rate=np.array(fps))


def _amass_dir(tmp_path):
    folder = tmp_path / "amass" / "CMU" / "01"
    folder.mkdir(parents=True)
    _write_smplh(folder / "01_01_poses.npz")
    _write_smplx(folder / "01_02_stageii.npz")
    return tmp_path / "amass"


def _poser():
    body = body_model()
    return motions.BodyPoser(body, {k: 0.5 for k in body.phenotype_labels})


def test_amass_clips_from_a_recipe_pose_standing_people(tmp_path):
    folder = _amass_dir(tmp_path)
    # No pairs: a partner whose AMASS draws all topple (these synthetic clips often do) falls
    # back to the library's standing family, as documented; this test is about the clips.
    recipe = recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "pair_prob": 0.0, "touch_pair_prob": 0.0,
        "motion": {"library": 0.0, "prior": 0.0,
                   "amass": {"path": str(folder), "fps": 30.0, "stride": 2}}}})
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    persons = place_persons(recipe, room, Seeds(4).child("persons"), body_model(), count=3)
    assert len(persons) == 3
    for p in persons:
        name, frame = p.pose_source.split("#")
        assert name in ("amass:01_01_poses.npz", "amass:01_02_stageii.npz")
        assert int(frame) % 2 == 0 or name.endswith("stageii.npz")
        assert p.activity in ("standing", "leaning")  # on free floor, at furniture, on a wall
    # Two people get different frames or clips: the draws come from each person's own stream.
    assert len({p.pose_source for p in persons}) >= 2


def test_amass_frames_face_forward_and_resample():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "clip.npz"
        _write_smplh(path, frames=120, fps=120.0, heading=2.0)
        clip = motions._clip(path)
        idx = motions.clip_frames(clip, fps=30.0, stride=3)
        assert idx[0] == 0 and np.all(np.diff(idx) == 12)  # 120 -> 30 fps, every 3rd
        frame = motions.facing_forward(clip.frame(int(idx[1])))
    joints, _ = _poser()(frame)
    hips = joints[11] - joints[12]  # left - right hip: +X when facing -Y
    assert hips[0] > 0.1 and abs(hips[1]) < 0.05


def test_amass_path_errors_name_the_key(tmp_path):
    with pytest.raises(RecipeError, match=r"persons\.motion\.amass\.path.*no \.npz"):
        recipe_from_dict({"persons": {"motion": {"amass": {"path": str(tmp_path)}}}})
    with pytest.raises(RecipeError, match=r"persons\.motion\.amass\.path.*neither"):
        recipe_from_dict({"persons": {"motion": {"amass": {"path": str(tmp_path / "nope")}}}})
    with pytest.raises(RecipeError, match=r"persons\.motion: give at least one"):
        recipe_from_dict({"persons": {"motion": {"library": 0.0, "prior": 0.0}}})
    with pytest.raises(RecipeError, match=r"persons\.motion\.amass: unknown key|bogus"):
        recipe_from_dict({"persons": {"motion": {"amass": {"path": str(tmp_path), "bogus": 1}}}})


def test_prior_angles_stay_within_joint_limits():
    rng = np.random.default_rng(0)
    for _ in range(200):
        angles, _ = sample_prior_angles(rng)
        for joint, xyz in angles.items():
            key = joint.split("_", 1)[1] if joint.startswith(("left_", "right_")) else joint
            lim = JOINT_LIMITS.get(key, ((-15.0, 15.0),) * 3)
            lo = np.array([a for a, _ in lim])
            hi = np.array([b for _, b in lim])
            if joint.startswith("right_"):
                lo, hi = np.where([1, 0, 0], lo, -hi), np.where([1, 0, 0], hi, -lo)
            assert np.all(xyz >= lo - 1e-9) and np.all(xyz <= hi + 1e-9), (joint, xyz)


def test_prior_poses_balance_after_levelling_and_leaning():
    poser = _poser()
    faces = poser.body.faces
    rng = np.random.default_rng(1)
    ok = raw_ok = 0
    for _ in range(40):
        motion = prior_pose(rng)
        joints, verts = poser(motion)
        raw_ok += balanced(joints, verts, faces)
        leaned, good = lean_to_balance(motion, poser, faces)
        if good:
            ok += 1
            j, v = poser(leaned)
            # Standing, both feet on the floor; a walker may lift one, its mass over the other;
            # a floor sitter on its buttocks.
            assert holds_up(leaned, j, v, faces)
            if leaned.meta["activity"] == "walking":
                assert balanced_in_stride(j, v, faces)
            elif leaned.meta["activity"] != "floor_sitting":
                assert balanced(j, v, faces)
    # The correction is what makes the draws stand, over twice as many as drawn (lunges, deep
    # bends and kneeling topple more): 17 of 40 against 7 (22 before standing people's levelling
    # stopped at prior.STANDING_MAX_KNEE_DEG: those that level only in a half squat topple).
    assert ok >= 16 and ok >= 2 * raw_ok


def test_the_weight_rests_where_the_pose_puts_it_over_the_feet():
    """The same pose leaned with the weight forward on the balls of the feet stands with its
    mass centre further ahead (-Y) than with the weight back on the heels; both stand."""
    poser = _poser()
    faces = poser.body.faces
    rng = np.random.default_rng(4)
    for _ in range(20):  # the first standing draw that stands both ways
        motion = prior_pose(rng, activity="standing")
        ys = []
        for ahead in (-0.03, 0.04):
            motion.meta["weight_ahead_m"] = ahead
            leaned, ok = lean_to_balance(motion, poser, faces)
            if not ok:
                break
            joints, verts = poser(leaned)
            ys.append(centre_of_mass(verts, faces)[1] - support_polygon(joints)[:, 1].mean())
        if len(ys) == 2:
            break
    assert len(ys) == 2
    assert ys[1] < ys[0] - 0.04


def test_balance_rejects_a_toppling_pose():
    poser = _poser()
    motion = library_pose("standing", np.random.default_rng(0))
    j, v = poser(motion)
    assert balanced(j, v, poser.body.faces)
    from scipy.spatial.transform import Rotation

    tipped = motions.Motion((Rotation.from_rotvec([0.5, 0.0, 0.0])
                             * Rotation.from_rotvec(motion.root_orient[0])).as_rotvec()[None],
                            motion.body, motion.trans, motion.fps)
    j, v = poser(tipped)
    assert not balanced(j, v, poser.body.faces)


def test_prior_is_more_varied_than_the_standing_family():
    poser = _poser()
    rng = np.random.default_rng(2)
    prior, library, activities = [], [], set()
    while len(prior) < 30:
        motion = motions.prior_motion(rng, poser)
        if motion is not None:
            prior.append(canonical_joints(poser(motion)[0], 1.7))
            activities.add(motion.meta["activity"])
    for _ in range(30):
        library.append(canonical_joints(poser(library_pose("standing", rng))[0], 1.7))
    # The prior's people do several things (walking, bending...), and their poses are more
    # varied than the library's one standing family with its jitter, though calm ones mostly.
    assert len(activities) >= 4
    assert np.median(nearest_neighbour_mpjpe(np.stack(prior))) > \
        np.median(nearest_neighbour_mpjpe(np.stack(library)))


def test_canonical_joints_ignore_position_heading_and_size():
    joints = np.random.default_rng(0).normal(size=(23, 3))
    c, s = np.cos(1.1), np.sin(1.1)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    moved = (joints @ rot.T) * 0.6 + np.array([3.0, -2.0, 0.5])
    np.testing.assert_allclose(canonical_joints(moved, 1.02), canonical_joints(joints, 1.7),
                               atol=1e-9)
    assert nearest_neighbour_mpjpe(np.stack([joints, joints + 0.1, joints + 1.0]))[2] == \
        pytest.approx(0.9 * np.sqrt(3))
