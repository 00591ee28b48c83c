"""Image geometry of the loader: crop/resize plans, intrinsics after them, nearest-neighbour
label resampling, depth unprojection. Conventions: OpenCV cameras, ``K`` with the top-left pixel
centre at (0, 0), ``cam2world`` 4x4, depth = planar z (0 = none)."""

from __future__ import annotations

import numpy as np
from PIL import Image

Plan = tuple[float, float, int, int, int, int]


def crop_resize_plan(src_wh: tuple[int, int], out_wh: tuple[int, int], *, zoom: float = 1.0,
                     shift: tuple[float, float] = (0.5, 0.5)) -> Plan:
    """How to bring an image of size ``src_wh`` to ``out_wh``: scale uniformly so it covers the
    target (times ``zoom`` >= 1), then crop at relative position ``shift`` in [0,1]^2
    ((0.5, 0.5) = centre crop).

    Returns ``(sx, sy, rw, rh, left, top)``: the exact per-axis scale factors (``rw / W``,
    ``rh / H``), the resized size and the crop offset."""
    (w, h), (ow, oh) = src_wh, out_wh
    s = max(ow / w, oh / h) * max(1.0, float(zoom))
    rw, rh = max(ow, round(w * s)), max(oh, round(h * s))
    left = round((rw - ow) * min(max(shift[0], 0.0), 1.0))
    top = round((rh - oh) * min(max(shift[1], 0.0), 1.0))
    return rw / w, rh / h, rw, rh, left, top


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
    ``src_hw``, the source indices computed once for all the maps of one view."""

    def __init__(self, plan: Plan, out_wh: tuple[int, int], src_hw: tuple[int, int]) -> None:
        sx, sy, _, _, left, top = plan
        self.rows = nearest_indices(out_wh[1], sy, top, src_hw[0])
        self.cols = nearest_indices(out_wh[0], sx, left, src_hw[1])
        # two 1-D gathers (cheaper than one 2-D): the column gather copies element by element,
        # the row gather whole rows, so gather columns on the map with fewer rows
        self.cols_first = src_hw[0] <= out_wh[1]

    def __call__(self, arr: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The resampled array (written to ``out`` when given, of the same dtype); keeps dtype
        (labels stay labels)."""
        # mode="clip" changes nothing (the indices are in range) but lets np.take write to
        # ``out`` directly instead of through a buffer
        if self.cols_first:
            return np.take(np.take(arr, self.cols, axis=1), self.rows, axis=0, out=out, mode="clip")
        return np.take(np.take(arr, self.rows, axis=0), self.cols, axis=1, out=out, mode="clip")


def resample_nearest(arr: np.ndarray, plan: Plan, out_wh: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour resize + crop of an H x W (x C) array; keeps dtype (labels stay labels)."""
    return NearestPlan(plan, out_wh, arr.shape[:2])(arr)


def resample_rgb(rgb: np.ndarray, plan: Plan, out_wh: tuple[int, int]) -> np.ndarray:
    """Antialiased resize + crop of a uint8 H x W x 3 image (Lanczos when shrinking, bilinear
    when enlarging, which is as good there and several times cheaper)."""
    _, _, rw, rh, left, top = plan
    img = Image.fromarray(rgb)
    if (rw, rh) != img.size:
        shrink = rw < img.size[0]
        img = img.resize((rw, rh), Image.Resampling.LANCZOS if shrink else Image.Resampling.BILINEAR)
    return np.array(img.crop((left, top, left + out_wh[0], top + out_wh[1])), dtype=np.uint8)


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
