"""The shard format module: the only place that names shard members, the lazy reader, and the
member bytes staying what existing datasets hold."""

from __future__ import annotations

import ast
import json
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
    with pytest.raises(ShardFormatError, match="v00: member sizes disagree"):
        SceneSample("scene-0000000", mixed).view(0)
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
