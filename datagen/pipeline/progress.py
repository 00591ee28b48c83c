"""Progress of a generation run: a bar with scenes/s, views/s and ETA, and a per-scene log.

Executors call :meth:`Progress.scene_done` from several threads; one lock keeps the counters and
the output consistent. On a terminal the bar redraws in place; otherwise (CI, logs) it prints one
line per scene. Every scene is also appended to ``scenes.jsonl`` in the run's log folder (worker,
process id, seconds, resident memory, CPU seconds per stage), which is what ``bench/generate.py``
reads.
"""

from __future__ import annotations

import contextlib
import json
import sys
import threading
import time
from pathlib import Path
from typing import IO, Any

BAR_WIDTH = 24


def format_seconds(seconds: float) -> str:
    seconds = round(seconds)
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    def __init__(self, total_scenes: int, *, views_per_scene: int = 1,
                 log_dir: str | Path | None = None, stream: IO[str] | None = None) -> None:
        self.total_scenes = total_scenes
        self.views_per_scene = views_per_scene
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.scenes = 0
        self.views = 0
        self.timings: dict[str, float] = {}
        self.start = time.perf_counter()
        self.log_dir = Path(log_dir) if log_dir is not None else None
        self._lock = threading.Lock()
        self._bar_shown = False

    def _write_log(self, entry: dict[str, Any]) -> None:
        if self.log_dir is None:
            return
        # A log that cannot be written (a full disk) must not take the run down with it: the
        # next shard's write meets the same disk and stops the run with the reason.
        with contextlib.suppress(OSError):
            self.log_dir.mkdir(parents=True, exist_ok=True)
            with open(self.log_dir / "scenes.jsonl", "a") as log:  # a line per scene: cheap enough
                log.write(json.dumps(entry, sort_keys=True) + "\n")

    def bar(self) -> str:
        elapsed = max(time.perf_counter() - self.start, 1e-9)
        frac = self.scenes / self.total_scenes if self.total_scenes else 1.0
        filled = round(BAR_WIDTH * frac)
        rate = self.scenes / elapsed
        left = self.total_scenes - self.scenes
        eta = format_seconds(left / rate) if rate > 0 else "?"
        return (f"[{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {self.scenes}/{self.total_scenes} "
                f"scenes | {rate:.2f} scenes/s | {self.views / elapsed:.2f} views/s | ETA {eta}")

    def _emit(self, line: str, transient: bool = False) -> None:
        if self.tty:
            self.stream.write("\r\x1b[2K" + line + ("" if transient else "\n"))
            if not transient:
                self.stream.write(self.bar())
            self._bar_shown = True
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def scene_done(self, *, index: int, views: int, seconds: float, worker: str = "main",
                   pid: int = 0, rss_mb: float = 0.0, peak_rss_mb: float = 0.0,
                   cpu_s: dict[str, float] | None = None) -> None:
        with self._lock:
            self.scenes += 1
            self.views += views
            self._write_log({"scene": index, "views": views, "seconds": round(seconds, 3),
                             "worker": worker, "pid": pid, "rss_mb": round(rss_mb, 1),
                             "peak_rss_mb": round(peak_rss_mb, 1), "cpu_s": cpu_s or {},
                             "t": round(time.perf_counter() - self.start, 3)})
            if self.tty:
                self._emit(self.bar(), transient=True)
            else:
                self._emit(f"scene {index} ({worker}): {self.bar()}")

    def shard_done(self, shard: int, info: dict[str, Any],
                   timings: dict[str, float] | None = None) -> None:
        with self._lock:
            for key, value in (timings or {}).items():
                self.timings[key] = self.timings.get(key, 0.0) + value
            self._emit(f"shard {shard:06d}: {info['scenes']} scenes, {info['views']} views, "
                       f"{info['bytes'] / 1e6:.1f} MB")

    def shard_scenes_done(self, scenes: int, views: int) -> None:
        """Executors without per-scene reports (Ray) count a whole shard at once."""
        with self._lock:
            self.scenes += scenes
            self.views += views

    def note(self, message: str) -> None:
        with self._lock:
            self._emit(message)

    def close(self) -> None:
        with self._lock:
            if self._bar_shown:
                self.stream.write("\n")
            if self.timings:
                t = self.timings
                self.stream.write(
                    f"render time: build {t.get('build_s', 0):.1f} s, rgb {t.get('rgb_s', 0):.1f} s, "
                    f"data passes {t.get('data_s', 0):.1f} s, read {t.get('read_s', 0):.1f} s "
                    "(summed over workers)\n")
            self.stream.flush()
