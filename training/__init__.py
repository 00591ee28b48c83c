"""Torch training side: a HAMSt3R-style trainer over hamgen shards.

- :mod:`training.data`: :class:`~training.data.PairStream` (resumable batches of view pairs)
- :mod:`training.model`: :class:`~training.model.HAMSt3R` (output contract in :mod:`training.model.hamst3r`)
- :mod:`training.losses`: :class:`~training.losses.HAMSt3RLoss` and its terms
- :mod:`training.engine`: :func:`~training.engine.fit`, :func:`~training.engine.load_model`
- :mod:`training.config`: YAML configs + ``key.sub=value`` overrides; :mod:`training.cli`: ``hamtrain``
"""
