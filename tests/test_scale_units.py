"""Pieces of the scale machinery that need no Blender: progress output, the workers section."""

import io
import json

import pytest

from datagen.pipeline.events import Failure
from datagen.pipeline.progress import Progress, format_seconds
from datagen.recipe import RecipeError, recipe_from_dict


def test_progress_reports_rates_eta_and_logs_each_scene(tmp_path):
    stream = io.StringIO()
    progress = Progress(4, views_per_scene=2, log_dir=tmp_path / "logs", stream=stream)
    progress.scene_done(index=7, views=2, seconds=1.5, worker="w01", pid=42, rss_mb=700.0,
                        peak_rss_mb=712.5)
    progress.shard_done(3, {"scenes": 1, "views": 2, "bytes": 2_500_000},
                        {"build_s": 1.0, "rgb_s": 2.0, "data_s": 0.5, "read_s": 0.1})
    progress.note("shard 000004: complete, skipped")
    progress.close()
    text = stream.getvalue()
    first = text.splitlines()[0]
    assert first.startswith("scene 7 (w01): [") and "1/4 scenes" in first
    assert "scenes/s" in first and "views/s" in first and "ETA" in first
    assert "shard 000003: 1 scenes, 2 views, 2.5 MB" in text
    assert "render time: build 1.0 s, rgb 2.0 s" in text
    (entry,) = [json.loads(line) for line in (tmp_path / "logs" / "scenes.jsonl").read_text().splitlines()]
    assert entry["scene"] == 7 and entry["pid"] == 42 and entry["peak_rss_mb"] == 712.5


def test_format_seconds():
    assert format_seconds(5) == "0:05" and format_seconds(125) == "2:05"
    assert format_seconds(3725) == "1:02:05"


def test_failure_names_scene_and_seed():
    text = str(Failure(shard=8, scene=17, seed=123, error="ValueError: boom"))
    assert text == "shard 000008, scene 17 (scene seed 123): ValueError: boom"
    assert str(Failure(8, None, None, "worker died")) == "shard 000008: worker died"


def test_workers_section_is_checked_and_left_out_of_the_recipe_hash():
    base = recipe_from_dict({"name": "x"})
    other = recipe_from_dict({"name": "x", "workers": {"recycle_after": 3, "retries": 0}})
    assert other.workers.recycle_after == 3 and base.workers.recycle_after == 20
    assert base.sha256() == other.sha256(), "how shards are made does not change what they hold"
    assert base.sha256() != recipe_from_dict({"name": "x", "seed": 1}).sha256()
    with pytest.raises(RecipeError, match=r"recipe\.workers\.recycle_after"):
        recipe_from_dict({"workers": {"recycle_after": 0}})
    with pytest.raises(RecipeError, match=r"recipe\.workers\.recycle: unknown key"):
        recipe_from_dict({"workers": {"recycle": 2}})
