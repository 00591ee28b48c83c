"""Small geometry helpers shared by alignment, fusion and metrics (numpy, float64).

Conventions as the dataset: OpenCV cameras, ``K`` with the top-left pixel centre at (0, 0),
``cam2world`` 4x4 ``[R t; 0 1]``; a similarity ``(s, R, t)`` maps ``x -> s R x + t``.
"""

from __future__ import annotations

import numpy as np


def umeyama(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None,
            with_scale: bool = True) -> tuple[float, np.ndarray, np.ndarray]:
    """Least-squares similarity (Umeyama 1991) ``dst ≈ s R src + t``.

    ``src``, ``dst``: (N, 3); ``weights``: (N,) >= 0 or None. Returns ``(s, R (3,3), t (3,))``
    with ``det R = +1``; ``s = 1`` when ``with_scale`` is False (rigid).
    """
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3:
        raise ValueError(f"umeyama needs two (N, 3) arrays, got {src.shape} and {dst.shape}")
    w = np.ones(len(src)) if weights is None else np.asarray(weights, dtype=np.float64)
    if w.sum() <= 0:
        raise ValueError("umeyama: total weight is zero")
    w = w / w.sum()
    mu_s, mu_d = w @ src, w @ dst
    xs, xd = src - mu_s, dst - mu_d
    cov = (xd * w[:, None]).T @ xs  # 3x3
    U, S, Vt = np.linalg.svd(cov)
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1.0
    R = U @ D @ Vt
    if with_scale:
        var_s = (w * (xs ** 2).sum(axis=1)).sum()
        s = float(np.trace(np.diag(S) @ D) / var_s) if var_s > 0 else 1.0
    else:
        s = 1.0
    t = mu_d - s * R @ mu_s
    return s, R, t


def apply_sim(s: float, R: np.ndarray, t: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """``s R x + t`` for points (..., 3)."""
    return s * np.asarray(pts, dtype=np.float64) @ np.asarray(R).T + np.asarray(t)


def transform(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply a 4x4 transform to points (..., 3)."""
    T = np.asarray(T, dtype=np.float64)
    return np.asarray(pts, dtype=np.float64) @ T[:3, :3].T + T[:3, 3]


def invert_rigid(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 rigid transform."""
    T = np.asarray(T, dtype=np.float64)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


def sim_to_matrix(s: float, R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """4x4 matrix of a similarity (upper-left block ``s R``)."""
    M = np.eye(4)
    M[:3, :3] = s * np.asarray(R)
    M[:3, 3] = t
    return M


def rotation_angle_deg(R: np.ndarray) -> np.ndarray:
    """Geodesic angle (degrees) of rotation matrices (..., 3, 3)."""
    R = np.asarray(R, dtype=np.float64)
    cos = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def pixel_rays(K: np.ndarray, height: int, width: int) -> np.ndarray:
    """Camera-frame rays with z = 1 for every pixel: (H, W, 3), so ``depth[..., None] * rays``
    is the planar-depth unprojection (skew handled)."""
    K = np.asarray(K, dtype=np.float64)
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    y = (v - K[1, 2]) / K[1, 1]
    x = (u - K[0, 2] - K[0, 1] * y) / K[0, 0]
    return np.stack([x, y, np.ones_like(x)], axis=-1)


def unproject(depth: np.ndarray, K: np.ndarray, cam2world: np.ndarray | None = None) -> np.ndarray:
    """Planar depth (H, W) -> points (H, W, 3) in the camera frame, or the world frame when
    ``cam2world`` is given."""
    pts = np.asarray(depth, dtype=np.float64)[..., None] * pixel_rays(K, *np.shape(depth))
    return pts if cam2world is None else transform(cam2world, pts)


def intrinsics_from_pointmap(pts: np.ndarray, weights: np.ndarray) -> tuple[float, float, float]:
    """Focal length (fx = fy) and principal point ``(f, cx, cy)`` in pixels that best explain a
    camera-frame pointmap (H, W, 3): weighted linear least squares of ``u = f x/z + cx`` and
    ``v = f y/z + cy`` over the pixels with z > 0. ``weights``: (H, W) >= 0."""
    h, w = pts.shape[:2]
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    z = pts[..., 2]
    ok = (z > 1e-6) & (weights > 0) & np.isfinite(pts).all(axis=-1)
    if ok.sum() < 4:
        raise ValueError("intrinsics_from_pointmap: fewer than 4 points in front of the camera")
    a, b, wt = pts[..., 0][ok] / z[ok], pts[..., 1][ok] / z[ok], np.sqrt(weights[ok])
    n = len(a)
    # Unknowns (f, cx, cy): rows [a 1 0] -> u and [b 0 1] -> v, each scaled by sqrt(weight).
    A = np.zeros((2 * n, 3))
    A[:n, 0], A[:n, 1], A[n:, 0], A[n:, 2] = a, 1.0, b, 1.0
    rhs = np.concatenate([u[ok], v[ok]])
    ww = np.concatenate([wt, wt])
    sol, *_ = np.linalg.lstsq(A * ww[:, None], rhs * ww, rcond=None)
    return float(sol[0]), float(sol[1]), float(sol[2])
