"""Per-image fusion of the human heads over all pairs, and the labelled 3D point cloud.

Each image appears in several pairs, each giving it a DensePose map and a body-mask probability;
the paper fuses DensePose "by performing a weighted average ..., using confidence scores as
weights". The weight of a pair's prediction at a pixel is that pair's pointmap confidence there
(the DensePose head has no confidence of its own); the body mask is fused the same way.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class ViewSemantics:
    """One image's prediction from one pair: ``densepose`` (H, W, 3) in [0, 1], ``body_prob``
    (H, W) in [0, 1], ``conf`` (H, W) >= 1 (pointmap confidence, the fusion weight)."""

    image: int
    densepose: np.ndarray
    body_prob: np.ndarray
    conf: np.ndarray


def fuse_views(preds: list[ViewSemantics], n_images: int) -> tuple[np.ndarray, np.ndarray]:
    """Confidence-weighted averages per image: DensePose (N, H, W, 3) and body probability (N, H, W).
    Images without any prediction get zeros."""
    h, w = preds[0].body_prob.shape
    dp = np.zeros((n_images, h, w, 3))
    body = np.zeros((n_images, h, w))
    wsum = np.zeros((n_images, h, w))
    for p in preds:
        wt = np.asarray(p.conf, dtype=np.float64)
        dp[p.image] += wt[..., None] * p.densepose
        body[p.image] += wt * p.body_prob
        wsum[p.image] += wt
    safe = np.maximum(wsum, 1e-12)
    return dp / safe[..., None], body / safe


@dataclasses.dataclass
class LabelledPoints:
    """The fused scene as a labelled point cloud (M points).

    ``xyz`` (M, 3) world; ``rgb`` (M, 3) uint8; ``conf`` (M,); ``person`` (M,) uint16 (0 = not a
    person); ``body`` (M,) bool (bare-body pixel); ``template`` (M, 3) DensePose template coordinate
    in [0, 1] (0 where not body); ``image`` (M,) source image; ``pixel`` (M, 2) (row, col).
    """

    xyz: np.ndarray
    rgb: np.ndarray
    conf: np.ndarray
    person: np.ndarray
    body: np.ndarray
    template: np.ndarray
    image: np.ndarray
    pixel: np.ndarray

    def __len__(self) -> int:
        return len(self.xyz)

    def of_person(self, pid: int, body_only: bool = True) -> LabelledPoints:
        sel = (self.person == pid) & (self.body if body_only else True)
        return LabelledPoints(*(getattr(self, f.name)[sel] for f in dataclasses.fields(self)))


def label_points(pts3d: np.ndarray, rgb: np.ndarray, conf: np.ndarray, labels: np.ndarray,
                 body_prob: np.ndarray, densepose: np.ndarray, min_conf: float = 1.0) -> LabelledPoints:
    """Per-image maps (N images, H x W: ``pts3d`` (N,H,W,3) world, ``rgb`` (N,H,W,3) uint8,
    ``conf`` (N,H,W), ``labels`` (N,H,W) person IDs, ``body_prob`` (N,H,W), ``densepose`` (N,H,W,3))
    -> the points with ``conf >= min_conf``. A point is a body point when its body probability is
    above 0.5 and it belongs to a person."""
    keep = (conf >= min_conf) & np.isfinite(pts3d).all(axis=-1)
    body = (body_prob > 0.5) & (labels > 0)
    img_idx, rows, cols = np.nonzero(keep)
    template = np.where(body[..., None], np.clip(densepose, 0.0, 1.0), 0.0)
    return LabelledPoints(
        xyz=pts3d[keep].astype(np.float64), rgb=rgb[keep].astype(np.uint8), conf=conf[keep].astype(np.float32),
        person=labels[keep].astype(np.uint16), body=body[keep], template=template[keep].astype(np.float32),
        image=img_idx.astype(np.int32), pixel=np.stack([rows, cols], axis=1).astype(np.int32))
