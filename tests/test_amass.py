"""AMASS .npz loading (SMPL-H and SMPL-X stage-ii layouts) and its error cases."""

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import skeleton as sk
from datagen.people.amass import AmassError, load_amass
from datagen.people.retarget import anny_world_rotations, upright_root

T = 5


def _smplh(tmp_path, name="clip_poses.npz", **over):
    poses = np.zeros((T, 156))
    poses[:, :3] = upright_root(0.3)
    poses[:, 3 + 3 * (sk.BODY_JOINTS.index("left_knee") - 1)] = np.linspace(0, 1.2, T)
    data = {"poses": poses, "trans": np.tile([0.1, 0.2, 0.9], (T, 1)), "betas": np.zeros(16),
                "gender": np.array("female"), "mocap_framerate": np.array(120.0)}
    data.update(over)
    data = {k: v for k, v in data.items() if v is not None}
    path = tmp_path / name
    np.savez(path, **data)
    return path


def _smplx(tmp_path, **over):
    src = np.load(_smplh(tmp_path, "src.npz"))
    p = src["poses"]
    data = {"root_orient": p[:, :3], "pose_body": p[:, 3:66], "pose_hand": p[:, 66:156],
                "pose_jaw": np.zeros((T, 3)), "trans": src["trans"], "betas": np.zeros(16),
                "gender": np.array("female"), "mocap_frame_rate": np.array(120.0)}
    data.update(over)
    data = {k: v for k, v in data.items() if v is not None}
    path = tmp_path / "clip_stageii.npz"
    np.savez(path, **data)
    return path


def test_smplh_and_smplx_layouts_give_the_same_motion(tmp_path):
    a, b = load_amass(_smplh(tmp_path)), load_amass(_smplx(tmp_path))
    assert a.frames == b.frames == T and a.fps == b.fps == 120.0
    assert a.meta["layout"] == "smplh" and b.meta["layout"] == "smplx"
    assert a.meta["gender"] == "female"
    for key in ("root_orient", "body", "hands", "trans"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert a.body.shape == (T, 21, 3) and a.hands.shape == (T, 30, 3)


def test_smplx_without_hands_loads(tmp_path):
    m = load_amass(_smplx(tmp_path, pose_hand=None))
    assert m.hands is None and m.frames == T


def test_amass_clip_retargets_frame_by_frame(tmp_path):
    body = body_model()
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})
    motion = load_amass(_smplh(tmp_path))
    rot = anny_world_rotations(motion, body.bone_labels, body.bone_parents, rest.bone_poses)
    out = body.pose(rest, rot)
    i, j, k = (body.bone_labels.index(b) for b in ("upperleg01.L", "lowerleg01.L", "foot.L"))
    h = out.bone_poses[:, :, :3, 3]
    cos = [np.dot(*(_u(h[t, j] - h[t, i]), _u(h[t, k] - h[t, j]))) for t in range(T)]
    angles = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    np.testing.assert_allclose(angles, np.degrees(np.linspace(0, 1.2, T)), atol=3.0)


def _u(v):
    return v / np.linalg.norm(v)


@pytest.mark.parametrize("over,key", [
    ({"trans": None}, "trans"),
    ({"poses": np.zeros((T, 100))}, "poses"),
    ({"trans": np.zeros((T + 1, 3))}, "trans"),
    ({"mocap_framerate": None}, "mocap_framerate"),
    ({"mocap_framerate": np.array(-5.0)}, "mocap_framerate"),
    ({"poses": np.full((T, 156), np.nan)}, "poses"),
    ({"poses": np.array(["a"] * 156 * T).reshape(T, 156)}, "poses"),
    ({"gender": np.array([{"x": 1}], dtype=object)}, "gender"),
])
def test_malformed_smplh_files_name_the_file_and_key(tmp_path, over, key):
    path = _smplh(tmp_path, **over)
    with pytest.raises(AmassError) as err:
        load_amass(path)
    assert str(path) in str(err.value) and repr(key) in str(err.value)


def test_smplx_bad_pose_body_names_the_key(tmp_path):
    path = _smplx(tmp_path, pose_body=np.zeros((T, 60)))
    with pytest.raises(AmassError, match="'pose_body'"):
        load_amass(path)


def test_unsupported_or_unreadable_files(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, joints=np.zeros((3, 22, 3)))
    with pytest.raises(AmassError, match="'poses'.*'root_orient'"):
        load_amass(other)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip file at all")
    with pytest.raises(AmassError, match="junk.npz"):
        load_amass(junk)
    with pytest.raises(AmassError, match="no such file"):
        load_amass(tmp_path / "missing.npz")
    single = tmp_path / "single.npy"
    np.save(single, np.zeros(3))
    with pytest.raises(AmassError, match="single array"):
        load_amass(single)


def test_empty_and_damaged_archives_are_one_error_naming_the_file(tmp_path):
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(AmassError, match=r"empty\.npz: an empty file"):
        load_amass(empty)
    good = _smplh(tmp_path).read_bytes()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(good[: len(good) // 2])  # the zip directory at the end is gone
    with pytest.raises(AmassError, match=r"cut\.npz: not a readable"):
        load_amass(cut)
    flipped = bytearray(good)
    at = good.index(b"poses.npy") + 200  # inside the poses member's data: its CRC no longer holds
    flipped[at:at + 16] = bytes(b ^ 0xFF for b in flipped[at:at + 16])
    bad_crc = tmp_path / "crc.npz"
    bad_crc.write_bytes(bytes(flipped))
    with pytest.raises(AmassError, match=r"crc\.npz: key 'poses' is not a readable"):
        load_amass(bad_crc)


@pytest.mark.parametrize("over,key", [
    ({"poses": np.full((T, 156), 1e300)}, "poses"),
    ({"poses": np.full((T, 156), 70.0)}, "poses"),  # each component sane, the joint angle (121 rad) not
    ({"trans": np.full((T, 3), 1e300)}, "trans"),
    ({"mocap_framerate": np.array(1e300)}, "mocap_framerate"),
])
def test_finite_absurd_values_are_refused_naming_the_key(tmp_path, over, key):
    path = _smplh(tmp_path, **over)
    # errstate: and no overflow on the way to saying so
    with np.errstate(all="raise"), pytest.raises(AmassError, match="at most") as err:
        load_amass(path)
    assert str(path) in str(err.value) and repr(key) in str(err.value)


def test_smplx_absurd_root_is_refused(tmp_path):
    path = _smplx(tmp_path, root_orient=np.full((T, 3), -1e300))
    with pytest.raises(AmassError, match="'root_orient' has a joint angle"):
        load_amass(path)
