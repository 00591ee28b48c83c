import tarfile

import numpy as np
import pytest
from synthetic import box_scene, write_scenes

from datagen.atomic import sha256_file
from datagen.dataset.shards import FORMAT, ShardWriter, iter_shard, load_manifest
from datagen.dataset.validate import validate_dataset

SIZE = (16, 12)  # W, H: small, the format does not care


def write_small_dataset(out, per_shard=2, shards=2):
    """The dataset at ``out`` and the scenes written, in order."""
    scenes = [[box_scene(s * per_shard + i, size=SIZE) for i in range(per_shard)] for s in range(shards)]
    write_scenes(out, scenes)
    return [scene for shard in scenes for scene in shard]


def test_round_trip_is_exact(tmp_path):
    scenes = write_small_dataset(tmp_path)
    manifest = load_manifest(tmp_path)
    assert manifest["format"] == FORMAT and manifest["scenes"] == 4 and manifest["views"] == 12
    read = [s for e in manifest["shards"] for s in iter_shard(tmp_path / e["file"])]
    assert [s.index for s in read] == [0, 1, 2, 3]
    for a, b in zip(scenes, read):
        assert a.record == b.record
        for va, vb in zip(a.views, b.views):
            for field in ("rgb", "depth", "inst", "body", "dp"):
                x, y = getattr(va, field), getattr(vb, field)
                assert x.dtype == y.dtype and x.shape == y.shape
                np.testing.assert_array_equal(x, y)
            assert (va.inst != va.body).any() and va.body.any()  # hair is instance, not body


def test_member_names_follow_the_format(tmp_path):
    write_small_dataset(tmp_path, shards=1)
    with tarfile.open(tmp_path / "shard-000000.tar") as tar:
        names = tar.getnames()
        assert all(m.mtime == 0 and m.mode == 0o644 for m in tar.getmembers())
    assert names[:6] == ["scene-0000000.json", "scene-0000000.v00.rgb.png",
                         "scene-0000000.v00.depth.exr", "scene-0000000.v00.inst.png",
                         "scene-0000000.v00.body.png", "scene-0000000.v00.dp.exr"]


def test_same_content_gives_identical_bytes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    write_small_dataset(a), write_small_dataset(b)
    assert sha256_file(a / "shard-000001.tar") == sha256_file(b / "shard-000001.tar")


def test_writer_aborts_cleanly(tmp_path):
    with pytest.raises(RuntimeError), ShardWriter(tmp_path, 0) as w:
        w.add(box_scene(0, size=SIZE))
        raise RuntimeError("crash mid-shard")
    assert list(tmp_path.iterdir()) == []


def test_validate_passes_on_a_good_dataset(tmp_path):
    write_small_dataset(tmp_path)
    report = validate_dataset(tmp_path)
    assert report.ok, report.text()
    assert (report.shards, report.scenes, report.views) == (2, 4, 12)


def test_one_flipped_byte_fails_naming_the_shard(tmp_path):
    write_small_dataset(tmp_path)
    path = tmp_path / "shard-000001.tar"
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0x01
    path.write_bytes(bytes(data))
    report = validate_dataset(tmp_path)
    assert not report.ok
    assert "shard-000001.tar" in report.text() and "sha256 mismatch" in report.text()
    assert "shard-000000.tar" not in report.text()


def test_truncated_shard_fails(tmp_path):
    write_small_dataset(tmp_path)
    path = tmp_path / "shard-000000.tar"
    path.write_bytes(path.read_bytes()[:5000])
    report = validate_dataset(tmp_path)
    assert not report.ok and "shard-000000.tar" in report.text()


def test_conventions_are_checked(tmp_path):
    scene = box_scene(0, size=SIZE)
    assert scene.views[0].inst[0, 0] == 0 == scene.views[1].inst[0, 0]
    scene.views[0].body[0, 0] = 1  # body pixel outside the instance mask
    scene.views[1].inst[0, 0] = 7  # an ID that is not a person
    write_scenes(tmp_path, [[scene]])
    text = validate_dataset(tmp_path).text()
    assert "v00: body mask not inside the instance mask" in text
    assert "v01: inst ids [7] are not persons" in text
    assert "scene-0000000" in text


def test_missing_manifest_is_one_clear_error(tmp_path):
    report = validate_dataset(tmp_path)
    assert not report.ok and "no dataset.json" in report.text()
