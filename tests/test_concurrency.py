"""Runs that share a folder, a disk that fills up, a device the machine lacks: real
``hamgen generate`` processes on a tiny recipe (renders through bpy).

Two runs on one ``--out`` started 0, 4 and 7 s apart, and six concurrent ``--shards`` slices
on a complete folder, all end rc 0 with a folder byte-identical to one run's (``--no-rgb``: the
exact passes only, so the shards themselves are byte-identical). A full disk (a tmpfs of a few
pages) and ``render.device: gpu`` without a GPU each end the run at once with one line.
"""

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from synthetic import small_tmpfs

from datagen.atomic import TMP_SUFFIX
from datagen.cli import main

pytestmark = pytest.mark.blender

RECIPE = {
    "name": "concurrent", "seed": 3, "scenes": 2, "scenes_per_shard": 1,
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 10.0]},
             "apartment_prob": 0.0, "clutter": [0.0, 0.0]},
    "persons": {"count": [1, 1]},
    "cameras": {"views": 1, "width": 64, "height": 48, "rigs": {"arc": 1.0}},
    "render": {"samples": 1, "denoise": False},
}
WAIT_S = 600


@pytest.fixture(scope="module")
def recipe_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("recipe") / "concurrent.yaml"
    path.write_text(yaml.safe_dump(RECIPE))
    return path


@pytest.fixture(scope="module")
def reference(recipe_path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reference") / "out"
    assert main(["generate", str(recipe_path), "--out", str(out), "--no-rgb"]) == 0
    return out


def folder_bytes(out: Path) -> dict[str, bytes]:
    """Every file of the dataset folder but the run logs, by name."""
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}


class Runs:
    """``hamgen generate`` subprocesses, each with its stderr in a file of its own."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.procs: list[tuple[subprocess.Popen, Path]] = []

    def start(self, recipe: Path, out: Path, *args: str) -> int:
        err = self.root / f"run-{len(self.procs)}.stderr"
        with open(err, "wb") as log:  # the child keeps its own descriptor
            proc = subprocess.Popen([sys.executable, "-m", "datagen.cli", "generate", str(recipe),
                                     "--out", str(out), *args],
                                    stdout=subprocess.DEVNULL, stderr=log)
        self.procs.append((proc, err))
        return len(self.procs) - 1

    def wait(self, k: int) -> tuple[int, str]:
        proc, err = self.procs[k]
        return proc.wait(timeout=WAIT_S), err.read_text()

    def kill_all(self) -> None:
        for proc, _ in self.procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.fixture
def runs(tmp_path):
    r = Runs(tmp_path)
    yield r
    r.kill_all()


def assert_like_reference(out: Path, reference: Path) -> None:
    assert folder_bytes(out) == folder_bytes(reference)
    leftovers = [p.name for p in out.rglob("*") if p.name.endswith((TMP_SUFFIX, ".lock"))]
    assert leftovers == [], "no temporary file or lock is left behind"


@pytest.mark.parametrize("delay_s", [0, 4, 7])
def test_two_runs_on_one_folder_end_like_one_run(reference, recipe_path, tmp_path, runs, delay_s):
    out = tmp_path / "out"
    first = runs.start(recipe_path, out, "--no-rgb")
    time.sleep(delay_s)
    second = runs.start(recipe_path, out, "--no-rgb")
    for k in (first, second):
        rc, err = runs.wait(k)
        assert rc == 0 and "Traceback" not in err, err
    assert_like_reference(out, reference)


def test_six_concurrent_slices_on_a_complete_folder(reference, recipe_path, tmp_path, runs):
    out = tmp_path / "out"
    out.mkdir()
    for name, data in folder_bytes(reference).items():
        (out / name).write_bytes(data)
    # First with recipe.json and dataset.json gone (all six write both at once), then as is.
    for missing in (("recipe.json", "dataset.json"), ()):
        for name in missing:
            (out / name).unlink()
        started = [runs.start(recipe_path, out, "--no-rgb", "--shards", s)
                   for s in ("0:1", "1:2", "0:2", "0:1", "1:2", "0:2")]
        for k in started:
            rc, err = runs.wait(k)
            assert rc == 0 and "Traceback" not in err, err
            assert err.count("complete, skipped") in (1, 2)
        assert_like_reference(out, reference)


@pytest.mark.skipif(shutil.which("mount") is None, reason="no mount command")
def test_a_full_disk_in_a_worker_is_one_line_naming_file_and_device(recipe_path, tmp_path, runs):
    # 8 pages: recipe.json, two shard locks and the worker's log fit; a 40 KB shard does not.
    with small_tmpfs(tmp_path, 32) as fs:
        out = fs / "out"
        rc, err = runs.wait(runs.start(recipe_path, out, "--no-rgb"))
        assert rc == 2 and "Traceback" not in err, err
        (line,) = [ln for ln in err.splitlines() if "error" in ln]
        assert line.startswith("hamgen generate: error: no space left on tmpfs at ")
        assert f"writing {out / 'shard-000000.tar'}" in line and "nothing was retried" in line
        assert "again" not in err and "rerun" not in err
        assert not [p for p in fs.rglob("*") if p.name.endswith((TMP_SUFFIX, ".lock"))]
        assert not list(out.glob("shard-*"))


def test_a_gpu_the_machine_lacks_stops_the_run_before_the_first_scene(tmp_path, runs):
    recipe = tmp_path / "gpu.yaml"
    recipe.write_text(yaml.safe_dump({**RECIPE, "scenes": 4, "render": {
        **RECIPE["render"], "device": "gpu"}}))
    out = tmp_path / "out"
    rc, err = runs.wait(runs.start(recipe, out, "--workers", "2"))
    if rc == 0:
        pytest.skip("this machine has a GPU Cycles can use")
    assert rc == 2 and "Traceback" not in err, err
    (line,) = [ln for ln in err.splitlines() if "error" in ln]
    assert "DeviceError: render.device is 'gpu' but Cycles finds no" in line
    assert "run stopped at shard" in line and "rerun" not in err and "again" not in err
    assert err.count("DeviceError") == 1
    assert not list(out.glob("shard-*")) and not list(out.glob("logs/*/scenes.jsonl"))
