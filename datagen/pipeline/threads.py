"""One BLAS/OpenMP thread for scene building, in every process that builds scenes.

Scene building (Anny in torch, numpy) sums in an order that depends on the thread count, which
changes the last bit of the scene JSON's floats. Every worker, local or Ray, builds with one
thread, so the scene JSON is identical whatever the executor or machine size; a process that
renders itself (``--workers 0``, ``--scene N``) must set the same before numpy and torch load,
which is why this module imports nothing. (Cycles has its own threads and ignores these.)
"""

from __future__ import annotations

import os

SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def use_single_thread() -> None:
    """Set :data:`SINGLE_THREAD_ENV` in this process (effective only before numpy loads)."""
    os.environ.update(SINGLE_THREAD_ENV)
