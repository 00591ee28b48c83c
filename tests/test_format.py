"""The shard format module: the only place that names shard members, the lazy reader, and the
member bytes staying what existing datasets hold."""

from __future__ import annotations

import ast
import json
import os
import re
import resource
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from synthetic import box_scene, write_dataset

from datagen.dataset import codecs
from datagen.dataset import format as fmt
from datagen.dataset.shards import (
    SceneSample,
    ShardFormatError,
    iter_dataset,
    iter_samples,
    iter_shard,
)

ROOT = Path(__file__).resolve().parents[1]
SCANNED = ("datagen", "training", "bench", "blender_addons")
FORMAT_MODULE = "datagen/dataset/format.py"
# Modules that still spell a member name, each with why (drop an entry once its module no
# longer does).
MEMBER_NAMES = (*fmt.VIEW_MEMBERS, fmt.RGB_LINEAR_MEMBER)
# whole literals: the record member and the template channels (U, V, I and Z are too common to scan for)
EXACT_NAMES = (fmt.RECORD_MEMBER, *fmt.TEMPLATE_CHANNELS)


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def member_literals(path: Path) -> list[str]:
    """``line: literal`` of each string literal (f-string parts included, docstrings not) in
    ``path`` that names a shard member or a template channel."""
    tree = ast.parse(path.read_text(), filename=str(path))
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            text = node.value
            if any(m in text for m in MEMBER_NAMES) or text in EXACT_NAMES:
                found.append(f"{node.lineno}: {text!r}")
    return found


def test_only_the_format_module_names_shard_members():
    offenders = {}
    for package in SCANNED:
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel == FORMAT_MODULE:
                continue
            hits = member_literals(path)
            if hits:
                offenders[rel] = hits
    assert not offenders, f"shard member names outside {FORMAT_MODULE}: {offenders}"
    assert member_literals(ROOT / FORMAT_MODULE), "the scan finds the names where they are defined"


def test_the_scan_sees_f_strings_and_skips_docstrings(tmp_path):
    path = tmp_path / "m.py"
    path.write_text('"""Reads v00.rgb.png."""\n\ndef f(name):\n    """The dp.exr member."""\n'
                    '    return f"{name}.depth.exr", "TX"\n')
    assert sorted(member_literals(path)) == ["5: '.depth.exr'", "5: 'TX'"]


def test_member_bytes_are_those_of_format_version_1():
    """The encoder writes exactly what version 1 specifies, spelled out here independently of
    the module: names and order, the EXR channel names, the codecs; and DensePose zeroed off
    the body. A change here means existing datasets would read differently: bump FORMAT instead."""
    scene = box_scene(3)
    view = scene.views[1]
    view.dp[0, 0] = 0.5  # off the body: the encoder must drop it
    assert view.body[0, 0] == 0
    members = fmt.encode_scene(scene)
    assert [name for name, _ in members] == ["scene-0000003.json"] + [
        f"scene-0000003.v{v:02d}.{m}" for v in range(3)
        for m in ("rgb.png", "depth.exr", "inst.png", "body.png", "dp.exr")]
    got = dict(members)
    assert json.loads(got["scene-0000003.json"]) == scene.record
    assert got["scene-0000003.json"] == json.dumps(scene.record, sort_keys=True, indent=1).encode()
    dp = np.where((view.body > 0)[..., None], view.dp, 0.0)
    expected = {
        "rgb.png": codecs.encode_rgb_png(view.rgb),
        "depth.exr": codecs.encode_exr({"Z": view.depth}),
        "inst.png": codecs.encode_u16_png(view.inst),
        "body.png": codecs.encode_u16_png(view.body),
        "dp.exr": codecs.encode_exr({c: dp[..., i] for i, c in enumerate(("TX", "TY", "TZ", "U", "V", "I"))}),
    }
    for member, data in expected.items():
        assert got[f"scene-0000003.v01.{member}"] == data, member
    assert codecs.decode_exr(got["scene-0000003.v01.dp.exr"])["TX"][0, 0] == 0.0


def test_a_sample_decodes_only_what_is_asked(synthetic_dataset):
    sample = next(iter_dataset(synthetic_dataset))
    scene = box_scene(0)
    members = dict(sample.members)
    del members["v02.dp.exr"]  # a view that cannot be decoded does not stop the others
    lazy = SceneSample(sample.key, members)
    assert lazy.index == 0 and [v["name"] for v in lazy.view_records] == ["v00", "v01", "v02"]
    view = lazy.view(1, dp_channels=fmt.TEMPLATE_CHANNELS, linear=False)
    assert view.dp.shape == (*view.depth.shape, 3)
    np.testing.assert_array_equal(view.dp, scene.views[1].template)
    np.testing.assert_array_equal(view.inst, scene.views[1].inst)
    with pytest.raises(ShardFormatError, match="scene-0000000: view v02 lacks dp.exr"):
        lazy.view(2)
    with pytest.raises(ShardFormatError, match="v02 lacks dp.exr"):
        lazy.decode()


def test_decoding_errors_name_the_member(synthetic_dataset):
    good = dict(next(iter_samples(synthetic_dataset / fmt.shard_name(0))).members)
    bad_png = {**good, "v01.inst.png": good["v01.inst.png"][:40]}
    with pytest.raises(ShardFormatError, match=r"scene-0000000\.v01\.inst\.png: not a readable PNG"):
        SceneSample("scene-0000000", bad_png).view(1)
    other = box_scene(0, size=(32, 24))
    small = dict(fmt.encode_scene(other))
    mixed = {**good, "v00.body.png": small["scene-0000000.v00.body.png"]}
    with pytest.raises(ShardFormatError, match=r"scene-0000000\.v00\.body\.png: header gives 32 x 24 pixels, "
                                               r"the record 168 x 112"):
        SceneSample("scene-0000000", mixed).view(0)
    # A record without sizes: the maps must still agree with each other.
    record = json.loads(good["json"])
    for view in record["views"]:
        del view["width"], view["height"]
    unsized = {**mixed, "json": json.dumps(record).encode()}
    with pytest.raises(ShardFormatError, match="v00: member sizes disagree"):
        SceneSample("scene-0000000", unsized).view(0)
    with pytest.raises(ShardFormatError, match="not valid JSON"):
        _ = SceneSample("scene-0000000", {**good, "json": b"{"}).record
    with pytest.raises(ShardFormatError, match="missing scene-0000000.json"):
        _ = SceneSample("scene-0000000", {k: v for k, v in good.items() if k != "json"}).record


def test_linear_rgb_round_trips_and_is_skipped_when_not_asked():
    scene = box_scene(0, views=1)
    scene.views[0].rgb_linear = np.linspace(0, 4, scene.views[0].rgb.size, dtype=np.float32).reshape(
        scene.views[0].rgb.shape)
    members = {name.split(".", 1)[1]: data for name, data in fmt.encode_scene(scene)}
    sample = SceneSample("scene-0000000", members)
    np.testing.assert_array_equal(sample.view(0).rgb_linear, scene.views[0].rgb_linear)
    assert sample.view(0, linear=False).rgb_linear is None


def test_a_missing_listed_shard_is_one_error(tmp_path):
    write_dataset(tmp_path, n_shards=2, per_shard=1)
    (tmp_path / fmt.shard_name(1)).unlink()
    with pytest.raises(ShardFormatError, match="missing: shard-000001.tar"):
        list(iter_dataset(tmp_path))
    assert [s.index for s in iter_shard(tmp_path / fmt.shard_name(0))] == [0]


# ------------------------------------------------------------------ hostile input


def _manifest(**changes):
    entry = {"file": "shard-000000.tar", "scenes": 1, "views": 3, "bytes": 10, "sha256": "ab"}
    return {"format": fmt.FORMAT, "name": "x", "scenes": 1, "views": 3, "shards": [entry], **changes}


@pytest.mark.parametrize("manifest, message", [
    ([], "the top level is a list, expected an object"),
    (None, "the top level is null"),
    (_manifest(format="other/1"), "format is 'other/1'"),
    ({"format": fmt.FORMAT}, "no shards list"),
    (_manifest(shards="shard-000000.tar"), "shards is a string, expected a list"),
    (_manifest(shards=None), "shards is null, expected a list"),
    (_manifest(shards=[5]), r"shards\[0\] is a number, expected an object"),
    (_manifest(shards=[{"file": 7}]), r"shards\[0\]\.file is 7, expected a file name"),
    (_manifest(shards=[{"file": "a.tar", "scenes": "2"}]), r"shards\[0\]\.scenes is '2'"),
    (_manifest(shards=[{"file": "a.tar", "bytes": -1}]), r"shards\[0\]\.bytes is -1"),
    (_manifest(shards=[{"file": "a.tar", "sha256": None}]), r"shards\[0\]\.sha256 is null"),
    (_manifest(scenes=True), "scenes is True, expected an integer"),
    (_manifest(name=["x"]), "name is a list, expected a string"),
    (_manifest(recipe="demo"), "recipe is a string, expected an object"),
])
def test_a_manifest_of_the_wrong_shape_names_the_key(manifest, message):
    with pytest.raises(ShardFormatError, match=f"^ds/dataset.json: {message}"):
        fmt.check_manifest(manifest, "ds/dataset.json")


def test_a_good_manifest_passes_unchanged():
    manifest = _manifest(extra={"anything": [1]})
    assert fmt.check_manifest(manifest, "dataset.json") is manifest


def test_shard_paths_stay_inside_the_dataset_and_are_regular_files(tmp_path):
    root = tmp_path / "ds"
    root.mkdir()
    (root / "shard-000000.tar").write_bytes(b"x")
    (tmp_path / "outside.tar").write_bytes(b"x")
    (root / "sub").mkdir()
    (root / "sub" / "s.tar").write_bytes(b"x")
    os.mkfifo(root / "fifo.tar")
    (root / "zero.tar").symlink_to("/dev/zero")
    (root / "out.tar").symlink_to(tmp_path / "outside.tar")
    (root / "in.tar").symlink_to("shard-000000.tar")
    (root / "dir.tar").mkdir()

    def path_of(name):
        return fmt.shard_path(root, {"file": name})

    assert path_of("shard-000000.tar") == root / "shard-000000.tar"
    assert path_of("sub/s.tar") == root / "sub" / "s.tar"
    assert path_of("in.tar") == root / "in.tar"  # a link inside the folder is followed
    for name, message in [("/etc/passwd", "is an absolute path"),
                          ("../outside.tar", "leads out of the dataset folder"),
                          ("sub/../../outside.tar", "leads out of the dataset folder"),
                          ("..\\outside.tar", "leads out of the dataset folder"),
                          ("C:\\x.tar", "is an absolute path"),
                          ("out.tar", "is a link that leads out of the dataset folder"),
                          ("zero.tar", "is a link that leads out of the dataset folder"),
                          ("fifo.tar", "shard is a FIFO, not a regular file"),
                          ("dir.tar", "shard is a directory, not a regular file"),
                          ("gone.tar", "shard listed in dataset.json but missing: gone.tar")]:
        with pytest.raises(ShardFormatError, match=re.escape(message)):
            path_of(name)
    with pytest.raises(ShardFormatError, match="a device, not a regular file"):
        fmt.regular_file("/dev/zero", "shard")


def _record(**changes):
    record = box_scene(3, views=2).record
    record.update(changes)
    return record


def _view_changed(i, **changes):
    record = _record()
    record["views"][i].update(changes)
    return record


def _person_changed(i, **changes):
    record = _record()
    record["persons"][i].update(changes)
    return record


@pytest.mark.parametrize("record, message", [
    ([1, 2], "not a JSON object"),
    (_record(scene="3"), "scene is '3', expected an integer >= 0"),
    (_record(scene=-1), "scene is -1"),
    (_record(seed=1.5), "seed is 1.5, expected an integer"),
    (_record(room="box"), "room is a string, expected an object"),
    (_record(views={"name": "v00"}), "views is an object, expected a list"),
    (_record(views=["v00"]), r"views\[0\] is a string, expected an object"),
    (_view_changed(1, name=None), r"views\[1\] has no name"),
    (_view_changed(1, K="eye(3)"), r"view 1 \(v01\): K is not a 3 x 3 matrix of finite numbers \(it is a string\)"),
    (_view_changed(0, K=[[1, 0, 0], [0, 1, 0]]), r"view 0 \(v00\): K is not a 3 x 3 matrix"),
    (_view_changed(0, cam2world=[[float("nan")] * 4] * 4), r"view 0 \(v00\): cam2world is not a 4 x 4"),
    (_view_changed(1, width="168"), r"view 1 \(v01\): width is '168', expected an integer >= 1"),
    (_view_changed(1, height=0), r"view 1 \(v01\): height is 0"),
    (_view_changed(1, name="v00"), r"view names \['v00'\] appear more than once"),
    (_record(persons="two"), "persons is a string, expected a list"),
    (_record(persons=[[1]]), r"persons\[0\] is a list, expected an object"),
    (_person_changed(1, id="2"), r"persons\[1\]\.id is '2', expected an integer in 1\.\.65535"),
    (_person_changed(1, id=0), r"persons\[1\]\.id is 0"),
    (_person_changed(0, joints3d=[[0, 0]]), r"person 1: joints3d is not a list of \[x, y, z\] numbers"),
    (_person_changed(0, keypoints2d=[]), "person 1: keypoints2d is a list, expected an object by view"),
    (_person_changed(0, keypoints2d={"v07": []}), "person 1: keypoints2d names view 'v07', which the record lacks"),
    (_person_changed(0, keypoints2d={"v01": [[1, 2]]}), "person 1: keypoints2d of view v01 is not a list of"),
    (_person_changed(0, phenotype=0.5), "person 1: phenotype is a number, expected an object"),
    (_record(covisibility=[[1.0]]), "covisibility is not a 2 x 2 matrix"),
])
def test_a_record_of_the_wrong_types_names_scene_view_and_key(record, message):
    members = {"json": json.dumps(record).encode()}
    with pytest.raises(ShardFormatError, match=f"^scene-0000003.json: {message}"):
        _ = SceneSample("scene-0000003", members).record


def test_the_synthetic_records_pass_the_record_check():
    record = box_scene(0, covisibility=True).record
    assert fmt.check_record(record, "scene-0000000.json") is record


def _png_claiming(width: int, height: int) -> bytes:
    """A valid PNG signature and IHDR (16-bit grey) claiming ``width`` x ``height``, then one
    tiny IDAT: a few hundred bytes that would decode to gigabytes."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 4096))
            + chunk(b"IEND", b""))


def _exr_claiming(width: int, height: int) -> bytes:
    """A real EXR of 8 x 6 pixels whose header's data window is patched to ``width`` x ``height``."""
    data = bytearray(codecs.encode_exr({"Z": np.zeros((6, 8), np.float32)}))
    at = data.index(b"dataWindow\0box2i\0") + len(b"dataWindow\0box2i\0") + 4
    data[at:at + 16] = struct.pack("<4i", 0, 0, width - 1, height - 1)
    return bytes(data)


def test_image_headers_are_checked_against_the_record_before_decoding():
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    huge_png, huge_exr = _png_claiming(12000, 12000), _exr_claiming(30000, 30000)
    assert len(huge_png) < 1000
    with pytest.raises(codecs.DecodeError, match="header gives 12000 x 12000 pixels, the record 168 x 112"):
        codecs.decode_png(huge_png, (112, 168))
    with pytest.raises(codecs.DecodeError, match="header gives 12000 x 12000 pixels, more than the"):
        codecs.decode_png(huge_png)  # no size known: the cap still holds
    with pytest.raises(codecs.DecodeError, match="header gives 30000 x 30000 pixels, the record 168 x 112"):
        codecs.decode_exr(huge_exr, (112, 168))
    with pytest.raises(codecs.DecodeError, match="header gives 30000 x 30000 pixels, more than the"):
        codecs.decode_exr(huge_exr)
    with pytest.raises(codecs.DecodeError, match="no EXR magic number"):
        codecs.decode_exr(huge_png)
    with pytest.raises(codecs.DecodeError, match="EXR header: cut short"):
        codecs.decode_exr(huge_exr[:40])
    # Nothing was decoded: the peak RSS (KiB) grew by far less than one such image.
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss < 100_000
    # The patched EXR is otherwise sound: at its real size it decodes.
    assert codecs.decode_exr(_exr_claiming(8, 6), (6, 8))["Z"].shape == (6, 8)


def test_a_member_larger_than_its_record_is_named(synthetic_dataset):
    good = dict(next(iter_samples(synthetic_dataset / fmt.shard_name(0))).members)
    for member, data in (("v01.inst.png", _png_claiming(12000, 12000)),
                         ("v01.depth.exr", _exr_claiming(12000, 12000))):
        with pytest.raises(ShardFormatError, match=re.escape(f"scene-0000000.{member}: header gives "
                                                             "12000 x 12000 pixels, the record 168 x 112")):
            SceneSample("scene-0000000", {**good, member: data}).view(1)
