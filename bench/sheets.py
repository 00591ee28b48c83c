"""Contact sheets for the bench scripts: labelled tiles pasted on a grid, written atomically.

    from sheets import label, write_sheet   # bench scripts run with bench/ on sys.path
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw


def to_image(rgb: np.ndarray) -> Image.Image:
    """A PIL image of a render's RGB (uint8, or float in [0, 1]); alpha is dropped."""
    rgb = np.asarray(rgb)[..., :3]
    if rgb.dtype != np.uint8:
        rgb = (np.clip(rgb, 0.0, 1.0) * 255).astype(np.uint8)
    return Image.fromarray(rgb)


def label(img: Image.Image, text: str, height: int = 14) -> Image.Image:
    """``img`` with ``text`` in white on a black band along its top edge (drawn in place)."""
    draw = ImageDraw.Draw(img)
    draw.rectangle([0, 0, img.width, height], fill=(0, 0, 0))
    draw.text((4, 1), text, fill=(255, 255, 255))
    return img


def write_sheet(tiles: list[Image.Image], cols: int, out: Path,
                background: tuple[int, int, int] = (255, 255, 255)) -> Path:
    """Paste ``tiles`` (all the size of the first) row by row, ``cols`` per row, and write the
    PNG at ``out`` through a temporary file (a half-written sheet never replaces a good one)."""
    if not tiles:
        raise ValueError("write_sheet: no tiles")
    w, h = tiles[0].size
    cols = max(1, min(cols, len(tiles)))
    rows = -(-len(tiles) // cols)
    sheet = Image.new("RGB", (cols * w, rows * h), background)
    for k, tile in enumerate(tiles):
        sheet.paste(tile, ((k % cols) * w, (k // cols) * h))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp.png")
    sheet.save(tmp, optimize=True)
    tmp.replace(out)
    return out


def caption(img: Image.Image, text: str, at: tuple[int, int] = (6, 5),
            line_height: int = 12) -> Image.Image:
    """``img`` with ``text`` (lines split at newlines) in white outlined in black, readable on
    any render (drawn in place)."""
    draw = ImageDraw.Draw(img)
    for k, line in enumerate(text.split("\n")):
        draw.text((at[0], at[1] + line_height * k), line, fill=(255, 255, 255), stroke_width=2,
                  stroke_fill=(0, 0, 0))
    return img
