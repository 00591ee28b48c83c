"""Where shards are rendered: in this process, a local pool of Blender workers, or Ray tasks.

The unit of work is one shard (a pure function of recipe and shard index), written by whichever
process renders it with the atomic temp + rename of :class:`datagen.dataset.shards.ShardWriter`; so the
result does not depend on how shards are scheduled, and shards may finish in any order on any
machine. Each executor returns the :class:`Failure` list; the caller assembles ``dataset.json``.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from datagen.pipeline.progress import Progress
from datagen.pipeline.workers import SINGLE_THREAD_ENV
from datagen.recipe import Recipe, WorkersRecipe


@dataclasses.dataclass
class Failure:
    shard: int
    scene: int | None  # the scene being rendered, when known
    seed: int | None  # its scene seed
    error: str

    def __str__(self) -> str:
        where = f"shard {self.shard:06d}"
        if self.scene is not None:
            where += f", scene {self.scene} (scene seed {self.seed})"
        return f"{where}: {self.error}"


def _task(recipe: Recipe, out: Path, shard: int, rgb: bool) -> dict[str, Any]:
    return {"op": "shard", "recipe": recipe.to_dict(), "out": str(out.resolve()),
            "shard": shard, "rgb": rgb}


def run_in_process(recipe: Recipe, out: Path, shards: list[int], *, rgb: bool,
                   progress: Progress) -> list[Failure]:
    """``--workers 0``: render here, one shard after another (debugging, profiling)."""
    from datagen.pipeline.workers import RenderSession, run_task

    session = RenderSession()
    failures = []
    for shard in shards:
        result = run_task(session, _task(recipe, out, shard, rgb),
                          lambda event: _report(event, progress, "main", os.getpid()))
        if result["event"] == "failed":
            failures.append(Failure(shard, result["scene"], result["seed"], result["error"]))
        else:
            progress.shard_done(shard, result["info"], result["timings"])
    return failures


def _report(event: dict[str, Any], progress: Progress, worker: str, pid: int) -> None:
    if event["event"] == "scene":
        progress.scene_done(index=event["scene"], views=event["views"],
                            seconds=event["seconds"], worker=worker, pid=pid,
                            rss_mb=event["rss_mb"], peak_rss_mb=event["peak_rss_mb"])


class WorkerDied(RuntimeError):
    pass


class _Worker:
    """One worker process seen from the pool: send a shard, read events until it is done."""

    def __init__(self, slot: int, log_dir: Path, recycle_after: int) -> None:
        self.name = f"w{slot:02d}"
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / f"worker-{slot:02d}.log"
        with open(self.log_path, "ab") as log:  # the child keeps its own descriptor
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "datagen.pipeline.workers", str(os.getpid()), str(recycle_after)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, text=True, bufsize=1,
                env={**os.environ, **SINGLE_THREAD_ENV})
        self.pid = self.proc.pid
        self.current_scene: int | None = None
        ready = self._next_event()
        if ready is None or ready.get("event") != "ready":
            raise WorkerDied(f"worker {self.name} did not start ({self._exit_status()}); "
                             f"see {self.log_path}")

    def _next_event(self) -> dict[str, Any] | None:
        line = self.proc.stdout.readline()
        return json.loads(line) if line else None

    def _exit_status(self) -> str:
        rc = self.proc.wait()
        if rc < 0:
            return f"killed by {signal.Signals(-rc).name}"
        return f"exit code {rc}"

    def render(self, task: dict[str, Any], progress: Progress) -> dict[str, Any]:
        """The shard's final event (``shard`` or ``failed``), plus ``recycled``; raises
        :class:`WorkerDied` if the process dies on the way."""
        try:
            self.proc.stdin.write(json.dumps(task) + "\n")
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
            kind = event["event"]
            if kind == "start":
                self.current_scene = event["scene"]
            elif kind == "scene":
                _report(event, progress, self.name, self.pid)
            elif kind in ("shard", "failed"):
                # The worker exits after a failure, or after the shard that reached K scenes.
                event["recycled"] = kind == "failed" or bool(event.get("recycle"))
                return event

    def quit(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write(json.dumps({"op": "quit"}) + "\n")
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
    (its shard is then rendered again by a fresh worker, up to ``retries`` times)."""

    def __init__(self, workers: int, log_dir: Path, config: WorkersRecipe) -> None:
        self.workers = workers
        self.log_dir = Path(log_dir)
        self.config = config

    def run(self, recipe: Recipe, out: Path, shards: list[int], *, rgb: bool,
            progress: Progress) -> list[Failure]:
        queue = collections.deque(shards)
        lock = threading.Lock()
        failures: list[Failure] = []
        broken: list[str] = []

        def next_shard() -> int | None:
            with lock:
                return queue.popleft() if queue and not broken else None

        def slot(k: int) -> None:
            worker: _Worker | None = None
            try:
                while (shard := next_shard()) is not None:
                    task = _task(recipe, out, shard, rgb)
                    for attempt in range(self.config.retries + 1):
                        try:
                            if worker is None:
                                worker = _Worker(k, self.log_dir, self.config.recycle_after)
                            result = worker.render(task, progress)
                        except WorkerDied as exc:
                            scene = worker.current_scene if worker is not None else None
                            starting = worker is None
                            if worker is not None:
                                worker.close()
                            worker = None
                            if starting:  # a worker that cannot even start: stop the pool
                                with lock:
                                    broken.append(str(exc))
                                    failures.append(Failure(shard, None, None, str(exc)))
                                return
                            seed = _seed(recipe, scene)
                            if attempt < self.config.retries:
                                progress.note(f"shard {shard:06d}: {exc}; rendering it again "
                                              f"({attempt + 1}/{self.config.retries})")
                                continue
                            with lock:
                                failures.append(Failure(shard, scene, seed, str(exc)))
                            break
                        if result["event"] == "failed":
                            with lock:
                                failures.append(Failure(shard, result["scene"], result["seed"],
                                                        result["error"]))
                            progress.note(f"shard {shard:06d}: scene {result['scene']} "
                                          f"(scene seed {result['seed']}) failed: "
                                          f"{result['error']}")
                        else:
                            progress.shard_done(shard, result["info"], result["timings"])
                        if result["recycled"]:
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
        return failures


def _seed(recipe: Recipe, scene: int | None) -> int | None:
    from datagen.scene import scene_seed

    return None if scene is None else scene_seed(recipe.seed, scene)


# ---------------------------------------------------------------------------------------- Ray

_RAY_SESSION: dict[str, Any] = {}  # per Ray worker process: its render session and log file


def _ray_render_shard(task: dict[str, Any], log_dir: str) -> dict[str, Any]:
    """Body of the Ray task: render one shard in this (long-lived) Ray worker process."""
    from datagen.pipeline.workers import RenderSession, memory_mb, run_task

    if "session" not in _RAY_SESSION:
        Path(log_dir).mkdir(parents=True, exist_ok=True)
        log = os.open(Path(log_dir) / f"ray-{socket.gethostname()}-{os.getpid()}.log",
                      os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        _RAY_SESSION["session"] = RenderSession()
    scenes: list[dict[str, Any]] = []
    result = run_task(_RAY_SESSION["session"], task,
                      lambda event: scenes.append(event) if event["event"] == "scene" else None)
    result["scenes"] = scenes
    result["pid"] = os.getpid()
    result["host"] = socket.gethostname()
    result["rss_mb"] = memory_mb()[0]
    return result


def run_ray(recipe: Recipe, out: Path, shards: list[int], *, rgb: bool, progress: Progress,
            address: str | None, workers: int, log_dir: Path) -> list[Failure]:
    """One Ray task per shard; a local Ray instance with ``workers`` CPUs unless ``address``
    names a cluster (``auto`` = the one this machine belongs to). ``out`` must be a folder every
    node sees (shared file system)."""
    try:
        import ray
    except ImportError:
        from datagen.pipeline.generate import GenerateError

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
    failures: list[Failure] = []
    try:
        refs = {remote.remote(_task(recipe, out, shard, rgb), str(log_dir.resolve())): shard
                for shard in shards}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                shard = refs.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:  # task error, crashed worker, ...
                    failures.append(Failure(shard, None, None,
                                            f"Ray task failed: {type(exc).__name__}: {exc}"))
                    continue
                worker = f"ray:{result['host']}:{result['pid']}"
                for event in result["scenes"]:
                    _report(event, progress, worker, result["pid"])
                if result["event"] == "failed":
                    failures.append(Failure(shard, result["scene"], result["seed"],
                                            result["error"]))
                else:
                    progress.shard_done(shard, result["info"], result["timings"])
    finally:
        if started_here:
            ray.shutdown()
    return failures

