"""Shards and datasets of the format ``hamgen-shards/1``: scenes in webdataset tars, the shard
writer, the dataset manifest, and readers (member names and codecs: :mod:`datagen.dataset.format`).

Tar members are written with fixed metadata (mtime 0, uid 0, mode 0644) in a fixed order, so the
same scenes give byte-identical shards. Every file goes to a temporary name of its own first
(:func:`datagen.atomic.create_temp`) and is renamed into place when complete, so a crash never
leaves a file that looks finished, and two processes writing the same shard never touch each
other's file. A tar that cannot be read (truncated, not a tar) is a :class:`ShardFormatError`
naming the shard.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tarfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Self

from datagen.atomic import (
    atomic_write_json,
    create_temp,
    naming_full_disk,
    sha256_file,
)
from datagen.dataset.format import (
    FORMAT,
    MANIFEST_FILE,
    SceneData,
    SceneSample,
    ShardFormatError,
    ViewData,
    check_manifest,
    encode_scene,
    regular_file,
    scene_key,
    shard_name,
    shard_path,
)

# The format's types and names are re-exported: writers and readers import them from here.
__all__ = [
    "FORMAT", "SceneData", "SceneSample", "ShardFormatError", "ShardWriter", "ViewData",
    "dataset_manifest", "encode_scene", "group_members", "iter_dataset", "iter_samples",
    "iter_shard", "iter_tar", "load_manifest", "scene_key", "shard_name", "shard_paths",
]


def group_members(names_and_bytes: Iterator[tuple[str, bytes]]) -> Iterator[tuple[str, dict[str, bytes]]]:
    """Group consecutive tar members by key (the part of the basename before the first dot)."""
    current, group = None, {}
    for name, data in names_and_bytes:
        base = os.path.basename(name)
        key, _, ext = base.partition(".")
        if key != current:
            if current is not None:
                yield current, group
            current, group = key, {}
        group[ext] = data
    if current is not None:
        yield current, group


def iter_tar(path: str | Path) -> Iterator[tuple[str, bytes]]:
    """(name, bytes) of each regular member of the tar ``path``, in stored order. A file that is
    not an uncompressed tar, or ends early, raises :class:`ShardFormatError` naming it."""
    try:
        # "r:": shards are never compressed, so no decompressor ever sees a hostile file.
        with tarfile.open(path, "r:") as tar:
            for info in tar:
                if not info.isfile():
                    continue
                f = tar.extractfile(info)
                yield info.name, f.read() if f is not None else b""
            # tarfile takes a file cut between two members for a shorter archive: a complete
            # one ends with two zero blocks after its last member.
            tar.fileobj.seek(tar.offset)
            end = tar.fileobj.read(2 * tarfile.BLOCKSIZE)
    except (tarfile.TarError, EOFError) as exc:
        raise ShardFormatError(f"{path}: not a readable shard tar ({exc})") from None
    if len(end) < 2 * tarfile.BLOCKSIZE or end.count(0) != len(end):
        raise ShardFormatError(f"{path}: not a readable shard tar (it ends before the tar's "
                               "end-of-archive blocks: truncated?)")


def iter_samples(path: str | Path) -> Iterator[SceneSample]:
    """The scenes of one shard in stored order, undecoded (:class:`SceneSample`)."""
    for key, members in group_members(iter_tar(path)):
        yield SceneSample(key, members)


def iter_shard(path: str | Path) -> Iterator[SceneData]:
    """The scenes of one shard, fully decoded."""
    for sample in iter_samples(path):
        yield sample.decode()


class ShardWriter:
    """Writes one shard to a temporary file of its own (``shard-NNNNNN.tar.<host>.<pid>.<random>.tmp``);
    :meth:`close` renames it into place and writes its sidecar ``shard-NNNNNN.json``
    (``path`` overrides the name, e.g. for a lone scene). Leaving the ``with`` block by an
    exception, or any failing write, deletes the temporary file; a full disk raises
    :class:`datagen.atomic.DiskFullError` naming the shard and the device."""

    def __init__(self, out_dir: str | Path, shard_index: int, path: str | Path | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.index = shard_index
        self.path = self.out_dir / shard_name(shard_index) if path is None else Path(path)
        fd, self.tmp_path = create_temp(self.path)
        # Held open across add() calls; close() or abort() closes them.
        self._file = os.fdopen(fd, "wb")
        self._tar = tarfile.open(fileobj=self._file, mode="w",  # noqa: SIM115
                                 format=tarfile.USTAR_FORMAT)
        self.scenes = 0
        self.views = 0

    def add(self, scene: SceneData) -> None:
        try:
            with naming_full_disk(self.path):
                for name, data in encode_scene(scene):
                    info = tarfile.TarInfo(name)
                    info.size = len(data)
                    info.mtime = 0
                    info.mode = 0o644
                    self._tar.addfile(info, io.BytesIO(data))
        except BaseException:
            self.abort()
            raise
        self.scenes += 1
        self.views += len(scene.views)

    def close(self) -> dict[str, Any]:
        try:
            with naming_full_disk(self.path):
                self._tar.close()
                self._file.flush()
                os.fsync(self._file.fileno())
                size = os.fstat(self._file.fileno()).st_size
                self._file.close()
            # Hashed under its own temporary name: exactly the bytes this writer wrote.
            sha256 = sha256_file(self.tmp_path)
            os.replace(self.tmp_path, self.path)
        except BaseException:
            self.abort()
            raise
        info = {"file": self.path.name, "scenes": self.scenes, "views": self.views,
                "bytes": size, "sha256": sha256}
        atomic_write_json(self.path.with_suffix(".json"), info)
        return info

    def abort(self) -> None:
        """Close and delete the temporary file; safe to call twice, and on a full disk (where
        closing the tar, which writes its end blocks, fails again)."""
        for close in (self._tar.close, self._file.close):
            with contextlib.suppress(OSError):
                close()
        self.tmp_path.unlink(missing_ok=True)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def dataset_manifest(*, name: str, seed: int, recipe: dict[str, Any], recipe_sha256: str,
                     generator: dict[str, str], shards: list[dict[str, Any]],
                     extra: dict[str, Any] | None = None) -> dict[str, Any]:
    manifest = {
        "format": FORMAT,
        "name": name,
        "seed": seed,
        "recipe": recipe,
        "recipe_sha256": recipe_sha256,
        "generator": generator,
        "scenes": sum(s["scenes"] for s in shards),
        "views": sum(s["views"] for s in shards),
        "shards": sorted(shards, key=lambda s: s["file"]),
    }
    manifest.update(extra or {})
    return manifest


def load_manifest(out_dir: str | Path) -> dict[str, Any]:
    """The dataset's ``dataset.json``, checked for the layout readers index
    (:func:`datagen.dataset.format.check_manifest`); any problem is a :class:`ShardFormatError`."""
    path = Path(out_dir) / MANIFEST_FILE
    if not os.path.lexists(path):
        raise ShardFormatError(f"{path}: no dataset.json (is this a hamgen dataset?)")
    try:
        manifest = json.loads(regular_file(path, MANIFEST_FILE).read_text())
    except UnicodeDecodeError as exc:
        raise ShardFormatError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ShardFormatError(f"{path}: not valid JSON ({exc})") from exc
    except OSError as exc:
        raise ShardFormatError(f"{path}: cannot be read ({exc.strerror})") from None
    return check_manifest(manifest, path)


def shard_paths(out_dir: str | Path) -> list[Path]:
    """The shard files ``dataset.json`` lists, in its order: each a regular file inside the
    dataset folder (:func:`datagen.dataset.format.shard_path`); one that is missing, or leads
    out of the folder, is an error."""
    root = Path(out_dir)
    return [shard_path(root, entry) for entry in load_manifest(root)["shards"]]


def iter_dataset(out_dir: str | Path) -> Iterator[SceneSample]:
    """Every scene of a dataset, shard after shard as ``dataset.json`` lists them, undecoded."""
    for path in shard_paths(out_dir):
        yield from iter_samples(path)
