"""One training view: decoding a view's members, augmenting and resizing it, and the dust3r
view dict. Keys of a view dict (H x W the training resolution):

- ``img`` float32 3 x H x W in [-1, 1]; ``depthmap`` float32 H x W (metres, 0 = none)
- ``camera_intrinsics`` float32 3 x 3 (after crop/resize); ``camera_pose`` float32 4 x 4 cam2world
- ``pts3d`` float32 H x W x 3 world points; ``valid_mask`` bool H x W (depth > 0 and finite)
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

from datagen import codecs
from datagen.shards import ShardFormatError
from training.data.geometry import (
    adjust_intrinsics,
    crop_resize_plan,
    depth_to_world,
    resample_nearest,
    resample_rgb,
)

TERMS = ("pts3d", "match", "seg", "densepose", "body")


@dataclass
class RawView:
    """A decoded view at its native size: ``rgb`` uint8 H x W x 3, ``depth`` float32 H x W,
    ``inst`` and ``body`` integer H x W (or None for data without them), ``dp`` float32
    H x W x 3 or None, ``K`` 3 x 3, ``cam2world`` 4 x 4, ``name``."""

    name: str
    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    cam2world: np.ndarray
    inst: np.ndarray | None = None
    body: np.ndarray | None = None
    dp: np.ndarray | None = None


def decode_hamgen_view(key: str, members: dict[str, bytes], meta: dict[str, Any]) -> RawView:
    """Decode view ``meta["name"]`` of a hamgen sample (members named relative to the key)."""
    name = meta["name"]
    try:
        rgb = codecs.decode_png(members[f"{name}.rgb.png"])
        depth = codecs.decode_exr(members[f"{name}.depth.exr"])["Z"]
        inst = codecs.decode_png(members[f"{name}.inst.png"])
        body = codecs.decode_png(members[f"{name}.body.png"])
        dp = codecs.decode_exr(members[f"{name}.dp.exr"])
        dp3 = np.stack([dp["TX"], dp["TY"], dp["TZ"]], axis=-1)
    except KeyError as exc:
        raise ShardFormatError(f"{key}.{name}: missing member or channel {exc}") from exc
    except codecs.DecodeError as exc:
        raise ShardFormatError(f"{key}.{name}: {exc}") from exc
    if rgb.ndim != 3 or rgb.shape[:2] != depth.shape or inst.shape != depth.shape:
        raise ShardFormatError(f"{key}.{name}: member sizes disagree")
    return RawView(name=name, rgb=rgb[..., :3], depth=depth, K=np.asarray(meta["K"], dtype=np.float64),
                   cam2world=np.asarray(meta["cam2world"], dtype=np.float64), inst=inst, body=body, dp=dp3)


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
        x += ((1 - s) * grey)[..., None]
        return np.clip(x, 0, 255).astype(np.uint8)


def make_view(raw: RawView, *, resolution: tuple[int, int], dataset: str, label: str,
              supervise: dict[str, bool], rng: np.random.Generator, augment: Augment = Augment(),
              rng_seed: int = 0, metric: bool = True) -> dict[str, Any]:
    """The dust3r view dict (module docstring) of ``raw`` at ``resolution = (W, H)``."""
    ow, oh = resolution
    h, w = raw.depth.shape
    zoom, shift = augment.crop(rng)
    plan = crop_resize_plan((w, h), resolution, zoom=zoom, shift=shift)
    K = adjust_intrinsics(raw.K, plan[0], plan[1], plan[4], plan[5])
    depth = resample_nearest(raw.depth, plan, resolution).astype(np.float32)
    valid = np.isfinite(depth) & (depth > 0)
    depth = np.where(valid, depth, 0.0).astype(np.float32)
    pts = depth_to_world(depth, K, raw.cam2world, dtype=np.float32)
    # the colour jitter is (up to clipping) linear, so it commutes with the resize: apply it on
    # the smaller of the source and the output image
    if raw.rgb.shape[0] * raw.rgb.shape[1] < ow * oh:
        rgb = resample_rgb(augment.jitter(raw.rgb, rng), plan, resolution)
    else:
        rgb = augment.jitter(resample_rgb(raw.rgb, plan, resolution), rng)
    zeros = np.zeros((oh, ow), dtype=np.int64)
    inst = resample_nearest(raw.inst, plan, resolution).astype(np.int64) if raw.inst is not None else zeros
    body = resample_nearest(raw.body, plan, resolution) > 0 if raw.body is not None else zeros.astype(bool)
    dp = (resample_nearest(raw.dp, plan, resolution).astype(np.float32) if raw.dp is not None
          else np.zeros((oh, ow, 3), dtype=np.float32))
    img = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float() / 127.5 - 1.0
    return {
        "img": img.contiguous(),
        "depthmap": torch.from_numpy(depth),
        "camera_intrinsics": torch.from_numpy(K.astype(np.float32)),
        "camera_pose": torch.from_numpy(raw.cam2world.astype(np.float32)),
        "pts3d": torch.from_numpy(pts),
        "valid_mask": torch.from_numpy(valid),
        "true_shape": torch.tensor([oh, ow], dtype=torch.int64),
        "dataset": dataset,
        "label": label,
        "instance": raw.name,
        "instances": torch.from_numpy(np.ascontiguousarray(inst)),
        "body_mask": torch.from_numpy(np.ascontiguousarray(body)),
        "densepose": torch.from_numpy(np.ascontiguousarray(dp)),
        "supervise": {t: bool(supervise.get(t, False)) for t in TERMS},
        "is_metric_scale": bool(metric),
        "rng_seed": torch.tensor(int(rng_seed) % (2**62), dtype=torch.int64),
    }
