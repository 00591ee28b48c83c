"""Training data: view pairs from ``hamgen-shards/1`` datasets (and dust3r-layout data).

- :mod:`~training.data.stream`: :class:`PairStream` (batches), :class:`SourceSpec`, :class:`StreamConfig`
- :mod:`~training.data.views`: the view dict; :mod:`~training.data.pairs`: co-visibility
- :mod:`~training.data.sources`: webdataset reader and the dust3r-layout adapter
- :mod:`~training.data.dust3r_dataset`: :class:`HamgenPairs`, a map-style dataset of dust3r / mast3r
  view lists (their training loops consume it); :mod:`~training.data.correspondences`: MASt3R's
  correspondence rule
- :mod:`~training.data.geometry`: :class:`~training.data.geometry.CropPlan` (crop/resize with its
  intrinsics), unprojection
"""

from training.data.dust3r_dataset import HamgenPairs
from training.data.stream import (
    PairStream,
    SourceSpec,
    StreamConfig,
    collate_views,
    first_pairs,
)

__all__ = ["HamgenPairs", "PairStream", "SourceSpec", "StreamConfig", "collate_views", "first_pairs"]
