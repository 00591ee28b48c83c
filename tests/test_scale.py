"""Shards at scale: the result does not depend on how it was made.

One uninterrupted single-worker run is the reference; a run killed with SIGKILL mid-shard and
rerun, a two-worker run, a run whose worker was killed, a Ray run on a local instance with two
workers, and a Ray run whose worker process was killed mid-shard must all give byte-identical
scene JSON and annotation members, and RGB within the sampler's noise.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from datagen.atomic import temp_owner
from datagen.cli import main
from datagen.dataset.codecs import decode_png
from datagen.dataset.shards import iter_tar, load_manifest
from datagen.dataset.validate import validate_dataset

pytestmark = pytest.mark.blender

RECIPE = {
    "name": "scale", "seed": 11, "scenes": 3, "scenes_per_shard": 1,
    # One small furnished room: the rooms engine at its lightest, to keep renders quick.
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 11.0]},
             "apartment_prob": 0.0, "clutter": [0.0, 0.3]},
    "persons": {"count": [1, 2]},
    "cameras": {"views": 2, "width": 64, "height": 48, "rigs": {"arc": 1.0}},
    "render": {"samples": 2, "denoise": False},
    "workers": {"recycle_after": 2},
}
WAIT_S = 600  # generous: a loaded CI machine renders these tiny scenes slowly


@pytest.fixture(scope="module")
def recipe_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("recipe") / "scale.yaml"
    path.write_text(yaml.safe_dump(RECIPE))
    return path


@pytest.fixture(scope="module")
def reference(recipe_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference") / "out"
    assert main(["generate", str(recipe_path), "--out", str(out), "--workers", "1"]) == 0
    return out


def members(out: Path) -> dict[str, bytes]:
    return {name: data for entry in load_manifest(out)["shards"]
            for name, data in iter_tar(out / entry["file"])}


def assert_same_dataset(reference: Path, other: Path) -> None:
    ref, got = members(reference), members(other)
    assert len(ref) == 3 * (1 + 2 * 5)
    assert_same_members(ref, got)
    assert not list(other.rglob("*.tmp")), "no temporary file is left behind"
    assert not list(other.glob("*.lock")), "no shard lock is left behind"
    report = validate_dataset(other)
    assert report.ok, report.text()


def assert_same_members(ref: dict[str, bytes], got: dict[str, bytes]) -> None:
    assert sorted(ref) == sorted(got)
    for name, data in ref.items():
        if name.endswith(".rgb.png"):
            a, b = decode_png(data).astype(float), decode_png(got[name]).astype(float)
            assert a.max() > 0 and np.abs(a - b).mean() <= 2.0, name
        elif name.endswith(".json") and data != got[name]:
            # Only what is measured on the RGB render may differ, within the sampler's noise.
            a, b = json.loads(data), json.loads(got[name])
            for va, vb in zip(a["views"], b["views"]):
                assert abs(va.pop("clipped_share", 0) - vb.pop("clipped_share", 0)) < 0.01, name
            assert a == b, name
        else:  # depth, inst, body, dp (and the scene JSON when RGB agrees): bit for bit
            assert data == got[name], name


@pytest.fixture
def generator():
    """Start ``hamgen generate`` as a subprocess; whatever a test leaves running is killed."""
    procs = []

    def start(recipe_path: Path, out: Path, *args: str) -> subprocess.Popen:
        with open(out.parent / f"{out.name}.stderr", "wb") as log:  # the child keeps its own fd
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "datagen.cli", "generate", str(recipe_path), "--out",
                 str(out), *args], stdout=subprocess.DEVNULL, stderr=log))
        return procs[-1]

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def wait_for(condition, proc: subprocess.Popen, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert proc.poll() is None, f"generator ended (rc {proc.returncode}) before {what}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def worker_pids(out: Path) -> list[int]:
    pids = []
    for log in out.glob("logs/*/worker-*.log"):
        for line in log.read_text(errors="replace").splitlines():
            if line.startswith("worker pid ") and line.endswith("scenes)"):
                pids.append(int(line.split()[2]))
    return pids


def gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # a zombie no one reaped has stopped all the same


def test_kill_9_mid_shard_then_rerun_matches_an_uninterrupted_run(reference, recipe_path,
                                                                   tmp_path, capsys, generator):
    out = tmp_path / "killed"
    proc = generator(recipe_path, out, "--workers", "2")
    # Mid-shard: one shard complete, another one's temporary file open.
    wait_for(lambda: any(out.glob("shard-*.json")) and any(out.glob("shard-*.tar.*.tmp")),
             proc, "a complete shard and a shard being written")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert list(out.glob("*.tmp")) and not (out / "dataset.json").exists()
    pids = worker_pids(out)
    assert len(pids) == 2
    deadline = time.monotonic() + 10
    while not all(gone(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert all(gone(p) for p in pids), "workers die with the generator"

    assert main(["generate", str(recipe_path), "--out", str(out), "--workers", "2"]) == 0
    assert "complete, skipped" in capsys.readouterr().err
    assert_same_dataset(reference, out)


def test_a_worker_killed_mid_shard_is_replaced_and_the_shard_rendered_again(
        reference, recipe_path, tmp_path, generator):
    out = tmp_path / "crash"
    # The same recipe (the workers section is not part of its hash) without recycling, so that
    # exactly the killed worker is replaced.
    unrecycled = tmp_path / "unrecycled.yaml"
    unrecycled.write_text(yaml.safe_dump({**RECIPE, "workers": {"recycle_after": 10}}))
    proc = generator(unrecycled, out, "--workers", "1")
    wait_for(lambda: worker_pids(out) and any(out.glob("shard-*.tar.*.tmp")), proc,
             "a worker writing a shard")
    os.kill(worker_pids(out)[0], signal.SIGKILL)
    assert proc.wait(timeout=WAIT_S) == 0
    err = (tmp_path / "crash.stderr").read_text()
    assert "died (killed by SIGKILL)" in err and "rendering it again" in err
    assert len(worker_pids(out)) == 2
    assert_same_dataset(reference, out)


def test_two_local_workers_and_two_ray_workers_match_one_worker(reference, recipe_path, tmp_path):
    import ray  # the optional extra; CI installs it, so this runs for real

    assert not ray.is_initialized()
    out = tmp_path / "ray"
    assert main(["generate", str(recipe_path), "--out", str(out), "--executor", "ray",
                 "--workers", "2"]) == 0
    assert not ray.is_initialized(), "the local Ray instance is shut down afterwards"
    assert_same_dataset(reference, out)
    ray_logs = list(out.glob("logs/*/ray-*.log"))
    assert ray_logs, "each Ray worker process logs to the dataset's log folder"
    scenes_log = next(out.glob("logs/*/scenes.jsonl")).read_text()
    assert scenes_log.count('"worker": "ray:') == 3


def shard_writers(out: Path) -> list[int]:
    """Pids of the processes writing a shard now (each temporary file's name holds its pid)."""
    pids = []
    for tmp in out.glob("shard-*.tar.*.tmp"):
        owner = temp_owner(tmp, tmp.name.split(".tar.")[0] + ".tar")
        if owner is not None:
            pids.append(owner[1])
    return pids


def test_a_ray_worker_killed_mid_shard_is_retried_and_the_run_matches(reference, recipe_path,
                                                                      tmp_path, generator):
    pytest.importorskip("ray")
    out = tmp_path / "ray-killed"
    proc = generator(recipe_path, out, "--executor", "ray", "--workers", "2")
    wait_for(lambda: any(out.glob("logs/*/ray-*.log")) and shard_writers(out), proc,
             "a Ray worker writing a shard")
    victim = shard_writers(out)[0]
    assert any(out.glob(f"logs/*/ray-*-{victim}.log")), "the writer is a Ray worker process"
    os.kill(victim, signal.SIGKILL)
    assert proc.wait(timeout=WAIT_S) == 0, (tmp_path / "ray-killed.stderr").read_text()
    assert gone(victim)
    assert_same_dataset(reference, out)


def test_one_scene_rendered_alone_matches_its_shard(reference, recipe_path, tmp_path):
    """What a failure report suggests: ``--scene N`` rebuilds exactly scene N."""
    out = tmp_path / "alone"
    proc = subprocess.run([sys.executable, "-m", "datagen.cli", "generate", str(recipe_path),
                           "--out", str(out), "--scene", "1"], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    alone = dict(iter_tar(out / "scenes" / "scene-0000001.tar"))
    ref = {k: v for k, v in members(reference).items() if k.startswith("scene-0000001.")}
    assert len(ref) == 1 + 2 * 5
    assert_same_members(ref, alone)
    assert not (out / "dataset.json").exists() and not list(out.glob("shard-*"))
