"""Contact sheets of a dataset: per view RGB, depth, instances, body mask, template coords, parts."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from datagen.shards import ViewData, atomic_write_bytes, iter_shard, load_manifest

# Piecewise-linear approximation of a perceptual colormap (dark blue -> yellow).
_DEPTH_KNOTS = np.array([[0.05, 0.03, 0.25], [0.15, 0.35, 0.6], [0.1, 0.65, 0.55],
                         [0.55, 0.85, 0.3], [0.99, 0.9, 0.15]])


def colorize_depth(depth: np.ndarray) -> np.ndarray:
    valid = depth > 0
    out = np.zeros(depth.shape + (3,), dtype=np.uint8)
    if not valid.any():
        return out
    lo, hi = np.percentile(depth[valid], [1, 99])
    t = np.clip((depth - lo) / max(hi - lo, 1e-6), 0, 1) * (len(_DEPTH_KNOTS) - 1)
    i = np.minimum(t.astype(int), len(_DEPTH_KNOTS) - 2)
    f = (t - i)[..., None]
    rgb = _DEPTH_KNOTS[i] * (1 - f) + _DEPTH_KNOTS[i + 1] * f
    out[valid] = (rgb[valid] * 255).astype(np.uint8)
    return out


def colorize_labels(labels: np.ndarray) -> np.ndarray:
    """Distinct fixed colours per integer label; 0 stays black."""
    labels = labels.astype(np.int64)
    golden = (labels * 0.618034) % 1.0
    hsv = np.stack([golden, np.full_like(golden, 0.75), np.full_like(golden, 0.95)], axis=-1)
    rgb = np.asarray(Image.fromarray((hsv * 255).astype(np.uint8), "HSV").convert("RGB"))
    return np.where((labels > 0)[..., None], rgb, 0).astype(np.uint8)


def view_row(view: ViewData) -> np.ndarray:
    template = (np.clip(view.dp[..., :3], 0, 1) * 255).astype(np.uint8)
    return np.concatenate([
        view.rgb, colorize_depth(view.depth), colorize_labels(view.inst),
        colorize_labels(view.body), template, colorize_labels(np.rint(view.dp[..., 5])),
    ], axis=1)


COLUMNS = ("RGB", "depth", "instances", "body mask", "template coords", "parts")


def contact_sheet(out_dir: str | Path, max_scenes: int = 3, max_views: int = 4) -> Image.Image:
    out = Path(out_dir)
    manifest = load_manifest(out)
    rows: list[np.ndarray] = []
    for entry in manifest["shards"]:
        for scene in iter_shard(out / entry["file"]):
            rows += [view_row(v) for v in scene.views[:max_views]]
            max_scenes -= 1
            if max_scenes == 0:
                break
        if max_scenes == 0:
            break
    if not rows:
        raise ValueError(f"{out}: no scenes to preview")
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 2), (0, width - r.shape[1]), (0, 0))) for r in rows]
    header_h = 14
    sheet = Image.new("RGB", (width, header_h + sum(r.shape[0] for r in rows)))
    draw = ImageDraw.Draw(sheet)
    col_w = rows[0].shape[1] // len(COLUMNS)
    for i, title in enumerate(COLUMNS):
        draw.text((i * col_w + 4, 1), title, fill=(255, 255, 255))
    sheet.paste(Image.fromarray(np.concatenate(rows, axis=0)), (0, header_h))
    return sheet


def write_contact_sheet(out_dir: str | Path, png_path: str | Path, **kwargs) -> Path:
    sheet = contact_sheet(out_dir, **kwargs)
    buf = io.BytesIO()
    sheet.save(buf, format="PNG")
    png_path = Path(png_path)
    png_path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(png_path, buf.getvalue())
    return png_path
