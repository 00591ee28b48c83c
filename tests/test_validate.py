"""hamgen validate on synthetic shards whose depth is exact geometry (no Blender): truncated and
bit-flipped shards, a sidecar that disagrees, and cameras that do not fit the depth maps."""

import json
import shutil

import numpy as np
from synthetic import (
    CLOSED_SIZE,
    box_cameras,
    closed_box_scene,
    intrinsics,
    ray_hits,
    write_scenes,
)

from datagen.cli import main
from datagen.dataset.format import DEPTH_MEMBER, view_member
from datagen.dataset.shards import iter_tar
from datagen.dataset.validate import validate_dataset
from datagen.geometry import backproject, project, reprojection_agreement

W, H = CLOSED_SIZE


def write_box_dataset(out, shards: int = 2, bad_pose_scene: int | None = None) -> None:
    """One closed-room scene per shard; scene ``bad_pose_scene``'s view v01 has a recorded pose
    that is not the one its depth was rendered from."""
    write_scenes(out, [[closed_box_scene(s, bad_pose_view=1 if s == bad_pose_scene else None)]
                       for s in range(shards)])


def test_exact_geometry_reprojects_and_a_moved_camera_does_not():
    Ta, Tb = box_cameras(0, 2)
    Ka = Kb = intrinsics(W, H)
    da, db = (ray_hits(K, T, W, H, ceiling=True)[0] for K, T in ((Ka, Ta), (Kb, Tb)))
    v, u = np.mgrid[0:H:3, 0:W:3]
    good = reprojection_agreement(da, Ka, Ta, db, Kb, Tb, u.ravel(), v.ravel())
    assert good.checked > 100 and good.agree_share > 0.95 and good.in_front_share < 0.02
    moved = Tb.copy()
    moved[:3, 3] += [0.0, 0.8, 0.0]
    bad = reprojection_agreement(da, Ka, Ta, db, Kb, moved, u.ravel(), v.ravel())
    assert bad.in_front_share > 0.3
    # Back-projection and projection are inverse; the depth of a pixel is its camera z.
    pts = backproject(da, Ka, Ta, u.ravel(), v.ravel())
    uv, z = project(pts, Ka, Ta)
    np.testing.assert_allclose(uv, np.stack([u.ravel(), v.ravel()], -1), atol=1e-6)
    np.testing.assert_allclose(z, da[v.ravel(), u.ravel()], rtol=1e-6)


def test_consistent_dataset_passes(closed_box_dataset, capsys):
    report = validate_dataset(closed_box_dataset)
    assert report.ok, report.text()
    assert report.reprojected_pairs == 6  # 2 scenes x 3 views, each the source once
    assert main(["validate", str(closed_box_dataset)]) == 0
    assert "OK" in capsys.readouterr().out


def test_a_camera_that_does_not_fit_its_depth_is_named(tmp_path):
    write_box_dataset(tmp_path, shards=3, bad_pose_scene=1)
    report = validate_dataset(tmp_path)
    wheres = {p.where for p in report.problems}
    assert wheres == {"shard-000001.tar:scene-0000001"}, report.text()
    assert "in front of" in report.text()


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def test_truncated_shard_is_caught_and_named(closed_box_dataset, tmp_path, capsys):
    bad = _copy(closed_box_dataset, tmp_path / "bad")
    tar = bad / "shard-000001.tar"
    data = tar.read_bytes()
    tar.write_bytes(data[: len(data) // 2])
    assert main(["validate", str(bad)]) == 1
    text = capsys.readouterr().out
    assert "FAILED" in text and "shard-000001.tar" in text and "shard-000000.tar" not in text
    assert "size" in text and "sha256 mismatch" in text


def test_bit_flip_inside_a_member_is_caught_and_names_the_scene(closed_box_dataset, tmp_path, capsys):
    bad = _copy(closed_box_dataset, tmp_path / "bad")
    tar = bad / "shard-000000.tar"
    members = list(iter_tar(tar))
    data = bytearray(tar.read_bytes())
    # Flip one bit in the middle of the depth EXR of view v01 (not in a tar header).
    _, payload = next((n, p) for n, p in members if n.endswith(view_member("v01", DEPTH_MEMBER)))
    offset = bytes(data).index(payload) + len(payload) // 2
    data[offset] ^= 0x04
    tar.write_bytes(bytes(data))
    report = validate_dataset(bad)
    assert not report.ok
    assert {p.where.split(":")[0] for p in report.problems} == {"shard-000000.tar"}
    assert any("sha256 mismatch" in p.what for p in report.problems)
    assert main(["validate", str(bad)]) == 1
    assert "shard-000000.tar" in capsys.readouterr().out


def test_sidecar_disagreeing_with_the_manifest_and_stray_temp_files(closed_box_dataset, tmp_path):
    tmp_path = _copy(closed_box_dataset, tmp_path / "ds")
    sidecar = tmp_path / "shard-000001.json"
    info = json.loads(sidecar.read_text())
    sidecar.write_text(json.dumps({**info, "scenes": 5}))
    (tmp_path / "shard-000002.tar.tmp").write_bytes(b"partial")
    report = validate_dataset(tmp_path)
    assert [p.where for p in report.problems] == ["shard-000001.tar"]
    assert "sidecar" in report.problems[0].what
    assert any("shard-000002.tar.tmp" in n for n in report.notes)
