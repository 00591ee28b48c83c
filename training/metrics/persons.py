"""Person metrics on 3D joints (HSfM protocol, used by the paper), in metres.

- W-MPJPE: mean per-joint error in the world frame, after the predicted world is aligned to the
  true one by the SE(3) fit of the camera centres (the same alignment as TE), optionally with a
  scale (our reconstructions are up to scale: the evaluator passes the Sim(3) of the cameras);
- GA-MPJPE: after one Sim(3) fit of all persons' joints together (group alignment);
- PA-MPJPE: after a Sim(3) (Procrustes) fit per person.

Joints: (P, J, 3) arrays, person p of ``pred`` matched to person p of ``gt``.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from training.fusion.geometry import apply_sim, umeyama


def mpjpe(pred: np.ndarray, gt: np.ndarray) -> float:
    """Mean Euclidean distance over all joints of all persons."""
    return float(np.linalg.norm(np.asarray(pred) - np.asarray(gt), axis=-1).mean())


def person_metrics(pred: np.ndarray, gt: np.ndarray, world_sim: tuple[float, np.ndarray, np.ndarray] | None = None
                   ) -> dict[str, float]:
    """W-, GA- and PA-MPJPE of matched persons; ``world_sim`` = ``(s, R, t)`` taking the predicted
    world to the true one (identity when None)."""
    pred, gt = np.asarray(pred, np.float64), np.asarray(gt, np.float64)
    if pred.shape != gt.shape or pred.ndim != 3:
        raise ValueError(f"person_metrics: need two (P, J, 3) arrays, got {pred.shape} and {gt.shape}")
    world = apply_sim(*world_sim, pred) if world_sim is not None else pred
    ga = apply_sim(*umeyama(pred.reshape(-1, 3), gt.reshape(-1, 3)), pred)
    pa = np.stack([apply_sim(*umeyama(p, g), p) for p, g in zip(pred, gt)])
    return {"W-MPJPE": mpjpe(world, gt), "GA-MPJPE": mpjpe(ga, gt), "PA-MPJPE": mpjpe(pa, gt)}


def match_by_overlap(overlap: np.ndarray) -> list[tuple[int, int]]:
    """Hungarian matching maximising an overlap matrix (pred x gt); pairs with zero overlap dropped."""
    overlap = np.asarray(overlap, np.float64)
    if overlap.size == 0:
        return []
    rows, cols = linear_sum_assignment(-overlap)
    return [(int(r), int(c)) for r, c in zip(rows, cols) if overlap[r, c] > 0]
