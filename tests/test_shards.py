import json
import tarfile

import numpy as np
import pytest

from datagen.atomic import atomic_write_json, sha256_file
from datagen.dataset.shards import (
    FORMAT,
    SceneData,
    ShardWriter,
    ViewData,
    dataset_manifest,
    iter_shard,
    load_manifest,
)
from datagen.dataset.validate import validate_dataset
from datagen.spec import intrinsics, look_at_cam2world

H, W = 12, 16


def make_scene(index: int, rng: np.random.Generator, views: int = 2) -> SceneData:
    view_records, view_data = [], []
    for v in range(views):
        inst = np.zeros((H, W), np.uint16)
        inst[3:9, 4:10] = 1
        body = inst.copy()
        body[3, 4:10] = 0  # hair row: instance but not body
        dp = np.zeros((H, W, 6), np.float32)
        on = body > 0
        dp[on, :3] = rng.uniform(0, 1, size=(on.sum(), 3))
        dp[on, 3:5] = rng.uniform(0, 1, size=(on.sum(), 2))
        dp[on, 5] = rng.integers(1, 25, size=on.sum())
        view_records.append({"name": f"v{v:02d}", "width": W, "height": H,
                             "K": intrinsics(W, H, 60.0).tolist(),
                             "cam2world": look_at_cam2world(np.array([v, -3.0, 1.5]),
                                                            np.zeros(3)).tolist(),
                             "frame": 0})
        view_data.append(ViewData(
            name=f"v{v:02d}", rgb=rng.integers(0, 256, (H, W, 3), dtype=np.uint8),
            depth=rng.uniform(0.5, 5, (H, W)).astype(np.float32), inst=inst, body=body, dp=dp))
    record = {"scene": index, "seed": 1000 + index, "room": {"type": "box", "size": [4, 4, 3]},
              "views": view_records,
              "persons": [{"id": 1, "phenotype": {"age": 0.5}, "pose_source": "test",
                           "joints3d": np.zeros((23, 3)).tolist(),
                           "keypoints2d": {r["name"]: [[0, 0, 0]] * 23 for r in view_records}}]}
    return SceneData(index=index, record=record, views=view_data)


def write_dataset(out, scenes_per_shard=2, shards=2, seed=0):
    rng = np.random.default_rng(seed)
    infos, scenes = [], []
    for s in range(shards):
        writer = ShardWriter(out, s)
        for i in range(scenes_per_shard):
            scene = make_scene(s * scenes_per_shard + i, rng)
            scenes.append(scene)
            writer.add(scene)
        infos.append(writer.close())
    manifest = dataset_manifest(name="t", seed=seed, recipe={}, recipe_sha256="0" * 64,
                                generator={"version": "test", "blender": "-", "anny": "-"},
                                shards=infos)
    atomic_write_json(out / "dataset.json", manifest)
    return scenes


def test_round_trip_is_exact(tmp_path):
    scenes = write_dataset(tmp_path)
    manifest = load_manifest(tmp_path)
    assert manifest["format"] == FORMAT and manifest["scenes"] == 4 and manifest["views"] == 8
    read = [s for e in manifest["shards"] for s in iter_shard(tmp_path / e["file"])]
    assert [s.index for s in read] == [0, 1, 2, 3]
    for a, b in zip(scenes, read):
        assert a.record == b.record
        for va, vb in zip(a.views, b.views):
            for field in ("rgb", "depth", "inst", "body", "dp"):
                x, y = getattr(va, field), getattr(vb, field)
                assert x.dtype == y.dtype and x.shape == y.shape
                np.testing.assert_array_equal(x, y)


def test_member_names_follow_the_format(tmp_path):
    write_dataset(tmp_path, shards=1)
    with tarfile.open(tmp_path / "shard-000000.tar") as tar:
        names = tar.getnames()
        assert all(m.mtime == 0 and m.mode == 0o644 for m in tar.getmembers())
    assert names[:6] == ["scene-0000000.json", "scene-0000000.v00.rgb.png",
                         "scene-0000000.v00.depth.exr", "scene-0000000.v00.inst.png",
                         "scene-0000000.v00.body.png", "scene-0000000.v00.dp.exr"]


def test_same_content_gives_identical_bytes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    write_dataset(a), write_dataset(b)
    assert sha256_file(a / "shard-000001.tar") == sha256_file(b / "shard-000001.tar")


def test_writer_aborts_cleanly(tmp_path):
    with pytest.raises(RuntimeError), ShardWriter(tmp_path, 0) as w:
        w.add(make_scene(0, np.random.default_rng(0)))
        raise RuntimeError("crash mid-shard")
    assert list(tmp_path.iterdir()) == []


def test_validate_passes_on_a_good_dataset(tmp_path):
    write_dataset(tmp_path)
    report = validate_dataset(tmp_path)
    assert report.ok, report.text()
    assert (report.shards, report.scenes, report.views) == (2, 4, 8)


def test_one_flipped_byte_fails_naming_the_shard(tmp_path):
    write_dataset(tmp_path)
    path = tmp_path / "shard-000001.tar"
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0x01
    path.write_bytes(bytes(data))
    report = validate_dataset(tmp_path)
    assert not report.ok
    assert "shard-000001.tar" in report.text() and "sha256 mismatch" in report.text()
    assert "shard-000000.tar" not in report.text()


def test_truncated_shard_fails(tmp_path):
    write_dataset(tmp_path)
    path = tmp_path / "shard-000000.tar"
    path.write_bytes(path.read_bytes()[:5000])
    report = validate_dataset(tmp_path)
    assert not report.ok and "shard-000000.tar" in report.text()


def test_conventions_are_checked(tmp_path):
    rng = np.random.default_rng(1)
    scene = make_scene(0, rng)
    scene.views[0].body[0, 0] = 1  # body pixel outside the instance mask
    scene.views[1].inst[0, 0] = 7  # an ID that is not a person
    with ShardWriter(tmp_path, 0) as w:
        w.add(scene)
    info = json.loads((tmp_path / "shard-000000.json").read_text())
    atomic_write_json(tmp_path / "dataset.json", dataset_manifest(
        name="t", seed=0, recipe={}, recipe_sha256="0", generator={}, shards=[info]))
    text = validate_dataset(tmp_path).text()
    assert "v00: body mask not inside the instance mask" in text
    assert "v01: inst ids [7] are not persons" in text
    assert "scene-0000000" in text


def test_missing_manifest_is_one_clear_error(tmp_path):
    report = validate_dataset(tmp_path)
    assert not report.ok and "no dataset.json" in report.text()
