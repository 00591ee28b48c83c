"""Choosing view pairs of a scene by co-visibility.

The scene JSON key ``covisibility`` (N x N floats, entry [i][j] = fraction of view i's pixels
seen by view j) is used when present. Otherwise :func:`estimate_covisibility` gives a cheap
stand-in from the record alone (no image decoding): the agreement of the optical axes and the
share of the people's keypoints visible in both views.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def estimate_covisibility(record: dict[str, Any]) -> np.ndarray:
    """N x N in [0, 1] (diagonal 1): ``0.5 * max(0, cos angle between optical axes) + 0.5 *
    (keypoints visible (flag 2) in both views / visible in either)`` (the axis term alone when
    the record has no keypoints)."""
    views = record.get("views", [])
    n = len(views)
    axes = np.array([np.asarray(v["cam2world"], dtype=np.float64)[:3, 2] for v in views]).reshape(n, 3)
    axis_term = np.clip(axes @ axes.T, 0.0, 1.0)
    vis = []
    for v in views:
        flags = []
        for p in record.get("persons", []):
            kp = p.get("keypoints2d", {}).get(v["name"])
            flags.extend([row[2] == 2 for row in kp] if kp else [])
        vis.append(flags)
    if vis and len({len(f) for f in vis}) == 1 and len(vis[0]) > 0:
        m = np.array(vis, dtype=bool)
        both = (m[:, None, :] & m[None, :, :]).sum(-1)
        either = (m[:, None, :] | m[None, :, :]).sum(-1)
        cov = 0.5 * axis_term + 0.5 * np.where(either > 0, both / np.maximum(either, 1), 0.0)
    else:
        cov = axis_term
    np.fill_diagonal(cov, 1.0)
    return cov


def covisibility(record: dict[str, Any]) -> np.ndarray:
    """The record's ``covisibility`` matrix when present and well-formed, else the estimate."""
    n = len(record.get("views", []))
    given = record.get("covisibility")
    if given is not None:
        arr = np.asarray(given, dtype=np.float64)
        if arr.shape == (n, n) and np.all(np.isfinite(arr)):
            return arr
    return estimate_covisibility(record)


def sample_pairs(cov: np.ndarray, k: int, rng: np.random.Generator, min_covis: float = 0.1) -> list[tuple[int, int]]:
    """Up to ``k`` distinct ordered pairs (i, j), i != j, drawn without replacement with
    probability proportional to the symmetric co-visibility ``min(cov[i,j], cov[j,i])`` among
    pairs reaching ``min_covis``; when none does, the best pair(s). Returns [] for < 2 views."""
    n = cov.shape[0]
    cand = [(i, j) for i in range(n) for j in range(n) if i != j]
    if not cand:
        return []
    score = np.array([min(cov[i, j], cov[j, i]) for i, j in cand])
    ok = score >= min_covis
    if not ok.any():
        best = np.flatnonzero(score == score.max())
        return [cand[t] for t in rng.permutation(best)[:k]]
    idx = np.flatnonzero(ok)
    p = score[idx] + 1e-9
    pick = rng.choice(idx, size=min(k, idx.size), replace=False, p=p / p.sum())
    return [cand[t] for t in pick]
