"""Contact sheets of a dataset: per view RGB, depth, instances, body mask, template coords, parts."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from datagen.shards import ViewData, atomic_write_bytes, iter_shard, load_manifest


def turbo(x: np.ndarray) -> np.ndarray:
    """Colour-map values in [0, 1] (any shape S) to uint8 S x 3 (polynomial fit of 'turbo')."""
    x = np.clip(x, 0.0, 1.0)[..., None]
    r = 0.13572138 + x * (4.61539260 + x * (-42.66032258 + x * (132.13108234 + x * (-152.94239396 + x * 59.28637943))))
    g = 0.09140261 + x * (2.19418839 + x * (4.84296658 + x * (-14.18503333 + x * (4.27729857 + x * 2.82956604))))
    b = 0.10667330 + x * (12.64194608 + x * (-60.58204836 + x * (110.36276771 + x * (-89.90310912 + x * 27.34824973))))
    return (np.clip(np.concatenate([r, g, b], axis=-1), 0, 1) * 255).astype(np.uint8)


def colorize(values: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """HxW floats -> HxWx3 uint8, range from the 2nd..98th percentile over ``mask``; masked-out
    pixels black; a constant map gets the middle colour."""
    mask = np.isfinite(values) if mask is None else (mask & np.isfinite(values))
    out = np.zeros(values.shape + (3,), dtype=np.uint8)
    if not mask.any():
        return out
    lo, hi = np.percentile(values[mask], [2, 98])
    if hi - lo <= 1e-6 * max(abs(hi), abs(lo), 1e-6):
        norm = np.full(values.shape, 0.5)  # (nearly) constant: mid colour rather than the bottom
    else:
        norm = (values - lo) / (hi - lo)
    out[mask] = turbo(norm[mask])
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
        view.rgb, colorize(view.depth, view.depth > 0), colorize_labels(view.inst),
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
