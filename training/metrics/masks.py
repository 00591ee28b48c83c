"""Human-head metrics per image: instance-mask IoU (Hungarian matching of predicted to true
persons) and DensePose template-coordinate error on the true body pixels."""

from __future__ import annotations

import numpy as np

from datagen.humans import TEMPLATE_BOX
from training.metrics.persons import match_by_overlap


def iou_matrix(pred: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, list[int], list[int]]:
    """IoU between every predicted and true person of label maps (..., H, W) (0 = nobody):
    (P_pred, P_gt) matrix and the two ID lists."""
    pids = [int(i) for i in np.unique(pred) if i > 0]
    gids = [int(i) for i in np.unique(gt) if i > 0]
    m = np.zeros((len(pids), len(gids)))
    for a, p in enumerate(pids):
        pm = pred == p
        for b, g in enumerate(gids):
            gm = gt == g
            union = np.logical_or(pm, gm).sum()
            m[a, b] = np.logical_and(pm, gm).sum() / union if union else 0.0
    return m, pids, gids


def instance_iou(pred: np.ndarray, gt: np.ndarray) -> float:
    """Mean over true persons of the IoU with their matched predicted person (0 when unmatched);
    NaN when there is no true person. Label maps of one image (H, W) or a stack (N, H, W), where a
    person is the same ID across the stack."""
    m, _, gids = iou_matrix(pred, gt)
    if not gids:
        return float("nan")
    ious = np.zeros(len(gids))
    for r, c in match_by_overlap(m):
        ious[c] = m[r, c]
    return float(ious.mean())


def densepose_error(pred_template: np.ndarray, gt_template: np.ndarray, gt_body: np.ndarray) -> float:
    """Mean distance in metres on the rest-pose template between predicted and true template
    coordinates ((..., 3) in [0, 1], mapped back through :data:`TEMPLATE_BOX`), over the true body
    pixels ``gt_body``; NaN if there are none."""
    if not np.any(gt_body):
        return float("nan")
    extent = np.array(TEMPLATE_BOX["max"]) - np.array(TEMPLATE_BOX["min"])
    diff = (np.asarray(pred_template, np.float64) - np.asarray(gt_template, np.float64)) * extent
    return float(np.linalg.norm(diff[gt_body], axis=-1).mean())


def mask_iou(pred: np.ndarray, gt: np.ndarray) -> float:
    """IoU of two boolean masks; NaN when both are empty."""
    union = np.logical_or(pred, gt).sum()
    return float(np.logical_and(pred, gt).sum() / union) if union else float("nan")
