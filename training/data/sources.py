"""Training data sources. A source yields *scene items* for one reader (one DDP rank x loader
worker), endlessly, epoch after epoch: ``(label, record, loader)`` where ``record`` is the scene
JSON (views with ``name``/``K``/``cam2world``, optional ``covisibility``, ``persons``) and
``loader(view_index) -> RawView`` decodes one view on demand (so views of skipped or unpicked
pairs are never decoded).

- :class:`HamgenSource`: a ``hamgen-shards/1`` directory read with webdataset.
- :class:`Dust3rDirSource`: the adapter for data in dust3r's preprocessed per-frame layout.

Splitting: reader ``r`` of ``R`` takes shards ``r, r + R, ...`` when there are at least ``R``
shards (scenes ``r, r + R, ...`` of every shard otherwise). Epoch ``e`` reads its shards in an
order shuffled by ``(seed, e)``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import webdataset as wds
from PIL import Image

from datagen.dataset import codecs
from datagen.dataset.format import MANIFEST_FILE, shard_path
from datagen.dataset.shards import (
    SceneSample,
    ShardFormatError,
    load_manifest,
)
from training.data.views import RawView, hamgen_raw_view

SceneItem = tuple[str, dict[str, Any], Callable[[int], RawView]]
CAMERA_KEYS = ("K", "cam2world")  # what the loader reads of a view record besides its maps


WARN_FIRST = 5  # skip warnings shown one by one; after them only at each doubling of the count


class SkipCounter:
    """Counts skipped (corrupt) samples of one reader; keeps the first 20 messages. Its
    warnings are rate-limited: the first :data:`WARN_FIRST` skips, then the 2^k-th ones (so a
    long run of bad samples costs a few lines, not one per sample)."""

    def __init__(self) -> None:
        self.count = 0
        self.messages: list[str] = []

    def skip(self, what: str) -> None:
        self.record(what)
        self.warn(what)

    def record(self, what: str) -> None:
        self.count += 1
        if len(self.messages) < 20:
            self.messages.append(what)

    def warn(self, what: str) -> None:
        if self.count <= WARN_FIRST or self.count & (self.count - 1) == 0:
            more = "" if self.count <= WARN_FIRST else f" ({self.count} skipped so far; shown at each doubling)"
            warnings.warn(f"skipping sample: {what}{more}", RuntimeWarning, stacklevel=3)


def _split(items: list, reader: int, readers: int) -> tuple[list, int, int]:
    """(my items, sample stride, sample offset) for reader ``reader`` of ``readers``."""
    if len(items) >= readers:
        return items[reader::readers], 1, 0
    return items, readers, reader


def _identity(src):
    return src


class HamgenSource:
    """Scenes of a ``hamgen-shards/1`` dataset (``dataset.json`` + ``shard-*.tar``)."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.manifest = load_manifest(self.root)
        self.name = self.manifest.get("name", self.root.name)
        self.shards = [str(shard_path(self.root, entry)) for entry in self.manifest["shards"]]
        if not self.shards:
            raise ShardFormatError(f"{self.root / MANIFEST_FILE}: lists no shards")

    def scenes(self, *, seed: int, reader: int, readers: int, skips: SkipCounter,
               epochs: int | None = None) -> Iterator[SceneItem]:
        epoch = 0
        while epochs is None or epoch < epochs:
            order = np.random.default_rng([seed, epoch, 7]).permutation(len(self.shards))
            mine, stride, offset = _split([self.shards[i] for i in order], reader, readers)

            def on_error(exc: BaseException) -> bool:
                skips.skip(f"tar read error: {exc!r}")
                return True

            data = wds.WebDataset(mine, shardshuffle=False, handler=on_error, nodesplitter=_identity,
                                  workersplitter=_identity, empty_check=False)
            yielded = 0
            for k, sample in enumerate(data):
                if k % stride != offset:
                    continue
                key = sample.get("__key__", "?")
                try:
                    item = self._item(key, sample)
                except (ShardFormatError, KeyError, TypeError, ValueError) as exc:
                    skips.skip(f"{sample.get('__url__', '?')}:{key}: {exc}")
                    continue
                yielded += 1
                yield item
            if not yielded:  # a whole pass without one readable scene: looping again would hang
                raise ShardFormatError(f"{self.root}: no readable scene for reader {reader} of {readers} "
                                       f"({skips.count} skipped: {'; '.join(skips.messages[:3])})")
            epoch += 1

    def _item(self, key: str, sample: dict[str, Any]) -> SceneItem:
        scene = SceneSample(key, {k: v for k, v in sample.items() if not k.startswith("__")})
        if not scene.view_records:
            raise ShardFormatError(f"{key}: the scene record lists no views")
        for i, view in enumerate(scene.view_records):
            lacking = [k for k in CAMERA_KEYS if k not in view]
            if lacking:
                raise ShardFormatError(f"{key}: view {i} ({view['name']}) has no {', '.join(lacking)}")

        def load(i: int) -> RawView:
            return hamgen_raw_view(scene, i)

        return f"{self.name}/{key}", scene.record, load


class Dust3rDirSource:
    """Adapter for generic multi-view data in dust3r's preprocessed per-frame layout
    (as dust3r's ``datasets_preprocess`` writes MegaDepth / BlendedMVS-style sets)::

        ROOT/<scene>/<frame>.jpg (or .png)   the image
        ROOT/<scene>/<frame>.exr             depth, one float channel, metres, 0 = none
                     (or <frame>.npy, H x W float)
        ROOT/<scene>/<frame>.npz             camera_intrinsics (or intrinsics) 3 x 3,
                                             camera_pose (or cam2world) 4 x 4, OpenCV
        ROOT/<scene>/<frame>.sky.png         optional, with ``mask_sky``: non-zero = sky

    A scene is a folder with at least two complete frames. Such data carries no people: it
    supervises only pointmaps and matching. The record gets no covisibility, so pairs are
    chosen by the optical-axis estimate.

    ``mask_sky`` is the equivalent of MASt3R's dataset option of that name: the frames mark their
    sky, by a ``<frame>.sky.png`` mask where there is one, else by negative depth (MASt3R's
    datasets' ``sky_mask = depthmap < 0``); sky pixels are never valid depth. Without it no
    pixel is sky.
    """

    def __init__(self, root: str | Path, mask_sky: bool = False) -> None:
        self.root = Path(root)
        self.mask_sky = bool(mask_sky)
        if not self.root.is_dir():
            raise ShardFormatError(f"{self.root}: not a directory")
        self.name = self.root.name
        self.scene_dirs = sorted(p for p in self.root.iterdir() if p.is_dir())
        if not self.scene_dirs:
            raise ShardFormatError(f"{self.root}: no scene folders")

    @staticmethod
    def frames(scene: Path) -> list[Path]:
        """Frame stems with image, depth and camera files."""
        out = []
        for npz in sorted(scene.glob("*.npz")):
            stem = npz.with_suffix("")
            has_img = stem.with_suffix(".jpg").is_file() or stem.with_suffix(".png").is_file()
            has_depth = stem.with_suffix(".exr").is_file() or stem.with_suffix(".npy").is_file()
            if has_img and has_depth:
                out.append(stem)
        return out

    @staticmethod
    def camera(stem: Path) -> tuple[np.ndarray, np.ndarray]:
        with np.load(stem.with_suffix(".npz"), allow_pickle=False) as z:
            K = z["camera_intrinsics"] if "camera_intrinsics" in z else z["intrinsics"]
            T = z["camera_pose"] if "camera_pose" in z else z["cam2world"]
        return np.asarray(K, dtype=np.float64).reshape(3, 3), np.asarray(T, dtype=np.float64).reshape(4, 4)

    def read(self, stem: Path) -> RawView:
        img_path = stem.with_suffix(".jpg") if stem.with_suffix(".jpg").is_file() else stem.with_suffix(".png")
        rgb = codecs.decode_png(img_path.read_bytes()) if img_path.suffix == ".png" else _read_jpeg(img_path)
        if stem.with_suffix(".exr").is_file():
            chans = codecs.read_exr_file(str(stem.with_suffix(".exr")))
            depth = next(iter(chans.values())).astype(np.float32)
        else:
            depth = np.load(stem.with_suffix(".npy"), allow_pickle=False).astype(np.float32)
        K, T = Dust3rDirSource.camera(stem)
        if depth.shape != rgb.shape[:2]:
            raise ShardFormatError(f"{stem}: depth {depth.shape} and image {rgb.shape[:2]} sizes differ")
        sky = None
        if self.mask_sky:
            sky_path = stem.with_suffix(".sky.png")
            if sky_path.is_file():
                with Image.open(sky_path) as im:
                    sky = np.asarray(im.convert("L")) > 0
                if sky.shape != depth.shape:
                    raise ShardFormatError(f"{sky_path}: sky mask {sky.shape} and depth {depth.shape} sizes differ")
            else:
                sky = depth < 0
            depth = np.where(sky, np.float32(0.0), depth)
        return RawView(name=stem.name, rgb=rgb[..., :3], depth=depth, K=K, cam2world=T, sky=sky)

    def scenes(self, *, seed: int, reader: int, readers: int, skips: SkipCounter,
               epochs: int | None = None) -> Iterator[SceneItem]:
        epoch = 0
        while epochs is None or epoch < epochs:
            order = np.random.default_rng([seed, epoch, 7]).permutation(len(self.scene_dirs))
            yielded = 0
            for scene in [self.scene_dirs[i] for i in order][reader::readers]:
                try:
                    stems = self.frames(scene)
                    if len(stems) < 2:
                        raise ShardFormatError(f"{scene}: fewer than two complete frames")
                    views = []
                    for s in stems:
                        K, T = self.camera(s)
                        views.append({"name": s.name, "K": K.tolist(), "cam2world": T.tolist()})
                except (OSError, KeyError, ValueError) as exc:
                    skips.skip(f"{scene}: {exc}")
                    continue
                yielded += 1
                yield (f"{self.name}/{scene.name}", {"views": views},
                       lambda i, stems=stems: self.read(stems[i]))
            if not yielded:
                raise ShardFormatError(f"{self.root}: no usable scene folder for reader {reader} of {readers}")
            epoch += 1


def _read_jpeg(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


SOURCE_KINDS = ("hamgen", "dust3r")


def open_source(kind: str, path: str | Path, *, mask_sky: bool = False):
    """A source of kind ``hamgen`` or ``dust3r`` (:data:`SOURCE_KINDS`) at ``path``;
    ``mask_sky`` applies to ``dust3r`` sources (hamgen data marks its sky by the format)."""
    if kind == "hamgen":
        return HamgenSource(path)
    if kind == "dust3r":
        return Dust3rDirSource(path, mask_sky=mask_sky)
    raise ValueError(f"unknown data source kind {kind!r} ({', '.join(SOURCE_KINDS)})")
