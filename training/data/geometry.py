"""Image geometry of the loader: crop/resize plans (:class:`CropPlan`: the intrinsics after them,
antialiased RGB and nearest-neighbour label resampling), depth unprojection. Conventions: OpenCV cameras, ``K`` with the top-left pixel
centre at (0, 0), ``cam2world`` 4x4, depth = planar z (0 = none)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image


@dataclass(frozen=True)
class CropPlan:
    """How an image of some source size is brought to the output size ``(out_w, out_h)``:
    resized by ``(scale_x, scale_y)`` to ``(resized_w, resized_h)``, then cropped at the offset
    ``(left, top)``. Made by :func:`crop_resize_plan`; applies itself to ``K`` and to images."""

    scale_x: float
    scale_y: float
    resized_w: int
    resized_h: int
    left: int
    top: int
    out_w: int
    out_h: int

    def intrinsics(self, K: np.ndarray) -> np.ndarray:
        """``K`` (3 x 3) of the output image, float64."""
        return adjust_intrinsics(K, self.scale_x, self.scale_y, self.left, self.top)

    def nearest(self, src_hw: tuple[int, int]) -> NearestPlan:
        """The nearest-neighbour resampler of this plan for maps of source size ``src_hw`` = (H, W)."""
        return NearestPlan(self, src_hw)

    def resample_nearest(self, arr: np.ndarray) -> np.ndarray:
        """Nearest-neighbour resize + crop of an H x W (x C) array to out_h x out_w (x C);
        keeps dtype (labels stay labels)."""
        return NearestPlan(self, arr.shape[:2])(arr)

    def resample_rgb(self, rgb: np.ndarray) -> np.ndarray:
        """Antialiased resize + crop of a uint8 H x W x 3 image to out_h x out_w x 3 (Lanczos
        when shrinking, bilinear when enlarging, which is as good there and several times cheaper)."""
        img = Image.fromarray(rgb)
        if (self.resized_w, self.resized_h) != img.size:
            shrink = self.resized_w < img.size[0]
            img = img.resize((self.resized_w, self.resized_h),
                             Image.Resampling.LANCZOS if shrink else Image.Resampling.BILINEAR)
        return np.array(img.crop((self.left, self.top, self.left + self.out_w, self.top + self.out_h)),
                        dtype=np.uint8)


def crop_resize_plan(src_wh: tuple[int, int], out_wh: tuple[int, int], *, zoom: float = 1.0,
                     shift: tuple[float, float] = (0.5, 0.5)) -> CropPlan:
    """How to bring an image of size ``src_wh`` to ``out_wh``: scale uniformly so it covers the
    target (times ``zoom`` >= 1), then crop at relative position ``shift`` in [0,1]^2
    ((0.5, 0.5) = centre crop). The scale factors are the exact per-axis ones (``rw / W``,
    ``rh / H``) of the rounded resized size ``(rw, rh)``."""
    (w, h), (ow, oh) = src_wh, out_wh
    s = max(ow / w, oh / h) * max(1.0, float(zoom))
    rw, rh = max(ow, round(w * s)), max(oh, round(h * s))
    left = round((rw - ow) * min(max(shift[0], 0.0), 1.0))
    top = round((rh - oh) * min(max(shift[1], 0.0), 1.0))
    return CropPlan(rw / w, rh / h, rw, rh, left, top, int(ow), int(oh))


def adjust_intrinsics(K: np.ndarray, sx: float, sy: float, left: int, top: int) -> np.ndarray:
    """``K`` (3x3) after resizing by ``(sx, sy)`` then cropping at ``(left, top)``. With pixel
    centres at integers a resize maps ``u -> (u + 0.5) * sx - 0.5``; a crop subtracts the offset."""
    A = np.array([[sx, 0.0, 0.5 * sx - 0.5 - left],
                  [0.0, sy, 0.5 * sy - 0.5 - top],
                  [0.0, 0.0, 1.0]])
    return A @ np.asarray(K, dtype=np.float64)


def nearest_indices(out_n: int, scale: float, offset: int, src_n: int) -> np.ndarray:
    """Source indices (int64, ``out_n``) of nearest-neighbour resampling along one axis: output
    pixel ``i`` sits at source coordinate ``(i + offset + 0.5) / scale - 0.5``."""
    src = np.floor((np.arange(out_n) + offset + 0.5) / scale).astype(np.int64)
    return np.clip(src, 0, src_n - 1)


class NearestPlan:
    """Nearest-neighbour resize + crop by ``plan`` of H x W (x C) arrays of source size
    ``src_hw`` = (H, W), the source indices computed once for all the maps of one view."""

    def __init__(self, plan: CropPlan, src_hw: tuple[int, int]) -> None:
        self.rows = nearest_indices(plan.out_h, plan.scale_y, plan.top, src_hw[0])
        self.cols = nearest_indices(plan.out_w, plan.scale_x, plan.left, src_hw[1])
        # two 1-D gathers (cheaper than one 2-D): the column gather copies element by element,
        # the row gather whole rows, so gather columns on the map with fewer rows
        self.cols_first = src_hw[0] <= plan.out_h

    def __call__(self, arr: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The resampled array (written to ``out`` when given, of the same dtype); keeps dtype
        (labels stay labels)."""
        # mode="clip" changes nothing (the indices are in range) but lets np.take write to
        # ``out`` directly instead of through a buffer
        if self.cols_first:
            return np.take(np.take(arr, self.cols, axis=1), self.rows, axis=0, out=out, mode="clip")
        return np.take(np.take(arr, self.rows, axis=0), self.cols, axis=1, out=out, mode="clip")


def depth_to_world(depth: np.ndarray, K: np.ndarray, cam2world: np.ndarray,
                   dtype=np.float64, out: np.ndarray | None = None) -> np.ndarray:
    """Unproject planar depth (H x W, metres) through ``K`` to world points (H x W x 3, ``dtype``;
    written to ``out`` when given):
    ``X = cam2world * (z K^-1 [u, v, 1])``. Pixels with z = 0 land on the camera centre; mask
    them with ``depth > 0``. The ray of pixel (u, v) is ``(rx(u) - skew * ry(v), ry(v), 1)``
    with 1-D ``ry = (v - cy) / fy`` and ``rx = (u - cx) / fx``, so nothing H x W is built twice."""
    h, w = depth.shape
    K = np.asarray(K, dtype=np.float64)
    ry = ((np.arange(h) - K[1, 2]) / K[1, 1]).astype(dtype)
    rx = ((np.arange(w) - K[0, 2]) / K[0, 0]).astype(dtype)
    skew = K[0, 1] / K[0, 0]
    z = depth.astype(dtype, copy=False)
    x = rx[None, :] - (skew * ry)[:, None] if skew else rx[None, :]
    T = np.asarray(cam2world, dtype=np.float64)
    R, t = T[:3, :3].astype(dtype), T[:3, 3].astype(dtype)
    # world = z * (R[c, 0] x + R[c, 1] ry + R[c, 2]) + t[c], in that order: each channel is built
    # by in-place passes over one contiguous H x W buffer (strided in-place arithmetic on the
    # interleaved output is several times slower), then copied into its channel
    if out is None:
        out = np.empty((h, w, 3), dtype=dtype)
    s = np.empty((h, w), dtype=dtype)
    for c in range(3):
        np.add(R[c, 0] * x, (R[c, 1] * ry)[:, None], out=s)
        s += R[c, 2]
        s *= z
        s += t[c]
        out[..., c] = s
    return out


def validate_resolution(resolution, patch: int, max_side: int = 518) -> tuple[int, int]:
    """``(W, H)`` checked: positive multiples of ``patch``, longest side <= ``max_side``."""
    w, h = int(resolution[0]), int(resolution[1])
    if w <= 0 or h <= 0 or w % patch or h % patch:
        raise ValueError(f"resolution {w}x{h} must be positive multiples of the patch size {patch}")
    if max(w, h) > max_side:
        raise ValueError(f"resolution {w}x{h}: longest side above {max_side}")
    return w, h
