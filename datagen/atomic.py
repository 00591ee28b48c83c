"""Atomic file writes: a temporary name first, fsync, then a rename, so a crash never leaves a file
that looks finished; and the checksum the shard sidecars record.

Each temporary file has a name of its own, ``<name>.<host>.<pid>.<random>.tmp``, created with
``O_EXCL`` in the folder of the file it becomes: two processes writing the same file never open,
rename or delete each other's temporary file, and the host and pid in the name tell a leftover of
a dead process (:func:`remove_stale_temps`) from a file still being written. A write that fails
removes its temporary file; one that fails for lack of space raises :class:`DiskFullError`,
naming the file and the device.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import json
import os
import secrets
import socket
from collections.abc import Iterator
from pathlib import Path
from typing import Any

TMP_SUFFIX = ".tmp"
HOST = socket.gethostname()
NO_SPACE = (errno.ENOSPC, errno.EDQUOT)


class DiskFullError(OSError):
    """A write that failed for lack of space (ENOSPC) or quota (EDQUOT); its message names the
    file being written and the device."""

    def __str__(self) -> str:
        return str(self.strerror)


def describe_device(path: str | Path) -> str:
    """The file system holding ``path`` (or its nearest existing parent), e.g.
    ``tmpfs at /mnt/small (device 0:52)``, from ``/proc/self/mountinfo`` where there is one."""
    probe = Path(path).absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    dev = probe.stat().st_dev
    where = f"device {os.major(dev)}:{os.minor(dev)}"
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/mountinfo").read_text().splitlines():
            fields = line.split()
            if "-" in fields and fields[2] == f"{os.major(dev)}:{os.minor(dev)}":
                fstype = fields[fields.index("-") + 1]
                return f"{fstype} at {fields[4]} ({where})"
    return where


def disk_full(path: str | Path, exc: OSError) -> DiskFullError:
    """The :class:`DiskFullError` for ``exc`` (an ENOSPC/EDQUOT error) met writing ``path``."""
    reason = "no space left" if exc.errno == errno.ENOSPC else "disk quota exceeded"
    return DiskFullError(exc.errno, f"{reason} on {describe_device(path)} writing {path}", str(path))


@contextlib.contextmanager
def naming_full_disk(path: str | Path) -> Iterator[None]:
    """Raise an ENOSPC/EDQUOT error inside the block as :class:`DiskFullError` naming ``path``."""
    try:
        yield
    except DiskFullError:
        raise
    except OSError as exc:
        if exc.errno in NO_SPACE:
            raise disk_full(path, exc) from exc
        raise


def create_temp(path: str | Path) -> tuple[int, Path]:
    """A new, empty temporary file for ``path`` in its folder: (open write descriptor, its path)."""
    path = Path(path)
    while True:
        tmp = path.with_name(f"{path.name}.{HOST}.{os.getpid()}.{secrets.token_hex(4)}{TMP_SUFFIX}")
        try:
            with naming_full_disk(path):
                return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666), tmp
        except FileExistsError:
            continue


def temp_owner(tmp: Path, name: str) -> tuple[str, int] | None:
    """(host, pid) of the process that made ``tmp``, a temporary file of ``name``; None for a
    name of another form (e.g. the fixed ``<name>.tmp`` of older versions)."""
    stem = tmp.name[:-len(TMP_SUFFIX)] if tmp.name.endswith(TMP_SUFFIX) else ""
    if not stem.startswith(name + "."):
        return None
    host, _, rest = stem[len(name) + 1:].rpartition(".")
    host, _, pid = host.rpartition(".")
    if not host or not pid.isdigit() or not rest:
        return None
    return host, int(pid)


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` of this host exists and is not a zombie."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[-1].split()[0]
    except (OSError, IndexError):
        return True
    return state not in ("Z", "X")


def remove_stale_temps(folder: str | Path, name: str, *, any_owner: bool = False) -> list[Path]:
    """Delete the temporary files of ``folder/name`` left by dead processes of this host (all of
    them with ``any_owner``, for a caller that knows no one else writes that file now: the
    holder of its shard's lock). Returns what was deleted."""
    removed = []
    folder = Path(folder)
    found = [*folder.glob(glob.escape(name) + ".*" + TMP_SUFFIX), folder / (name + TMP_SUFFIX)]
    for tmp in (p for p in found if p.is_file()):
        owner = temp_owner(tmp, name)
        if any_owner or (owner is not None and owner[0] == HOST and not pid_alive(owner[1])):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "wb", **kwargs: Any) -> Iterator[Any]:
    """A file to write ``path`` through: a unique temporary file in its folder, synced and
    renamed into place when the block ends, removed if it raises (a full disk is a
    :class:`DiskFullError` naming ``path``). ``mode`` ``"wb"`` or ``"w"`` (``kwargs`` go to
    :func:`os.fdopen`, e.g. ``encoding``)."""
    path = Path(path)
    fd, tmp = create_temp(path)
    try:
        with naming_full_disk(path):
            with os.fdopen(fd, mode, **kwargs) as f:
                yield f
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_open(path) as f:
        f.write(data)


def atomic_write_json(path: str | Path, obj: Any) -> None:
    atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True) + "\n").encode())
