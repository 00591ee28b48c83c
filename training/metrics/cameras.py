"""Camera metrics.

Relative pose (CO3D protocol of DUSt3R / VGGT): for every unordered image pair, the angle between
the predicted and true relative rotations, and the angle between the predicted and true relative
translation *directions* (scale-free; sign-ambiguous, so ``min(e, 180 - e)`` as VGGT's
``translation_angle``). RRA@τ / RTA@τ = fraction of pairs under τ degrees; mAA(30) = mean over the
integer thresholds 1..30 of the fraction of pairs whose max(rotation, translation) error is below.

Absolute cameras (HSfM protocol, used by the paper): predicted camera centres aligned to the true
ones by SE(3) (TE, AE, CCA) or Sim(3) (s-TE, s-CCA) Umeyama fits. TE = mean centre error (metres);
AE = mean over pairs of the relative-rotation angle error (degrees); CCA@τ = fraction of cameras
whose centre error is below τ% of the scene scale, the largest distance between two true centres.
"""

from __future__ import annotations

import itertools

import numpy as np

from training.fusion.geometry import rotation_angle_deg, umeyama


def relative_pose_errors(pred_c2w: np.ndarray, gt_c2w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per unordered pair (i < j): rotation and translation-direction errors in degrees."""
    pred_c2w, gt_c2w = np.asarray(pred_c2w, np.float64), np.asarray(gt_c2w, np.float64)
    r_err, t_err = [], []
    for i, j in itertools.combinations(range(len(gt_c2w)), 2):
        rel_p = np.linalg.inv(pred_c2w[i]) @ pred_c2w[j]  # camera j in camera i's frame
        rel_g = np.linalg.inv(gt_c2w[i]) @ gt_c2w[j]
        r_err.append(float(rotation_angle_deg(rel_g[:3, :3].T @ rel_p[:3, :3])))
        tp, tg = rel_p[:3, 3], rel_g[:3, 3]
        denom = np.linalg.norm(tp) * np.linalg.norm(tg)
        cos = float(np.clip(tp @ tg / denom, -1, 1)) if denom > 1e-12 else 1.0
        e = float(np.degrees(np.arccos(cos)))
        t_err.append(min(e, 180.0 - e))
    return np.array(r_err), np.array(t_err)


def mean_average_accuracy(r_err: np.ndarray, t_err: np.ndarray, max_threshold: int = 30) -> float:
    """mAA: mean over thresholds 1..``max_threshold`` degrees of the fraction of pairs with
    max(r, t) < threshold (the area under the accuracy curve, CO3D / VGGT ``calculate_auc_np``)."""
    err = np.maximum(r_err, t_err)
    if err.size == 0:
        return float("nan")
    return float(np.mean([(err < th).mean() for th in range(1, max_threshold + 1)]))


def relative_pose_metrics(pred_c2w: np.ndarray, gt_c2w: np.ndarray, threshold: float = 15.0) -> dict[str, float]:
    r_err, t_err = relative_pose_errors(pred_c2w, gt_c2w)
    return {f"RRA@{threshold:g}": float((r_err < threshold).mean()),
            f"RTA@{threshold:g}": float((t_err < threshold).mean()),
            "mAA(30)": mean_average_accuracy(r_err, t_err, 30),
            "rot_err_deg": float(r_err.mean()), "trans_err_deg": float(t_err.mean())}


def camera_metrics(pred_c2w: np.ndarray, gt_c2w: np.ndarray, cca_percent: float = 10.0) -> dict[str, float]:
    """TE, s-TE (metres), AE (degrees), CCA@τ and s-CCA@τ (fractions) as described above."""
    pred_c2w, gt_c2w = np.asarray(pred_c2w, np.float64), np.asarray(gt_c2w, np.float64)
    pc, gc = pred_c2w[:, :3, 3], gt_c2w[:, :3, 3]
    scale = max(np.linalg.norm(a - b) for a, b in itertools.combinations(gc, 2)) if len(gc) > 1 else 1.0
    out = {}
    for prefix, with_scale in (("", False), ("s-", True)):
        s, R, t = umeyama(pc, gc, with_scale=with_scale)
        err = np.linalg.norm(s * pc @ R.T + t - gc, axis=1)
        out[f"{prefix}TE"] = float(err.mean())
        out[f"{prefix}CCA@{cca_percent:g}"] = float((err < cca_percent / 100.0 * scale).mean())
    r_err, _ = relative_pose_errors(pred_c2w, gt_c2w)
    out["AE"] = float(r_err.mean()) if r_err.size else 0.0
    return out
