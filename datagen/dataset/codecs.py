"""Byte codecs of the shard members: 8-bit sRGB PNG, uint16 PNG, float32 EXR.

Shared by the writer, the validator and the training loader, so the three never disagree.
OpenEXR's Python API reads and writes named files only, hence the temporary files.

Decoding reads the image header first and refuses, before any pixel is decoded, an image whose
size is not the one the caller expects or that exceeds :data:`MAX_PIXELS` (a few hundred bytes
of PNG can claim gigabytes of pixels).
"""

from __future__ import annotations

import dataclasses
import io
import os
import struct
import tempfile

import numpy as np
import OpenEXR
from PIL import Image

# Largest map decoded: the largest view a recipe can ask for (cameras.width and height are at
# most 4096). Larger headers are refused before decoding.
MAX_PIXELS = 4096 * 4096
# Most float samples (pixels x channels, every part) one EXR may decode to: 8 channels of the
# largest view (DensePose has 6), 512 MiB of float32.
MAX_EXR_SAMPLES = 8 * MAX_PIXELS
MAX_EXR_CHANNELS = 64
EXR_MAGIC = b"\x76\x2f\x31\x01"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_EXR_MULTIPART = 0x1000
_EXR_DEEP = 0x800


class DecodeError(ValueError):
    """A member whose bytes do not decode to what the format promises."""


def check_image_size(height: int, width: int, expected: tuple[int, int] | None) -> None:
    """Refuse a header size (``height`` x ``width``) that is empty, over :data:`MAX_PIXELS` or
    not ``expected`` = (H, W) when given."""
    if height < 1 or width < 1:
        raise DecodeError(f"header gives an empty image ({width} x {height})")
    if expected is not None and (height, width) != tuple(expected):
        raise DecodeError(f"header gives {width} x {height} pixels, the record {expected[1]} x {expected[0]}")
    if height * width > MAX_PIXELS:
        raise DecodeError(f"header gives {width} x {height} pixels, more than the {MAX_PIXELS} decoded")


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


def png_size(data: bytes) -> tuple[int, int]:
    """(H, W) from a PNG's IHDR chunk, which the format puts first, read without PIL (so an
    image too large is refused before PIL warns of or decodes anything)."""
    if len(data) < 24 or data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise DecodeError("not a readable PNG (no PNG signature and IHDR)")
    width, height = struct.unpack_from(">II", data, 16)
    return height, width


def decode_png(data: bytes, size: tuple[int, int] | None = None) -> np.ndarray:
    """uint8 HxWx3 for RGB PNGs, uint16 HxW for 16-bit grey ones. ``size`` = (H, W) the caller
    expects: the header must give it (and at most :data:`MAX_PIXELS`) before anything is decoded."""
    check_image_size(*png_size(data), size)
    try:
        img = Image.open(io.BytesIO(data), formats=["PNG"])  # reads the header only
    except Exception as exc:  # PIL raises many types for bad bytes
        raise DecodeError(f"not a readable PNG ({exc})") from exc
    if img.mode not in ("RGB", "I;16", "I;16B", "I"):
        raise DecodeError(f"unexpected PNG mode {img.mode}")
    try:
        img.load()
    except Exception as exc:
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


@dataclasses.dataclass(frozen=True)
class ExrPart:
    """What an EXR header says of one part: its data window's size and its channel names."""

    height: int
    width: int
    channels: tuple[str, ...]


def _c_string(data: bytes, pos: int, limit: int) -> tuple[str, int]:
    end = data.find(b"\0", pos, pos + limit + 1)
    if end < 0:
        raise DecodeError("EXR header: unterminated or over-long name")
    return data[pos:end].decode("latin-1"), end + 1


def _chlist(value: bytes) -> tuple[str, ...]:
    names, pos = [], 0
    while pos < len(value) and value[pos] != 0:
        name, pos = _c_string(value, pos, 255)
        pos += 16  # pixel type, pLinear + reserved, x and y sampling
        if pos > len(value):
            raise DecodeError("EXR header: channel list cut short")
        names.append(name)
    return tuple(names)


def exr_header(data: bytes) -> list[ExrPart]:
    """Parse the header(s) of an EXR file (every part of a multi-part one) without decoding any
    pixel data; deep (non-image) files are refused."""
    if len(data) < 8 or data[:4] != EXR_MAGIC:
        raise DecodeError("not a readable EXR (no EXR magic number)")
    (flags,) = struct.unpack_from("<I", data, 4)
    if flags & _EXR_DEEP:
        raise DecodeError("deep EXR data is not an image")
    limit = 255 if flags & 0x400 else 31
    parts, pos = [], 8
    while True:
        if pos >= len(data):
            raise DecodeError("EXR header: cut short")
        if data[pos] == 0:  # the empty header that ends a multi-part file's list
            break
        window, channels = None, ()
        while True:
            if pos >= len(data):
                raise DecodeError("EXR header: cut short")
            if data[pos] == 0:
                pos += 1
                break
            name, pos = _c_string(data, pos, limit)
            kind, pos = _c_string(data, pos, limit)
            if pos + 4 > len(data):
                raise DecodeError("EXR header: cut short")
            (length,) = struct.unpack_from("<i", data, pos)
            pos += 4
            if length < 0:
                raise DecodeError(f"EXR header: attribute {name} has a negative size")
            if pos + length > len(data):
                raise DecodeError(f"EXR header: cut short (in attribute {name})")
            value = data[pos:pos + length]
            pos += length
            if name == "dataWindow":
                if kind != "box2i" or length != 16:
                    raise DecodeError("EXR header: dataWindow is not a box2i")
                window = struct.unpack("<4i", value)
            elif name == "channels":
                channels = _chlist(value)
            elif name == "type" and value.startswith(b"deep"):
                raise DecodeError("deep EXR data is not an image")
        if window is None:
            raise DecodeError("EXR header: no dataWindow")
        x0, y0, x1, y1 = window
        parts.append(ExrPart(height=y1 - y0 + 1, width=x1 - x0 + 1, channels=channels))
        if not flags & _EXR_MULTIPART:
            break
    return parts


def check_exr_header(data: bytes, size: tuple[int, int] | None = None) -> list[ExrPart]:
    """The parts of an EXR header, each checked like a PNG's size (:func:`check_image_size`);
    and at most :data:`MAX_EXR_CHANNELS` channels and :data:`MAX_EXR_SAMPLES` samples in all."""
    parts = exr_header(data)
    if not parts:
        raise DecodeError("EXR header: no part")
    for part in parts:
        check_image_size(part.height, part.width, size)
    channels = sum(len(p.channels) for p in parts)
    if channels > MAX_EXR_CHANNELS:
        raise DecodeError(f"EXR header: {channels} channels, more than {MAX_EXR_CHANNELS}")
    samples = sum(p.height * p.width * len(p.channels) for p in parts)
    if samples > MAX_EXR_SAMPLES:
        raise DecodeError(f"EXR header: {samples} samples, more than the {MAX_EXR_SAMPLES} decoded")
    return parts


def decode_exr(data: bytes, size: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
    """Every channel of every part, as float32 HxW arrays keyed by channel name. ``size`` =
    (H, W) the caller expects: every part's data window must have it; the header is checked
    (:func:`check_exr_header`) before any pixel is decoded."""
    parts = check_exr_header(data, size)
    fd, path = tempfile.mkstemp(suffix=".exr")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        return _read_exr(path, parts)
    finally:
        os.unlink(path)


def read_exr_file(path: str) -> dict[str, np.ndarray]:
    """Every channel of every part of the EXR file at ``path`` (float32 HxW arrays by name);
    its header is checked (:func:`check_exr_header`) first."""
    try:
        with open(path, "rb") as f:
            head = f.read(1 << 20)
    except OSError as exc:
        raise DecodeError(f"cannot read EXR ({exc.strerror})") from exc
    return _read_exr(path, check_exr_header(head))


def _read_exr(path: str, parts: list[ExrPart]) -> dict[str, np.ndarray]:
    """Decode the file whose header gave ``parts``. OpenEXR's Python API only warns on stderr
    when a part's pixel data cannot be read and hands back that part without (some of) its
    channels: a channel the header lists but the decoder did not return is an error here."""
    try:
        exr = OpenEXR.File(path, separate_channels=True)
    except Exception as exc:
        raise DecodeError(f"not a readable EXR ({exc})") from exc
    out: dict[str, np.ndarray] = {}
    for part in exr.parts:
        for name, channel in part.channels.items():
            out[name] = np.asarray(channel.pixels, dtype=np.float32)
    unread = sorted({c for p in parts for c in p.channels} - set(out))
    if unread:
        raise DecodeError(f"not a readable EXR (pixel data of channel {', '.join(unread)} unreadable)")
    shapes = {(p.height, p.width) for p in parts}
    odd = sorted(name for name, a in out.items() if a.ndim != 2 or a.shape not in shapes)
    if odd:
        raise DecodeError(f"not a readable EXR (channel {', '.join(odd)} not of the header's size)")
    return out
