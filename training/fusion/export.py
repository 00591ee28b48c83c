"""Writing the fused scene: PLY and GLB point clouds with per-point attributes, cameras as JSON,
and a contact sheet of the per-view predictions. Every file is written atomically.

Point attributes (both formats): colour, ``person_id`` (uint16, 0 = not a person), ``body``
(uint8 0/1), template coordinate ``tx, ty, tz`` (float32 in [0, 1], 0 off-body) and ``conf``.
In GLB they are glTF application-specific vertex attributes ``_PERSON_ID``, ``_BODY``,
``_TEMPLATE`` and ``_CONFIDENCE`` of one ``POINTS`` primitive (glTF 2.0 allows custom attributes
whose names start with an underscore); trimesh's exporter writes only positions and colours.
"""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw

from datagen.atomic import atomic_write_bytes, atomic_write_json
from datagen.dataset.preview import colorize, colorize_labels
from training.fusion.semantics import LabelledPoints

PLY_FIELDS = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1"),
              ("person_id", "<u2"), ("body", "u1"), ("tx", "<f4"), ("ty", "<f4"), ("tz", "<f4"), ("conf", "<f4")]
_PLY_TYPES = {"<f4": "float", "u1": "uchar", "<u2": "ushort"}


def ply_bytes(points: LabelledPoints) -> bytes:
    """Binary little-endian PLY of the labelled points."""
    arr = np.zeros(len(points), dtype=PLY_FIELDS)
    arr["x"], arr["y"], arr["z"] = points.xyz.T
    arr["red"], arr["green"], arr["blue"] = points.rgb.T
    arr["person_id"], arr["body"] = points.person, points.body
    arr["tx"], arr["ty"], arr["tz"] = points.template.T
    arr["conf"] = points.conf
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(points)}"]
    header += [f"property {_PLY_TYPES[t]} {name}" for name, t in PLY_FIELDS]
    header.append("end_header")
    return ("\n".join(header) + "\n").encode("ascii") + arr.tobytes()


def read_ply(data: bytes) -> np.ndarray:
    """Parse a PLY written by :func:`ply_bytes` into a structured array (for tests and tools)."""
    end = data.index(b"end_header\n") + len(b"end_header\n")
    return np.frombuffer(data[end:], dtype=PLY_FIELDS)


def _pad4(b: bytes, fill: bytes = b"\x00") -> bytes:
    return b + fill * (-len(b) % 4)


def glb_bytes(points: LabelledPoints) -> bytes:
    """A binary glTF 2.0 file with one ``POINTS`` primitive carrying the point attributes."""
    n = len(points)
    columns = [
        ("POSITION", points.xyz.astype(np.float32), 5126, "VEC3", False),
        ("COLOR_0", points.rgb.astype(np.uint8), 5121, "VEC3", True),
        ("_PERSON_ID", points.person.astype(np.uint16), 5123, "SCALAR", False),
        ("_BODY", points.body.astype(np.uint8), 5121, "SCALAR", False),
        ("_TEMPLATE", points.template.astype(np.float32), 5126, "VEC3", False),
        ("_CONFIDENCE", points.conf.astype(np.float32), 5126, "SCALAR", False),
    ]
    blob, views, accessors, attributes = b"", [], [], {}
    for name, arr, ctype, kind, normalized in columns:
        raw = np.ascontiguousarray(arr)
        stride = raw.itemsize * (raw.shape[1] if raw.ndim == 2 else 1)
        view = {"buffer": 0, "byteOffset": len(blob), "byteLength": raw.nbytes, "target": 34962}
        if stride % 4:  # vertex attribute strides must be multiples of 4 (glTF 2.0 §3.6.2.4)
            padded_stride = stride + (-stride % 4)
            rows = np.zeros((n, padded_stride), np.uint8)
            rows[:, :stride] = raw.reshape(n, -1).view(np.uint8).reshape(n, stride)
            raw, view["byteStride"], view["byteLength"] = rows, padded_stride, rows.nbytes
        blob = _pad4(blob + raw.tobytes())
        acc: dict[str, Any] = {"bufferView": len(views), "componentType": ctype, "count": n, "type": kind}
        if normalized:
            acc["normalized"] = True
        if name == "POSITION":
            acc["min"] = arr.min(axis=0).tolist() if n else [0.0] * 3
            acc["max"] = arr.max(axis=0).tolist() if n else [0.0] * 3
        attributes[name] = len(accessors)
        views.append(view)
        accessors.append(acc)
    gltf = {
        "asset": {"version": "2.0", "generator": "hamgen training.fusion.export"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0, "name": "fused_points"}],
        "meshes": [{"name": "fused_points", "primitives": [{"attributes": attributes, "mode": 0}]}],
        "buffers": [{"byteLength": len(blob)}], "bufferViews": views, "accessors": accessors,
    }
    js = _pad4(json.dumps(gltf, separators=(",", ":")).encode(), b" ")
    total = 12 + 8 + len(js) + 8 + len(blob)
    return (struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), 0x4E4F534A) + js
            + struct.pack("<II", len(blob), 0x004E4942) + blob)


def read_glb(data: bytes) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Parse a GLB written by :func:`glb_bytes`: the JSON and the first primitive's attributes."""
    magic, version, _ = struct.unpack_from("<III", data, 0)
    if magic != 0x46546C67 or version != 2:
        raise ValueError("not a glTF 2.0 binary")
    jlen, _ = struct.unpack_from("<II", data, 12)
    gltf = json.loads(data[20:20 + jlen])
    blen, _ = struct.unpack_from("<II", data, 20 + jlen)
    blob = data[28 + jlen:28 + jlen + blen]
    dtypes = {5126: np.float32, 5121: np.uint8, 5123: np.uint16}
    widths = {"SCALAR": 1, "VEC3": 3}
    out = {}
    for name, idx in gltf["meshes"][0]["primitives"][0]["attributes"].items():
        acc = gltf["accessors"][idx]
        view = gltf["bufferViews"][acc["bufferView"]]
        dt = np.dtype(dtypes[acc["componentType"]])
        width = widths[acc["type"]]
        stride = view.get("byteStride", dt.itemsize * width)
        raw = np.frombuffer(blob[view["byteOffset"]:view["byteOffset"] + view["byteLength"]], np.uint8)
        rows = raw.reshape(acc["count"], stride)[:, :dt.itemsize * width]
        arr = np.ascontiguousarray(rows).view(dt).reshape(acc["count"], width)
        out[name] = arr[:, 0] if width == 1 else arr
    return gltf, out


def write_ply(path: str | Path, points: LabelledPoints) -> Path:
    atomic_write_bytes(path, ply_bytes(points))
    return Path(path)


def write_glb(path: str | Path, points: LabelledPoints) -> Path:
    atomic_write_bytes(path, glb_bytes(points))
    return Path(path)


def cameras_json(names: list[str], K: np.ndarray, cam2world: np.ndarray, image_size: tuple[int, int]) -> dict[str, Any]:
    """The estimated cameras in the dataset's conventions (OpenCV, ``K`` with pixel centres at
    integers, ``cam2world`` 4x4; the world is image 0's camera frame)."""
    h, w = image_size
    return {"convention": "opencv; K top-left pixel centre (0,0); cam2world 4x4; world = first camera",
            "views": [{"name": n, "width": w, "height": h, "K": np.asarray(k).tolist(),
                       "cam2world": np.asarray(c).tolist()} for n, k, c in zip(names, K, cam2world)]}


def write_cameras(path: str | Path, names: list[str], K: np.ndarray, cam2world: np.ndarray,
                  image_size: tuple[int, int]) -> Path:
    atomic_write_json(path, cameras_json(names, K, cam2world, image_size))
    return Path(path)


SHEET_COLUMNS = ("RGB", "depth", "confidence", "persons", "body mask", "template coords")


def contact_sheet(rgb: np.ndarray, depth: np.ndarray, conf: np.ndarray, labels: np.ndarray,
                  body_prob: np.ndarray, densepose: np.ndarray) -> Image.Image:
    """One row per view (arrays N x H x W[...] as in :func:`training.fusion.semantics.label_points`):
    RGB | aligned depth | confidence | fused person IDs | body mask | template coordinates."""
    rows = []
    for n in range(len(rgb)):
        body = (body_prob[n] > 0.5) & (labels[n] > 0)
        dp = (np.clip(densepose[n], 0, 1) * 255).astype(np.uint8) * body[..., None]
        rows.append(np.concatenate([
            rgb[n], colorize(depth[n], depth[n] > 0), colorize(np.log(conf[n])), colorize_labels(labels[n]),
            colorize_labels(body.astype(np.int64)), dp.astype(np.uint8)], axis=1))
        rows[-1] = np.pad(rows[-1], ((0, 2), (0, 0), (0, 0)))
    header_h = 14
    body_img = np.concatenate(rows, axis=0)
    sheet = Image.new("RGB", (body_img.shape[1], header_h + body_img.shape[0]))
    draw = ImageDraw.Draw(sheet)
    col_w = body_img.shape[1] // len(SHEET_COLUMNS)
    for i, title in enumerate(SHEET_COLUMNS):
        draw.text((i * col_w + 4, 1), title, fill=(255, 255, 255))
    sheet.paste(Image.fromarray(body_img), (0, header_h))
    return sheet


def write_png(path: str | Path, image: Image.Image) -> Path:
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)
