"""Where shards are rendered: in this process, a local pool of Blender workers, or Ray tasks.

The unit of work is one shard (a pure function of recipe and shard index,
:func:`datagen.pipeline.work.run_task`), written by whichever process renders it with the atomic
temp + rename of :class:`datagen.dataset.shards.ShardWriter`; so the result does not depend on
how shards are scheduled, and shards may finish in any order on any machine. Workers report
:mod:`datagen.pipeline.events`; each executor shows them on the :class:`Progress` and returns
the :class:`Failure` list; the caller assembles ``dataset.json``.
"""

from __future__ import annotations

import collections
import os
import signal
import socket
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from datagen.pipeline import events
from datagen.pipeline.errors import GenerateError, RunStoppedError
from datagen.pipeline.progress import Progress
from datagen.pipeline.threads import SINGLE_THREAD_ENV
from datagen.pipeline.work import RenderSession, run_task
from datagen.recipe import Recipe, WorkersRecipe


def shard_task(recipe: Recipe, out: Path, shard: int, rgb: bool) -> events.ShardTask:
    return events.ShardTask(recipe=recipe.to_dict(), out=str(out.resolve()), shard=shard, rgb=rgb)


def _show_scene(progress: Progress, event: events.Event, worker: str, pid: int) -> None:
    if isinstance(event, events.SceneDone):
        progress.scene_done(index=event.scene, views=event.views, seconds=event.seconds,
                            worker=worker, pid=pid, rss_mb=event.rss_mb,
                            peak_rss_mb=event.peak_rss_mb, cpu_s=event.cpu_s)


def _show_end(progress: Progress, end: events.ShardEnd) -> events.Failure | None:
    """Show a shard's final event; its failure, if it failed (a :class:`RunStopped` is the
    caller's to handle first)."""
    if isinstance(end, events.ShardFailed):
        return end.failure
    progress.shard_done(end.shard, end.info, end.timings)
    return None


def stopped(end: events.RunStopped) -> RunStoppedError:
    """The error that ends a run at a :class:`RunStopped` event."""
    return RunStoppedError(f"{end.error} (run stopped at shard {end.shard:06d}; "
                           "nothing was retried)")


def run_in_process(recipe: Recipe, out: Path, shards: list[int], *, rgb: bool,
                   progress: Progress, session: RenderSession | None = None) -> list[events.Failure]:
    """``--workers 0``: render here, one shard after another (debugging, profiling). Raises
    :class:`RunStoppedError` at an error every shard would meet."""
    session = RenderSession() if session is None else session
    failures = []
    for shard in shards:
        end = run_task(session, shard_task(recipe, out, shard, rgb),
                       lambda event: _show_scene(progress, event, "main", os.getpid()))
        if isinstance(end, events.RunStopped):
            raise stopped(end)
        if (failure := _show_end(progress, end)) is not None:
            failures.append(failure)
    return failures


class WorkerDied(RuntimeError):
    """A worker process that exited, was killed or broke the protocol; its shard is retried."""


class _Worker:
    """One worker process seen from the pool: send a shard, read events until it is done."""

    def __init__(self, slot: int, log_dir: Path, recycle_after: int) -> None:
        self.name = f"w{slot:02d}"
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / f"worker-{slot:02d}.log"
        with open(self.log_path, "ab") as log:  # the child keeps its own descriptor
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "datagen.pipeline.workers", str(os.getpid()),
                 str(recycle_after)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True, bufsize=1,
                env={**os.environ, **SINGLE_THREAD_ENV})
        self.pid = self.proc.pid
        self.current_scene: int | None = None
        try:
            ready = self._next_event()
        except WorkerDied:
            ready = None
        if not isinstance(ready, events.WorkerReady):
            raise WorkerDied(f"worker {self.name} did not start ({self._exit_status()}); "
                             f"see {self.log_path}")

    def _next_event(self) -> events.Event | None:
        """The next event, or None once the worker's end of the pipe is closed."""
        line = self.proc.stdout.readline()
        if not line:
            return None
        try:
            event = events.from_line(line)
        except events.ProtocolError as exc:
            self.proc.kill()
            raise WorkerDied(f"worker {self.name} (pid {self.pid}) broke the protocol ({exc}); "
                             f"see {self.log_path}") from None
        return event

    def _exit_status(self) -> str:
        rc = self.proc.wait()
        if rc < 0:
            return f"killed by {signal.Signals(-rc).name}"
        return f"exit code {rc}"

    def render(self, task: events.ShardTask, progress: Progress) -> events.ShardEnd:
        """The shard's final event; raises :class:`WorkerDied` if the process dies on the way."""
        try:
            self.proc.stdin.write(events.to_line(task))
            self.proc.stdin.flush()
        except BrokenPipeError:
            raise WorkerDied(f"worker {self.name} (pid {self.pid}) had died "
                             f"({self._exit_status()})") from None
        self.current_scene = None
        while True:
            event = self._next_event()
            if event is None:
                raise WorkerDied(f"worker {self.name} (pid {self.pid}) died "
                                 f"({self._exit_status()}); see {self.log_path}")
            if isinstance(event, events.SceneStarted):
                self.current_scene = event.scene
            elif isinstance(event, events.SceneDone):
                _show_scene(progress, event, self.name, self.pid)
            elif isinstance(event, events.ShardDone | events.ShardFailed | events.RunStopped):
                return event

    def quit(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(events.to_line(events.Quit()))
                self.proc.stdin.flush()
            except BrokenPipeError:
                pass
        self.close()

    def close(self) -> None:
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for stream in (self.proc.stdin, self.proc.stdout):
            try:
                stream.close()
            except OSError:
                pass


class LocalPool:
    """``workers`` slots, each running one worker process at a time. A worker is replaced after
    the shard in which it reaches ``recycle_after`` scenes, after a failed scene, and when it dies
    (its shard is then rendered again by a fresh worker, up to ``retries`` times). A
    :class:`RunStopped` from any worker stops the pool: no slot takes another shard, and
    :meth:`run` raises :class:`RunStoppedError` once the slots are done."""

    def __init__(self, workers: int, log_dir: Path, config: WorkersRecipe) -> None:
        self.workers = workers
        self.log_dir = Path(log_dir)
        self.config = config

    def run(self, recipe: Recipe, out: Path, shards: list[int], *, rgb: bool,
            progress: Progress) -> list[events.Failure]:
        queue = collections.deque(shards)
        lock = threading.Lock()
        failures: list[events.Failure] = []
        broken: list[str] = []
        stops: list[events.RunStopped] = []

        def next_shard() -> int | None:
            with lock:
                return queue.popleft() if queue and not broken else None

        def slot(k: int) -> None:
            worker: _Worker | None = None
            try:
                while (shard := next_shard()) is not None:
                    task = shard_task(recipe, out, shard, rgb)
                    for attempt in range(self.config.retries + 1):
                        try:
                            if worker is None:
                                worker = _Worker(k, self.log_dir, self.config.recycle_after)
                            end = worker.render(task, progress)
                        except WorkerDied as exc:
                            scene = worker.current_scene if worker is not None else None
                            starting = worker is None
                            if worker is not None:
                                worker.close()
                            worker = None
                            if starting:  # a worker that cannot even start: stop the pool
                                with lock:
                                    broken.append(str(exc))
                                    failures.append(events.Failure.of(recipe, shard, None, str(exc)))
                                return
                            if attempt < self.config.retries:
                                progress.note(f"shard {shard:06d}: {exc}; rendering it again "
                                              f"({attempt + 1}/{self.config.retries})")
                                continue
                            with lock:
                                failures.append(events.Failure.of(recipe, shard, scene, str(exc)))
                            break
                        if isinstance(end, events.RunStopped):
                            with lock:
                                stops.append(end)
                                broken.append(end.error)
                            worker.close()
                            worker = None
                            return
                        if (failure := _show_end(progress, end)) is not None:
                            with lock:
                                failures.append(failure)
                            progress.note(f"shard {shard:06d}: scene {failure.scene} "
                                          f"(scene seed {failure.seed}) failed: {failure.error}")
                        # The worker exits after a failure, or after the shard that reached K scenes.
                        if failure is not None or end.recycle:
                            worker.close()
                            worker = None
                        break
            finally:
                if worker is not None:
                    worker.quit()

        threads = [threading.Thread(target=slot, args=(k,), name=f"hamgen-slot-{k}", daemon=True)
                   for k in range(min(self.workers, len(shards)))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        if stops:
            raise stopped(min(stops, key=lambda end: end.shard))
        return failures


# ---------------------------------------------------------------------------------------- Ray


@dataclass(frozen=True)
class RayShardOutcome:
    """What a Ray task returns: the shard's events and the worker process that rendered it."""

    host: str
    pid: int
    scenes: list[events.SceneDone]
    end: events.ShardEnd

    @property
    def worker(self) -> str:
        return f"ray:{self.host}:{self.pid}"


_RAY_SESSION: dict[str, Any] = {}  # per Ray worker process: its render session and log file


def _ray_render_shard(task: events.ShardTask, log_dir: str) -> RayShardOutcome:
    """Body of the Ray task: render one shard in this (long-lived) Ray worker process."""
    if "session" not in _RAY_SESSION:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        log = os.open(Path(log_dir) / f"ray-{socket.gethostname()}-{os.getpid()}.log",
                      os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        _RAY_SESSION["session"] = RenderSession()
    scenes: list[events.SceneDone] = []
    end = run_task(_RAY_SESSION["session"], task,
                   lambda event: scenes.append(event) if isinstance(event, events.SceneDone) else None)
    return RayShardOutcome(socket.gethostname(), os.getpid(), scenes, end)


def run_ray(recipe: Recipe, out: Path, shards: list[int], *, rgb: bool, progress: Progress,
            address: str | None, workers: int, log_dir: Path) -> list[events.Failure]:
    """One Ray task per shard; a local Ray instance with ``workers`` CPUs unless ``address``
    names a cluster (``auto`` = the one this machine belongs to). ``out`` must be a folder every
    node sees (shared file system)."""
    try:
        import ray
    except ImportError:
        raise GenerateError("--executor ray needs Ray: pip install '.[ray]'") from None
    cfg = recipe.workers
    started_here = not ray.is_initialized()
    if started_here:
        env = {k: os.environ[k] for k in ("ANNY_CACHE_DIR",) if k in os.environ}
        env.update(SINGLE_THREAD_ENV)
        if address is None:
            ray.init(num_cpus=max(1, round(workers * cfg.cpus_per_task)), include_dashboard=False,
                     log_to_driver=False, runtime_env={"env_vars": env})
        else:
            ray.init(address=address, log_to_driver=False, runtime_env={"env_vars": env})
    remote = ray.remote(
        num_cpus=cfg.cpus_per_task, num_gpus=cfg.gpus_per_task, max_retries=cfg.retries,
        # Ray's own recycling: a worker process exits after this many shards.
        max_calls=max(1, cfg.recycle_after // recipe.scenes_per_shard))(_ray_render_shard)
    failures: list[events.Failure] = []
    try:
        refs = {remote.remote(shard_task(recipe, out, shard, rgb), str(log_dir.resolve())): shard
                for shard in shards}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                shard = refs.pop(ref)
                try:
                    outcome: RayShardOutcome = ray.get(ref)
                except ray.exceptions.RayError as exc:  # task error, crashed worker, ...
                    failures.append(events.Failure.of(recipe, shard, None,
                                               f"Ray task failed: {type(exc).__name__}: {exc}"))
                    continue
                for event in outcome.scenes:
                    _show_scene(progress, event, outcome.worker, outcome.pid)
                if isinstance(outcome.end, events.RunStopped):
                    for other in refs:
                        ray.cancel(other, force=True)
                    raise stopped(outcome.end)
                if (failure := _show_end(progress, outcome.end)) is not None:
                    failures.append(failure)
    finally:
        if started_here:
            ray.shutdown()
    return failures
