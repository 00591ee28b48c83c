"""The shard format ``hamgen-shards/1`` (``docs/dataset-format.md``): the one module that names a
sample's members and their channels, and turns arrays into member bytes and back.

A sample is one scene under the key ``scene-NNNNNNN``; its members are named relative to the key:
the scene record (:data:`RECORD_MEMBER`) and, per view ``vNN``, ``vNN.<member>`` for each of
:data:`VIEW_MEMBERS` (plus :data:`RGB_LINEAR_MEMBER` when the recipe asks for it). Conventions:
depth is planar camera z in metres, 0 = no hit; ``inst``/``body`` are uint16 person IDs, 0 = not a
person; DensePose is exactly 0 where ``body`` is 0.

Readers: :class:`SceneSample` holds one sample's member bytes and decodes the record or any view
on demand (the trainer decodes only the views of the pairs it picks); :meth:`SceneSample.decode`
gives the whole :class:`SceneData`. Before anything is indexed, :func:`check_manifest` checks the
layout of ``dataset.json``, :func:`shard_path` that a listed shard is a regular file inside the
dataset folder, and :func:`check_record` the types of a scene record: bad input is one
:class:`ShardFormatError` naming the file, the scene, the view and the key.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import stat
from collections.abc import Mapping, Sequence
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

import numpy as np

from datagen.dataset import codecs

FORMAT = "hamgen-shards/1"
MANIFEST_FILE = "dataset.json"

RECORD_MEMBER = "json"
RGB_MEMBER = "rgb.png"
DEPTH_MEMBER = "depth.exr"
INST_MEMBER = "inst.png"
BODY_MEMBER = "body.png"
DENSEPOSE_MEMBER = "dp.exr"
RGB_LINEAR_MEMBER = "rgb.exr"
VIEW_MEMBERS = (RGB_MEMBER, DEPTH_MEMBER, INST_MEMBER, BODY_MEMBER, DENSEPOSE_MEMBER)

DEPTH_CHANNEL = "Z"
DP_CHANNELS = ("TX", "TY", "TZ", "U", "V", "I")
TEMPLATE_CHANNELS = DP_CHANNELS[:3]  # rest-pose template coordinate in [0, 1]^3
PART_CHANNEL = "I"  # DensePose part 1..24, 0 = none
LINEAR_CHANNELS = ("R", "G", "B")


class ShardFormatError(ValueError):
    """A shard or dataset that does not follow the format; the message names the file."""


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_matrix(value: Any, rows: int | None, cols: int) -> bool:
    """A list of ``rows`` (any number when None) lists of ``cols`` finite numbers."""
    return (isinstance(value, list) and (rows is None or len(value) == rows)
            and all(isinstance(row, list) and len(row) == cols and all(_is_number(x) for x in row)
                    for row in value))


def _kind(value: Any) -> str:
    """What a JSON value is, for messages."""
    if value is None:
        return "null"
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string", list: "a list",
            dict: "an object"}.get(type(value), type(value).__name__)


MANIFEST_COUNTS = ("scenes", "views")
ENTRY_COUNTS = ("scenes", "views", "bytes")


def check_manifest(manifest: Any, where: str | Path) -> dict[str, Any]:
    """``manifest``, the parsed ``dataset.json`` at ``where``, checked for the layout readers index:
    an object of format :data:`FORMAT` whose ``shards`` is a list of objects, each with a ``file``
    name (a string) and, where present, ``scenes``/``views``/``bytes`` counts (integers >= 0) and
    ``sha256`` (a string); the top-level counts, ``name`` (a string) and ``recipe``/``generator``
    (objects) likewise where present. Returns it unchanged; raises :class:`ShardFormatError`
    naming ``where`` and the key."""
    if not isinstance(manifest, dict):
        raise ShardFormatError(f"{where}: the top level is {_kind(manifest)}, expected an object")
    if manifest.get("format") != FORMAT:
        raise ShardFormatError(f"{where}: format is {manifest.get('format')!r}, expected {FORMAT!r}")
    for key in MANIFEST_COUNTS:
        if key in manifest and not (_is_int(manifest[key]) and manifest[key] >= 0):
            raise ShardFormatError(f"{where}: {key} is {manifest[key]!r}, expected an integer >= 0")
    if "name" in manifest and not isinstance(manifest["name"], str):
        raise ShardFormatError(f"{where}: name is {_kind(manifest['name'])}, expected a string")
    for key in ("recipe", "generator"):
        if key in manifest and not isinstance(manifest[key], dict):
            raise ShardFormatError(f"{where}: {key} is {_kind(manifest[key])}, expected an object")
    if "shards" not in manifest:
        raise ShardFormatError(f"{where}: no shards list")
    shards = manifest["shards"]
    if not isinstance(shards, list):
        raise ShardFormatError(f"{where}: shards is {_kind(shards)}, expected a list")
    for i, entry in enumerate(shards):
        if not isinstance(entry, dict):
            raise ShardFormatError(f"{where}: shards[{i}] is {_kind(entry)}, expected an object")
        if not isinstance(entry.get("file"), str) or not entry["file"]:
            raise ShardFormatError(f"{where}: shards[{i}].file is {entry.get('file')!r}, "
                                   "expected a file name")
        for key in ENTRY_COUNTS:
            if key in entry and not (_is_int(entry[key]) and entry[key] >= 0):
                raise ShardFormatError(f"{where}: shards[{i}].{key} is {entry[key]!r}, "
                                       "expected an integer >= 0")
        if "sha256" in entry and not isinstance(entry["sha256"], str):
            raise ShardFormatError(f"{where}: shards[{i}].sha256 is {_kind(entry['sha256'])}, "
                                   "expected a string")
    return manifest


def regular_file(path: str | Path, what: str = "file") -> Path:
    """``path`` when it is (or a symlink ends at) a regular file; anything else (missing, a
    directory, a FIFO, a device) is a :class:`ShardFormatError`. Looks without opening, so a
    FIFO or ``/dev/zero`` never blocks or streams forever."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise ShardFormatError(f"{path}: {what} missing") from None
    except OSError as exc:
        raise ShardFormatError(f"{path}: cannot read {what} ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        kind = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
                if stat.S_ISSOCK(mode) else "not a plain file")
        raise ShardFormatError(f"{path}: {what} is {kind}, not a regular file")
    return path


def shard_path(root: str | Path, entry: Mapping[str, Any]) -> Path:
    """The shard file of one entry of a checked manifest (:func:`check_manifest`) of the dataset
    at ``root``: ``entry["file"]`` must be a relative name without ``..`` that resolves inside
    ``root`` (symlinks included) to a regular file (:func:`regular_file`)."""
    root = Path(root)
    name = entry["file"]
    where = root / MANIFEST_FILE
    if "\0" in name or PurePosixPath(name).is_absolute() or PureWindowsPath(name).anchor:
        raise ShardFormatError(f"{where}: shard file {name!r} is an absolute path; "
                               "shards are named relative to the dataset folder")
    if ".." in PurePosixPath(name).parts or ".." in PureWindowsPath(name).parts:
        raise ShardFormatError(f"{where}: shard file {name!r} leads out of the dataset folder")
    path = root / name
    if not os.path.lexists(path):
        raise ShardFormatError(f"{root}: shard listed in {MANIFEST_FILE} but missing: {name}")
    real, real_root = Path(os.path.realpath(path)), Path(os.path.realpath(root))
    if not real.is_relative_to(real_root):
        raise ShardFormatError(f"{where}: shard file {name!r} is a link that leads out of the "
                               f"dataset folder (to {real})")
    return regular_file(path, "shard")


def scene_key(index: int) -> str:
    """The sample key of scene ``index``: ``scene-NNNNNNN``."""
    return f"scene-{index:07d}"


def shard_name(index: int) -> str:
    """The file name of shard ``index``: ``shard-NNNNNN.tar``."""
    return f"shard-{index:06d}.tar"


def record_member(key: str) -> str:
    """The full tar member name of a sample's scene record."""
    return f"{key}.{RECORD_MEMBER}"


def view_member(view: str, member: str) -> str:
    """A view's member name relative to the sample key (``v00.rgb.png``)."""
    return f"{view}.{member}"


@dataclasses.dataclass
class ViewData:
    """One rendered view, as arrays (H x W its size). ``dp`` is H x W x 6 in :data:`DP_CHANNELS`
    order, or H x W x C in the order a reader was asked for (:meth:`SceneSample.view`)."""

    name: str
    rgb: np.ndarray  # uint8 HxWx3, sRGB
    depth: np.ndarray  # float32 HxW, planar z in metres, 0 = no hit
    inst: np.ndarray  # uint16 HxW person IDs, 0 = none
    body: np.ndarray  # uint16 HxW person IDs of the bare body, 0 = none
    dp: np.ndarray  # float32 HxWx6
    # float32 HxWx3 linear scene-referred RGB, when the recipe asks for it.
    rgb_linear: np.ndarray | None = None

    @property
    def template(self) -> np.ndarray:
        """float32 H x W x 3 rest-pose template coordinates (a view into ``dp``, no copy)."""
        return self.dp[..., :len(TEMPLATE_CHANNELS)]

    @property
    def part(self) -> np.ndarray:
        """float32 H x W DensePose part index (0 = none); needs ``dp`` with all of :data:`DP_CHANNELS`."""
        return self.dp[..., DP_CHANNELS.index(PART_CHANNEL)]


@dataclasses.dataclass
class SceneData:
    """One decoded scene: its index, the scene record (JSON) and its views in record order."""

    index: int
    record: dict[str, Any]
    views: list[ViewData]


def encode_scene(scene: SceneData) -> list[tuple[str, bytes]]:
    """Tar members (full name, bytes) of one scene, in the order they are written. DensePose is
    zeroed where ``body`` is 0."""
    key = scene_key(scene.index)
    members = [(record_member(key), json.dumps(scene.record, sort_keys=True, indent=1).encode())]
    for view in scene.views:
        dp = np.where((view.body > 0)[..., None], view.dp, 0.0).astype(np.float32)
        encoded = [
            (RGB_MEMBER, codecs.encode_rgb_png(view.rgb)),
            (DEPTH_MEMBER, codecs.encode_exr({DEPTH_CHANNEL: view.depth})),
            (INST_MEMBER, codecs.encode_u16_png(view.inst)),
            (BODY_MEMBER, codecs.encode_u16_png(view.body)),
            (DENSEPOSE_MEMBER, codecs.encode_exr({c: dp[..., i] for i, c in enumerate(DP_CHANNELS)})),
        ]
        if view.rgb_linear is not None:
            encoded.append((RGB_LINEAR_MEMBER, codecs.encode_exr(
                {c: view.rgb_linear[..., i] for i, c in enumerate(LINEAR_CHANNELS)})))
        members += [(f"{key}.{view_member(view.name, member)}", data) for member, data in encoded]
    return members


def _check_view_record(view: Any, i: int, where: str) -> str:
    if not isinstance(view, dict):
        raise ShardFormatError(f"{where}: views[{i}] is {_kind(view)}, expected an object")
    name = view.get("name")
    if not isinstance(name, str) or not name:
        raise ShardFormatError(f"{where}: views[{i}] has no name (name is {name!r})")
    tag = f"{where}: view {i} ({name})"
    for key in ("width", "height"):
        if key in view and not (_is_int(view[key]) and view[key] >= 1):
            raise ShardFormatError(f"{tag}: {key} is {view[key]!r}, expected an integer >= 1")
    for key, rows, cols in (("K", 3, 3), ("cam2world", 4, 4)):
        if key in view and not _is_matrix(view[key], rows, cols):
            raise ShardFormatError(f"{tag}: {key} is not a {rows} x {cols} matrix of finite numbers "
                                   f"(it is {_kind(view[key])})")
    return name


def _check_person_record(person: Any, i: int, where: str, views: set[str]) -> None:
    if not isinstance(person, dict):
        raise ShardFormatError(f"{where}: persons[{i}] is {_kind(person)}, expected an object")
    pid = person.get("id")
    if not (_is_int(pid) and 1 <= pid <= 65535):
        raise ShardFormatError(f"{where}: persons[{i}].id is {pid!r}, expected an integer in 1..65535")
    tag = f"{where}: person {pid}"
    if "joints3d" in person and not _is_matrix(person["joints3d"], None, 3):
        raise ShardFormatError(f"{tag}: joints3d is not a list of [x, y, z] numbers")
    if "phenotype" in person and not isinstance(person["phenotype"], dict):
        raise ShardFormatError(f"{tag}: phenotype is {_kind(person['phenotype'])}, expected an object")
    keypoints = person.get("keypoints2d", {})
    if not isinstance(keypoints, dict):
        raise ShardFormatError(f"{tag}: keypoints2d is {_kind(keypoints)}, expected an object by view")
    for view, points in keypoints.items():
        if view not in views:
            raise ShardFormatError(f"{tag}: keypoints2d names view {view!r}, which the record lacks")
        if not _is_matrix(points, None, 3):
            raise ShardFormatError(f"{tag}: keypoints2d of view {view} is not a list of "
                                   "[u, v, visible] numbers")


def check_record(record: Any, where: str) -> dict[str, Any]:
    """``record``, a parsed scene record (``where`` names it: ``scene-NNNNNNN.json``), checked
    for the types readers index, key by key where present: ``scene`` an integer >= 0, ``seed``
    an integer, ``room`` an object; ``views`` a list of objects each with a distinct ``name``,
    ``width``/``height`` integers >= 1, ``K`` 3 x 3 and ``cam2world`` 4 x 4 finite numbers;
    ``persons`` a list of objects each with an ``id`` in 1..65535, ``joints3d`` N x 3 numbers,
    ``keypoints2d`` per view of the record N x 3 numbers; ``covisibility`` V x V numbers for V
    views. Returns it unchanged; raises :class:`ShardFormatError` naming the scene, the view
    or person, and the key. Value conventions (a sane K, a rigid pose) are ``validate``'s."""
    if not isinstance(record, dict):
        raise ShardFormatError(f"{where}: not a JSON object")
    if "scene" in record and not (_is_int(record["scene"]) and record["scene"] >= 0):
        raise ShardFormatError(f"{where}: scene is {record['scene']!r}, expected an integer >= 0")
    if "seed" in record and not _is_int(record["seed"]):
        raise ShardFormatError(f"{where}: seed is {record['seed']!r}, expected an integer")
    if "room" in record and not isinstance(record["room"], dict):
        raise ShardFormatError(f"{where}: room is {_kind(record['room'])}, expected an object")
    views = record.get("views", [])
    if not isinstance(views, list):
        raise ShardFormatError(f"{where}: views is {_kind(views)}, expected a list")
    names: list[str] = [_check_view_record(view, i, where) for i, view in enumerate(views)]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ShardFormatError(f"{where}: view names {twice} appear more than once")
    persons = record.get("persons", [])
    if not isinstance(persons, list):
        raise ShardFormatError(f"{where}: persons is {_kind(persons)}, expected a list")
    for i, person in enumerate(persons):
        _check_person_record(person, i, where, set(names))
    if "covisibility" in record and not _is_matrix(record["covisibility"], len(views), len(views)):
        raise ShardFormatError(f"{where}: covisibility is not a {len(views)} x {len(views)} matrix "
                               "of finite numbers (one row and column per view)")
    return record


class SceneSample:
    """One stored scene: ``members`` maps names relative to ``key`` (``json``, ``v00.rgb.png``,
    ...) to their bytes. Nothing is decoded until asked for; every decoding problem is a
    :class:`ShardFormatError` naming the key, the view and the member."""

    def __init__(self, key: str, members: Mapping[str, bytes]) -> None:
        self.key = key
        self.members = members

    @functools.cached_property
    def record(self) -> dict[str, Any]:
        """The scene record (parsed once)."""
        if RECORD_MEMBER not in self.members:
            raise ShardFormatError(f"{self.key}: missing {record_member(self.key)}")
        where = record_member(self.key)
        try:
            record = json.loads(self.members[RECORD_MEMBER])
        except (UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise ShardFormatError(f"{where}: not valid JSON ({exc})") from exc
        return check_record(record, where)

    @property
    def index(self) -> int:
        """The scene index the record gives (-1 when it gives none)."""
        return self.record.get("scene", -1)

    @property
    def view_records(self) -> list[dict[str, Any]]:
        """The record's ``views`` entries (name, width, height, K, cam2world, ...), checked by
        :func:`check_record`."""
        return self.record.get("views", [])

    def _size(self, i: int) -> tuple[int, int] | None:
        """(H, W) the record gives view ``i``, which every map must have; None when it gives none."""
        view = self.view_records[i]
        if "height" in view and "width" in view:
            return view["height"], view["width"]
        return None

    def _member(self, view: str, member: str) -> bytes:
        try:
            return self.members[view_member(view, member)]
        except KeyError:
            raise ShardFormatError(f"{self.key}: view {view} lacks {member}") from None

    def _exr(self, view: str, member: str, channels: Sequence[str],
             size: tuple[int, int] | None) -> list[np.ndarray]:
        try:
            decoded = codecs.decode_exr(self._member(view, member), size)
        except codecs.DecodeError as exc:
            raise ShardFormatError(f"{self.key}.{view_member(view, member)}: {exc}") from exc
        lacking = [c for c in channels if c not in decoded]
        if lacking:
            raise ShardFormatError(f"{self.key}.{view_member(view, member)}: no channel {', '.join(lacking)}")
        return [decoded[c] for c in channels]

    def _png(self, view: str, member: str, size: tuple[int, int] | None) -> np.ndarray:
        try:
            return codecs.decode_png(self._member(view, member), size)
        except codecs.DecodeError as exc:
            raise ShardFormatError(f"{self.key}.{view_member(view, member)}: {exc}") from exc

    def view(self, i: int, *, dp_channels: Sequence[str] = DP_CHANNELS, linear: bool = True) -> ViewData:
        """View ``i`` of the record, decoded: ``dp`` holds ``dp_channels`` in that order (the
        trainer asks for :data:`TEMPLATE_CHANNELS` only); ``rgb_linear`` is decoded when the
        member is there and ``linear``. All maps must share one H x W: the record's
        ``height`` x ``width`` when it gives them, checked in each member's header before its
        pixels are decoded."""
        name = self.view_records[i]["name"]
        size = self._size(i)
        missing = [m for m in VIEW_MEMBERS if view_member(name, m) not in self.members]
        if missing:
            raise ShardFormatError(f"{self.key}: view {name} lacks {', '.join(missing)}")
        (depth,) = self._exr(name, DEPTH_MEMBER, (DEPTH_CHANNEL,), size)
        dp = self._exr(name, DENSEPOSE_MEMBER, dp_channels, size)
        rgb = self._png(name, RGB_MEMBER, size)
        inst = self._png(name, INST_MEMBER, size)
        body = self._png(name, BODY_MEMBER, size)
        rgb_linear = None
        if linear and view_member(name, RGB_LINEAR_MEMBER) in self.members:
            rgb_linear = np.stack(self._exr(name, RGB_LINEAR_MEMBER, LINEAR_CHANNELS, size), axis=-1)
        shapes = {"rgb": rgb.shape[:2], "depth": depth.shape, "inst": inst.shape, "body": body.shape,
                  "dp": dp[0].shape if dp else depth.shape}
        if rgb.ndim != 3 or len(set(shapes.values())) != 1:
            raise ShardFormatError(f"{self.key}.{name}: member sizes disagree "
                                   f"({', '.join(f'{k} {v}' for k, v in shapes.items())})")
        return ViewData(name=name, rgb=rgb, depth=depth, inst=inst, body=body,
                        dp=np.stack(dp, axis=-1) if dp else np.zeros(depth.shape + (0,), np.float32),
                        rgb_linear=rgb_linear)

    def decode(self) -> SceneData:
        """The whole scene: every view with every member."""
        return SceneData(index=self.index, record=self.record,
                         views=[self.view(i) for i in range(len(self.view_records))])


def decode_scene(key: str, members: Mapping[str, bytes]) -> SceneData:
    """Decode the members of one sample (names relative to the key: ``json``, ``v00.rgb.png``, ...)."""
    return SceneSample(key, members).decode()
