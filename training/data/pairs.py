"""Choosing view pairs of a scene by co-visibility.

The scene JSON key ``covisibility`` (N x N floats, entry [i][j] = fraction of view i's pixels
seen by view j) is used when present. Otherwise :func:`estimate_covisibility` gives a cheap
stand-in from the record alone (no image decoding): the agreement of the optical axes and the
share of the people's keypoints visible in both views.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class RecordError(ValueError):
    """A scene record whose views or keypoints cannot be read; the message names the key."""


def _axes(views: list) -> np.ndarray:
    """N x 3 optical axes (the third column of each 4 x 4 ``cam2world``)."""
    axes = []
    for i, v in enumerate(views):
        try:
            c2w = np.asarray(v["cam2world"], dtype=np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise RecordError(f"views[{i}].cam2world: not a 4 x 4 matrix of numbers ({exc!r})") from None
        if c2w.shape != (4, 4):
            raise RecordError(f"views[{i}].cam2world: shape {c2w.shape}, expected 4 x 4")
        axes.append(c2w[:3, 2])
    return np.array(axes).reshape(len(views), 3)


def _visible_flags(record: dict[str, Any], name: Any) -> list[bool]:
    """Per keypoint of every person, whether it is visible (flag 2) in view ``name``."""
    flags = []
    for k, p in enumerate(record.get("persons") or []):
        try:
            kp = p.get("keypoints2d", {}).get(name)
            flags.extend([row[2] == 2 for row in kp] if kp else [])
        except (AttributeError, TypeError, IndexError, KeyError) as exc:
            raise RecordError(f"persons[{k}].keypoints2d[{name!r}]: not rows of (x, y, flag) ({exc!r})") from None
    return flags


def _views(record: Any) -> list:
    if not isinstance(record, dict):
        raise RecordError(f"the scene record is a {type(record).__name__}, not an object")
    views = record.get("views", [])
    if not isinstance(views, list) or not all(isinstance(v, dict) for v in views):
        raise RecordError("views: not a list of objects")
    return views


def estimate_covisibility(record: dict[str, Any]) -> np.ndarray:
    """N x N in [0, 1] (diagonal 1): ``0.5 * max(0, cos angle between optical axes) + 0.5 *
    (keypoints visible (flag 2) in both views / visible in either)`` (the axis term alone when
    the record has no keypoints). :class:`RecordError` naming the key when the record's
    cameras or keypoints are malformed."""
    views = _views(record)
    axes = _axes(views)
    axis_term = np.clip(axes @ axes.T, 0.0, 1.0)
    if not isinstance(record.get("persons") or [], list):
        raise RecordError("persons: not a list")
    vis = [_visible_flags(record, v.get("name")) for v in views]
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
    """N x N: the record's ``covisibility`` matrix when present and well-formed, else the
    estimate (:class:`RecordError` when neither can be had)."""
    n = len(_views(record))
    given = record.get("covisibility")
    if given is not None:
        try:
            arr = np.asarray(given, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None  # not numbers: fall back on the estimate, as for a misshaped matrix
        if arr is not None and arr.shape == (n, n) and np.all(np.isfinite(arr)):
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
