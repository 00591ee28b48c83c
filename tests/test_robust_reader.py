"""Hostile datasets through every reader (``hamgen validate``, ``preview``, ``stats`` and the
trainer's source): a ``dataset.json`` of the wrong shape, shard paths outside the dataset folder,
shards that are a FIFO or a link to ``/dev/zero``, scene records of the wrong types and image
members larger than their record. Each gives one clear error naming the file, the scene, the
view and the key; nothing hangs (a SIGALRM guard) and nothing decodes a huge image."""

from __future__ import annotations

import contextlib
import json
import os
import re
import resource
import shutil
import signal
import struct
import zlib
from pathlib import Path

import pytest
from synthetic import closed_box_scene, tar_bytes, write_scenes

from datagen.cli import main
from datagen.dataset.format import (
    INST_MEMBER,
    MANIFEST_FILE,
    record_member,
    scene_key,
    shard_name,
    view_member,
)
from datagen.dataset.shards import ShardFormatError, iter_tar
from datagen.dataset.validate import validate_dataset
from training.data.sources import HamgenSource, SkipCounter

GUARD_S = 20  # far above what any of these takes; a hang fails the test instead of the CI job


@contextlib.contextmanager
def no_hang(seconds: int = GUARD_S):
    def alarm(signum, frame):
        raise TimeoutError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _edit_manifest(root: Path, edit) -> None:
    path = root / MANIFEST_FILE
    path.write_text(json.dumps(edit(json.loads(path.read_text()))))


def _with_entry(**changes):
    def edit(manifest):
        manifest["shards"][0].update(changes)
        return manifest
    return edit


BAD_MANIFESTS = {
    "shards a string": (lambda m: {**m, "shards": "shard-000000.tar"}, "shards is a string, expected a list"),
    "shards null": (lambda m: {**m, "shards": None}, "shards is null, expected a list"),
    "an entry a list": (lambda m: {**m, "shards": [["shard-000000.tar"]]}, "shards[0] is a list"),
    "file a number": (_with_entry(file=5), "shards[0].file is 5, expected a file name"),
    "scenes a string": (_with_entry(scenes="1"), "shards[0].scenes is '1'"),
    "file /etc/passwd": (_with_entry(file="/etc/passwd"), "shard file '/etc/passwd' is an absolute path"),
    "file ../../..": (_with_entry(file="../../../etc/passwd"), "leads out of the dataset folder"),
}


def _one_error_line(capsys, tool: str) -> str:
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"hamgen {tool}: error: "), err
    assert "Traceback" not in err
    return err


def _every_reader_refuses(root: Path, message: str, tmp_path: Path, capsys) -> None:
    with no_hang():
        report = validate_dataset(root)
        assert not report.ok and message in report.text(), report.text()
        assert main(["validate", str(root)]) == 1
        capsys.readouterr()
        assert main(["preview", str(root), "--out", str(tmp_path / "sheet.png")]) == 2
        assert message in _one_error_line(capsys, "preview")
        assert main(["preview", str(root), "--out", str(tmp_path / "scenes")]) == 2
        assert message in _one_error_line(capsys, "preview")
        assert main(["stats", str(root)]) == 2
        assert message in _one_error_line(capsys, "stats")
        with pytest.raises(ShardFormatError, match=re.escape(message)):
            HamgenSource(root)
    assert not (tmp_path / "sheet.png").exists()


@pytest.mark.parametrize("case", list(BAD_MANIFESTS))
def test_a_manifest_of_the_wrong_shape_is_one_error_in_every_reader(case, closed_box_dataset, tmp_path, capsys):
    edit, message = BAD_MANIFESTS[case]
    root = _copy(closed_box_dataset, tmp_path / "ds")
    _edit_manifest(root, edit)
    _every_reader_refuses(root, message, tmp_path, capsys)


@pytest.mark.parametrize("kind", ["fifo", "dev-zero", "link-outside", "directory"])
def test_a_shard_that_is_not_a_regular_file_inside_the_folder_is_refused(kind, closed_box_dataset, tmp_path,
                                                                          capsys):
    root = _copy(closed_box_dataset, tmp_path / "ds")
    shard = root / shard_name(1)
    shard.unlink()
    if kind == "fifo":
        os.mkfifo(shard)
        message = "shard is a FIFO, not a regular file"
    elif kind == "dev-zero":
        shard.symlink_to("/dev/zero")
        message = "is a link that leads out of the dataset folder (to /dev/zero)"
    elif kind == "link-outside":
        shutil.copy(closed_box_dataset / shard_name(1), tmp_path / "elsewhere.tar")
        shard.symlink_to(tmp_path / "elsewhere.tar")
        message = "is a link that leads out of the dataset folder"
    else:
        shard.mkdir()
        message = "shard is a directory, not a regular file"
    _every_reader_refuses(root, message, tmp_path, capsys)
    # The shard is named, and the counts it would have held are missing from the totals.
    assert {p.where for p in validate_dataset(root).problems} == {shard_name(1), MANIFEST_FILE}


def test_a_sidecar_that_is_a_fifo_does_not_hang_validate(closed_box_dataset, tmp_path):
    root = _copy(closed_box_dataset, tmp_path / "ds")
    sidecar = (root / shard_name(0)).with_suffix(".json")
    sidecar.unlink()
    os.mkfifo(sidecar)
    with no_hang():
        report = validate_dataset(root)
    assert [str(p) for p in report.problems] == [f"{shard_name(0)}: {sidecar}: sidecar is a FIFO, not a regular file"]


def test_a_manifest_that_is_a_fifo_is_refused_without_reading_it(closed_box_dataset, tmp_path, capsys):
    root = _copy(closed_box_dataset, tmp_path / "ds")
    (root / MANIFEST_FILE).unlink()
    os.mkfifo(root / MANIFEST_FILE)
    _every_reader_refuses(root, "dataset.json is a FIFO, not a regular file", tmp_path, capsys)


def _scene_with(index: int, edit):
    scene = closed_box_scene(index)
    edit(scene.record)
    return scene


def _view_edit(i, **changes):
    def edit(record):
        record["views"][i].update(changes)
    return edit


def _del_view_key(i, key):
    def edit(record):
        del record["views"][i][key]
    return edit


BAD_RECORDS = {
    "a view without name": (_del_view_key(1, "name"), "views[1] has no name"),
    "K a string": (_view_edit(2, K="identity"), "view 2 (v02): K is not a 3 x 3 matrix of finite numbers"),
    "cam2world 3 x 4": (_view_edit(0, cam2world=[[1, 0, 0, 0]] * 3), "view 0 (v00): cam2world is not a 4 x 4"),
    "height a string": (_view_edit(1, height="48"), "view 1 (v01): height is '48', expected an integer >= 1"),
    "persons a string": (lambda r: r.update(persons="two"), "persons is a string, expected a list"),
    "a person id a list": (lambda r: r["persons"][1].update(id=[2]), "persons[1].id is [2]"),
    "keypoints a string": (lambda r: r["persons"][0].update(keypoints2d="v00"), "person 1: keypoints2d is a string"),
    "views an object": (lambda r: r.update(views={"v00": {}}), "views is an object, expected a list"),
}


@pytest.mark.parametrize("case", list(BAD_RECORDS))
def test_a_record_of_the_wrong_types_names_scene_view_and_key(case, tmp_path, capsys):
    edit, message = BAD_RECORDS[case]
    root = write_scenes(tmp_path / "ds", [[closed_box_scene(0)], [_scene_with(1, edit)]])
    where = record_member(scene_key(1))
    with no_hang():
        report = validate_dataset(root)
        problems = [str(p) for p in report.problems]
        expected = f"{shard_name(1)}:{scene_key(1)}: {where}: {message}"
        assert any(p.startswith(expected) for p in problems), report.text()
        assert {p.where.split(":")[0] for p in report.problems} <= {shard_name(1), MANIFEST_FILE}
        assert main(["stats", str(root)]) == 2
        assert f"{where}: {message}" in _one_error_line(capsys, "stats")
        assert main(["preview", str(root), "--out", str(tmp_path / "scenes"), "--scene", "1"]) == 2
        assert f"{where}: {message}" in _one_error_line(capsys, "preview")
        skips = SkipCounter()
        with pytest.warns(RuntimeWarning, match="skipping sample"):
            items = list(HamgenSource(root).scenes(seed=0, reader=0, readers=1, skips=skips, epochs=1))
    assert [label for label, _, _ in items] == [f"synthetic/{scene_key(0)}"]
    assert skips.count == 1 and f"{where}: {message}" in skips.messages[0]


def test_a_view_record_without_a_camera_is_named_by_stats_preview_and_the_trainer(tmp_path, capsys):
    root = write_scenes(tmp_path / "ds", [[_scene_with(0, _del_view_key(1, "K"))]])
    message = f"{scene_key(0)}: view 1 (v01) has no K"
    assert "v01 lacks ['K']" in validate_dataset(root).text()
    assert main(["stats", str(root)]) == 2
    assert message in _one_error_line(capsys, "stats")
    assert main(["preview", str(root), "--out", str(tmp_path / "scenes")]) == 2
    assert "view v01 has no K or cam2world" in _one_error_line(capsys, "preview")
    skips = SkipCounter()
    with pytest.warns(RuntimeWarning), pytest.raises(ShardFormatError, match="no readable scene"):
        list(HamgenSource(root).scenes(seed=0, reader=0, readers=1, skips=skips, epochs=1))
    assert message in skips.messages[0]


def _png_claiming(width: int, height: int) -> bytes:
    """A 16-bit grey PNG header claiming ``width`` x ``height`` (valid CRCs), a few hundred bytes."""
    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * 4096)) + chunk(b"IEND", b""))


def _replace_member(shard: Path, name: str, data: bytes) -> None:
    shard.write_bytes(tar_bytes([(n, data if n == name else d) for n, d in iter_tar(shard)]))


def test_an_image_larger_than_its_record_is_refused_before_decoding(closed_box_dataset, tmp_path, capsys):
    root = _copy(closed_box_dataset, tmp_path / "ds")
    member = f"{scene_key(1)}.{view_member('v02', INST_MEMBER)}"
    _replace_member(root / shard_name(1), member, _png_claiming(12000, 12000))
    message = f"{member}: header gives 12000 x 12000 pixels, the record 64 x 48"
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    with no_hang():
        report = validate_dataset(root)
        assert f"{shard_name(1)}:{scene_key(1)}: {message}" in [str(p) for p in report.problems]
        assert main(["stats", str(root)]) == 2
        assert message in _one_error_line(capsys, "stats")
        assert main(["preview", str(root), "--out", str(tmp_path / "scenes"), "--scene", "1"]) == 2
        assert message in _one_error_line(capsys, "preview")
    # 12000^2 16-bit pixels would be 288 MB; the peak RSS (KiB) barely moved.
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss < 100_000
