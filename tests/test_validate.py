"""hamgen validate on synthetic shards whose depth is exact geometry (no Blender): truncated and
bit-flipped shards, a sidecar that disagrees, and cameras that do not fit the depth maps."""

import json
import shutil

import numpy as np

from datagen.atomic import atomic_write_json
from datagen.cli import main
from datagen.dataset.shards import (
    SceneData,
    ShardWriter,
    ViewData,
    dataset_manifest,
    iter_tar,
)
from datagen.dataset.validate import validate_dataset
from datagen.geometry import backproject, project, reprojection_agreement
from datagen.spec import intrinsics, look_at_cam2world

H, W = 48, 64
BOX_MIN, BOX_MAX = np.array([-2.0, -2.5, 0.0]), np.array([2.5, 2.0, 2.8])


def box_depth(K: np.ndarray, cam2world: np.ndarray) -> np.ndarray:
    """Planar depth (H, W) of the inside of an axis-aligned box room seen by a camera in it."""
    v, u = np.mgrid[0:H, 0:W]
    rays = np.stack([u, v, np.ones_like(u)], -1).reshape(-1, 3) @ np.linalg.inv(K).T
    dirs = rays @ cam2world[:3, :3].T  # world direction per unit of camera z
    eye = cam2world[:3, 3]
    with np.errstate(divide="ignore"):
        t_far = np.maximum((BOX_MIN - eye) / dirs, (BOX_MAX - eye) / dirs)
    return t_far.min(axis=1).reshape(H, W).astype(np.float32)


def box_cameras(views: int) -> list[tuple[np.ndarray, np.ndarray]]:
    cams = []
    for k in range(views):
        angle = -0.6 + 1.2 * k / max(views - 1, 1)
        eye = np.array([1.2 * np.sin(angle), -1.6 * np.cos(angle), 1.5])
        cams.append((intrinsics(W, H, 65.0), look_at_cam2world(eye, np.array([0.2, 0.5, 1.0]))))
    return cams


def box_scene(index: int, views: int = 3, bad_pose: bool = False) -> SceneData:
    records, data = [], []
    for k, (K, c2w) in enumerate(box_cameras(views)):
        depth = box_depth(K, c2w)
        if bad_pose and k == 1:  # the record's pose is not the one the depth was rendered from
            c2w = look_at_cam2world(c2w[:3, 3] + np.array([0.0, 0.8, 0.0]), np.array([0.2, 0.5, 1.0]))
        inst = np.zeros((H, W), np.uint16)
        inst[20:30, 30:36] = 1
        body = inst.copy()
        dp = np.zeros((H, W, 6), np.float32)
        dp[body > 0] = [0.5, 0.5, 0.5, 0.2, 0.3, 3.0]
        name = f"v{k:02d}"
        records.append({"name": name, "width": W, "height": H, "K": K.tolist(),
                        "cam2world": c2w.tolist(), "frame": 0})
        data.append(ViewData(name=name, rgb=np.full((H, W, 3), 100, np.uint8), depth=depth,
                             inst=inst, body=body, dp=dp))
    record = {"scene": index, "seed": 7 + index, "room": {"type": "box"}, "views": records,
              "persons": [{"id": 1, "phenotype": {}, "pose_source": "test",
                           "joints3d": np.zeros((23, 3)).tolist(),
                           "keypoints2d": {r["name"]: [[0, 0, 0]] * 23 for r in records}}]}
    return SceneData(index=index, record=record, views=data)


def write_box_dataset(out, shards: int = 2, bad_pose_scene: int | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    infos = []
    for s in range(shards):
        writer = ShardWriter(out, s)
        writer.add(box_scene(s, bad_pose=s == bad_pose_scene))
        infos.append(writer.close())
    atomic_write_json(out / "dataset.json", dataset_manifest(
        name="box", seed=0, recipe={}, recipe_sha256="0" * 64,
        generator={"version": "test", "blender": "-", "anny": "-"}, shards=infos))


def test_exact_geometry_reprojects_and_a_moved_camera_does_not():
    (Ka, Ta), (Kb, Tb) = box_cameras(2)
    da, db = box_depth(Ka, Ta), box_depth(Kb, Tb)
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


def test_consistent_dataset_passes(tmp_path, capsys):
    write_box_dataset(tmp_path)
    report = validate_dataset(tmp_path)
    assert report.ok, report.text()
    assert report.reprojected_pairs == 6  # 2 scenes x 3 views, each the source once
    assert main(["validate", str(tmp_path)]) == 0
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


def test_truncated_shard_is_caught_and_named(tmp_path, capsys):
    write_box_dataset(tmp_path / "ok")
    bad = _copy(tmp_path / "ok", tmp_path / "bad")
    tar = bad / "shard-000001.tar"
    data = tar.read_bytes()
    tar.write_bytes(data[: len(data) // 2])
    assert main(["validate", str(bad)]) == 1
    text = capsys.readouterr().out
    assert "FAILED" in text and "shard-000001.tar" in text and "shard-000000.tar" not in text
    assert "size" in text and "sha256 mismatch" in text


def test_bit_flip_inside_a_member_is_caught_and_names_the_scene(tmp_path, capsys):
    write_box_dataset(tmp_path / "ok")
    bad = _copy(tmp_path / "ok", tmp_path / "bad")
    tar = bad / "shard-000000.tar"
    members = list(iter_tar(tar))
    data = bytearray(tar.read_bytes())
    # Flip one bit in the middle of the depth EXR of view v01 (not in a tar header).
    _, payload = next((n, p) for n, p in members if n.endswith("v01.depth.exr"))
    offset = bytes(data).index(payload) + len(payload) // 2
    data[offset] ^= 0x04
    tar.write_bytes(bytes(data))
    report = validate_dataset(bad)
    assert not report.ok
    assert {p.where.split(":")[0] for p in report.problems} == {"shard-000000.tar"}
    assert any("sha256 mismatch" in p.what for p in report.problems)
    assert main(["validate", str(bad)]) == 1
    assert "shard-000000.tar" in capsys.readouterr().out


def test_sidecar_disagreeing_with_the_manifest_and_stray_temp_files(tmp_path):
    write_box_dataset(tmp_path)
    sidecar = tmp_path / "shard-000001.json"
    info = json.loads(sidecar.read_text())
    sidecar.write_text(json.dumps({**info, "scenes": 5}))
    (tmp_path / "shard-000002.tar.tmp").write_bytes(b"partial")
    report = validate_dataset(tmp_path)
    assert [p.where for p in report.problems] == ["shard-000001.tar"]
    assert "sidecar" in report.problems[0].what
    assert any("shard-000002.tar.tmp" in n for n in report.notes)
