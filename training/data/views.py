"""One training view: a hamgen view read through :class:`datagen.dataset.format.SceneSample`,
augmenting and resizing it, and the dust3r view dict. Keys of a view dict (H x W the training resolution):

- ``img`` float32 3 x H x W in [-1, 1]; ``depthmap`` float32 H x W (metres, 0 = none)
- ``camera_intrinsics`` float32 3 x 3 (after crop/resize); ``camera_pose`` float32 4 x 4 cam2world
- ``pts3d`` float32 H x W x 3 world points; ``valid_mask`` bool H x W (depth > 0 and finite)
- ``sky_mask`` bool H x W: rays that hit nothing (hamgen data: depth exactly 0, the sky beyond the
  windows, see docs/dataset-format.md; dust3r-layout data: only with the source's ``mask_sky``)
- ``true_shape`` int64 (2,) = (H, W); ``dataset`` str; ``label`` str (scene); ``instance`` str (view)
- ``instances`` int64 H x W person ids (0 = none); ``body_mask`` bool H x W;
  ``densepose`` float32 H x W x 3 (template coordinates, 0 off-body)
- ``supervise`` dict term -> bool (see :data:`training.losses.TERMS`); ``is_metric_scale`` bool;
  ``rng_seed`` int64 (seeds the losses' per-sample random choices)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from datagen.dataset.format import TEMPLATE_CHANNELS, SceneSample
from training.data.geometry import crop_resize_plan, depth_to_world
from training.losses.terms import TERMS


@dataclass
class RawView:
    """A decoded view at its native size: ``rgb`` uint8 H x W x 3, ``depth`` float32 H x W,
    ``inst`` and ``body`` integer H x W (or None for data without them), ``dp`` float32
    H x W x 3 or None, ``sky`` bool H x W or None (no sky marked), ``K`` 3 x 3, ``cam2world``
    4 x 4, ``name``."""

    name: str
    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    cam2world: np.ndarray
    inst: np.ndarray | None = None
    body: np.ndarray | None = None
    dp: np.ndarray | None = None
    sky: np.ndarray | None = None


def hamgen_raw_view(sample: SceneSample, i: int) -> RawView:
    """View ``i`` of a hamgen sample with what the loader uses: the maps (DensePose as the
    template coordinates only, no linear RGB) and the record's cameras. Sky is depth exactly
    0: the format's rays that hit nothing, which in a closed room leave through a window."""
    meta = sample.view_records[i]
    view = sample.view(i, dp_channels=TEMPLATE_CHANNELS, linear=False)
    return RawView(name=view.name, rgb=view.rgb, depth=view.depth, K=np.asarray(meta["K"], dtype=np.float64),
                   cam2world=np.asarray(meta["cam2world"], dtype=np.float64), inst=view.inst, body=view.body,
                   dp=view.dp, sky=view.depth == 0)


@dataclass(frozen=True)
class Augment:
    """Training augmentation: random crop zoom in [1, ``zoom_max``] at a random position, and a
    colour jitter (brightness, contrast, saturation factors in [1 - j, 1 + j])."""

    zoom_max: float = 1.0
    brightness: float = 0.0
    contrast: float = 0.0
    saturation: float = 0.0

    def crop(self, rng: np.random.Generator) -> tuple[float, tuple[float, float]]:
        if self.zoom_max <= 1.0:
            return 1.0, (0.5, 0.5)
        return float(rng.uniform(1.0, self.zoom_max)), (float(rng.random()), float(rng.random()))

    def jitter(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Colour-jittered copy of a uint8 H x W x 3 image."""
        if not (self.brightness or self.contrast or self.saturation):
            return rgb
        b, c, s = (float(rng.uniform(1 - a, 1 + a)) for a in (self.brightness, self.contrast, self.saturation))
        x = rgb.astype(np.float32)
        mean = float(x.mean()) * b
        # brightness then contrast: x * b * c + mean * (1 - c), one pass
        x *= b * c
        x += mean * (1 - c) + 0.5
        grey = x @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
        x *= s
        g = (1 - s) * grey
        for ch in range(3):  # three strided adds: a broadcast over the length-3 axis is slower
            x[..., ch] += g
        return np.clip(x, 0, 255, out=x).astype(np.uint8)


def _clean_depth(depth: np.ndarray) -> np.ndarray:
    """float32 depth with the invalid pixels (not finite or not > 0) set to 0."""
    depth = depth.astype(np.float32, copy=False)
    return np.where(np.isfinite(depth) & (depth > 0), depth, np.float32(0.0))


# the per-pixel keys: (dtype, shape after the (H, W) of the view; img is 3 x H x W). make_view
# writes them into given tensors, which can be slots of batch tensors (nothing to copy when
# collating)
PIXEL_KEYS: dict[str, tuple[type, tuple[int, ...]]] = {
    "img": (np.float32, ()),
    "depthmap": (np.float32, ()),
    "pts3d": (np.float32, (3,)),
    "valid_mask": (np.bool_, ()),
    "sky_mask": (np.bool_, ()),
    "instances": (np.int64, ()),
    "body_mask": (np.bool_, ()),
    "densepose": (np.float32, (3,)),
}


def pixel_tensors(resolution: tuple[int, int], batch: int | None = None,
                  shared: bool = False) -> dict[str, torch.Tensor]:
    """Uninitialised tensors for the :data:`PIXEL_KEYS` of one view (``batch`` None) or of a
    batch of views (leading dim ``batch``), in shared memory when ``shared`` (as
    ``default_collate`` allocates batches in DataLoader workers: no copy on the way out)."""
    ow, oh = resolution
    lead = () if batch is None else (int(batch),)
    out = {}
    for key, (dtype, extra) in PIXEL_KEYS.items():
        shape = lead + ((3, oh, ow) if key == "img" else (oh, ow) + extra)
        if shared:
            out[key] = torch.from_numpy(np.empty(shape, dtype=dtype)).share_memory_()
        else:
            # numpy asks the kernel for huge pages (madvise) for blocks of 4 MB and more: a
            # batch is fresh memory every time, and this cuts its page faults about 3x
            out[key] = torch.from_numpy(np.empty(shape, dtype=dtype))
    return out


def make_view(raw: RawView, *, resolution: tuple[int, int], dataset: str, label: str,
              supervise: dict[str, bool], rng: np.random.Generator, augment: Augment = Augment(),
              rng_seed: int = 0, metric: bool = True,
              out: dict[str, torch.Tensor] | None = None) -> dict[str, Any]:
    """The dust3r view dict (module docstring) of ``raw`` at ``resolution = (W, H)``. Its
    per-pixel tensors are ``out``'s (contiguous tensors as :func:`pixel_tensors` makes) when
    given, else new ones."""
    ow, oh = resolution
    h, w = raw.depth.shape
    if out is None:
        out = pixel_tensors(resolution)
    o = {k: out[k].numpy() for k in PIXEL_KEYS if k != "img"}
    zoom, shift = augment.crop(rng)
    plan = crop_resize_plan((w, h), resolution, zoom=zoom, shift=shift)
    K = plan.intrinsics(raw.K)
    pick = plan.nearest((h, w))
    # nearest resampling only moves pixels, so the per-pixel depth clean-up gives the same result
    # before it as after; do it on the smaller map (usually the source: renders are upsampled)
    if h * w <= ow * oh:
        pick(_clean_depth(raw.depth), out=o["depthmap"])
    else:
        o["depthmap"][...] = _clean_depth(pick(raw.depth))
    np.greater(o["depthmap"], 0, out=o["valid_mask"])  # the cleaned depth is > 0 exactly where valid
    depth_to_world(o["depthmap"], K, raw.cam2world, dtype=np.float32, out=o["pts3d"])
    # the colour jitter is (up to clipping) linear, so it commutes with the resize: apply it on
    # the smaller of the source and the output image
    if raw.rgb.shape[0] * raw.rgb.shape[1] < ow * oh:
        rgb = plan.resample_rgb(augment.jitter(raw.rgb, rng))
    else:
        rgb = augment.jitter(plan.resample_rgb(raw.rgb), rng)
    # uint8 HWC -> float32 CHW in one strided copy, then x / 127.5 - 1 in place
    img = out["img"].numpy()
    np.copyto(img, rgb.transpose(2, 0, 1), casting="unsafe")
    np.divide(img, np.float32(127.5), out=img)
    np.subtract(img, np.float32(1.0), out=img)
    if raw.sky is not None:
        pick(raw.sky, out=o["sky_mask"])
    else:
        o["sky_mask"].fill(False)
    if raw.inst is not None:
        np.copyto(o["instances"], pick(raw.inst), casting="unsafe")
    else:
        o["instances"].fill(0)
    if raw.body is not None:
        np.greater(pick(raw.body), 0, out=o["body_mask"])
    else:
        o["body_mask"].fill(False)
    if raw.dp is None:
        o["densepose"].fill(0)
    elif raw.dp.dtype == np.float32:
        pick(raw.dp, out=o["densepose"])
    else:
        np.copyto(o["densepose"], pick(raw.dp), casting="unsafe")
    return {
        "img": out["img"],
        "depthmap": out["depthmap"],
        "camera_intrinsics": torch.from_numpy(K.astype(np.float32)),
        "camera_pose": torch.from_numpy(raw.cam2world.astype(np.float32)),
        "pts3d": out["pts3d"],
        "valid_mask": out["valid_mask"],
        "sky_mask": out["sky_mask"],
        "true_shape": torch.tensor([oh, ow], dtype=torch.int64),
        "dataset": dataset,
        "label": label,
        "instance": raw.name,
        "instances": out["instances"],
        "body_mask": out["body_mask"],
        "densepose": out["densepose"],
        "supervise": {t: bool(supervise.get(t, False)) for t in TERMS},
        "is_metric_scale": bool(metric),
        "rng_seed": torch.tensor(int(rng_seed) % (2**62), dtype=torch.int64),
    }
