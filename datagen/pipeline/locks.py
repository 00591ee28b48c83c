"""One lock file per shard being rendered, so that runs sharing an output folder (a second
``generate`` on the same ``--out``, the slices of a SLURM array) never render the same shard at
once.

``shard-NNNNNN.lock`` is created with ``O_EXCL`` (atomic on local file systems and NFS v3+) and
holds its owner: host, pid, the process's start time and a random token. A lock is stale, and
is broken, when its owner is a process of this host that no longer runs (or whose pid now
belongs to a younger process), or, for an owner on another host, when the file has not changed
for :data:`STALE_AFTER_S` seconds of this process's clock: its holder touches it every
:data:`HEARTBEAT_S` seconds. Breaking goes through ``<lock>.break`` (also ``O_EXCL``) and
re-reads the lock first, so two runs finding the same stale lock never delete a fresh one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import secrets
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Self

from datagen.atomic import HOST, naming_full_disk, pid_alive
from datagen.dataset.shards import shard_name

LOCK_SUFFIX = ".lock"
HEARTBEAT_S = 10.0
STALE_AFTER_S = 120.0


def process_start(pid: int) -> int | None:
    """Start time of process ``pid`` (clock ticks since boot, ``/proc/PID/stat`` field 22)."""
    try:
        return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[-1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


@dataclass(frozen=True)
class LockOwner:
    """Who holds a lock: ``host`` and ``pid``, the process's ``start`` time (to tell a reused
    pid) and a random ``token`` (two locks of one process differ)."""

    host: str
    pid: int
    start: int | None
    token: str

    @classmethod
    def this_process(cls) -> LockOwner:
        return cls(HOST, os.getpid(), process_start(os.getpid()), secrets.token_hex(8))

    @classmethod
    def from_bytes(cls, data: bytes) -> LockOwner | None:
        """The owner a lock file records; None for a file not (yet) of that form."""
        try:
            fields = json.loads(data)
            return cls(str(fields["host"]), int(fields["pid"]),
                       None if fields.get("start") is None else int(fields["start"]),
                       str(fields["token"]))
        except (ValueError, TypeError, KeyError):
            return None

    def to_bytes(self) -> bytes:
        return (json.dumps(dataclasses.asdict(self), sort_keys=True) + "\n").encode()

    def alive(self) -> bool | None:
        """Whether the owner still runs: known for this host only (None for another host)."""
        if self.host != HOST:
            return None
        if not pid_alive(self.pid):
            return False
        start = process_start(self.pid)
        return self.start is None or start is None or start == self.start

    def __str__(self) -> str:
        return f"{self.host} pid {self.pid}"


def lock_path(out: Path, shard: int) -> Path:
    return out / (Path(shard_name(shard)).stem + LOCK_SUFFIX)


def _read(path: Path) -> bytes | None:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return None


def _create(path: Path, data: bytes) -> bool:
    """Create ``path`` holding ``data`` if it does not exist; whether it was created."""
    try:
        with naming_full_disk(path):
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except FileExistsError:
        return False
    try:
        with naming_full_disk(path), os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    return True


class ShardLocks:
    """The shard locks of one run in ``out``: :meth:`claim` a shard before rendering it,
    :meth:`release` it after; leaving the ``with`` block releases every lock still held. While
    in the block, a thread touches the held locks every :data:`HEARTBEAT_S` seconds."""

    def __init__(self, out: str | Path, *, stale_after_s: float = STALE_AFTER_S,
                 heartbeat_s: float = HEARTBEAT_S) -> None:
        self.out = Path(out)
        self.owner = LockOwner.this_process()
        self.stale_after_s = stale_after_s
        self.heartbeat_s = heartbeat_s
        self.held: dict[int, Path] = {}
        # Per lock path of another run: (what it looked like, since when, on our clock).
        self._seen: dict[Path, tuple[tuple, float]] = {}
        self._guard = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def claim(self, shard: int) -> LockOwner | None:
        """Take the lock of ``shard``: None when taken (by this run), else the run holding it
        (an owner with pid -1 when its lock file cannot be read yet)."""
        path = lock_path(self.out, shard)
        data = self.owner.to_bytes()
        holder = LockOwner("?", -1, None, "")
        for _ in range(5):
            if _create(path, data):
                with self._guard:
                    self.held[shard] = path
                self._seen.pop(path, None)
                return None
            content = _read(path)
            if content is None:
                continue  # released meanwhile: try again
            holder = LockOwner.from_bytes(content) or LockOwner("?", -1, None, "")
            if not self._is_stale(path, content, holder):
                return holder
            self._break(path, content)
        return holder

    def _is_stale(self, path: Path, content: bytes, holder: LockOwner) -> bool:
        alive = holder.alive() if holder.pid >= 0 else None
        if alive is not None:
            return not alive
        try:
            st = path.stat()
        except FileNotFoundError:
            return False
        look = (st.st_ino, st.st_mtime_ns, content)
        now = time.monotonic()
        previous = self._seen.get(path)
        if previous is None or previous[0] != look:
            self._seen[path] = (look, now)
            return False
        return now - previous[1] >= self.stale_after_s

    def _break(self, path: Path, content: bytes) -> None:
        """Delete the stale lock ``path`` if it still holds ``content``."""
        guard = path.with_name(path.name + ".break")
        if not _create(guard, self.owner.to_bytes()):
            breaker = LockOwner.from_bytes(_read(guard) or b"")
            if breaker is not None and breaker.alive() is False:
                guard.unlink(missing_ok=True)  # a breaker that died in its few microseconds
            return
        try:
            if _read(path) == content:
                path.unlink(missing_ok=True)
        finally:
            guard.unlink(missing_ok=True)
        self._seen.pop(path, None)

    def release(self, shard: int) -> None:
        with self._guard:
            path = self.held.pop(shard, None)
        if path is not None and _read(path) == self.owner.to_bytes():
            path.unlink(missing_ok=True)

    def _heartbeat(self) -> None:
        while not self._stop.wait(self.heartbeat_s):
            with self._guard:
                paths = list(self.held.values())
            for path in paths:
                with contextlib.suppress(OSError):
                    os.utime(path)

    def __enter__(self) -> Self:
        self._thread = threading.Thread(target=self._heartbeat, name="hamgen-lock-heartbeat",
                                        daemon=True)
        self._thread.start()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        for shard in list(self.held):
            self.release(shard)
