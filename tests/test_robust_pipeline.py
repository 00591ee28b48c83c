"""The generation pipeline against hostile folders, full disks and concurrent writers, without
Blender: temporary names, shard locks, the merged manifest, a truncated tar, errors every scene
would meet, and ENOSPC on a real (tiny) tmpfs."""

import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from synthetic import box_scene, small_tmpfs

from datagen.atomic import (
    HOST,
    TMP_SUFFIX,
    DiskFullError,
    atomic_write_bytes,
    atomic_write_json,
    remove_stale_temps,
    temp_owner,
)
from datagen.cli import main
from datagen.dataset.shards import (
    ShardFormatError,
    ShardWriter,
    ViewData,
    iter_samples,
    iter_tar,
    shard_name,
    shard_paths,
)
from datagen.pipeline import generate as generate_module
from datagen.pipeline.errors import GenerateError, RunStoppedError
from datagen.pipeline.events import RunStopped, WorkerReady, from_line, to_line
from datagen.pipeline.executors import run_in_process, shard_task
from datagen.pipeline.generate import assemble_manifest, shard_is_complete
from datagen.pipeline.locks import LockOwner, ShardLocks, lock_path
from datagen.pipeline.progress import Progress
from datagen.pipeline.work import RenderSession, render_one_scene
from datagen.pipeline.workers import serve
from datagen.recipe import recipe_from_dict

RECIPE_DICT = {
    "name": "robust", "seed": 5, "scenes": 2, "scenes_per_shard": 1,
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 11.0]},
             "apartment_prob": 0.0, "clutter": [0.0, 0.0]},
    "persons": {"count": [1, 1]},
    "cameras": {"views": 1, "width": 32, "height": 24, "rigs": {"arc": 1.0}},
}
RECIPE = recipe_from_dict(RECIPE_DICT)


def dead_pid() -> int:
    """The pid of a process of this host that has exited (and been reaped)."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def temps(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob(f"*{TMP_SUFFIX}"))


# ------------------------------------------------------------------------ temporary names


def test_each_write_has_a_temporary_name_of_its_own_and_leaves_none(tmp_path, monkeypatch):
    target = tmp_path / "dataset.json"
    seen = []
    real_replace = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: seen.append(Path(a)) or real_replace(a, b))
    atomic_write_json(target, {"a": 1})
    atomic_write_json(target, {"a": 2})
    assert json.loads(target.read_text()) == {"a": 2}
    assert len(set(seen)) == 2 and all(p.parent == tmp_path for p in seen)
    assert temp_owner(seen[0], "dataset.json") == (HOST, os.getpid())
    assert temps(tmp_path) == []

    class Boom(Exception):
        pass

    monkeypatch.setattr(os, "fsync", lambda fd: (_ for _ in ()).throw(Boom()))
    with pytest.raises(Boom):
        atomic_write_bytes(target, b"never")
    assert json.loads(target.read_text()) == {"a": 2} and temps(tmp_path) == []


def test_stale_temporary_files_are_those_of_dead_processes_of_this_host(tmp_path):
    name = "recipe.json"
    dead = tmp_path / f"{name}.{HOST}.{dead_pid()}.0a0b0c0d{TMP_SUFFIX}"
    live = tmp_path / f"{name}.{HOST}.{os.getpid()}.0a0b0c0d{TMP_SUFFIX}"
    other_host = tmp_path / f"{name}.other.host.{dead_pid()}.0a0b0c0d{TMP_SUFFIX}"
    old_style = tmp_path / f"{name}{TMP_SUFFIX}"
    other_file = tmp_path / f"dataset.json.{HOST}.{dead_pid()}.0a0b0c0d{TMP_SUFFIX}"
    for p in (dead, live, other_host, old_style, other_file):
        p.write_bytes(b"x")
    assert temp_owner(other_host, name) == ("other.host", int(other_host.name.split(".")[-3]))
    assert temp_owner(old_style, name) is None
    assert remove_stale_temps(tmp_path, name) == [dead]
    assert sorted(remove_stale_temps(tmp_path, name, any_owner=True)) == sorted(
        [live, other_host, old_style])
    assert [p.name for p in tmp_path.iterdir()] == [other_file.name]


# ------------------------------------------------------------------------------ shard locks


def test_a_shard_lock_is_held_by_one_run_and_released(tmp_path):
    with ShardLocks(tmp_path) as mine, ShardLocks(tmp_path) as theirs:
        assert mine.claim(3) is None
        holder = theirs.claim(3)
        assert holder == mine.owner and str(holder) == f"{HOST} pid {os.getpid()}"
        assert LockOwner.from_bytes(lock_path(tmp_path, 3).read_bytes()) == mine.owner
        mine.release(3)
        assert not lock_path(tmp_path, 3).exists()
        assert theirs.claim(3) is None
        assert mine.claim(4) is None
    assert list(tmp_path.iterdir()) == [], "leaving the block releases every lock"


def test_a_lock_of_a_dead_process_is_broken_at_once(tmp_path):
    path = lock_path(tmp_path, 0)
    path.write_bytes(LockOwner(HOST, dead_pid(), None, "t").to_bytes())
    with ShardLocks(tmp_path) as locks:
        assert locks.claim(0) is None
        assert LockOwner.from_bytes(path.read_bytes()) == locks.owner
    # A live pid whose process started at another time is a reused pid: stale as well.
    reused = LockOwner.this_process()
    path.write_bytes(LockOwner(HOST, reused.pid, (reused.start or 0) + 1, "t").to_bytes())
    with ShardLocks(tmp_path) as locks:
        assert locks.claim(0) is None


def test_a_lock_of_another_host_is_stale_only_once_it_stops_changing(tmp_path):
    path = lock_path(tmp_path, 0)
    path.write_bytes(LockOwner("elsewhere", 1, None, "t").to_bytes())
    with ShardLocks(tmp_path, stale_after_s=0.3) as locks:
        assert locks.claim(0).host == "elsewhere"
        for _ in range(3):  # its holder's heartbeat: the file keeps changing
            time.sleep(0.15)
            os.utime(path, ns=(time.time_ns(), time.time_ns()))
            assert locks.claim(0) is not None
        time.sleep(0.4)
        assert locks.claim(0) is None, "unchanged for stale_after_s: broken"


def test_the_holder_touches_its_locks(tmp_path):
    with ShardLocks(tmp_path, heartbeat_s=0.05) as locks:
        locks.claim(0)
        path = lock_path(tmp_path, 0)
        os.utime(path, (0, 0))
        time.sleep(0.3)
        assert path.stat().st_mtime > 0


def test_concurrent_processes_never_hold_one_shard_at_once(tmp_path):
    """Four processes claim twelve shards; each records entering and leaving its shards: no two
    ever overlap on one shard, and each shard was taken."""
    script = (
        "import json, os, sys, time\n"
        "from pathlib import Path\n"
        "from datagen.pipeline.locks import ShardLocks\n"
        "out = Path(sys.argv[1])\n"
        "with ShardLocks(out) as locks:\n"
        "    for shard in range(12):\n"
        "        if locks.claim(shard) is None:\n"
        "            with open(out / 'log', 'a') as f:\n"
        "                f.write(json.dumps([shard, os.getpid(), 'in']) + '\\n')\n"
        "            time.sleep(0.02)\n"
        "            with open(out / 'log', 'a') as f:\n"
        "                f.write(json.dumps([shard, os.getpid(), 'out']) + '\\n')\n"
        "            locks.release(shard)\n")
    procs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path)]) for _ in range(4)]
    assert all(p.wait(timeout=120) == 0 for p in procs)
    inside: dict[int, int] = {}
    taken = set()
    for line in (tmp_path / "log").read_text().splitlines():
        shard, pid, what = json.loads(line)
        if what == "in":
            assert shard not in inside, f"shard {shard} held by {inside.get(shard)} and {pid}"
            inside[shard] = pid
            taken.add(shard)
        else:
            assert inside.pop(shard) == pid
    assert taken == set(range(12))
    assert not list(tmp_path.glob("*.lock*"))


# ------------------------------------------------------------- a fake renderer, fake sessions


class FakeTimings:
    build_s = 0.0


class NoiseRenderer:
    """Views of noise (RGB that does not compress) at the cameras' sizes, 2 m deep, no person."""

    def __init__(self) -> None:
        self.timings = FakeTimings()
        self.rng = np.random.default_rng(0)

    def render(self, spec):
        views = []
        for cam in spec.cameras:
            h, w = cam.height, cam.width
            views.append(ViewData(
                name=cam.name, rgb=self.rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
                depth=np.full((h, w), 2.0, np.float32), inst=np.zeros((h, w), np.uint16),
                body=np.zeros((h, w), np.uint16), dp=np.zeros((h, w, 6), np.float32)))
        return views


def session_raising(exc: Exception) -> RenderSession:
    def make(recipe, rgb):
        raise exc

    return RenderSession(make)


def progress_in(tmp_path: Path) -> Progress:
    return Progress(2, log_dir=tmp_path / "logs", stream=open(os.devnull, "w"))


# -------------------------------------------------- errors that hold for every scene (item 15)


class NoGpu(RuntimeError):
    pass


def test_a_renderer_that_cannot_be_made_stops_the_run_before_the_first_scene(tmp_path):
    session = session_raising(NoGpu("render.device is 'gpu' but Cycles finds no device"))
    with pytest.raises(RunStoppedError) as info:
        run_in_process(RECIPE, tmp_path, [0, 1], rgb=True, progress=progress_in(tmp_path),
                       session=session)
    text = str(info.value)
    assert "\n" not in text and "NoGpu: render.device is 'gpu'" in text
    assert "shard 000000" in text and "rerun" not in text
    assert not list(tmp_path.glob("shard-*")) and not (tmp_path / "logs" / "scenes.jsonl").exists()


def test_a_worker_reports_a_setup_error_once_and_exits(tmp_path):
    tasks = "".join(to_line(shard_task(RECIPE, tmp_path, s, True)) for s in (0, 1))
    events = io.StringIO()
    serve(io.StringIO(tasks), events, 10, session_raising(NoGpu("no GPU")))
    got = [from_line(line) for line in events.getvalue().splitlines()]
    assert [type(e) for e in got] == [WorkerReady, RunStopped]
    assert got[1] == RunStopped(0, "NoGpu: no GPU")
    assert from_line(to_line(got[1])) == got[1]


# ------------------------------------------------------------------ folder contents (item 12)


@pytest.fixture
def recipe_file(tmp_path) -> Path:
    path = tmp_path / "robust.yaml"
    path.write_text(yaml.safe_dump(RECIPE_DICT))
    return path


def one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    (line,) = err.strip().splitlines()
    assert line.startswith("hamgen generate: error: ")
    return line


@pytest.mark.parametrize("content", [b"{not json", b"\xff\xfe\x00", b"[1, 2]", b'{"recipe_sha256": 5}'])
def test_a_corrupt_recipe_lock_is_one_clear_error(tmp_path, recipe_file, capsys, content):
    out = tmp_path / "out"
    out.mkdir()
    (out / "recipe.json").write_bytes(content)
    assert main(["generate", str(recipe_file), "--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert "recipe.json" in line and "--force" in line
    assert (out / "recipe.json").read_bytes() == content and temps(out) == []


def test_out_that_is_a_file_is_one_clear_error(tmp_path, recipe_file, capsys):
    out = tmp_path / "a-file"
    out.write_text("x")
    assert main(["generate", str(recipe_file), "--out", str(out)]) == 2
    assert "is a file, not a folder" in one_error_line(capsys)
    assert main(["generate", str(recipe_file), "--out", str(out / "below")]) == 2
    assert "cannot make the folder" in one_error_line(capsys)
    with pytest.raises(GenerateError, match="cannot make the folder"):
        render_one_scene(RECIPE, out, 0, renderer=NoiseRenderer())


def write_shards(out: Path, count: int = 2) -> list[dict]:
    infos = []
    for shard in range(count):
        with ShardWriter(out, shard) as writer:
            writer.add(box_scene(shard, views=1, size=(32, 24)))
        infos.append(json.loads((out / shard_name(shard)).with_suffix(".json").read_text()))
    return infos


@pytest.mark.parametrize("sidecar", ["[1, 2]", "null", "{not json", '{"file": 3}', ""])
def test_a_sidecar_that_is_not_a_record_makes_its_shard_incomplete(tmp_path, sidecar):
    write_shards(tmp_path)
    (tmp_path / "shard-000001.json").write_text(sidecar)
    assert shard_is_complete(tmp_path, 0) and not shard_is_complete(tmp_path, 1)
    assert assemble_manifest(tmp_path, RECIPE) is None
    assert not (tmp_path / "dataset.json").exists()


def test_the_manifest_merges_and_never_drops_or_zeroes_an_entry(tmp_path, monkeypatch):
    monkeypatch.setattr(generate_module, "generator_info", lambda: {"version": "test"})
    monkeypatch.setattr(generate_module, "manifest_extra", dict)
    infos = write_shards(tmp_path)
    first = assemble_manifest(tmp_path, RECIPE)
    assert first["shards"] == infos and all(e["bytes"] > 0 for e in first["shards"])
    # A sidecar gone (another run re-rendering it, a careless rm): its listed entry is kept.
    (tmp_path / "shard-000000.json").unlink()
    assert assemble_manifest(tmp_path, RECIPE) == first
    # A sidecar claiming an empty file is no entry; a tar replaced by an empty file neither.
    (tmp_path / "shard-000000.json").write_text(json.dumps({**infos[0], "bytes": 0}))
    assert assemble_manifest(tmp_path, RECIPE) == first
    (tmp_path / shard_name(1)).write_bytes(b"")
    assert assemble_manifest(tmp_path, RECIPE) is None
    assert json.loads((tmp_path / "dataset.json").read_text()) == first, "left as it was"


# -------------------------------------------------------------------- truncated tar (item 4)


def test_a_truncated_or_foreign_tar_is_the_readers_error_naming_the_shard(tmp_path):
    write_shards(tmp_path, 1)
    whole = (tmp_path / shard_name(0)).read_bytes()
    assert len(list(iter_tar(tmp_path / shard_name(0)))) > 3
    cases = {"truncated": whole[: len(whole) // 2 + 100], "header-only": whole[:300],
             "not-a-tar": os.urandom(4096), "gzip": b"\x1f\x8b" + os.urandom(2000)}
    for label, data in cases.items():
        path = tmp_path / f"{label}.tar"
        path.write_bytes(data)
        with pytest.raises(ShardFormatError, match=f"{label}.tar: not a readable shard tar"):
            list(iter_samples(path))
    with tarfile.open(tmp_path / "empty.tar", "w"):
        pass
    assert list(iter_tar(tmp_path / "empty.tar")) == []


# -------------------------------------------------------------- a full disk (item 2), tmpfs


def fill(mount: Path, leave_kib: int) -> None:
    """Fill the file system at ``mount`` but about ``leave_kib`` KiB."""
    st = os.statvfs(mount)
    free = st.f_bavail * st.f_frsize
    (mount / "filler").write_bytes(b"\0" * max(0, free - leave_kib * 1024))


needs_mount = pytest.mark.skipif(shutil.which("mount") is None, reason="no mount command")


@needs_mount
def test_a_full_disk_is_one_error_naming_file_and_device_and_leaves_no_temp(tmp_path):
    with small_tmpfs(tmp_path, 64) as fs:
        target = fs / "big.bin"
        with pytest.raises(DiskFullError) as info:
            atomic_write_bytes(target, b"x" * 200_000)
        assert str(info.value) == f"no space left on tmpfs at {fs} (device " + \
            str(info.value).split("(device ")[1].split(")")[0] + f") writing {target}"
        assert not target.exists() and temps(fs) == []
        with (pytest.raises(DiskFullError, match=rf"tmpfs at {fs} .* writing {fs / shard_name(0)}"),
              ShardWriter(fs, 0) as writer):
            for index in range(40):
                writer.add(box_scene(index % 4))
        assert list(fs.iterdir()) == []


@needs_mount
def test_a_full_disk_stops_the_run_once_with_nothing_retried(tmp_path):
    with small_tmpfs(tmp_path, 128) as fs:
        fill(fs, 8)
        session = RenderSession(lambda recipe, rgb: NoiseRenderer())
        with pytest.raises(RunStoppedError) as info:
            run_in_process(recipe_from_dict({**RECIPE_DICT, "cameras": {
                **RECIPE_DICT["cameras"], "width": 168, "height": 112}}), fs, [0, 1], rgb=True,
                progress=progress_in(tmp_path), session=session)
        text = str(info.value)
        assert "\n" not in text and f"no space left on tmpfs at {fs}" in text
        assert f"writing {fs / shard_name(0)}" in text and "nothing was retried" in text
        assert temps(fs) == [] and not (fs / shard_name(0)).exists()


@needs_mount
def test_a_full_disk_while_writing_the_recipe_lock_is_one_line(tmp_path, recipe_file, capsys):
    with small_tmpfs(tmp_path, 64) as fs:
        out = fs / "out"
        out.mkdir()
        fill(fs, 0)
        assert main(["generate", str(recipe_file), "--out", str(out)]) == 2
        line = one_error_line(capsys)
        assert f"no space left on tmpfs at {fs}" in line and f"writing {out / 'recipe.json'}" in line
        assert temps(fs) == [] and list(out.iterdir()) == []


def test_a_killed_runs_lock_on_a_finished_shard_is_cleared_by_the_next_run(tmp_path, capsys):
    infos = write_shards(tmp_path)
    manifest = {"recipe_sha256": RECIPE.sha256(), "shards": infos, "format": "x"}
    (tmp_path / "dataset.json").write_text(json.dumps(manifest))
    atomic_write_json(tmp_path / "recipe.json", {"recipe_sha256": RECIPE.sha256()})
    lock_path(tmp_path, 0).write_bytes(LockOwner(HOST, dead_pid(), None, "t").to_bytes())
    assert generate_module.generate(RECIPE, tmp_path) == manifest, "left as it was"
    assert capsys.readouterr().err.count("complete, skipped") == 2
    assert not list(tmp_path.glob("*.lock*")) and temps(tmp_path) == []


@pytest.mark.parametrize(("content", "says"), [
    (b"[1, 2]", "the top level is a list"), (b"\xff\xfe{", "not UTF-8 text"),
    (b"{", "not valid JSON"),
    (json.dumps({"format": "hamgen-shards/1", "shards": [{"file": "../x.tar"}]}).encode(),
     "leads out of the dataset folder")])
def test_load_manifest_and_shard_paths_refuse_a_bad_dataset_json(tmp_path, content, says):
    (tmp_path / "dataset.json").write_bytes(content)
    with pytest.raises(ShardFormatError, match=says):
        shard_paths(tmp_path)
