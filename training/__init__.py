"""Torch training side: a DUSt3R-style two-view pointmap trainer over hamgen shards.

- :mod:`training.data`: :class:`~training.data.PairDataset` (view pairs from shards)
- :mod:`training.model`: :class:`~training.model.PairNet` and :func:`~training.model.build_model`
- :mod:`training.losses`: :func:`~training.losses.conf_regr3d_loss`
- :mod:`training.train`: :func:`~training.train.fit`; :mod:`training.cli`: ``hamtrain``
"""
