"""Hostile input to the trainer (issue 20): data whose every view is undecodable stops with one
error instead of looping, checkpoint fields of the wrong type name the file, overrides stand
anywhere among the options, and a time-bounded run's progress follows the time."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
import tarfile
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from synthetic import box_scene, tiny_config, write_dataset, write_manifest

from datagen.dataset.format import RGB_MEMBER
from datagen.dataset.shards import encode_scene, shard_name
from training.cli import main, parse_args
from training.data import PairStream, SourceSpec, StreamConfig
from training.data.pairs import RecordError, covisibility
from training.data.sources import WARN_FIRST
from training.data.stream import BoundedSkips, UnreadableData
from training.engine import CheckpointError, Trainer, load_checkpoint, load_model
from training.engine.loop import _previous_heldout_init
from training.engine.sinks import JsonlSink, ProgressSink, run_progress

ROOT = Path(__file__).resolve().parents[1]
FIT = ["--resolution", "84x56", "--threads", "1", "train.progress=false", "train.tensorboard=false",
       "train.previews=0", "loss.seg_points=64", "loss.match_max=64", "data.shuffle_buffer=2"]


def write_undecodable_dataset(root: Path, scenes: int = 2) -> Path:
    """A dataset whose scene JSON parses but every view's RGB member is cut to a third."""
    root.mkdir(parents=True, exist_ok=True)
    path = root / shard_name(0)
    with tarfile.open(path, "w", format=tarfile.USTAR_FORMAT) as tar:
        for index in range(scenes):
            for name, data in encode_scene(box_scene(index)):
                if name.endswith(RGB_MEMBER):
                    data = data[: len(data) // 3]
                info = tarfile.TarInfo(name)
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))
    write_manifest(root, [{"file": path.name, "scenes": scenes, "views": 3 * scenes,
                           "bytes": path.stat().st_size, "sha256": "-"}])
    return root


@pytest.fixture(scope="module")
def undecodable(tmp_path_factory) -> Path:
    return write_undecodable_dataset(tmp_path_factory.mktemp("undecodable") / "ds")


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("good") / "ds", n_shards=1, per_shard=2)


# ------------------------------------------------------------------ item 8: no endless skipping

def test_undecodable_views_stop_the_stream_with_few_warnings(undecodable):
    limit = 64
    stream = PairStream([SourceSpec(str(undecodable))], batch_size=2,
                        config=StreamConfig(resolutions=((56, 42),), max_failures=limit))
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        with pytest.raises(UnreadableData, match=f"{limit} samples in a row could not be read") as err:
            next(iter(stream))
    assert str(undecodable) in str(err.value) and "not a readable PNG" in str(err.value)
    skips = [w for w in shown if "skipping sample" in str(w.message)]
    # the first few one by one, then one per doubling of the count: 8, 16, 32
    assert len(skips) == WARN_FIRST + 3, [str(w.message) for w in skips]
    assert "32 skipped so far" in str(skips[-1].message)


def test_bounded_skips_counts_failures_in_a_row():
    skips = BoundedSkips(3, "data")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        skips.skip("a")
        skips.skip("b")
        skips.succeeded()
        skips.skip("c")
        skips.skip("d")
        with pytest.raises(UnreadableData, match=r"data: 3 samples in a row .*\(5 skipped in all\); the last: e"):
            skips.skip("e")
    assert skips.messages == ["a", "b", "c", "d", "e"]


def test_a_bad_scene_among_good_ones_does_not_stop_the_stream(tmp_path):
    # scene 2's v01 is cut: at most 4 of its 6 pairs fail, one after another
    ds = write_dataset(tmp_path / "one-bad", n_shards=2, per_shard=2, corrupt=2)
    stream = PairStream([SourceSpec(str(ds))], batch_size=2,
                        config=StreamConfig(resolutions=((56, 42),), shuffle_buffer=0, pairs_per_scene=6,
                                            max_failures=5))
    it = iter(stream)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = [next(it) for _ in range(12)]
    assert got[-1][2]["skipped"] >= 4


def test_scenes_without_a_view_pair_stop_the_stream(tmp_path):
    ds = write_dataset(tmp_path / "single-view", n_shards=1, per_shard=2, views=1)
    stream = PairStream([SourceSpec(str(ds))], batch_size=1,
                        config=StreamConfig(resolutions=((56, 42),), max_failures=10))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(UnreadableData, match="no view pair to train on"):
            next(iter(stream))


@pytest.mark.parametrize("record, key", [
    ({"views": [{"name": "v00", "cam2world": "abc"}, {"name": "v01"}]}, r"views\[0\]\.cam2world"),
    ({"views": [{"name": "v00", "cam2world": [[1, 0], [0, 1]]}]}, r"views\[0\]\.cam2world: shape"),
    ({"views": "v00"}, "views: not a list"),
    ({"views": [{"name": "v00", "cam2world": np.eye(4).tolist()}], "persons": "bob"}, "persons: not a list"),
    ({"views": [{"name": "v00", "cam2world": np.eye(4).tolist()}], "persons": [{"keypoints2d": {"v00": 3}}]},
     r"persons\[0\]\.keypoints2d\['v00'\]"),
    ([1, 2], "a list, not an object"),
])
def test_malformed_records_are_one_record_error_naming_the_key(record, key):
    with pytest.raises(RecordError, match=key):
        covisibility(record)


def test_fit_on_undecodable_data_is_one_error_line(undecodable, tmp_path, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(["fit", "--data", str(undecodable), "--out", str(tmp_path / "o"), "--steps", "2",
                   "data.max_failures=20", *FIT])
    err = capsys.readouterr().err
    assert rc == 1
    assert [line for line in err.splitlines() if line.startswith("hamtrain fit: error:")] == [
        line for line in err.splitlines() if "error" in line]
    assert "20 samples in a row could not be read" in err and "Traceback" not in err


def test_fit_with_loader_workers_on_undecodable_data_ends_with_the_same_line(undecodable, tmp_path):
    # a DataLoader worker's error comes back as its traceback: the CLI still says one line
    args = [sys.executable, "-m", "training.cli", "fit", "--data", str(undecodable), "--out", str(tmp_path / "o"),
            "--steps", "2", "--workers", "1", *FIT]
    proc = subprocess.run(args, check=False, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)},
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr[-2000:]
    errors = [line for line in proc.stderr.splitlines() if line.startswith("hamtrain fit: error:")]
    assert len(errors) == 1 and "200 samples in a row could not be read" in errors[0]
    assert "Traceback" not in proc.stderr
    assert len(proc.stderr.splitlines()) < 60  # the warnings are rate-limited, not one per sample


# ------------------------------------------------------------------ item 10: checkpoint fields

@pytest.fixture(scope="module")
def checkpoint(good, tmp_path_factory) -> Path:
    """A real checkpoint of an untrained tiny model (step 0)."""
    path = tmp_path_factory.mktemp("ckpt") / "checkpoint.pt"
    Trainer.from_config(tiny_config(good)).save(path)
    return path


def _damaged(checkpoint: Path, tmp_path: Path, **fields) -> Path:
    state = torch.load(checkpoint, weights_only=True)
    for key, value in fields.items():
        if key == "config_model":
            state["config"]["model"] = value
        else:
            state[key] = value
    path = tmp_path / "checkpoint.pt"
    torch.save(state, path)
    return path


@pytest.mark.parametrize("fields, says", [
    ({"config": [1, 2]}, "field 'config' is a list"),
    ({"step": "3"}, "field 'step' is '3' (str)"),
    ({"step": True}, "field 'step' is True (bool)"),
    ({"step": -1}, "field 'step' is -1"),
    ({"model": [0]}, "field 'model' is a list"),
    ({"optimizer": None}, "field 'optimizer' is a NoneType"),
    ({"config_model": "tiny"}, "field 'config.model' is a str"),
])
def test_checkpoint_fields_of_the_wrong_type_name_the_file_and_field(checkpoint, tmp_path, good, fields, says):
    path = _damaged(checkpoint, tmp_path, **fields)
    with pytest.raises(CheckpointError, match=re.escape(says)) as err:
        load_checkpoint(path)
    assert str(path) in str(err.value)
    with pytest.raises(CheckpointError, match=str(path)):
        load_model(path)
    with pytest.raises(CheckpointError, match="--no-resume") as err:
        Trainer.from_config(tiny_config(good)).resume(path)
    assert says in str(err.value)


def test_state_dicts_that_do_not_fit_suggest_starting_afresh(checkpoint, tmp_path, good):
    path = _damaged(checkpoint, tmp_path, optimizer={"state": 3, "param_groups": "x"})
    with pytest.raises(CheckpointError, match=rf"{path}: does not fit the model .*--no-resume"):
        Trainer.from_config(tiny_config(good)).resume(path)


def test_fit_cli_on_a_damaged_checkpoint_says_which_file_and_no_resume_starts_afresh(
        checkpoint, good, tmp_path, capsys):
    out = tmp_path / "run"
    out.mkdir()
    path = _damaged(checkpoint, out, step="3")
    assert main(["fit", "--data", str(good), "--out", str(out), "--steps", "1", *FIT]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "'step'" in err and "--no-resume" in err
    assert main(["fit", "--data", str(good), "--out", str(out), "--steps", "1", "--no-resume", *FIT]) == 0
    assert load_checkpoint(path)["step"] == 1


def test_a_half_written_log_line_does_not_stop_a_resume(tmp_path):
    log = tmp_path / "log.jsonl"
    log.write_text('{"step": 1, "loss": 1.0}\n{"step": 2, "loss": 2.0}\n[3]\n{"step": "x"}\n{"step": 3, "lo')
    JsonlSink(log, start_step=2).close()
    assert [json.loads(line)["step"] for line in log.read_text().splitlines()] == [1, 2]


@pytest.mark.parametrize("text, found", [
    ('{"heldout_init": {"regr": 0.5}}', {"regr": 0.5}),
    ('{"heldout_init": {"regr": 0.', None), ("[1, 2]", None), ('{"heldout_init": "x"}', None), (b"\xff\xfe", None),
])
def test_an_unreadable_summary_means_measuring_the_heldout_start_again(tmp_path, text, found):
    path = tmp_path / "summary.json"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    assert _previous_heldout_init(path) == found
    assert _previous_heldout_init(tmp_path / "absent.json") is None


# ------------------------------------------------------------------ item 13: overrides anywhere

@pytest.mark.parametrize("argv, overrides", [
    (["fit", "a.b=1", "--out", "o", "c.d=2"], ["a.b=1", "c.d=2"]),
    (["fit", "a.b=1", "e.f=3", "--out", "o", "--steps", "3", "c.d=2", "a.b=4"], ["a.b=1", "e.f=3", "c.d=2", "a.b=4"]),
    (["fit", "--out", "o", "--steps", "3", "a.b=1"], ["a.b=1"]),
    (["fit", "--out", "o"], []),
])
def test_fit_overrides_stand_anywhere_in_command_line_order(argv, overrides):
    args = parse_args(argv)
    assert args.overrides == overrides and args.out == "o"


def test_unknown_options_are_still_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        parse_args(["fit", "a.b=1", "--out", "o", "--bogus", "c.d=2"])
    assert exc.value.code == 2 and "unrecognized arguments: --bogus" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parse_args(["infer", "stray=1"])


def test_fit_runs_with_an_override_before_the_options(good, tmp_path):
    out = tmp_path / "o"
    assert main(["fit", "train.seed=3", "--data", str(good), "--out", str(out), "data.pairs_per_scene=2",
                 "--steps", "1", *FIT]) == 0
    config = json.loads((out / "summary.json").read_text())["config"]
    assert config["train"]["seed"] == 3 and config["data"]["pairs_per_scene"] == 2


# ------------------------------------------------------------------ item 14: honest progress

def test_run_progress_follows_whichever_limit_comes_first():
    # 3 minutes with a 100000-step budget (what `make demo` runs): the time decides
    fraction, left = run_progress(60.0, 5, 0, 100000, 3.0)
    assert fraction == pytest.approx(1 / 3) and left == pytest.approx(120.0)
    # 10 steps of an hour's budget, 5 done in 10 s: the steps decide
    fraction, left = run_progress(10.0, 5, 0, 10, 60.0)
    assert fraction == pytest.approx(0.5) and left == pytest.approx(10.0)
    # a resumed run extrapolates from its own steps only
    assert run_progress(10.0, 105, 100, 110, None) == (pytest.approx(0.5), pytest.approx(10.0))
    assert run_progress(0.0, 0, 0, 10, None) == (0.0, None)  # nothing to extrapolate from yet
    assert run_progress(200.0, 7, 0, 100000, 3.0) == (1.0, 0.0)  # past the deadline


def test_progress_bar_of_a_time_bounded_run_shows_the_time_left():
    now = [0.0]
    out = io.StringIO()
    sink = ProgressSink(100000, 0, minutes=3.0, clock=lambda: now[0], file=out)
    for step, t in ((1, 20.0), (2, 40.0), (3, 60.0)):
        now[0] = t
        sink.scalars(step, "train", {"loss": 1.0, "pairs_s": 2.0})
    assert sink.bar.n == pytest.approx(100 / 3)
    sink.bar.refresh()
    text = out.getvalue().split("\r")[-1]
    assert text.lstrip().startswith("33%") and "02:00 left" in text and "step 3/100000" in text
    sink.close()
    steps_only = ProgressSink(10, 2, file=io.StringIO())
    steps_only.scalars(3, "train", {"loss": 1.0, "pairs_s": 2.0})
    assert (steps_only.bar.n, steps_only.bar.total) == (3, 10)
    steps_only.close()
