"""What the generator and its workers tell each other: tasks down, events up, as frozen dataclasses.

The local pool carries them as one JSON line each (:func:`to_line` / :func:`from_line`) over a
worker's stdin and stdout; Ray carries the same objects pickled. A shard's work sends
:class:`SceneStarted` and :class:`SceneDone` per scene and ends with one :class:`ShardDone`,
:class:`ShardFailed` or :class:`RunStopped`; a worker process announces itself with :class:`WorkerReady` first.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

from datagen.recipe import Recipe
from datagen.scene import scene_seed


@dataclass(frozen=True)
class Failure:
    """A shard that could not be rendered: the scene being rendered and its scene seed when
    known (None when the worker could not start, or Ray lost the task)."""

    shard: int
    scene: int | None
    seed: int | None
    error: str

    @classmethod
    def of(cls, recipe: Recipe, shard: int, scene: int | None, error: str) -> Failure:
        """The failure of ``shard`` of ``recipe``, at ``scene`` if known: every failure record
        of a run is made here, so each names the scene's seed the same way."""
        return cls(shard, scene, None if scene is None else scene_seed(recipe.seed, scene), error)

    def __str__(self) -> str:
        where = f"shard {self.shard:06d}"
        if self.scene is not None:
            where += f", scene {self.scene} (scene seed {self.seed})"
        return f"{where}: {self.error}"


# ------------------------------------------------------------------------------ parent -> worker


@dataclass(frozen=True)
class ShardTask:
    """Render shard ``shard`` of the recipe (as :meth:`Recipe.to_dict`) into the folder ``out``."""

    recipe: dict[str, Any]
    out: str
    shard: int
    rgb: bool


@dataclass(frozen=True)
class Quit:
    """Exit after the current task."""


# ------------------------------------------------------------------------------ worker -> parent


@dataclass(frozen=True)
class WorkerReady:
    pid: int


@dataclass(frozen=True)
class SceneStarted:
    shard: int
    scene: int


@dataclass(frozen=True)
class SceneDone:
    """A scene written into its shard: its wall seconds, the worker's resident memory after it
    (MiB), and its CPU seconds per stage (``spec``, ``blender``, ``rgb``, ``data``, ``read``,
    ``record``, ``write``; see :func:`datagen.pipeline.work.render_scene`)."""

    shard: int
    scene: int
    views: int
    seconds: float
    rss_mb: float
    peak_rss_mb: float
    cpu_s: dict[str, float] = dataclasses.field(default_factory=dict)


@dataclass(frozen=True)
class ShardDone:
    """A complete shard: its sidecar (``file``, ``scenes``, ``views``, ``bytes``, ``sha256``),
    the renderer's seconds per stage over it, and whether the worker exits next (recycling)."""

    shard: int
    info: dict[str, Any]
    timings: dict[str, float]
    recycle: bool = False


@dataclass(frozen=True)
class ShardFailed:
    """A scene of the shard raised; nothing of the shard was kept. The worker exits next."""

    failure: Failure


@dataclass(frozen=True)
class RunStopped:
    """An error every shard would meet, found at shard ``shard`` (no render device, a renderer
    that cannot be made, a full disk): the run stops and nothing is retried. Nothing of the
    shard was kept; the worker exits next."""

    shard: int
    error: str


Task = ShardTask | Quit
Event = WorkerReady | SceneStarted | SceneDone | ShardDone | ShardFailed | RunStopped
ShardEnd = ShardDone | ShardFailed | RunStopped

_MESSAGES: dict[str, type] = {cls.__name__: cls for cls in (
    ShardTask, Quit, WorkerReady, SceneStarted, SceneDone, ShardDone, ShardFailed, RunStopped)}


class ProtocolError(RuntimeError):
    """A line on a worker pipe that is not a message of this module."""


def to_line(message: Task | Event) -> str:
    """``message`` as one JSON line (newline included)."""
    if type(message).__name__ not in _MESSAGES:
        raise ProtocolError(f"not a pipeline message: {message!r}")
    return json.dumps({"type": type(message).__name__, **dataclasses.asdict(message)}) + "\n"


def from_line(line: str) -> Task | Event:
    """The message :func:`to_line` wrote."""
    try:
        data = json.loads(line)
        cls = _MESSAGES[data.pop("type")]
        if cls is ShardFailed:
            data["failure"] = Failure(**data["failure"])
        return cls(**data)
    except (json.JSONDecodeError, AttributeError, KeyError, TypeError) as exc:
        raise ProtocolError(f"not a pipeline message ({type(exc).__name__}: {exc}): "
                            f"{line[:200]!r}") from None
