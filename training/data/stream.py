"""The training stream: view pairs from weighted sources, shuffled, batched, resumable.

:class:`PairStream` is a torch ``IterableDataset`` that yields whole *batches* (use it with
``DataLoader(stream, batch_size=None, num_workers=...)``), each ``(view1, view2, info)``: two
collated view dicts (keys in :mod:`training.data.views`, tensors with a leading batch dim B,
strings as lists) and ``info`` = ``{"reader", "skipped", "errors"}`` (this reader's counts).

Pipeline per reader (a DDP rank x loader worker, ``reader = rank * workers + worker``): every
source streams its share of scenes endlessly (:mod:`training.data.sources`); for each scene
``pairs_per_scene`` view pairs are chosen by co-visibility (:mod:`training.data.pairs`); the
next pair is taken from a source drawn by the mixing weights; pairs pass a shuffle buffer of
lightweight descriptors (no pixels decoded yet); a batch takes ``batch_size`` descriptors, one
resolution (aspect ratio) drawn for the whole batch, and only then decodes its views. A view
that fails to decode drops its pair, counted in ``info["skipped"]``, and the batch is refilled.

Determinism and resume: all randomness comes from numpy Generators seeded by ``(seed, reader,
...)``; with ``start_batch = S`` the stream skips the first S global batches (reader ``w`` of
the DataLoader round robin skips its share) *without decoding them*, so a resumed run sees the
batches an uninterrupted run would have seen.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from torch.utils.data import IterableDataset, default_collate, get_worker_info

from datagen.shards import ShardFormatError
from training.data.geometry import validate_resolution
from training.data.pairs import covisibility, sample_pairs
from training.data.sources import SkipCounter, open_source
from training.data.views import TERMS, Augment, make_view

GENERIC_TERMS = ("pts3d", "match")


@dataclass(frozen=True)
class SourceSpec:
    """One entry of the mixture: ``path``, ``kind`` (hamgen | dust3r), ``weight``, ``supervise``
    (terms this data supervises; default all for hamgen data, pointmaps + matching for
    dust3r-layout data or when ``generic``), ``metric`` (depths in metres)."""

    path: str
    kind: str = "hamgen"
    weight: float = 1.0
    generic: bool = False
    supervise: tuple[str, ...] | None = None
    metric: bool = True

    def terms(self) -> tuple[str, ...]:
        if self.supervise is not None:
            bad = sorted(set(self.supervise) - set(TERMS))
            if bad:
                raise ValueError(f"source {self.path}: unknown supervise terms {bad} (known: {', '.join(TERMS)})")
            return tuple(self.supervise)
        return GENERIC_TERMS if (self.generic or self.kind != "hamgen") else TERMS


@dataclass(frozen=True)
class StreamConfig:
    """Loader settings (plain data; part of the training config)."""

    resolutions: tuple[tuple[int, int], ...] = ((224, 168),)
    pairs_per_scene: int = 4
    min_covis: float = 0.1
    shuffle_buffer: int = 32
    zoom_max: float = 1.2
    brightness: float = 0.3
    contrast: float = 0.3
    saturation: float = 0.3
    extras: dict[str, Any] = field(default_factory=dict)


def collate_views(views: list[dict[str, Any]]) -> dict[str, Any]:
    """Stack view dicts into one batched dict (default_collate: tensors gain a batch dim,
    bools/ints become tensors, strings lists, the ``supervise`` dict a dict of B-bool tensors)."""
    return default_collate(views)


class PairStream(IterableDataset):
    """Endless batches of view pairs (module docstring). ``sources``: list of :class:`SourceSpec`."""

    def __init__(self, sources: list[SourceSpec], *, batch_size: int, config: StreamConfig = StreamConfig(),
                 patch_size: int = 14, seed: int = 0, rank: int = 0, world_size: int = 1,
                 start_batch: int = 0, augment: bool = True) -> None:
        super().__init__()
        if not sources:
            raise ValueError("no data sources")
        weights = np.array([float(s.weight) for s in sources])
        if np.any(weights < 0) or weights.sum() <= 0:
            raise ValueError(f"source weights must be >= 0 with a positive sum, got {weights.tolist()}")
        self.specs = list(sources)
        self.weights = weights / weights.sum()
        self.sources = [open_source(s.kind, s.path) for s in sources]
        self.terms = [s.terms() for s in sources]
        self.batch_size = int(batch_size)
        self.config = config
        self.resolutions = [validate_resolution(r, patch_size) for r in config.resolutions]
        self.seed, self.rank, self.world_size = int(seed), int(rank), int(world_size)
        self.start_batch = int(start_batch)
        self.augment = (Augment(config.zoom_max, config.brightness, config.contrast, config.saturation)
                        if augment else Augment())

    # ------------------------------------------------------------------ descriptors
    def _descriptors(self, reader: int, readers: int, skips: SkipCounter) -> Iterator[tuple]:
        """Endless shuffled ``(source index, label, record, loader, i, j, pair seed)``."""
        rng = np.random.default_rng([self.seed, reader, 1])
        iters = [src.scenes(seed=self.seed + 7919 * k, reader=reader, readers=readers, skips=skips)
                 for k, src in enumerate(self.sources)]
        pending: list[list[tuple]] = [[] for _ in self.sources]
        buffer: list[tuple] = []
        counter = 0
        while True:
            k = int(rng.choice(len(self.sources), p=self.weights))
            while not pending[k]:
                label, record, loader = next(iters[k])
                prng = np.random.default_rng([self.seed, reader, 2, counter])
                counter += 1
                for i, j in sample_pairs(covisibility(record), self.config.pairs_per_scene, prng,
                                         self.config.min_covis):
                    pending[k].append((k, label, record, loader, i, j, int(prng.integers(2**62))))
            buffer.append(pending[k].pop(0))
            if len(buffer) > self.config.shuffle_buffer:
                yield buffer.pop(int(rng.integers(len(buffer))))

    def _make_pair(self, desc: tuple, resolution: tuple[int, int]) -> tuple[dict, dict]:
        k, label, _record, loader, i, j, pseed = desc
        rng = np.random.default_rng(pseed)
        sup = {t: t in self.terms[k] for t in TERMS}
        name = self.sources[k].name
        out = []
        for n, v in enumerate((i, j)):
            raw = loader(v)
            out.append(make_view(raw, resolution=resolution, dataset=name, label=label, supervise=sup, rng=rng,
                                 augment=self.augment, rng_seed=pseed + n, metric=self.specs[k].metric))
        return out[0], out[1]

    # ------------------------------------------------------------------ iteration
    def reader_ids(self) -> tuple[int, int, int, int]:
        """(reader, readers, slot, workers) of the calling process / worker. The DataLoader asks
        its workers in turn starting with worker 0, and global batch g is made by worker slot
        g % workers; a run resumed at batch S starts with slot S % workers, so worker w plays
        slot (w + S) % workers."""
        info = get_worker_info()
        wid, nw = (info.id, info.num_workers) if info is not None else (0, 1)
        slot = (wid + self.start_batch) % nw
        return self.rank * nw + slot, self.world_size * nw, slot, nw

    def __iter__(self) -> Iterator[tuple[dict, dict, dict]]:
        reader, readers, wid, nw = self.reader_ids()
        skips = SkipCounter()
        descs = self._descriptors(reader, readers, skips)
        brng = np.random.default_rng([self.seed, reader, 3])
        to_skip = max(0, -(-(self.start_batch - wid) // nw))  # my slot's share of the first start_batch batches
        for _ in range(to_skip):
            brng.integers(len(self.resolutions))
            for _ in range(self.batch_size):
                next(descs)
        while True:
            resolution = self.resolutions[int(brng.integers(len(self.resolutions)))]
            pairs: list[tuple[dict, dict]] = []
            while len(pairs) < self.batch_size:
                desc = next(descs)
                try:
                    pairs.append(self._make_pair(desc, resolution))
                except (ShardFormatError, KeyError, TypeError, ValueError, IndexError, OSError) as exc:
                    skips.skip(f"{desc[1]} views {desc[4]},{desc[5]}: {exc}")
            v1 = collate_views([p[0] for p in pairs])
            v2 = collate_views([p[1] for p in pairs])
            yield v1, v2, {"reader": reader, "skipped": skips.count, "errors": list(skips.messages)}


def first_pairs(source: SourceSpec, n: int, *, resolution: tuple[int, int], seed: int = 0,
                pairs_per_scene: int = 1, patch_size: int = 14) -> list[tuple[dict, dict]]:
    """The first ``n`` pairs of one pass over ``source`` without augmentation or shuffling (for
    previews and held-out evaluation): per scene, ``pairs_per_scene`` pairs by co-visibility."""
    validate_resolution(resolution, patch_size)
    src = open_source(source.kind, source.path)
    stream = PairStream([source], batch_size=1, config=StreamConfig(resolutions=(tuple(resolution),)),
                        patch_size=patch_size, seed=seed, augment=False)
    skips = SkipCounter()
    out = []
    for counter, (label, record, loader) in enumerate(src.scenes(seed=seed, reader=0, readers=1, skips=skips, epochs=1)):
        prng = np.random.default_rng([seed, counter, 5])
        for i, j in sample_pairs(covisibility(record), pairs_per_scene, prng, stream.config.min_covis):
            try:
                out.append(stream._make_pair((0, label, record, loader, i, j, int(prng.integers(2**62))),
                                             tuple(resolution)))
            except (ShardFormatError, KeyError, TypeError, ValueError, IndexError, OSError) as exc:
                skips.skip(f"{label}: {exc}")
            if len(out) >= n:
                return out
    return out
