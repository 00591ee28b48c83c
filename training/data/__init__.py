"""Data loading for training: view pairs from ``hamgen-shards/1`` datasets."""

from training.data.shards import PairDataset, collate_pairs, make_view

__all__ = ["PairDataset", "collate_pairs", "make_view"]
