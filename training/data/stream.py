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
resolution (aspect ratio) drawn for the whole batch, and only then decodes its views (a view
used by several pairs of its scene once: :class:`SceneViews`), made straight into the batch
tensors. A view that fails to decode drops its pair, counted in ``info["skipped"]``, and the
batch is refilled. Data that keeps failing stops the stream: after ``max_failures`` failed
pairs or scenes in a row a reader raises :class:`UnreadableData` (a ``ShardFormatError``) with
the count and the last error, instead of skipping forever; the skip warnings are rate-limited
(:class:`BoundedSkips`).

Determinism and resume: all randomness comes from numpy Generators seeded by ``(seed, reader,
...)``; with ``start_batch = S`` the stream skips the first S global batches (reader ``w`` of
the DataLoader round robin skips its share) *without decoding them*, so a resumed run sees the
batches an uninterrupted run would have seen.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch.utils.data import IterableDataset, default_collate, get_worker_info

from datagen.dataset.shards import ShardFormatError
from training.data.geometry import validate_resolution
from training.data.pairs import RecordError, covisibility, sample_pairs
from training.data.sources import SkipCounter, open_source
from training.data.views import Augment, RawView, make_view, pixel_tensors
from training.losses.terms import GENERIC_TERMS, TERMS


@dataclass(frozen=True)
class SourceSpec:
    """One entry of the mixture: ``path``, ``kind`` (hamgen | dust3r), ``weight``, ``supervise``
    (terms this data supervises; default all for hamgen data, pointmaps + matching for
    dust3r-layout data or when ``generic``), ``metric`` (depths in metres), ``mask_sky``
    (dust3r-layout data marks its sky, see :class:`~training.data.sources.Dust3rDirSource`;
    hamgen data always does)."""

    path: str
    kind: str = "hamgen"
    weight: float = 1.0
    generic: bool = False
    supervise: tuple[str, ...] | None = None
    metric: bool = True
    mask_sky: bool = False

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
    max_failures: int = 200
    extras: dict[str, Any] = field(default_factory=dict)


class UnreadableData(ShardFormatError):
    """A reader met ``max_failures`` unreadable pairs or scenes in a row; the message names the
    sources, the count and the last error."""




class BoundedSkips(SkipCounter):
    """A reader's :class:`~training.data.sources.SkipCounter` that stops data which keeps
    failing: :meth:`skip` raises :class:`UnreadableData` at the ``limit``-th failure since the
    last :meth:`succeeded`; its warnings are rate-limited as the counter's."""

    def __init__(self, limit: int, where: str) -> None:
        super().__init__()
        self.limit, self.where = int(limit), where
        self.in_a_row = 0

    def skip(self, what: str) -> None:
        self.record(what)
        self.in_a_row += 1
        if self.in_a_row >= self.limit:
            raise UnreadableData(
                f"{self.where}: {self.in_a_row} samples in a row could not be read ({self.count} skipped in "
                f"all); the last: {what}. Check the data with `hamgen validate`; data.max_failures sets the bound"
            ) from None
        self.warn(what)

    def succeeded(self) -> None:
        """A pair was made: the run of failures is over."""
        self.in_a_row = 0


# what making a pair from bad data raises (the reader's errors, malformed records, I/O)
PAIR_ERRORS = (ShardFormatError, KeyError, TypeError, ValueError, IndexError, OSError)


class SceneViews:
    """A scene's ``loader`` that decodes each view once for all of the scene's ``pairs``: a view
    used by several pairs is kept (read-only) until the last of them has been made, then
    dropped, so what is held is bounded by the views of pairs still waiting in the shuffle
    buffer. A view that fails to decode is not kept: each of its pairs fails (and is counted)."""

    def __init__(self, loader: Callable[[int], RawView], pairs: list[tuple[int, int]]) -> None:
        self.loader = loader
        self.uses = Counter(v for pair in pairs for v in pair)
        self.kept: dict[int, RawView] = {}

    def __call__(self, i: int) -> RawView:
        raw = self.kept.pop(i, None)
        if raw is None:
            raw = self.loader(i)
        self.uses[i] -= 1
        if self.uses[i] > 0:
            for a in (raw.rgb, raw.depth, raw.K, raw.cam2world, raw.inst, raw.body, raw.dp, raw.sky):
                if a is not None:
                    a.flags.writeable = False  # shared by later pairs: make_view must not write
            self.kept[i] = raw
        return raw


def collate_views(views: list[dict[str, Any]], batched: dict[str, torch.Tensor] | None = None) -> dict[str, Any]:
    """Stack view dicts into one batched dict (default_collate: tensors gain a batch dim,
    bools/ints become tensors, strings lists, the ``supervise`` dict a dict of B-bool tensors).
    ``batched``: keys whose batch tensors exist already (the views' tensors are their slots, as
    :meth:`PairStream` makes them), taken as they are instead of stacked."""
    if not batched:
        return default_collate(views)
    rest = default_collate([{k: v for k, v in view.items() if k not in batched} for view in views])
    return {k: batched[k] if k in batched else rest[k] for k in views[0]}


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
        self.sources = [open_source(s.kind, s.path, mask_sky=s.mask_sky) for s in sources]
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
                try:
                    pairs = sample_pairs(covisibility(record), self.config.pairs_per_scene, prng,
                                         self.config.min_covis)
                except RecordError as exc:
                    skips.skip(f"{label}: no view pairs ({exc})")
                    continue
                if not pairs:  # one view, or cameras without a usable axis
                    skips.skip(f"{label}: no view pair to train on")
                    continue
                views = SceneViews(loader, pairs)
                for i, j in pairs:
                    pending[k].append((k, label, record, views, i, j, int(prng.integers(2**62))))
            buffer.append(pending[k].pop(0))
            if len(buffer) > self.config.shuffle_buffer:
                yield buffer.pop(int(rng.integers(len(buffer))))

    def _make_pair(self, desc: tuple, resolution: tuple[int, int],
                   out: tuple[dict, dict] | None = None) -> tuple[dict, dict]:
        """The two view dicts of ``desc``; ``out``: per view, the tensors to write the per-pixel
        keys into (see :func:`~training.data.views.make_view`)."""
        k, label, _record, loader, i, j, pseed = desc
        rng = np.random.default_rng(pseed)
        sup = {t: t in self.terms[k] for t in TERMS}
        name = self.sources[k].name
        views = []
        for n, v in enumerate((i, j)):
            raw = loader(v)
            views.append(make_view(raw, resolution=resolution, dataset=name, label=label, supervise=sup, rng=rng,
                                   augment=self.augment, rng_seed=pseed + n, metric=self.specs[k].metric,
                                   out=None if out is None else out[n]))
        return views[0], views[1]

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

    def _skips(self, reader: int, readers: int) -> BoundedSkips:
        names = ", ".join(s.path for s in self.specs)
        return BoundedSkips(self.config.max_failures, f"{names} (reader {reader} of {readers})")

    def __iter__(self) -> Iterator[tuple[dict, dict, dict]]:
        reader, readers, wid, nw = self.reader_ids()
        skips = self._skips(reader, readers)
        descs = self._descriptors(reader, readers, skips)
        brng = np.random.default_rng([self.seed, reader, 3])
        to_skip = max(0, -(-(self.start_batch - wid) // nw))  # my slot's share of the first start_batch batches
        for _ in range(to_skip):
            brng.integers(len(self.resolutions))
            for _ in range(self.batch_size):
                next(descs)
        while True:
            resolution = self.resolutions[int(brng.integers(len(self.resolutions)))]
            # views are made straight into their batch slots (shared memory in a worker, as
            # default_collate would allocate), so collating copies no pixels; a failed pair's
            # slot is overwritten by the next one
            bufs = [pixel_tensors(resolution, self.batch_size, shared=get_worker_info() is not None)
                    for _ in range(2)]
            pairs: list[tuple[dict, dict]] = []
            while len(pairs) < self.batch_size:
                desc = next(descs)
                slot = len(pairs)
                try:
                    pairs.append(self._make_pair(desc, resolution,
                                                 tuple({k: t[slot] for k, t in b.items()} for b in bufs)))
                except PAIR_ERRORS as exc:
                    skips.skip(f"{desc[1]} views {desc[4]},{desc[5]}: {exc}")
                else:
                    skips.succeeded()
            v1 = collate_views([p[0] for p in pairs], bufs[0])
            v2 = collate_views([p[1] for p in pairs], bufs[1])
            yield v1, v2, {"reader": reader, "skipped": skips.count, "errors": list(skips.messages)}


def first_pairs(source: SourceSpec, n: int, *, resolution: tuple[int, int], seed: int = 0,
                pairs_per_scene: int = 1, patch_size: int = 14) -> list[tuple[dict, dict]]:
    """The first ``n`` pairs of one pass over ``source`` without augmentation or shuffling (for
    previews and held-out evaluation): per scene, ``pairs_per_scene`` pairs by co-visibility."""
    validate_resolution(resolution, patch_size)
    src = open_source(source.kind, source.path, mask_sky=source.mask_sky)
    stream = PairStream([source], batch_size=1, config=StreamConfig(resolutions=(tuple(resolution),)),
                        patch_size=patch_size, seed=seed, augment=False)
    skips = stream._skips(0, 1)
    out = []
    for counter, (label, record, loader) in enumerate(src.scenes(seed=seed, reader=0, readers=1, skips=skips, epochs=1)):
        prng = np.random.default_rng([seed, counter, 5])
        try:
            pairs = sample_pairs(covisibility(record), pairs_per_scene, prng, stream.config.min_covis)
        except RecordError as exc:
            skips.skip(f"{label}: no view pairs ({exc})")
            continue
        views = SceneViews(loader, pairs)
        for i, j in pairs:
            try:
                out.append(stream._make_pair((0, label, record, views, i, j, int(prng.integers(2**62))),
                                             tuple(resolution)))
            except PAIR_ERRORS as exc:
                skips.skip(f"{label}: {exc}")
            else:
                skips.succeeded()
            if len(out) >= n:
                return out
    return out
