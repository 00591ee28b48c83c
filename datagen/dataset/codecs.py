"""Byte codecs of the shard members: 8-bit sRGB PNG, uint16 PNG, float32 EXR.

Shared by the writer, the validator and the training loader, so the three never disagree.
OpenEXR's Python API reads and writes named files only, hence the temporary files.
"""

from __future__ import annotations

import io
import os
import tempfile

import numpy as np
import OpenEXR
from PIL import Image


class DecodeError(ValueError):
    """A member whose bytes do not decode to what the format promises."""


def encode_rgb_png(rgb: np.ndarray) -> bytes:
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"RGB must be uint8 HxWx3, got {rgb.dtype} {rgb.shape}")
    buf = io.BytesIO()
    Image.fromarray(rgb, mode="RGB").save(buf, format="PNG", compress_level=6)
    return buf.getvalue()


def encode_u16_png(labels: np.ndarray) -> bytes:
    if labels.ndim != 2:
        raise ValueError(f"label map must be HxW, got {labels.shape}")
    if labels.min(initial=0) < 0 or labels.max(initial=0) > 65535:
        raise ValueError("label values must fit in uint16")
    buf = io.BytesIO()
    Image.fromarray(labels.astype(np.uint16)).save(buf, format="PNG")
    return buf.getvalue()


def decode_png(data: bytes) -> np.ndarray:
    """uint8 HxWx3 for RGB PNGs, uint16 HxW for 16-bit grey ones."""
    try:
        img = Image.open(io.BytesIO(data))
        img.load()
    except Exception as exc:  # PIL raises many types for bad bytes
        raise DecodeError(f"not a readable PNG ({exc})") from exc
    if img.mode == "RGB":
        return np.asarray(img, dtype=np.uint8)
    if img.mode in ("I;16", "I;16B", "I"):
        arr = np.asarray(img)
        return arr.astype(np.uint16)
    raise DecodeError(f"unexpected PNG mode {img.mode}")


def encode_exr(channels: dict[str, np.ndarray]) -> bytes:
    """A single-part float32 EXR (ZIP, lossless) with the given HxW channels."""
    arrays = {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}
    shapes = {a.shape for a in arrays.values()}
    if len(shapes) != 1 or len(next(iter(shapes))) != 2:
        raise ValueError(f"EXR channels must share one HxW shape, got {shapes}")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    fd, path = tempfile.mkstemp(suffix=".exr")
    os.close(fd)
    try:
        OpenEXR.File(header, arrays).write(path)
        with open(path, "rb") as f:
            return f.read()
    finally:
        os.unlink(path)


def decode_exr(data: bytes) -> dict[str, np.ndarray]:
    """Every channel of every part, as float32 HxW arrays keyed by channel name."""
    fd, path = tempfile.mkstemp(suffix=".exr")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        return read_exr_file(path)
    finally:
        os.unlink(path)


def read_exr_file(path: str) -> dict[str, np.ndarray]:
    try:
        exr = OpenEXR.File(path, separate_channels=True)
    except Exception as exc:
        raise DecodeError(f"not a readable EXR ({exc})") from exc
    out: dict[str, np.ndarray] = {}
    for part in exr.parts:
        for name, channel in part.channels.items():
            out[name] = np.asarray(channel.pixels, dtype=np.float32)
    return out
