"""The work itself, the same in every executor: one scene (spec -> render -> :class:`SceneData`)
and one shard (its scenes -> tar + sidecar), reported as :mod:`datagen.pipeline.events`.

The renderer is anything shaped like :class:`Renderer`: in a worker the Blender one, reused
across shards by a :class:`RenderSession`; in tests a fake.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import resource
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

from datagen.atomic import NO_SPACE, DiskFullError, disk_full
from datagen.dataset.covisibility import covisibility
from datagen.dataset.shards import SceneData, ShardWriter, ViewData, scene_key
from datagen.people.keypoints import keypoints2d as people_keypoints2d
from datagen.pipeline.errors import GenerateError, SceneFailure
from datagen.pipeline.events import (
    Event,
    Failure,
    RunStopped,
    SceneDone,
    SceneStarted,
    ShardDone,
    ShardEnd,
    ShardFailed,
    ShardTask,
)
from datagen.recipe import Recipe, recipe_from_dict
from datagen.rooms.lighting import clipped_share
from datagen.scene import build_scene, scene_seed
from datagen.spec import SceneSpec


class StageTimings(Protocol):
    """A dataclass of wall/CPU seconds per render stage (``build_s``, ``rgb_s``, ``data_s``,
    ``read_s``, ...), accumulated until it is replaced by a fresh instance."""

    __dataclass_fields__: ClassVar[dict[str, Any]]


@runtime_checkable
class Renderer(Protocol):
    """What the work needs of a renderer (:class:`datagen.blender.renderer.BlenderRenderer` is
    one): the views of a scene, each with (H, W, 3) uint8 ``rgb``, (H, W) float32 planar
    ``depth`` (0 = no hit), (H, W) uint16 ``inst`` and ``body``, (H, W, 6) float32 ``dp``, in
    the order of ``spec.cameras``; and its stage timings so far."""

    timings: StageTimings

    def render(self, spec: SceneSpec) -> list[ViewData]: ...


RendererFactory = Callable[[Recipe, bool], Renderer]


def blender_renderer(recipe: Recipe, rgb: bool) -> Renderer:
    """The Blender renderer for the recipe's ``render`` section (``rgb=False``: data passes only).
    The render device is chosen here, so that a device the machine lacks fails once, before the
    first scene (:class:`~datagen.pipeline.events.RunStopped`), not once per scene."""
    from datagen.blender.renderer import BlenderRenderer, render_settings, select_device

    settings = render_settings(recipe.render, rgb=rgb)
    select_device(settings.device)
    return BlenderRenderer(settings)


class RenderSession:
    """One renderer for a worker process, made again only when the render settings change."""

    def __init__(self, make_renderer: RendererFactory = blender_renderer) -> None:
        self._make_renderer = make_renderer
        self._key: str | None = None
        self._renderer: Renderer | None = None

    def renderer(self, recipe: Recipe, rgb: bool) -> Renderer:
        key = json.dumps([recipe.to_dict()["render"], rgb], sort_keys=True)
        if key != self._key or self._renderer is None:
            self._renderer = self._make_renderer(recipe, rgb)
            self._key = key
        return self._renderer

    def take_timings(self) -> dict[str, float]:
        """Render timings since the last call, in seconds by stage."""
        if self._renderer is None:
            return {}
        timings = dataclasses.asdict(self._renderer.timings)
        self._renderer.timings = type(self._renderer.timings)()
        return timings


def memory_mb() -> tuple[float, float]:
    """(current resident set, peak resident set) of this process, in MiB."""
    rss = peak = 0.0
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    rss = int(line.split()[1]) / 1024
                elif line.startswith("VmHWM:"):
                    peak = int(line.split()[1]) / 1024
    except OSError:  # not Linux: ru_maxrss is KiB on Linux, bytes on macOS; peak only
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / (1024 * 1024)
        rss = peak
    return rss, peak


# ---------------------------------------------------------------------------------- one scene


def keypoints2d(spec: SceneSpec, views: list[ViewData]) -> dict[int, dict[str, list]]:
    """Per person, per view: [u, v, visible] with visible 0 = out of frame, 1 = occluded,
    2 = visible (depth-tested against the rendered depth, see datagen/people/keypoints.py).
    Each view projects the people as its own video frame shows them."""
    out: dict[int, dict[str, list]] = {p.id: {} for p in spec.persons}
    for cam, view in zip(spec.cameras, views):
        for pid, per_view in people_keypoints2d(spec.persons_at(cam.frame), [cam], [view.depth]).items():
            out[pid].update(per_view)
    return out


def scene_record(spec: SceneSpec, views: list[ViewData]) -> dict[str, Any]:
    """The scene JSON: the spec's record plus what is measured on the render (2D keypoints,
    the (N, N) view co-visibility, each view's clipped share for the exposure check of
    docs/rooms.md)."""
    record = spec.to_json()
    kp = keypoints2d(spec, views)
    for person in record["persons"]:
        person["keypoints2d"] = kp[person["id"]]
    record["covisibility"] = covisibility(spec.cameras, [v.depth for v in views]).round(4).tolist()
    for view_record, view in zip(record["views"], views):
        view_record["clipped_share"] = round(clipped_share(view.rgb), 5)
    return record


# The renderer's CPU-second timings that a scene's cost is split by; the rest of its render
# call is the Blender scene build (reset, room, people, cameras) and the render setup.
RENDER_CPU_STAGES = {"rgb": "rgb_cpu_s", "data": "data_cpu_s", "read": "read_cpu_s"}


def _cpu_timings(renderer: Renderer) -> dict[str, float]:
    # getattr: a renderer that does not time a stage (a test's fake) spent nothing on it.
    return {stage: float(getattr(renderer.timings, key, 0.0))
            for stage, key in RENDER_CPU_STAGES.items()}


def render_scene(recipe: Recipe, index: int, renderer: Renderer,
                 cpu_s: dict[str, float] | None = None) -> SceneData:
    """Build and render scene ``index``: a pure function of (recipe, index). Any error is
    raised as :class:`SceneFailure` naming the scene and its seed.

    ``cpu_s``, when given, receives this process's CPU seconds (all threads) per stage:
    ``spec`` (:func:`build_scene`), ``blender`` (the renderer's scene build and setup),
    ``rgb``, ``data`` (the annotation renders), ``read`` (decoding them), ``record`` (2D
    keypoints, co-visibility, clipped shares)."""
    try:
        c0 = time.process_time()
        spec = build_scene(recipe, index)
        c1 = time.process_time()
        before = _cpu_timings(renderer)
        views = renderer.render(spec)
        c2 = time.process_time()
        after = _cpu_timings(renderer)
        record = scene_record(spec, views)
        c3 = time.process_time()
    except Exception as exc:
        raise SceneFailure(index, scene_seed(recipe.seed, index),
                           f"{type(exc).__name__}: {exc}") from exc
    if cpu_s is not None:
        passes = {stage: after[stage] - before[stage] for stage in RENDER_CPU_STAGES}
        cpu_s.update(spec=c1 - c0, blender=max(c2 - c1 - sum(passes.values()), 0.0), **passes,
                     record=c3 - c2)
    return SceneData(index=index, record=record, views=views)


def render_one_scene(recipe: Recipe, out: str | Path, index: int, *, rgb: bool = True,
                     renderer: Renderer | None = None) -> Path:
    """Render scene ``index`` alone, in this process, into ``out/scenes/scene-NNNNNNN.tar``
    (same members as in a shard): for re-rendering the scene a failure report names."""
    if not 0 <= index < recipe.scenes:
        raise GenerateError(f"--scene {index} is outside the recipe's scenes 0..{recipe.scenes - 1}")
    folder = Path(out) / "scenes"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GenerateError(f"--out {out}: cannot make the folder {folder} ({exc.strerror})") from None
    renderer = blender_renderer(recipe, rgb) if renderer is None else renderer
    path = folder / f"{scene_key(index)}.tar"
    try:
        with ShardWriter(folder, index, path=path) as writer:
            writer.add(render_scene(recipe, index, renderer))
    except DiskFullError as exc:
        raise GenerateError(str(exc)) from None
    return path


# ---------------------------------------------------------------------------------- one shard


def shard_scenes(recipe: Recipe, shard: int) -> range:
    """The global scene indices of shard ``shard``."""
    start = shard * recipe.scenes_per_shard
    return range(start, min(start + recipe.scenes_per_shard, recipe.scenes))


def render_shard(recipe: Recipe, out: Path, shard: int, renderer: Renderer,
                 send: Callable[[Event], None] = lambda event: None) -> dict[str, Any]:
    """Render shard ``shard`` into ``out`` (temp name, renamed when complete, then its sidecar);
    returns the sidecar. Sends :class:`SceneStarted` and :class:`SceneDone` for each scene; a
    failing scene raises :class:`SceneFailure` and leaves no file of the shard."""
    writer = ShardWriter(out, shard)
    try:
        for index in shard_scenes(recipe, shard):
            send(SceneStarted(shard, index))
            t0 = time.perf_counter()
            cpu_s: dict[str, float] = {}
            scene = render_scene(recipe, index, renderer, cpu_s)
            c0 = time.process_time()
            writer.add(scene)
            cpu_s["write"] = time.process_time() - c0
            rss, peak = memory_mb()
            send(SceneDone(shard, index, len(scene.views), time.perf_counter() - t0, rss, peak,
                           {stage: round(s, 3) for stage, s in cpu_s.items()}))
    except BaseException:
        writer.abort()
        raise
    return writer.close()


def _log_traceback() -> None:
    """The current exception's traceback into the worker's log, unless the log cannot be
    written (it may be on the disk that just filled up): the event says what happened."""
    with contextlib.suppress(OSError):
        traceback.print_exc()


def _disk_full(exc: BaseException | None) -> DiskFullError | None:
    """``exc`` or its cause as a full-disk error, if it is one."""
    while exc is not None:
        if isinstance(exc, DiskFullError):
            return exc
        if isinstance(exc, OSError) and exc.errno in NO_SPACE:
            if exc.filename:
                return disk_full(exc.filename, exc)
            return DiskFullError(exc.errno, f"no space left on a device ({exc})")
        exc = exc.__cause__
    return None


def run_task(session: RenderSession, task: ShardTask, send: Callable[[Event], None]) -> ShardEnd:
    """Render one shard task with the session's renderer, sending the scenes' events; returns
    the shard's final event (the caller sends it): :class:`RunStopped` for what every shard
    would meet (a renderer that cannot be made, a full disk), before or instead of its scenes."""
    recipe = recipe_from_dict(task.recipe)
    try:
        renderer = session.renderer(recipe, task.rgb)
    except Exception as exc:  # noqa: BLE001 -- made from the render settings alone: any error holds for every scene
        _log_traceback()
        return RunStopped(task.shard, f"{type(exc).__name__}: {exc}")
    try:
        info = render_shard(recipe, Path(task.out), task.shard, renderer, send)
    except SceneFailure as exc:
        _log_traceback()  # the report names the scene, the log says where
        if (full := _disk_full(exc)) is not None:
            return RunStopped(task.shard, str(full))
        return ShardFailed(Failure.of(recipe, task.shard, exc.index, exc.error))
    except OSError as exc:
        if (full := _disk_full(exc)) is None:
            raise
        _log_traceback()
        return RunStopped(task.shard, str(full))
    return ShardDone(task.shard, info, session.take_timings())
