"""How much of each view another view sees, from rendered depth. Pure numpy.

``covisibility(cameras, depths)[i, j]`` is the fraction of view i's pixels with depth that, moved
to world space with view i's ``K`` and ``cam2world`` and projected into view j, land inside view
j where j's own depth agrees within ``rel_tol`` (so the point is seen, not occluded, by j). The
matrix is not symmetric; its diagonal is 1 (0 for a view without depth).
"""

from __future__ import annotations

import numpy as np

from datagen.geometry import backproject
from datagen.spec import CameraSpec


def reprojection_agreement(cam_i: CameraSpec, depth_i: np.ndarray, cam_j: CameraSpec,
                           depth_j: np.ndarray, stride: int = 1,
                           rel_tol: float = 0.01) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For view i's valid pixels (sampled every ``stride``): (inside j (N,) bool, relative
    depth difference (N,) to j's depth at the nearest pixel, agreeing within ``rel_tol`` (N,))."""
    ys, xs = np.mgrid[0:depth_i.shape[0]:stride, 0:depth_i.shape[1]:stride]
    ys, xs = ys.ravel(), xs.ravel()
    keep = depth_i[ys, xs] > 0
    ys, xs = ys[keep], xs[keep]
    uv, z = cam_j.project(backproject(depth_i, cam_i.K, cam_i.cam2world, xs, ys))
    u, v = np.rint(uv[:, 0]).astype(int), np.rint(uv[:, 1]).astype(int)
    h, w = depth_j.shape
    inside = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    rel = np.full(len(z), np.inf)
    target = depth_j[v[inside], u[inside]]
    rel[inside] = np.where(target > 0, np.abs(target - z[inside]) / z[inside], np.inf)
    return inside, rel, rel <= rel_tol


def covisibility(cameras: list[CameraSpec], depths: list[np.ndarray], stride: int = 4,
                 rel_tol: float = 0.01) -> np.ndarray:
    """(N, N) float: see the module docstring."""
    n = len(cameras)
    out = np.zeros((n, n))
    for i in range(n):
        if not (depths[i] > 0).any():
            continue
        out[i, i] = 1.0
        for j in range(n):
            if j != i:
                _, _, agree = reprojection_agreement(cameras[i], depths[i], cameras[j],
                                                     depths[j], stride, rel_tol)
                out[i, j] = float(agree.mean()) if len(agree) else 0.0
    return out
