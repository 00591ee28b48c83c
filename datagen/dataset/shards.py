"""The shard format v1 (``docs/dataset-format.md``): writing, reading and decoding.

Tar members are written with fixed metadata (mtime 0, uid 0, mode 0644) in a fixed order, so the
same scenes give byte-identical shards. Every file goes to a temporary name first and is renamed
into place when complete, so a crash never leaves a file that looks finished.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import tarfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Self

import numpy as np

from datagen.atomic import (
    TMP_SUFFIX,
    atomic_write_json,
    sha256_file,
)
from datagen.dataset import codecs

FORMAT = "hamgen-shards/1"
VIEW_MEMBERS = ("rgb.png", "depth.exr", "inst.png", "body.png", "dp.exr")
DP_CHANNELS = ("TX", "TY", "TZ", "U", "V", "I")


class ShardFormatError(ValueError):
    """A shard or dataset that does not follow the format; the message names the file."""


def scene_key(index: int) -> str:
    return f"scene-{index:07d}"


def shard_name(index: int) -> str:
    return f"shard-{index:06d}.tar"


@dataclasses.dataclass
class ViewData:
    """One rendered view, as arrays. ``dp`` is HxWx6 in :data:`DP_CHANNELS` order."""

    name: str
    rgb: np.ndarray  # uint8 HxWx3, sRGB
    depth: np.ndarray  # float32 HxW, planar z in metres, 0 = no hit
    inst: np.ndarray  # uint16 HxW
    body: np.ndarray  # uint16 HxW
    dp: np.ndarray  # float32 HxWx6
    # float32 HxWx3 linear scene-referred RGB (member rgb.exr), when the recipe asks for it.
    rgb_linear: np.ndarray | None = None


@dataclasses.dataclass
class SceneData:
    index: int
    record: dict[str, Any]  # the scene JSON
    views: list[ViewData]


def encode_scene(scene: SceneData) -> list[tuple[str, bytes]]:
    """Tar members (name, bytes) of one scene, in the order they are written."""
    key = scene_key(scene.index)
    members = [(f"{key}.json", json.dumps(scene.record, sort_keys=True, indent=1).encode())]
    for view in scene.views:
        prefix = f"{key}.{view.name}"
        dp = np.where((view.body > 0)[..., None], view.dp, 0.0).astype(np.float32)
        members += [
            (f"{prefix}.rgb.png", codecs.encode_rgb_png(view.rgb)),
            (f"{prefix}.depth.exr", codecs.encode_exr({"Z": view.depth})),
            (f"{prefix}.inst.png", codecs.encode_u16_png(view.inst)),
            (f"{prefix}.body.png", codecs.encode_u16_png(view.body)),
            (f"{prefix}.dp.exr", codecs.encode_exr(
                {name: dp[..., i] for i, name in enumerate(DP_CHANNELS)})),
        ]
        if view.rgb_linear is not None:
            members.append((f"{prefix}.rgb.exr", codecs.encode_exr(
                {c: view.rgb_linear[..., i] for i, c in enumerate("RGB")})))
    return members


def decode_scene(key: str, members: dict[str, bytes]) -> SceneData:
    """Decode the members of one sample (names relative to the key: ``json``,
    ``v00.rgb.png``, ...), checking that each view has all of its members."""
    if "json" not in members:
        raise ShardFormatError(f"{key}: missing {key}.json")
    try:
        record = json.loads(members["json"])
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ShardFormatError(f"{key}.json: not valid JSON ({exc})") from exc
    views = []
    for view in record.get("views", []):
        name = view["name"]
        missing = [m for m in VIEW_MEMBERS if f"{name}.{m}" not in members]
        if missing:
            raise ShardFormatError(f"{key}: view {name} lacks {', '.join(missing)}")
        try:
            depth = codecs.decode_exr(members[f"{name}.depth.exr"])
            dp = codecs.decode_exr(members[f"{name}.dp.exr"])
            rgb = codecs.decode_png(members[f"{name}.rgb.png"])
            inst = codecs.decode_png(members[f"{name}.inst.png"])
            body = codecs.decode_png(members[f"{name}.body.png"])
        except codecs.DecodeError as exc:
            raise ShardFormatError(f"{key}.{name}: {exc}") from exc
        if "Z" not in depth:
            raise ShardFormatError(f"{key}.{name}.depth.exr: no channel Z")
        lacking = [c for c in DP_CHANNELS if c not in dp]
        if lacking:
            raise ShardFormatError(f"{key}.{name}.dp.exr: no channel {', '.join(lacking)}")
        rgb_linear = None
        if f"{name}.rgb.exr" in members:
            try:
                lin = codecs.decode_exr(members[f"{name}.rgb.exr"])
                rgb_linear = np.stack([lin[c] for c in "RGB"], axis=-1)
            except (codecs.DecodeError, KeyError) as exc:
                raise ShardFormatError(f"{key}.{name}.rgb.exr: {exc}") from exc
        views.append(ViewData(
            name=name, rgb=rgb, depth=depth["Z"], inst=inst, body=body,
            dp=np.stack([dp[c] for c in DP_CHANNELS], axis=-1), rgb_linear=rgb_linear,
        ))
    return SceneData(index=int(record.get("scene", -1)), record=record, views=views)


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
    with tarfile.open(path, "r") as tar:
        for info in tar:
            if not info.isfile():
                continue
            f = tar.extractfile(info)
            yield info.name, f.read() if f is not None else b""


def iter_shard(path: str | Path) -> Iterator[SceneData]:
    for key, members in group_members(iter_tar(path)):
        yield decode_scene(key, members)


class ShardWriter:
    """Writes one shard to ``shard-NNNNNN.tar.tmp``; :meth:`close` renames it into place and writes
    its sidecar ``shard-NNNNNN.json`` (``path`` overrides the name, e.g. for a lone scene).
    Leaving the ``with`` block by an exception deletes it."""

    def __init__(self, out_dir: str | Path, shard_index: int, path: str | Path | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.index = shard_index
        self.path = self.out_dir / shard_name(shard_index) if path is None else Path(path)
        self.tmp_path = self.path.with_name(self.path.name + TMP_SUFFIX)
        # Held open across add() calls; close() or abort() closes them.
        self._file = open(self.tmp_path, "wb")  # noqa: SIM115
        self._tar = tarfile.open(fileobj=self._file, mode="w",  # noqa: SIM115
                                 format=tarfile.USTAR_FORMAT)
        self.scenes = 0
        self.views = 0

    def add(self, scene: SceneData) -> None:
        for name, data in encode_scene(scene):
            info = tarfile.TarInfo(name)
            info.size = len(data)
            info.mtime = 0
            info.mode = 0o644
            self._tar.addfile(info, io.BytesIO(data))
        self.scenes += 1
        self.views += len(scene.views)

    def close(self) -> dict[str, Any]:
        self._tar.close()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self.tmp_path, self.path)
        info = {
            "file": self.path.name,
            "scenes": self.scenes,
            "views": self.views,
            "bytes": self.path.stat().st_size,
            "sha256": sha256_file(self.path),
        }
        atomic_write_json(self.path.with_suffix(".json"), info)
        return info

    def abort(self) -> None:
        self._tar.close()
        self._file.close()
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
    path = Path(out_dir) / "dataset.json"
    try:
        manifest = json.loads(path.read_text())
    except FileNotFoundError:
        raise ShardFormatError(f"{path}: no dataset.json (is this a hamgen dataset?)") from None
    except json.JSONDecodeError as exc:
        raise ShardFormatError(f"{path}: not valid JSON ({exc})") from exc
    if manifest.get("format") != FORMAT:
        raise ShardFormatError(f"{path}: format is {manifest.get('format')!r}, expected {FORMAT!r}")
    return manifest
