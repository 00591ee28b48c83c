"""Training loader over a ``hamgen-shards/1`` dataset (``docs/dataset-format.md``).

:class:`PairDataset` streams the shards with webdataset, decodes each scene with
:func:`datagen.shards.decode_scene`, and yields *view pairs* in DUSt3R's convention: a tuple
``(view1, view2)`` of dicts (keys listed in :func:`make_view`). Views are resized and centre-cropped
to a training resolution whose sides are multiples of the patch size, with ``K`` adjusted.

Conventions (from the format): OpenCV cameras, ``K`` with the top-left pixel centre at (0, 0),
``cam2world`` 4x4, depth = planar camera z in metres (0 = no hit). Every random choice comes from a
numpy Generator seeded from ``(seed, epoch, ...)``; the global RNGs are never touched.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import torch
import webdataset as wds
from PIL import Image
from torch.utils.data import IterableDataset, default_collate, get_worker_info

from datagen.shards import SceneData, ShardFormatError, ViewData, decode_scene, load_manifest

DEFAULT_PATCH = 14
DEFAULT_RESOLUTION = (224, 168)  # (W, H): 16 x 12 patches of 14 px


# ----------------------------------------------------------------------------------- geometry

def crop_resize_plan(src_wh: tuple[int, int], out_wh: tuple[int, int]) -> tuple[float, float, int, int, int, int]:
    """How to bring an image of size ``src_wh`` to ``out_wh``: scale uniformly so it covers the
    target, then centre-crop.

    Returns ``(sx, sy, rw, rh, left, top)``: the exact per-axis scale factors of the resize
    (``rw / W``, ``rh / H``; equal up to rounding), the resized size, and the crop offset.
    """
    (w, h), (ow, oh) = src_wh, out_wh
    s = max(ow / w, oh / h)
    rw, rh = max(ow, round(w * s)), max(oh, round(h * s))
    return rw / w, rh / h, rw, rh, (rw - ow) // 2, (rh - oh) // 2


def adjust_intrinsics(K: np.ndarray, sx: float, sy: float, left: int, top: int) -> np.ndarray:
    """``K`` (3x3) after resizing by ``(sx, sy)`` then cropping at ``(left, top)``.

    With pixel centres at integers, a resize maps ``u -> (u + 0.5) * sx - 0.5``; a crop subtracts
    the offset. Returns float64 3x3.
    """
    K = np.asarray(K, dtype=np.float64)
    A = np.array([[sx, 0.0, 0.5 * sx - 0.5 - left],
                  [0.0, sy, 0.5 * sy - 0.5 - top],
                  [0.0, 0.0, 1.0]])
    return A @ K


def nearest_indices(out_n: int, scale: float, offset: int, src_n: int) -> np.ndarray:
    """Source indices (int64, ``out_n``) of nearest-neighbour resampling along one axis: output
    pixel ``i`` of the crop sits at resized coordinate ``i + offset``, i.e. source coordinate
    ``(i + offset + 0.5) / scale - 0.5``; its nearest source pixel is the floor of that + 0.5."""
    src = np.floor((np.arange(out_n) + offset + 0.5) / scale).astype(np.int64)
    return np.clip(src, 0, src_n - 1)


def resample_nearest(arr: np.ndarray, plan: tuple, out_wh: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour resize + crop of an HxW(xC) array; keeps dtype (labels stay integers)."""
    sx, sy, _, _, left, top = plan
    rows = nearest_indices(out_wh[1], sy, top, arr.shape[0])
    cols = nearest_indices(out_wh[0], sx, left, arr.shape[1])
    return arr[rows[:, None], cols[None, :]]


def resample_rgb(rgb: np.ndarray, plan: tuple, out_wh: tuple[int, int]) -> np.ndarray:
    """Antialiased (Lanczos) resize + crop of a uint8 HxWx3 image."""
    _, _, rw, rh, left, top = plan
    img = Image.fromarray(rgb)
    if (rw, rh) != img.size:
        img = img.resize((rw, rh), Image.Resampling.LANCZOS)
    img = img.crop((left, top, left + out_wh[0], top + out_wh[1]))
    return np.array(img, dtype=np.uint8)


def depth_to_world(depth: np.ndarray, K: np.ndarray, cam2world: np.ndarray) -> np.ndarray:
    """Unproject planar depth (HxW, metres) through ``K`` (3x3) to world points (HxWx3, float64):
    ``X = cam2world · (z · K^-1 [u, v, 1])``. Pixels without depth get whatever z=0 gives (the
    camera centre); mask them with ``depth > 0``."""
    h, w = depth.shape
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    z = depth.astype(np.float64)
    x = (u - K[0, 2] - K[0, 1] * (v - K[1, 2]) / K[1, 1]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    cam = np.stack([x, y, z], axis=-1)
    R, t = np.asarray(cam2world, dtype=np.float64)[:3, :3], np.asarray(cam2world, dtype=np.float64)[:3, 3]
    return cam @ R.T + t


# ----------------------------------------------------------------------------------- views

def make_view(view: ViewData, meta: dict[str, Any], *, resolution: tuple[int, int],
              dataset: str, label: str) -> dict[str, Any]:
    """One view at the training resolution ``resolution = (W, H)``, as a dict of tensors.

    Keys and shapes (H, W of the training resolution):

    - ``img`` float32 3xHxW in [-1, 1]; ``depthmap`` float32 HxW (metres, 0 = none)
    - ``camera_intrinsics`` float32 3x3 (adjusted); ``camera_pose`` float32 4x4 cam2world
    - ``pts3d`` float32 HxWx3 world points; ``valid_mask`` bool HxW (depth > 0 and finite)
    - ``true_shape`` int64 (2,) = (H, W); ``dataset``, ``label`` (scene key), ``instance`` (view)
    - ``instances`` int64 HxW person ids; ``body_mask`` bool HxW; ``densepose`` float32 3xHxW
      (TX, TY, TZ)
    """
    ow, oh = resolution
    h, w = view.depth.shape
    plan = crop_resize_plan((w, h), resolution)
    K = adjust_intrinsics(np.asarray(meta["K"], dtype=np.float64), plan[0], plan[1], plan[4], plan[5])
    cam2world = np.asarray(meta["cam2world"], dtype=np.float64)
    depth = resample_nearest(view.depth, plan, resolution).astype(np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    depth = np.where(valid, depth, 0.0).astype(np.float32)
    pts = depth_to_world(depth, K, cam2world)
    rgb = resample_rgb(view.rgb, plan, resolution)
    inst = resample_nearest(view.inst, plan, resolution)
    body = resample_nearest(view.body, plan, resolution)
    dp = resample_nearest(view.dp[..., :3], plan, resolution)
    img = torch.from_numpy(rgb).permute(2, 0, 1).float() / 127.5 - 1.0
    return {
        "img": img.contiguous(),
        "depthmap": torch.from_numpy(depth),
        "camera_intrinsics": torch.from_numpy(K.astype(np.float32)),
        "camera_pose": torch.from_numpy(cam2world.astype(np.float32)),
        "pts3d": torch.from_numpy(pts.astype(np.float32)),
        "valid_mask": torch.from_numpy(valid),
        "true_shape": torch.tensor([oh, ow], dtype=torch.int64),
        "dataset": dataset,
        "label": label,
        "instance": view.name,
        "instances": torch.from_numpy(inst.astype(np.int64)),
        "body_mask": torch.from_numpy(body > 0),
        "densepose": torch.from_numpy(np.ascontiguousarray(dp.transpose(2, 0, 1), dtype=np.float32)),
    }


def sample_pairs(n_views: int, pairs_per_scene: int, rng: np.random.Generator,
                 both_orders: bool = True) -> list[tuple[int, int]]:
    """Up to ``pairs_per_scene`` distinct unordered view pairs drawn without replacement; each is
    returned in both orders when ``both_orders`` (so up to 2x as many), else in a random order."""
    combos = [(i, j) for i in range(n_views) for j in range(i + 1, n_views)]
    if not combos:
        return []
    picks = rng.permutation(len(combos))[:pairs_per_scene]
    out = []
    for k in picks:
        i, j = combos[k]
        if both_orders:
            out += [(i, j), (j, i)]
        else:
            out.append((i, j) if rng.random() < 0.5 else (j, i))
    return out


def scene_members(sample: dict[str, Any]) -> dict[str, bytes]:
    """A webdataset sample without its ``__key__``/``__url__``/``__local_path__`` bookkeeping."""
    return {k: v for k, v in sample.items() if not k.startswith("__")}


def validate_resolution(resolution: tuple[int, int], patch: int) -> tuple[int, int]:
    w, h = int(resolution[0]), int(resolution[1])
    if w <= 0 or h <= 0 or w % patch or h % patch:
        raise ValueError(f"resolution {w}x{h} must be positive multiples of the patch size {patch}")
    return w, h


class PairDataset(IterableDataset):
    """View pairs from a dataset directory (``dataset.json`` + ``shard-NNNNNN.tar``).

    Each iteration is one epoch over the shards: the shard order is shuffled with
    ``(seed, epoch)``, shards are split across nodes and DataLoader workers, each scene is decoded
    with :func:`datagen.shards.decode_scene`, and ``pairs_per_scene`` pairs are drawn per scene
    (see :func:`sample_pairs`), then passed through a seeded shuffle buffer of ``shuffle_buffer``
    pairs (0 = off). Yields ``(view1, view2)`` dicts as made by :func:`make_view`.

    A scene that fails to decode (or a tar read error) is skipped with a warning and counted in
    :attr:`skipped` (per process: with DataLoader workers each worker counts its own).
    """

    def __init__(self, root: str | Path, *, resolution: tuple[int, int] = DEFAULT_RESOLUTION,
                 patch_size: int = DEFAULT_PATCH, pairs_per_scene: int = 2, both_orders: bool = True,
                 seed: int = 0, shuffle_buffer: int = 16) -> None:
        super().__init__()
        self.root = Path(root)
        self.manifest = load_manifest(self.root)
        self.name = str(self.manifest.get("name", self.root.name))
        self.shards = [str(self.root / s["file"]) for s in self.manifest.get("shards", [])]
        if not self.shards:
            raise ShardFormatError(f"{self.root / 'dataset.json'}: lists no shards")
        missing = [p for p in self.shards if not Path(p).is_file()]
        if missing:
            raise ShardFormatError(f"{self.root}: missing shard files {', '.join(missing)}")
        self.resolution = validate_resolution(resolution, patch_size)
        self.patch_size = patch_size
        self.pairs_per_scene = pairs_per_scene
        self.both_orders = both_orders
        self.seed = int(seed)
        self.shuffle_buffer = shuffle_buffer
        self.epoch = 0
        self.skipped = 0
        self.errors: list[str] = []

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def _skip(self, what: str) -> None:
        self.skipped += 1
        if len(self.errors) < 100:
            self.errors.append(what)
        warnings.warn(f"skipping sample: {what}", RuntimeWarning, stacklevel=3)

    def _on_tar_error(self, exc: BaseException) -> bool:
        self._skip(f"tar read error: {exc!r}")
        return True  # keep going

    def shard_order(self) -> list[str]:
        """This epoch's shard order (a permutation seeded by ``(seed, epoch)``)."""
        rng = np.random.default_rng([self.seed, self.epoch, 0])
        return [self.shards[i] for i in rng.permutation(len(self.shards))]

    def webdataset(self) -> wds.WebDataset:
        return wds.WebDataset(
            self.shard_order(), shardshuffle=False, handler=self._on_tar_error,
            nodesplitter=wds.split_by_node, workersplitter=wds.split_by_worker, empty_check=False,
        )

    def scenes(self) -> Iterator[SceneData]:
        """Decoded scenes of this epoch (this worker's share); bad ones skipped and counted."""
        for sample in self.webdataset():
            key = sample.get("__key__", "?")
            try:
                yield decode_scene(key, scene_members(sample))
            except (ShardFormatError, KeyError, TypeError, ValueError) as exc:
                self._skip(f"{sample.get('__url__', '?')}:{key}: {exc}")

    def pairs_of(self, scene: SceneData) -> Iterator[tuple[dict, dict]]:
        metas = {v["name"]: v for v in scene.record.get("views", [])}
        rng = np.random.default_rng([self.seed, self.epoch, 1, max(scene.index, 0)])
        label = f"scene-{scene.index:07d}"
        made: dict[int, dict] = {}
        for i, j in sample_pairs(len(scene.views), self.pairs_per_scene, rng, self.both_orders):
            for k in (i, j):
                if k not in made:
                    v = scene.views[k]
                    made[k] = make_view(v, metas[v.name], resolution=self.resolution,
                                        dataset=self.name, label=label)
            yield made[i], made[j]

    def __iter__(self) -> Iterator[tuple[dict, dict]]:
        info = get_worker_info()
        wid = info.id if info is not None else 0
        rng = np.random.default_rng([self.seed, self.epoch, 2, wid])
        buffer: list[tuple[dict, dict]] = []
        for scene in self.scenes():
            try:
                pairs = list(self.pairs_of(scene))
            except (KeyError, TypeError, ValueError, IndexError) as exc:
                self._skip(f"scene {scene.index}: {exc}")
                continue
            for pair in pairs:
                if self.shuffle_buffer <= 0:
                    yield pair
                    continue
                buffer.append(pair)
                if len(buffer) >= self.shuffle_buffer:
                    yield buffer.pop(int(rng.integers(len(buffer))))
        while buffer:
            yield buffer.pop(int(rng.integers(len(buffer))))


def collate_pairs(batch: list[tuple[dict, dict]]) -> tuple[dict, dict]:
    """Stack a list of ``(view1, view2)`` pairs into one ``(view1, view2)`` of batched dicts
    (tensors gain a leading batch dim B; strings become lists of B strings)."""
    v1, v2 = default_collate(batch)
    return v1, v2
