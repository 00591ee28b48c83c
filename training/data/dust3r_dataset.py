"""A map-style torch ``Dataset`` of view pairs over a ``hamgen-shards/1`` dataset in the format
naver/dust3r's and naver/mast3r's training loops consume (their ``BaseStereoViewDataset`` /
``MASt3RBaseStereoViewDataset``): ``dataset[idx]`` or ``dataset[idx, ar_idx]`` is a list of two
view dicts, and a ``DataLoader`` with the default collate (and :meth:`HamgenPairs.make_sampler`,
one aspect ratio per batch, as their ``BatchedRandomSampler``) batches them for
``loss_of_one_batch``.

Keys of a view (H x W the resolution, W >= H after the landscape transpose; portrait views are
stored transposed as dust3r does, ``true_shape`` giving their real shape):

- ``img`` torch float32 3 x H x W in [-1, 1]; ``depthmap`` float32 H x W (metres, 0 = none);
  ``camera_pose`` float32 4 x 4 cam2world; ``camera_intrinsics`` float32 3 x 3; ``pts3d``
  float32 H x W x 3 world; ``valid_mask`` bool H x W; ``sky_mask`` bool H x W (depth exactly 0:
  the rays that leave through a window); ``true_shape`` int32 (2,) = (H, W) before the transpose;
  ``idx`` (idx, ar_idx, view); ``instance`` (view name), ``label`` (scene), ``dataset`` str;
  ``is_metric_scale`` bool; ``rng`` int (a draw of the item's generator, as theirs)
- ``corres`` and ``valid_corres`` (mast3r): with ``n_corres > 0`` int64 n_corres x 2 pixel (x, y)
  and bool n_corres, by MASt3R's rule (:mod:`training.data.correspondences`); otherwise
  ``corres`` is mast3r's float32 0 x 2 NaN placeholder and there is no ``valid_corres``
- with ``people`` (default): ``instances`` int64 H x W person ids, ``body_mask`` bool H x W,
  ``densepose`` float32 H x W x 3 (HAMSt3R's extra supervision; dust3r ignores them)

Pairs: per scene, ``pairs_per_scene`` ordered view pairs by co-visibility
(:func:`~training.data.pairs.sample_pairs`), fixed at construction from ``pair_seed``. Random
choices of an item (correspondence draws, augmentation, portrait-or-landscape of square views)
come from ``default_rng([seed, epoch, idx])``: the same item gives the same views within an
epoch, in any worker and any order, and new draws after :meth:`HamgenPairs.set_epoch` (which
dust3r's ``train_one_epoch`` calls; with ``persistent_workers`` the workers keep the epoch they
started with). dust3r's unseeded mode (a generator per process from ``torch.initial_seed()``) is
not offered: nothing here draws from a process-wide seed.
"""

from __future__ import annotations

import tarfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from torch.utils.data import Dataset, Sampler

from datagen.dataset.format import (
    RECORD_MEMBER,
    SceneSample,
    ShardFormatError,
    shard_path,
    view_member,
)
from datagen.dataset.shards import group_members, load_manifest
from training.data.correspondences import reciprocal_correspondences
from training.data.pairs import covisibility, sample_pairs
from training.data.views import Augment, hamgen_raw_view, make_view

# per-pixel keys swapped to landscape with the image (H x W leading)
PIXEL_MAPS = ("depthmap", "pts3d", "valid_mask", "sky_mask", "instances", "body_mask", "densepose")
PEOPLE_KEYS = ("instances", "body_mask", "densepose")


def _resolutions(resolution) -> list[tuple[int, int]]:
    """dust3r's resolution argument (an int, a (W, H), or a list of them) as (W, H) pairs, each
    landscape (W >= H)."""
    items = resolution if isinstance(resolution, list) else [resolution]
    out = []
    for r in items:
        w, h = (r, r) if isinstance(r, int) else (int(r[0]), int(r[1]))
        if w < h or h <= 0:
            raise ValueError(f"resolution {w}x{h}: give (width, height) with width >= height > 0 "
                             "(portrait views are made by transposing, as dust3r does)")
        out.append((w, h))
    if not out:
        raise ValueError("no resolution given")
    return out


class SceneIndex:
    """Where each scene's members sit in the shard tars (offset, size), read from the tar
    headers once, so an item reads only its record and its two views."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.manifest = load_manifest(self.root)
        self.scenes: list[tuple[Path, str, dict[str, tuple[int, int]]]] = []
        for entry in self.manifest["shards"]:
            path = shard_path(self.root, entry)
            try:
                with tarfile.open(path, "r:") as tar:
                    members = [(info.name, (info.offset_data, info.size)) for info in tar if info.isfile()]
            except (tarfile.TarError, EOFError) as exc:
                raise ShardFormatError(f"{path}: not a readable shard tar ({exc})") from None
            for key, where in group_members(iter(members)):
                self.scenes.append((path, key, where))

    def __len__(self) -> int:
        return len(self.scenes)

    def sample(self, k: int, views: Sequence[str] | None = None) -> SceneSample:
        """Scene ``k`` with its record and the members of ``views`` (view names; all when None)."""
        path, key, where = self.scenes[k]
        prefixes = None if views is None else tuple(view_member(v, "") for v in views)
        wanted = {m: loc for m, loc in where.items()
                  if m == RECORD_MEMBER or prefixes is None or m.startswith(prefixes)}
        members = {}
        with open(path, "rb") as f:
            for name, (offset, size) in wanted.items():
                f.seek(offset)
                members[name] = f.read(size)
        return SceneSample(key, members)


class HamgenPairs(Dataset):
    """dust3r / mast3r view lists over the hamgen dataset at ``root`` (module docstring).

    ``resolution``: dust3r's argument (int, (W, H) or a list; index ``ar_idx`` picks one);
    ``n_corres`` / ``nneg``: mast3r's correspondence rows and negative fraction (0 = none);
    ``augment``: the loader's crop zoom and colour jitter (:class:`~training.data.views.Augment`;
    none by default); ``people``: add the HAMSt3R keys."""

    def __init__(self, root: str | Path, *, resolution=(224, 168), pairs_per_scene: int = 4,
                 min_covis: float = 0.1, pair_seed: int = 0, seed: int = 0, n_corres: int = 0,
                 nneg: float = 0.0, augment: Augment | None = None, people: bool = True,
                 is_metric_scale: bool = True) -> None:
        if n_corres < 0 or not 0.0 <= nneg < 1.0:
            raise ValueError(f"n_corres must be >= 0 and nneg in [0, 1), got {n_corres}, {nneg}")
        self.index = SceneIndex(root)
        self.name = self.index.manifest.get("name", Path(root).name)
        self._resolutions = _resolutions(resolution)
        self.seed, self.epoch, self.n_corres, self.nneg = int(seed), 0, int(n_corres), float(nneg)
        self.augment = augment or Augment()
        self.people, self.is_metric_scale = bool(people), bool(is_metric_scale)
        self.pairs: list[tuple[int, int, int]] = []
        self.view_names: list[list[str]] = []
        for k in range(len(self.index)):
            record = self.index.sample(k, views=()).record
            self.view_names.append([v["name"] for v in record.get("views", [])])
            rng = np.random.default_rng([pair_seed, k])
            self.pairs += [(k, i, j) for i, j in sample_pairs(covisibility(record), pairs_per_scene, rng, min_covis)]
        if not self.pairs:
            raise ShardFormatError(f"{root}: no scene with a view pair")

    def __len__(self) -> int:
        return len(self.pairs)

    def __repr__(self) -> str:
        res = ";".join(f"{w}x{h}" for w, h in self._resolutions)
        return f"HamgenPairs({len(self)} pairs of {self.name}, resolutions=[{res}], n_corres={self.n_corres})"

    def set_epoch(self, epoch: int) -> None:
        """dust3r's hook: the items' random draws of ``epoch`` (the pairs stay)."""
        self.epoch = int(epoch)

    def make_sampler(self, batch_size: int, shuffle: bool = True, world_size: int = 1, rank: int = 0,
                     drop_last: bool = True, seed: int = 0) -> BatchedPairSampler:
        """dust3r's ``EasyDataset.make_sampler``: a :class:`BatchedPairSampler` over this dataset."""
        if not shuffle:
            raise NotImplementedError("the batched sampler always shuffles, as dust3r's")
        return BatchedPairSampler(len(self), batch_size, len(self._resolutions), world_size=world_size, rank=rank,
                                  drop_last=drop_last, seed=seed)

    def __getitem__(self, item) -> list[dict[str, Any]]:
        idx, ar_idx = item if isinstance(item, tuple) else (item, 0)
        if not isinstance(item, tuple) and len(self._resolutions) > 1:
            raise IndexError("several resolutions: index with (idx, ar_idx), as the batched sampler does")
        idx, ar_idx = int(idx), int(ar_idx)
        rng = np.random.default_rng([self.seed, self.epoch, idx])
        k, i, j = self.pairs[idx]
        names = self.view_names[k]
        sample = self.index.sample(k, views=(names[i], names[j]))
        views = []
        for v, vi in enumerate((i, j)):
            raw = hamgen_raw_view(sample, vi)
            w, h = self._resolutions[ar_idx]
            src_h, src_w = raw.depth.shape
            if src_h > 1.1 * src_w or (0.9 < src_h / src_w < 1.1 and w != h and rng.integers(2)):
                w, h = h, w  # a portrait view, stored transposed below (dust3r's rule)
            made = make_view(raw, resolution=(w, h), dataset=self.name, label=f"{self.name}/{sample.key}",
                             supervise={}, rng=rng, augment=self.augment, metric=self.is_metric_scale)
            view = {"img": made["img"]}
            for key in ("depthmap", "camera_pose", "camera_intrinsics", "pts3d", "valid_mask", "sky_mask"):
                view[key] = made[key].numpy()
            view["true_shape"] = np.int32((h, w))
            view["idx"] = (idx, ar_idx, v)
            view["instance"] = raw.name
            view["label"] = made["label"]
            view["dataset"] = self.name
            view["is_metric_scale"] = self.is_metric_scale
            if self.people:
                for key in PEOPLE_KEYS:
                    view[key] = made[key].numpy()
            views.append(view)
        if self.n_corres > 0:
            c1, c2, valid = reciprocal_correspondences(views[0], views[1], self.n_corres, rng, nneg=self.nneg)
            views[0]["corres"], views[1]["corres"] = c1, c2
            views[0]["valid_corres"] = views[1]["valid_corres"] = valid
        else:
            for view in views:
                view["corres"] = np.full((0, 2), np.nan, dtype=np.float32)
        for view in views:
            to_landscape(view)
            view["rng"] = int.from_bytes(rng.bytes(4), "big")
        return views


def to_landscape(view: dict[str, Any]) -> None:
    """dust3r's ``transpose_to_landscape``: a portrait view (``true_shape`` H < W false) has its
    maps transposed to W x H, ``camera_intrinsics`` rows 0 and 1 swapped and ``corres`` (x, y)
    swapped, in place; ``true_shape`` keeps the real shape."""
    height, width = view["true_shape"]
    if width >= height:
        return
    view["img"] = view["img"].swapaxes(1, 2)
    for key in PIXEL_MAPS:
        if key in view:
            view[key] = view[key].swapaxes(0, 1)
    view["camera_intrinsics"] = view["camera_intrinsics"][[1, 0, 2]]
    view["corres"] = view["corres"][:, [1, 0]]


class BatchedPairSampler(Sampler):
    """dust3r's ``BatchedRandomSampler``: a shuffled order of the ``n`` items, each yielded as
    ``(idx, ar_idx)`` with the same aspect-ratio index ``ar_idx`` (of ``pool_size``) for each run
    of ``batch_size``; a process of ``world_size`` takes its slice of whole batches. The order
    comes from ``(seed, epoch)`` (:meth:`set_epoch`), never from a global generator."""

    def __init__(self, n: int, batch_size: int, pool_size: int, *, world_size: int = 1, rank: int = 0,
                 drop_last: bool = True, seed: int = 0) -> None:
        if world_size > 1 and not drop_last:
            raise ValueError("several processes need drop_last (whole batches per process)")
        self.batch_size, self.pool_size = int(batch_size), int(pool_size)
        self.total = (n // (batch_size * world_size)) * (batch_size * world_size) if drop_last else n
        self.world_size, self.rank, self.seed, self.epoch = int(world_size), int(rank), int(seed), 0

    def __len__(self) -> int:
        return self.total // self.world_size

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __iter__(self) -> Iterator[tuple[int, int]]:
        rng = np.random.default_rng([self.seed, self.epoch])
        order = rng.permutation(self.total)
        n_batches = -(-self.total // self.batch_size)
        feats = np.repeat(rng.integers(self.pool_size, size=n_batches), self.batch_size)[: self.total]
        per = self.batch_size * (-(-self.total // (self.world_size * self.batch_size)))
        lo, hi = self.rank * per, (self.rank + 1) * per
        yield from ((int(i), int(a)) for i, a in zip(order[lo:hi], feats[lo:hi], strict=True))
