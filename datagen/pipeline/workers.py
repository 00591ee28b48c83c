"""A Blender worker process: loads bpy once, renders whole shards, exits after K scenes.

Started by :class:`datagen.pipeline.executors.LocalPool` as ``python -m datagen.pipeline.workers PARENT_PID K``.
Protocol: one JSON task per line on stdin (``{"op": "shard", "recipe": {...}, "out": DIR,
"shard": N, "rgb": bool}`` or ``{"op": "quit"}``); one JSON event per line back on the *original*
stdout: ``ready``, ``start`` (a scene begins), ``scene`` (one done, with memory), ``shard`` (its
sidecar; ``recycle: true`` when it exits next, having rendered K scenes), ``failed`` (scene
index, seed, error; it exits next).
File descriptor 1 is then pointed at the log (stderr), so whatever Blender prints goes to the
worker's log file instead of corrupting the event stream.

The process dies with its parent (``PR_SET_PDEATHSIG``), so a generator killed with SIGKILL
leaves no orphan still writing a shard that the rerun renders again.
"""

from __future__ import annotations

import ctypes
import json
import os
import resource
import signal
import sys
import traceback
from pathlib import Path
from typing import IO, Any

PR_SET_PDEATHSIG = 1
# Scene building (Anny in torch, numpy) sums in an order that depends on the BLAS/OpenMP thread
# count, which changes the last bit of the scene JSON's floats. Every worker, local or Ray, runs
# that part with one thread, so the scene JSON is identical whatever the executor or machine
# size. (Cycles has its own threads and ignores these.)
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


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


def die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to SIGKILL us when the parent goes; exit now if it is already gone."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)


class RenderSession:
    """A Blender renderer reused across shards while the render settings stay the same."""

    def __init__(self) -> None:
        self._key: str | None = None
        self._renderer = None

    def renderer(self, recipe, rgb: bool):
        from datagen.blender.renderer import BlenderRenderer, render_settings

        key = json.dumps([recipe.to_dict()["render"], rgb], sort_keys=True)
        if key != self._key:
            self._renderer = BlenderRenderer(render_settings(recipe.render, rgb=rgb))
            self._key = key
        return self._renderer

    def take_timings(self) -> dict[str, float]:
        """Render timings since the last call (build, rgb, data passes, read), in seconds."""
        if self._renderer is None:
            return {}
        import dataclasses

        timings = dataclasses.asdict(self._renderer.timings)
        self._renderer.timings = type(self._renderer.timings)()
        return timings


def run_task(session: RenderSession, task: dict[str, Any], send) -> dict[str, Any]:
    """Render one shard task, reporting through ``send``; returns the final event."""
    from datagen.pipeline.generate import SceneFailure, render_shard
    from datagen.recipe import recipe_from_dict

    recipe = recipe_from_dict(task["recipe"])
    shard = int(task["shard"])

    def on_start(index: int) -> None:
        send({"event": "start", "shard": shard, "scene": index})

    def on_scene(index: int, views: int, seconds: float) -> None:
        rss, peak = memory_mb()
        send({"event": "scene", "shard": shard, "scene": index, "views": views,
              "seconds": seconds, "rss_mb": rss, "peak_rss_mb": peak})

    try:
        info = render_shard(recipe, Path(task["out"]), shard,
                            session.renderer(recipe, bool(task["rgb"])),
                            on_scene_start=on_start, on_scene=on_scene)
    except SceneFailure as exc:
        traceback.print_exc()
        return {"event": "failed", "shard": shard, "scene": exc.index, "seed": exc.seed,
                "error": exc.error}
    return {"event": "shard", "shard": shard, "info": info, "timings": session.take_timings()}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parent_pid, recycle_after = int(argv[0]), int(argv[1])
    die_with_parent(parent_pid)
    events: IO[str] = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # Blender writes to fd 1 from C; send it to the log with everything else
    sys.stdout = sys.stderr

    def send(event: dict[str, Any]) -> None:
        events.write(json.dumps(event) + "\n")
        events.flush()

    print(f"worker pid {os.getpid()} started (recycle after {recycle_after} scenes)", flush=True)
    session = RenderSession()
    send({"event": "ready", "pid": os.getpid()})
    rendered = 0
    for line in sys.stdin:
        task = json.loads(line)
        if task.get("op") == "quit":
            break
        result = run_task(session, task, send)
        if result["event"] == "failed":
            send(result)
            break  # Blender's state after a failed scene is unknown: start afresh
        rendered += result["info"]["scenes"]
        result["recycle"] = rendered >= recycle_after
        send(result)
        if result["recycle"]:
            print(f"worker pid {os.getpid()}: {rendered} scenes rendered, recycling", flush=True)
            break
    print(f"worker pid {os.getpid()} exits", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
