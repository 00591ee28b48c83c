"""Multi-view geometry on rendered views: back-projection, projection, reprojection agreement.

Conventions of ``docs/dataset-format.md``: OpenCV cameras, ``K`` with the top-left pixel centre at
(0, 0), ``cam2world`` 4x4, planar depth z with 0 = no hit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import ndimage


def backproject(depth: np.ndarray, K: np.ndarray, cam2world: np.ndarray, u: np.ndarray,
                v: np.ndarray) -> np.ndarray:
    """World points (N, 3) of integer pixels ``u``, ``v`` (N,) of an HxW planar depth map."""
    z = depth[v, u].astype(np.float64)
    rays = np.stack([u, v, np.ones_like(u)], axis=-1).astype(np.float64) @ np.linalg.inv(K).T
    cam = rays * z[:, None]
    return cam @ cam2world[:3, :3].T + cam2world[:3, 3]


def project(points: np.ndarray, K: np.ndarray, cam2world: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2) and camera z (N,) of world points (N, 3)."""
    R, t = cam2world[:3, :3], cam2world[:3, 3]
    cam = (points - t) @ R
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (cam @ K.T)[:, :2] / z[:, None]
    return uv, z


@dataclasses.dataclass
class Agreement:
    """How points seen by view a relate to what view b sees at the same place."""

    sampled: int  # valid-depth pixels of a that were tried
    checked: int  # landed inside b, on a pixel of b with depth
    agree: int  # within the range of b's depths around that pixel (within the tolerance)
    in_front: int  # in front of every surface b sees there: impossible for correct geometry

    @property
    def agree_share(self) -> float:
        return self.agree / self.checked if self.checked else 0.0

    @property
    def in_front_share(self) -> float:
        return self.in_front / self.checked if self.checked else 0.0


def reprojection_agreement(depth_a: np.ndarray, K_a: np.ndarray, c2w_a: np.ndarray,
                           depth_b: np.ndarray, K_b: np.ndarray, c2w_b: np.ndarray,
                           u: np.ndarray, v: np.ndarray, rel_tol: float = 0.02) -> Agreement:
    """Reproject pixels ``u, v`` of view a (valid depth) into view b.

    A point behind b's surface is occluded there (fine); one in front of it means b's ray passes
    through a surface a sees, which correct depth and cameras never produce. Nearest-pixel lookup
    next to a depth edge may land on either side of it, so a point is compared with the 3x3
    neighbourhood of b's depth: "in front" of all of it, or "agreeing" with its range.
    """
    keep = depth_a[v, u] > 0
    u, v = u[keep], v[keep]
    sampled = len(u)
    if sampled == 0:
        return Agreement(0, 0, 0, 0)
    uv, z = project(backproject(depth_a, K_a, c2w_a, u, v), K_b, c2w_b)
    h, w = depth_b.shape
    ub, vb = np.rint(uv[:, 0]), np.rint(uv[:, 1])
    inside = (z > 1e-6) & (ub >= 0) & (ub < w) & (vb >= 0) & (vb < h)
    ub, vb, z = ub[inside].astype(int), vb[inside].astype(int), z[inside]
    d = depth_b.astype(np.float64)
    hit = d > 0
    lo = ndimage.minimum_filter(np.where(hit, d, np.inf), size=3, mode="nearest")
    hi = ndimage.maximum_filter(np.where(hit, d, 0.0), size=3, mode="nearest")
    ok = hit[vb, ub]
    z, lo, hi = z[ok], lo[vb[ok], ub[ok]], hi[vb[ok], ub[ok]]
    in_front = z < lo * (1.0 - rel_tol)
    agree = ~in_front & (z <= hi * (1.0 + rel_tol))
    return Agreement(sampled=sampled, checked=int(ok.sum()), agree=int(agree.sum()),
                     in_front=int(in_front.sum()))
