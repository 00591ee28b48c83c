"""Multi-view depth metrics as robustmvd (and DUSt3R's MVS table): absolute relative error and the
inlier ratio τ at 1.03, after aligning each predicted depth map to the ground truth by the ratio of
medians ("median" alignment: the network's depth is up to scale)."""

from __future__ import annotations

import numpy as np


def median_scale(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray) -> float:
    """``median(gt) / median(pred)`` over ``valid`` (pred > 0 required)."""
    ok = valid & (pred > 0)
    if not ok.any():
        return float("nan")
    return float(np.median(gt[ok]) / np.median(pred[ok]))


def depth_metrics(pred: np.ndarray, gt: np.ndarray, valid: np.ndarray | None = None,
                  align: bool = True, threshold: float = 1.03) -> dict[str, float]:
    """One depth map (H, W): ``rel`` = mean |d - d*| / d* and ``tau`` = fraction of pixels with
    max(d / d*, d* / d) < ``threshold``, over pixels with d* > 0 (and ``valid``); ``pred`` scaled
    by :func:`median_scale` first when ``align``. Also returns the scale used."""
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    ok = (gt > 0) & np.isfinite(gt) & np.isfinite(pred)
    if valid is not None:
        ok &= valid
    if not ok.any():
        return {"rel": float("nan"), "tau": float("nan"), "scale": float("nan")}
    s = median_scale(pred, gt, ok) if align else 1.0
    d, g = pred[ok] * s, gt[ok]
    rel = float(np.mean(np.abs(d - g) / g))
    with np.errstate(divide="ignore"):
        ratio = np.maximum(d / g, np.where(d > 0, g / np.maximum(d, 1e-300), np.inf))
    return {"rel": rel, "tau": float(np.mean(ratio < threshold)), "scale": s}
