"""Shared fixtures: written synthetic datasets whose geometry is exact (the scene builders are
plain functions in ``tests/synthetic.py``). The datasets are session-scoped and shared: copy one
before changing it."""

from __future__ import annotations

from pathlib import Path

import pytest
from synthetic import CLOSED_SIZE, write_dataset


@pytest.fixture(scope="session")
def synthetic_dataset(tmp_path_factory) -> Path:
    """2 shards x 2 scenes (indices 0-3) of the open-top room (rays through the top hit nothing),
    three 168 x 112 views and two persons each: ``synthetic.box_scene(i)``."""
    return write_dataset(tmp_path_factory.mktemp("synthetic") / "ds")


@pytest.fixture(scope="session")
def closed_box_dataset(tmp_path_factory) -> Path:
    """2 shards x 1 scene (indices 0, 1) of the closed room (every pixel has depth), three views
    and two persons each: ``synthetic.closed_box_scene(i)``."""
    return write_dataset(tmp_path_factory.mktemp("closed") / "ds", n_shards=2, per_shard=1,
                         ceiling=True, size=CLOSED_SIZE)
