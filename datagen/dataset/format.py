"""The shard format ``hamgen-shards/1`` (``docs/dataset-format.md``): the one module that names a
sample's members and their channels, and turns arrays into member bytes and back.

A sample is one scene under the key ``scene-NNNNNNN``; its members are named relative to the key:
the scene record (:data:`RECORD_MEMBER`) and, per view ``vNN``, ``vNN.<member>`` for each of
:data:`VIEW_MEMBERS` (plus :data:`RGB_LINEAR_MEMBER` when the recipe asks for it). Conventions:
depth is planar camera z in metres, 0 = no hit; ``inst``/``body`` are uint16 person IDs, 0 = not a
person; DensePose is exactly 0 where ``body`` is 0.

Readers: :class:`SceneSample` holds one sample's member bytes and decodes the record or any view
on demand (the trainer decodes only the views of the pairs it picks); :meth:`SceneSample.decode`
gives the whole :class:`SceneData`.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from datagen.dataset import codecs

FORMAT = "hamgen-shards/1"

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
        try:
            record = json.loads(self.members[RECORD_MEMBER])
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ShardFormatError(f"{record_member(self.key)}: not valid JSON ({exc})") from exc
        if not isinstance(record, dict):
            raise ShardFormatError(f"{record_member(self.key)}: not a JSON object")
        return record

    @property
    def index(self) -> int:
        """The scene index the record gives (-1 when it gives none)."""
        return int(self.record.get("scene", -1))

    @property
    def view_records(self) -> list[dict[str, Any]]:
        """The record's ``views`` entries (name, width, height, K, cam2world, ...)."""
        views = self.record.get("views", [])
        if not isinstance(views, list):
            raise ShardFormatError(f"{record_member(self.key)}: views is not a list")
        return views

    def _member(self, view: str, member: str) -> bytes:
        try:
            return self.members[view_member(view, member)]
        except KeyError:
            raise ShardFormatError(f"{self.key}: view {view} lacks {member}") from None

    def _exr(self, view: str, member: str, channels: Sequence[str]) -> list[np.ndarray]:
        try:
            decoded = codecs.decode_exr(self._member(view, member))
        except codecs.DecodeError as exc:
            raise ShardFormatError(f"{self.key}.{view_member(view, member)}: {exc}") from exc
        lacking = [c for c in channels if c not in decoded]
        if lacking:
            raise ShardFormatError(f"{self.key}.{view_member(view, member)}: no channel {', '.join(lacking)}")
        return [decoded[c] for c in channels]

    def _png(self, view: str, member: str) -> np.ndarray:
        try:
            return codecs.decode_png(self._member(view, member))
        except codecs.DecodeError as exc:
            raise ShardFormatError(f"{self.key}.{view_member(view, member)}: {exc}") from exc

    def view(self, i: int, *, dp_channels: Sequence[str] = DP_CHANNELS, linear: bool = True) -> ViewData:
        """View ``i`` of the record, decoded: ``dp`` holds ``dp_channels`` in that order (the
        trainer asks for :data:`TEMPLATE_CHANNELS` only); ``rgb_linear`` is decoded when the
        member is there and ``linear``. All maps must share one H x W."""
        name = self.view_records[i]["name"]
        missing = [m for m in VIEW_MEMBERS if view_member(name, m) not in self.members]
        if missing:
            raise ShardFormatError(f"{self.key}: view {name} lacks {', '.join(missing)}")
        (depth,) = self._exr(name, DEPTH_MEMBER, (DEPTH_CHANNEL,))
        dp = self._exr(name, DENSEPOSE_MEMBER, dp_channels)
        rgb = self._png(name, RGB_MEMBER)
        inst = self._png(name, INST_MEMBER)
        body = self._png(name, BODY_MEMBER)
        rgb_linear = None
        if linear and view_member(name, RGB_LINEAR_MEMBER) in self.members:
            rgb_linear = np.stack(self._exr(name, RGB_LINEAR_MEMBER, LINEAR_CHANNELS), axis=-1)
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
