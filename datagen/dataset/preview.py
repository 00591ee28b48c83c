"""Previews of a dataset: an overview contact sheet (a row per view: RGB, depth, instances, body
mask, template coords, parts), per-scene sheets with instance overlay and 2D keypoints, and per-scene
point clouds (PLY) from depth + cameras coloured by RGB or by person."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from datagen.atomic import atomic_write_bytes
from datagen.dataset.format import (
    ShardFormatError,
)
from datagen.dataset.shards import (
    SceneData,
    ViewData,
    iter_dataset,
    scene_key,
)
from datagen.geometry import backproject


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
    template = (np.clip(view.template, 0, 1) * 255).astype(np.uint8)
    return np.concatenate([
        view.rgb, colorize(view.depth, view.depth > 0), colorize_labels(view.inst),
        colorize_labels(view.body), template, colorize_labels(np.rint(view.part)),
    ], axis=1)


COLUMNS = ("RGB", "depth", "instances", "body mask", "template coords", "parts")


def contact_sheet(out_dir: str | Path, max_scenes: int = 3, max_views: int = 4) -> Image.Image:
    out = Path(out_dir)
    rows: list[np.ndarray] = []
    for sample in iter_dataset(out):
        if max_scenes == 0:
            break
        # only the views shown are decoded
        rows += [view_row(sample.view(i)) for i in range(min(max_views, len(sample.view_records)))]
        max_scenes -= 1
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


# ------------------------------------------------------------------ per-scene sheets and clouds

SCENE_COLUMNS = ("RGB", "depth", "instances", "body mask", "template coords", "parts", "keypoints")
MIN_TILE_WIDTH = 192  # small renders are enlarged (nearest neighbour) so keypoints stay legible


def find_scenes(out_dir: str | Path, indices: list[int] | None = None, count: int = 3
                ) -> list[SceneData]:
    """Decoded scenes of a dataset: those of ``indices`` (all must exist), else the first
    ``count``. Only the wanted samples are decoded."""
    out = Path(out_dir)
    wanted = None if indices is None else set(indices)
    found: dict[int, SceneData] = {}
    wanted_keys = set() if wanted is None else {scene_key(i) for i in wanted}
    for sample in iter_dataset(out):
        if wanted is not None and sample.key not in wanted_keys:
            continue
        scene = sample.decode()
        found[scene.index] = scene
        if wanted is None and len(found) == count:
            return list(found.values())
        if wanted is not None and wanted <= set(found):
            return [found[i] for i in indices]
    if wanted is not None:
        raise ValueError(f"{out}: no scene {sorted(wanted - set(found))} in this dataset")
    if not found:
        raise ValueError(f"{out}: no scenes to preview")
    return list(found.values())


def _enlarge(img: np.ndarray, k: int) -> np.ndarray:
    return np.repeat(np.repeat(img, k, axis=0), k, axis=1)


def instance_overlay(rgb: np.ndarray, inst: np.ndarray, alpha: float = 0.55) -> np.ndarray:
    """RGB with each person's pixels tinted by its label colour (HxWx3 uint8)."""
    colours = colorize_labels(inst).astype(float)
    on = (inst > 0)[..., None]
    return np.where(on, (1 - alpha) * rgb + alpha * colours, rgb).astype(np.uint8)


def scene_sheet(scene: SceneData, max_views: int = 8) -> Image.Image:
    """One scene: a row per view, :data:`SCENE_COLUMNS` as columns; keypoints drawn as dots in
    the person's instance colour (filled: visible, ring: occluded; out of frame: not drawn)."""
    views = scene.views[:max_views]
    if not views:
        raise ShardFormatError(f"{scene_key(scene.index)}: no views to preview")
    h, w = views[0].depth.shape
    k = max(1, -(-MIN_TILE_WIDTH // w))
    header, gap = 30, 2  # scene line, then column titles
    sheet = Image.new("RGB", (len(SCENE_COLUMNS) * w * k, header + len(views) * (h * k + gap)))
    draw = ImageDraw.Draw(sheet)
    persons = scene.record.get("persons", [])
    draw.text((4, 2), f"scene {scene.index}  seed {scene.record.get('seed')}  "
                      f"{len(persons)} person(s)  {len(scene.views)} view(s)", fill=(255, 255, 0))
    for i, title in enumerate(SCENE_COLUMNS):
        draw.text((i * w * k + 4, 16), title, fill=(255, 255, 255))
    palette = {p["id"]: tuple(int(c) for c in colorize_labels(np.array([[p["id"]]]))[0, 0])
               for p in persons}
    x_kp = (len(SCENE_COLUMNS) - 1) * w * k
    for row, view in enumerate(views):
        rgb = _as_srgb8(view.rgb)
        tiles = [rgb, colorize(view.depth, view.depth > 0), instance_overlay(rgb, view.inst),
                 colorize_labels(view.body), (np.clip(view.template, 0, 1) * 255).astype(np.uint8),
                 colorize_labels(np.rint(view.part)), rgb]
        y0 = header + row * (h * k + gap)
        sheet.paste(Image.fromarray(_enlarge(np.concatenate(tiles, axis=1), k)), (0, y0))
        for person in persons:
            colour = palette.get(person["id"], (255, 255, 255))
            for u, v, vis in person.get("keypoints2d", {}).get(view.name, []):
                if vis == 0:
                    continue
                cx, cy, r = x_kp + (u + 0.5) * k - 0.5, y0 + (v + 0.5) * k - 0.5, max(2, k)
                box = (cx - r, cy - r, cx + r, cy + r)
                if vis == 2:
                    draw.ellipse(box, fill=colour, outline=(0, 0, 0))
                else:
                    draw.ellipse(box, outline=colour, width=max(1, k // 2))
        draw.text((4, y0 + 2), view.name, fill=(255, 255, 255))
    return sheet


def _as_srgb8(rgb: np.ndarray) -> np.ndarray:
    """uint8 sRGB for display; linear float RGB (``rgb_format: exr``) gets a 2.2 gamma."""
    rgb = np.asarray(rgb)
    if rgb.dtype == np.uint8:
        return rgb
    if rgb.dtype == np.uint16:
        return (rgb >> 8).astype(np.uint8)
    return (np.clip(rgb, 0, 1) ** (1 / 2.2) * 255).astype(np.uint8)


def scene_points(scene: SceneData, color: str = "rgb", max_points: int = 300_000
                 ) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) float64 and colours (N, 3) uint8 of every view's depth pixels.
    ``color``: "rgb" (the render) or "person" (instance colour, background grey)."""
    if color not in ("rgb", "person"):
        raise ValueError(f"color must be 'rgb' or 'person', got {color!r}")
    for rec in scene.record["views"]:
        if "K" not in rec or "cam2world" not in rec:
            raise ShardFormatError(f"{scene_key(scene.index)}: view {rec['name']} has no K or cam2world")
    total = sum(int((v.depth > 0).sum()) for v in scene.views)
    stride = max(1, int(np.ceil(np.sqrt(total / max_points))))
    points, colours = [], []
    for rec, view in zip(scene.record["views"], scene.views):
        h, w = view.depth.shape
        v, u = np.mgrid[0:h:stride, 0:w:stride]
        u, v = u.ravel(), v.ravel()
        keep = view.depth[v, u] > 0
        u, v = u[keep], v[keep]
        points.append(backproject(view.depth, np.asarray(rec["K"], float),
                                  np.asarray(rec["cam2world"], float), u, v))
        if color == "rgb":
            colours.append(_as_srgb8(view.rgb)[v, u][..., :3])
        else:
            inst = view.inst[v, u]
            colours.append(np.where((inst > 0)[:, None], colorize_labels(inst[None])[0], 128))
    return np.concatenate(points), np.concatenate(colours).astype(np.uint8)


def write_scene_previews(out_dir: str | Path, folder: str | Path, indices: list[int] | None = None,
                         count: int = 3, max_views: int = 8, color: str = "rgb") -> list[Path]:
    """Per scene ``scene-NNNNNNN.png`` (:func:`scene_sheet`) and ``scene-NNNNNNN.ply`` (the
    point cloud of :func:`scene_points`) in ``folder``; returns the paths written."""
    import trimesh

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for scene in find_scenes(out_dir, indices, count):
        key = scene_key(scene.index)
        buf = io.BytesIO()
        scene_sheet(scene, max_views).save(buf, format="PNG")
        atomic_write_bytes(folder / f"{key}.png", buf.getvalue())
        points, colours = scene_points(scene, color)
        cloud = trimesh.PointCloud(points, colors=np.concatenate(
            [colours, np.full((len(colours), 1), 255, np.uint8)], axis=1))
        atomic_write_bytes(folder / f"{key}.ply", cloud.export(file_type="ply"))
        written += [folder / f"{key}.png", folder / f"{key}.ply"]
    return written
