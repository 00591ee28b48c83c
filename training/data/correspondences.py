"""Ground-truth pixel correspondences of a view pair by MASt3R's rule (its datasets'
``extract_correspondences_from_pts3d``), for the dust3r/mast3r view lists of
:mod:`training.data.dust3r_dataset`.

Every pixel's world point is projected into the other view and rounded to the nearest pixel
(clipped to the image); a pair of pixels corresponds when each projects onto the other
(*reciprocal*), which also rejects most occluded points. ``n_corres`` rows are drawn: at most
``int(n_corres * (1 - nneg))`` correspondences, the rest *negatives* (a pixel of each view with no
reciprocal partner, drawn at random, ``valid`` false) that InfoNCE uses only in its
denominators. Same numpy generator, same draws as the reference.
"""

from __future__ import annotations

import numpy as np


def project_to_pixels(pts3d: np.ndarray, K: np.ndarray, cam2world: np.ndarray,
                      shape: tuple[int, int]) -> np.ndarray:
    """Flat pixel index ``x + W * y`` (int32, H1*W1) in an image of ``shape`` = (H, W) with
    camera ``K`` (3 x 3), ``cam2world`` (4 x 4) of each point of ``pts3d`` (H1 x W1 x 3 world),
    rounded and clipped to the image (points behind the camera land anywhere: the
    reciprocity test removes them)."""
    P = K @ np.linalg.inv(cam2world)[:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        T = P.swapaxes(-1, -2)
        pos = pts3d @ T[:-1, :] + T[-1:, :]
        pos = (pos / pos[..., -1:])[..., :2]
        qx, qy = pos.reshape(-1, 2).round().astype(np.int32).T
    h, w = shape
    return qx.clip(min=0, max=w - 1, out=qx) + w * qy.clip(min=0, max=h - 1, out=qy)


def _xy(pos: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Flat indices (N) -> N x 2 int64 pixel (x, y)."""
    pos = pos.astype(np.int64)
    return np.stack([pos % shape[1], pos // shape[1]], axis=1)


def reciprocal_correspondences(view1: dict, view2: dict, n_corres: int, rng: np.random.Generator,
                               nneg: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(corres1 N x 2, corres2 N x 2, valid N)`` with ``N = n_corres``: pixel (x, y) int64
    in view 1 and view 2 of each row and whether the row is a correspondence (bool; false rows
    are negatives). Views are dicts with ``pts3d`` H x W x 3 (world), ``camera_intrinsics`` 3 x 3,
    ``camera_pose`` 4 x 4 cam2world (float32, as the view lists hold them). ValueError when the
    pair has too few correspondences and non-corresponding pixels to fill ``n_corres`` rows."""
    shape1, shape2 = view1["pts3d"].shape[:2], view2["pts3d"].shape[:2]
    to2 = project_to_pixels(view1["pts3d"], view2["camera_intrinsics"], view2["camera_pose"], shape2)
    to1 = project_to_pixels(view2["pts3d"], view1["camera_intrinsics"], view1["camera_pose"], shape1)
    recip1 = to1[to2] == np.arange(len(to2))
    recip2 = to2[to1] == np.arange(len(to1))
    pos1 = recip1.nonzero()[0]
    pos2 = to2[pos1]

    available = min(int((~recip1).sum()), int((~recip2).sum()))
    n_pos = min(len(pos1), int(n_corres * (1 - nneg)))
    n_neg = min(n_corres - n_pos, available)
    if n_pos + n_neg != n_corres:  # too few negatives: more correspondences instead
        n_pos = n_corres - n_neg
        if n_pos > len(pos1):
            raise ValueError(f"view pair: {len(pos1)} correspondences and {available} free pixels cannot "
                             f"fill n_corres = {n_corres} rows")
    valid = np.ones(n_pos, dtype=bool)
    if n_pos < len(pos1):
        perm = rng.permutation(len(pos1))[:n_pos]
        pos1, pos2 = pos1[perm], pos2[perm]
    if n_neg > 0:
        free1, free2 = ~recip1, ~recip2
        pos1 = np.r_[pos1, rng.choice(shape1[0] * shape1[1], size=n_neg, replace=False, p=free1 / free1.sum())]
        pos2 = np.r_[pos2, rng.choice(shape2[0] * shape2[1], size=n_neg, replace=False, p=free2 / free2.sum())]
        valid = np.r_[valid, np.zeros(n_neg, dtype=bool)]
    return _xy(pos1, shape1), _xy(pos2, shape2), valid
