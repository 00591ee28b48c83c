"""The pipeline without Blender: messages, the work on scenes and shards with a fake renderer,
the worker's serving loop, and the failure record."""

import dataclasses
import io
import json

import numpy as np
import pytest

from datagen.dataset.shards import ViewData, iter_shard, shard_name
from datagen.pipeline.events import (
    Failure,
    ProtocolError,
    Quit,
    SceneDone,
    SceneStarted,
    ShardDone,
    ShardFailed,
    ShardTask,
    WorkerReady,
    from_line,
    to_line,
)
from datagen.pipeline.executors import run_in_process, shard_task
from datagen.pipeline.generate import shard_is_complete
from datagen.pipeline.progress import Progress
from datagen.pipeline.work import Renderer, RenderSession
from datagen.pipeline.workers import serve
from datagen.recipe import recipe_from_dict
from datagen.scene import scene_seed

RECIPE = recipe_from_dict({
    "name": "fake", "seed": 5, "scenes": 3, "scenes_per_shard": 1,
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 11.0]},
             "apartment_prob": 0.0, "clutter": [0.0, 0.0]},
    "persons": {"count": [1, 1]},
    "cameras": {"views": 2, "width": 32, "height": 24, "rigs": {"arc": 1.0}},
})


@dataclasses.dataclass
class FakeTimings:
    build_s: float = 0.0


class FakeRenderer:
    """Every pixel 2 m away, no person visible; scenes in ``fail_on`` raise."""

    def __init__(self, fail_on: tuple[int, ...] = ()) -> None:
        self.timings = FakeTimings()
        self.fail_on = fail_on

    def render(self, spec):
        if spec.index in self.fail_on:
            raise ValueError("boom")
        self.timings.build_s += 1.0
        views = []
        for cam in spec.cameras:
            h, w = cam.height, cam.width
            views.append(ViewData(
                name=cam.name, rgb=np.full((h, w, 3), 128, np.uint8),
                depth=np.full((h, w), 2.0, np.float32), inst=np.zeros((h, w), np.uint16),
                body=np.zeros((h, w), np.uint16), dp=np.zeros((h, w, 6), np.float32)))
        return views


def fake_session(fail_on: tuple[int, ...] = ()) -> RenderSession:
    return RenderSession(lambda recipe, rgb: FakeRenderer(fail_on))


def test_every_message_survives_the_pipe():
    failure = Failure(shard=2, scene=5, seed=99, error="ValueError: boom")
    messages = [ShardTask(recipe=RECIPE.to_dict(), out="/data", shard=2, rgb=False), Quit(),
                WorkerReady(pid=7), SceneStarted(2, 5), SceneDone(2, 5, 2, 1.25, 700.0, 712.5),
                ShardDone(2, {"file": "shard-000002.tar", "scenes": 1}, {"rgb_s": 0.5}, True),
                ShardFailed(failure)]
    for message in messages:
        line = to_line(message)
        assert line.endswith("\n") and line.count("\n") == 1
        assert from_line(line) == message
    for bad in ("not json\n", '{"type": "Nope"}\n', '{"type": "SceneStarted", "shard": 1}\n',
                '["SceneStarted"]\n'):
        with pytest.raises(ProtocolError, match="not a pipeline message"):
            from_line(bad)


def test_failure_record_names_the_scene_seed():
    failure = Failure.of(RECIPE, 1, 4, "ValueError: boom")
    assert failure == Failure(1, 4, scene_seed(RECIPE.seed, 4), "ValueError: boom")
    assert str(failure) == f"shard 000001, scene 4 (scene seed {failure.seed}): ValueError: boom"
    assert Failure.of(RECIPE, 1, None, "worker died").seed is None


def test_shards_render_on_any_renderer_and_a_failing_scene_costs_only_its_shard(tmp_path):
    stream = io.StringIO()
    progress = Progress(3, views_per_scene=2, log_dir=tmp_path / "logs", stream=stream)
    failures = run_in_process(RECIPE, tmp_path, [0, 1, 2], rgb=True, progress=progress,
                              session=fake_session(fail_on=(1,)))
    assert failures == [Failure.of(RECIPE, 1, 1, "ValueError: boom")]
    assert not (tmp_path / shard_name(1)).exists() and not list(tmp_path.glob("*.tmp"))
    for shard in (0, 2):
        assert shard_is_complete(tmp_path, shard)
        (scene,) = iter_shard(tmp_path / shard_name(shard))
        record = scene.record
        assert record["scene"] == shard and record["seed"] == scene_seed(RECIPE.seed, shard)
        assert [v["clipped_share"] for v in record["views"]] == [0.0, 0.0]
        assert np.array(record["covisibility"]).shape == (2, 2)
        for person in record["persons"]:
            assert set(person["keypoints2d"]) == {"v00", "v01"}
        np.testing.assert_array_equal(scene.views[0].depth, 2.0)
    # One renderer for the session, its timings handed over (and reset) once per shard.
    assert progress.timings == {"build_s": 2.0}
    logged = [json.loads(line) for line in (tmp_path / "logs" / "scenes.jsonl").read_text().splitlines()]
    assert [e["scene"] for e in logged] == [0, 2] and {e["worker"] for e in logged} == {"main"}
    # A shard whose tar no longer matches its sidecar is not complete (it is rendered again).
    tar = tmp_path / shard_name(2)
    tar.write_bytes(tar.read_bytes()[:-512])
    assert not shard_is_complete(tmp_path, 2)


def serve_lines(tmp_path, tasks, recycle_after, fail_on=()):
    events = io.StringIO()
    rendered = serve(io.StringIO("".join(to_line(t) for t in tasks)), events, recycle_after,
                     fake_session(fail_on))
    return rendered, [from_line(line) for line in events.getvalue().splitlines()]


def test_worker_serves_shards_until_it_has_rendered_k_scenes(tmp_path):
    tasks = [shard_task(RECIPE, tmp_path, shard, True) for shard in range(3)]
    rendered, events = serve_lines(tmp_path, tasks, recycle_after=2)
    assert rendered == 2
    assert [type(e) for e in events] == [WorkerReady, SceneStarted, SceneDone, ShardDone,
                                         SceneStarted, SceneDone, ShardDone]
    assert [e.recycle for e in events if isinstance(e, ShardDone)] == [False, True]
    assert [e.info["file"] for e in events if isinstance(e, ShardDone)] == [shard_name(0),
                                                                            shard_name(1)]
    assert not (tmp_path / shard_name(2)).exists(), "the recycled worker takes no more tasks"


def test_worker_stops_after_a_failed_shard_or_quit(tmp_path):
    tasks = [shard_task(RECIPE, tmp_path, shard, True) for shard in range(2)]
    rendered, events = serve_lines(tmp_path, tasks, recycle_after=10, fail_on=(0,))
    assert rendered == 0
    assert [type(e) for e in events] == [WorkerReady, SceneStarted, ShardFailed]
    assert events[-1].failure == Failure.of(RECIPE, 0, 0, "ValueError: boom")
    assert not list(tmp_path.glob("shard-*")), "nothing after a failure: Blender starts afresh"
    rendered, events = serve_lines(tmp_path, [Quit(), tasks[1]], recycle_after=10)
    assert rendered == 0 and [type(e) for e in events] == [WorkerReady]


def test_the_session_keeps_its_renderer_while_the_settings_stay():
    made = []
    session = RenderSession(lambda recipe, rgb: made.append(rgb) or FakeRenderer())
    first = session.renderer(RECIPE, True)
    assert session.renderer(RECIPE, True) is first and made == [True]
    assert session.renderer(RECIPE, False) is not first and made == [True, False]
    other = recipe_from_dict({**RECIPE.to_dict(), "render": {"samples": 3}})
    session.renderer(other, False)
    assert made == [True, False, False]


def test_the_blender_renderer_is_a_renderer():
    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    renderer = BlenderRenderer(RenderSettings())
    assert isinstance(renderer, Renderer) and dataclasses.is_dataclass(renderer.timings)
    assert not isinstance(object(), Renderer)
