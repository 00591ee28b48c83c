"""Anny's model as this project builds it, and where its cache lives; importable with only
torch and anny installed.

The first ``anny.Anny()`` of a machine builds Anny's cache (~790 MB): about 4.5 CPU-minutes on
one core of the 2-core development machine, most of it Anny parsing its text blend shapes row by
row. ``python -m datagen.anny_model`` builds it alone, which the Makefile does on one core while
pip installs the rest of the environment on the other.
"""

from __future__ import annotations

import os
from pathlib import Path

# anny.Anny's arguments: they are the cache's key, so every caller must pass the same ones.
ANNY_ARGS = {"skinning_method": "lbs"}


def anny_cache_dir() -> Path:
    """The one Anny cache: env ``ANNY_CACHE_DIR``; else ``.cache/anny`` in the project checkout
    this package runs from; else ``~/.cache/hamgen/anny``."""
    if "ANNY_CACHE_DIR" in os.environ:
        return Path(os.environ["ANNY_CACHE_DIR"]).resolve()
    checkout = Path(__file__).resolve().parents[1]
    if (checkout / "pyproject.toml").is_file():
        return checkout / ".cache" / "anny"
    return Path.home() / ".cache" / "hamgen" / "anny"


def new_anny():
    """A new ``anny.Anny`` with :data:`ANNY_ARGS`, its cache in :func:`anny_cache_dir` (built
    there on first use)."""
    os.environ.setdefault("ANNY_CACHE_DIR", str(anny_cache_dir()))
    import anny
    import anny.paths

    anny.paths.set_anny_cache_path(os.environ["ANNY_CACHE_DIR"])
    return anny.Anny(**ANNY_ARGS)


if __name__ == "__main__":
    new_anny()
