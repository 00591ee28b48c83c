"""A Blender worker process: loads bpy once, renders whole shards, exits after K scenes.

Started by :class:`datagen.pipeline.executors.LocalPool` as
``python -m datagen.pipeline.workers PARENT_PID K``, with
:data:`datagen.pipeline.threads.SINGLE_THREAD_ENV` in its environment. Protocol
(:mod:`datagen.pipeline.events`, one JSON line per message): tasks on stdin (:class:`ShardTask`,
or :class:`Quit`); events back on the *original* stdout: :class:`WorkerReady`, then per shard
:class:`SceneStarted` / :class:`SceneDone` per scene and :class:`ShardDone` (``recycle`` set when
it exits next, having rendered K scenes) or :class:`ShardFailed` (it exits next: Blender's state
after a failed scene is unknown). File descriptor 1 is then pointed at the log (stderr), so
whatever Blender prints goes to the worker's log file instead of corrupting the event stream.

The process dies with its parent (``PR_SET_PDEATHSIG``), so a generator killed with SIGKILL
leaves no orphan still writing a shard that the rerun renders again.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import os
import signal
import sys
from typing import IO

from datagen.pipeline.events import (
    Event,
    Quit,
    ShardDone,
    ShardTask,
    WorkerReady,
    from_line,
    to_line,
)
from datagen.pipeline.work import RenderSession, run_task

PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Ask the kernel to SIGKILL us when the parent goes; exit now if it is already gone."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:
        os._exit(1)


def say(message: str) -> None:
    """One line into the worker's log; a log that cannot be written (a full disk) is no reason
    to die: the events tell the generator what happened."""
    with contextlib.suppress(OSError):
        print(message, flush=True)


def serve(tasks: IO[str], events: IO[str], recycle_after: int,
          session: RenderSession | None = None) -> int:
    """Render the shard tasks read from ``tasks`` until :class:`Quit`, end of input, a failed
    shard, or the shard in which ``recycle_after`` scenes are reached; events go to ``events``.
    Returns the number of scenes rendered."""
    session = RenderSession() if session is None else session

    def send(event: Event) -> None:
        events.write(to_line(event))
        events.flush()

    send(WorkerReady(os.getpid()))
    rendered = 0
    for line in tasks:
        task = from_line(line)
        if isinstance(task, Quit):
            break
        if not isinstance(task, ShardTask):
            raise TypeError(f"a worker takes ShardTask or Quit, not {type(task).__name__}")
        end = run_task(session, task, send)
        if not isinstance(end, ShardDone):
            send(end)
            break
        rendered += end.info["scenes"]
        end = dataclasses.replace(end, recycle=rendered >= recycle_after)
        send(end)
        if end.recycle:
            say(f"worker pid {os.getpid()}: {rendered} scenes rendered, recycling")
            break
    return rendered


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parent_pid, recycle_after = int(argv[0]), int(argv[1])
    die_with_parent(parent_pid)
    events: IO[str] = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # Blender writes to fd 1 from C; send it to the log with everything else
    sys.stdout = sys.stderr
    say(f"worker pid {os.getpid()} started (recycle after {recycle_after} scenes)")
    serve(sys.stdin, events, recycle_after)
    say(f"worker pid {os.getpid()} exits")
    return 0


if __name__ == "__main__":
    sys.exit(main())
