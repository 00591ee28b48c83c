"""A hamgen dataset as COCO annotations (``docs/coco.md``): instances (RLE of the exact instance
mask), person keypoints (COCO-17) and DensePose (the COCO-DensePose fields), the format
Detectron2, mmpose and DensePose's loaders read, plus the RGB images.

Read from the shards alone, one scene at a time, one view decoded at a time: images and
annotations go to two temporary files as they are made and are joined into the final JSON at the
end, so memory does not grow with the dataset.

Conventions: a COCO ``bbox`` is ``[x, y, w, h]`` in pixel edges (pixel column c spans
[c, c + 1]); keypoints are in our ``K`` convention, pixel centres at integers, which is what
COCO's integer keypoint labels mean. DensePose point coordinates ``dp_x``, ``dp_y`` are in
[0, 256] across the box, ``dp_masks`` 256 x 256 masks over the box, as in DensePose-COCO.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from datagen.atomic import atomic_open, atomic_write_bytes
from datagen.dataset.format import (
    DP_CHANNELS,
    FORMAT,
    PART_CHANNEL,
    RGB_MEMBER,
    TEMPLATE_CHANNELS,
    SceneSample,
    ShardFormatError,
    ViewData,
    view_member,
)
from datagen.dataset.shards import iter_samples, load_manifest, shard_paths
from datagen.seeds import Seeds

PERSON_CATEGORY_ID = 1
COCO_KEYPOINT_NAMES = (
    "nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder", "right_shoulder",
    "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip", "right_hip",
    "left_knee", "right_knee", "left_ankle", "right_ankle",
)
# COCO's person skeleton, 1-based keypoint indices (as in person_keypoints_*.json).
COCO_SKELETON = (
    (16, 14), (14, 12), (17, 15), (15, 13), (12, 13), (6, 12), (7, 13), (6, 7), (6, 8), (7, 9),
    (8, 10), (9, 11), (2, 3), (1, 2), (1, 3), (2, 4), (3, 5), (4, 6), (5, 7),
)
# Anny's 6 foot keypoints after the COCO-17, for datasets whose dataset.json predates joint_names.
FOOT_KEYPOINT_NAMES = ("left_big_toe", "right_big_toe", "left_small_toe", "right_small_toe",
                       "left_heel", "right_heel")
# DensePose's 14 coarse parts (dp_masks) and the coarse part of each fine part I (index I, 0 = none).
COARSE_PART_NAMES = (
    "torso", "right_hand", "left_hand", "left_foot", "right_foot", "upper_leg_right",
    "upper_leg_left", "lower_leg_right", "lower_leg_left", "upper_arm_left", "upper_arm_right",
    "lower_arm_left", "lower_arm_right", "head",
)
COARSE_OF_PART = np.array([0, 1, 1, 2, 3, 4, 5, 6, 7, 6, 7, 8, 9, 8, 9, 10, 11, 10, 11, 12, 13,
                           12, 13, 14, 14], dtype=np.uint8)
DP_MASK_SIZE = 256
DEFAULT_DP_POINTS = 100
DEFAULT_MIN_PIXELS = 100
ImageMode = Literal["copy", "link"]
SmallMode = Literal["crowd", "skip"]
_U, _V = DP_CHANNELS.index("U"), DP_CHANNELS.index("V")
_I = DP_CHANNELS.index(PART_CHANNEL)
_TEMPLATE = slice(0, len(TEMPLATE_CHANNELS))
# View names become parts of image file names.
SAFE_NAME = re.compile(r"[A-Za-z0-9_-]+")


class CocoExportError(ValueError):
    """A dataset or an option the export cannot use; the message names it."""


# ------------------------------------------------------------------ masks

def encode_rle(mask: np.ndarray) -> dict[str, Any]:
    """COCO's compressed RLE of an H x W mask (``{"size": [H, W], "counts": str}``): run lengths
    in column-major order starting with a run of zeros, from the fourth on each coded relative to
    the one two before, in 5-bit groups as pycocotools' ``rleToString`` does (ASCII 48..111)."""
    h, w = mask.shape
    flat = np.asarray(mask, dtype=bool).ravel(order="F")
    edges = np.flatnonzero(flat[1:] != flat[:-1]) + 1
    counts = np.diff(np.concatenate([[0], edges, [flat.size]])).astype(np.int64)
    if flat.size and flat[0]:
        counts = np.concatenate([[0], counts])
    x = counts.copy()
    x[3:] -= counts[1:-2]  # from the fourth run on (pycocotools' `i > 2`)
    shifts = 5 * np.arange(13, dtype=np.int64)  # 13 groups of 5 bits hold any int64
    groups = (x[:, None] >> shifts) & 0x1F
    rest = x[:, None] >> (shifts + 5)
    more = np.where(groups & 0x10, rest != -1, rest != 0)
    used = np.arange(13) <= np.argmin(more, axis=1)[:, None]  # up to the first group with no more
    chars = (groups | (more << 5)) + 48
    return {"size": [int(h), int(w)], "counts": chars[used].astype(np.uint8).tobytes().decode("ascii")}


def mask_bbox(mask: np.ndarray) -> list[int]:
    """``[x, y, w, h]`` of an H x W mask's pixels in pixel edges (pycocotools' ``toBbox``);
    zeros for an empty mask."""
    cols, rows = np.flatnonzero(mask.any(axis=0)), np.flatnonzero(mask.any(axis=1))
    if not cols.size:
        return [0, 0, 0, 0]
    return [int(cols[0]), int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1)]


# ------------------------------------------------------------------ keypoints

@dataclasses.dataclass(frozen=True)
class KeypointLayout:
    """Where COCO's 17 keypoints and the extra foot keypoints sit in our 23 (indices into
    ``keypoints2d``)."""

    coco: tuple[int, ...]
    foot: tuple[int, ...]
    foot_names: tuple[str, ...]

    @classmethod
    def from_joint_names(cls, names: Sequence[str] | None) -> KeypointLayout:
        """From ``dataset.json``'s ``joint_names``; without them, COCO-17 first, then the feet."""
        if not names:
            return cls(tuple(range(17)), tuple(range(17, 23)), FOOT_KEYPOINT_NAMES)
        names = list(names)
        missing = [n for n in COCO_KEYPOINT_NAMES if n not in names]
        if missing:
            raise CocoExportError(f"dataset.json joint_names lack COCO keypoints {', '.join(missing)}")
        foot = tuple(i for i, n in enumerate(names) if n not in COCO_KEYPOINT_NAMES)
        return cls(tuple(names.index(n) for n in COCO_KEYPOINT_NAMES), foot,
                   tuple(names[i] for i in foot))


def coco_keypoints(points: Sequence[Sequence[float]], indices: Sequence[int]) -> tuple[list[float], int]:
    """Flat ``[x, y, v] * len(indices)`` of our ``[u, v, visible]`` keypoints (23 x 3) at
    ``indices``, and how many are labelled (v > 0). Visibility is COCO's already (0 outside the
    image, 1 inside but occluded, 2 visible); an unlabelled point is written as 0, 0, 0."""
    flat: list[float] = []
    labelled = 0
    for i in indices:
        u, v, vis = points[i]
        vis = int(vis)
        if vis not in (0, 1, 2):
            raise CocoExportError(f"keypoint visibility {vis} is not 0, 1 or 2")
        if vis:
            flat += [round(float(u), 3), round(float(v), 3), vis]
            labelled += 1
        else:
            flat += [0.0, 0.0, 0]
    return flat, labelled


# ------------------------------------------------------------------ DensePose

def densepose_fields(body: np.ndarray, dp: np.ndarray, bbox: Sequence[int], rng: np.random.Generator,
                     points: int) -> dict[str, Any] | None:
    """The COCO-DensePose fields of one person: ``body`` H x W bool (the person's bare-body
    pixels), ``dp`` H x W x 6 (:data:`DP_CHANNELS`), ``bbox`` its COCO box. ``dp_I``, ``dp_U``,
    ``dp_V`` and ``hamgen_dp_template`` (N x 3) at up to ``points`` body pixels drawn from ``rng``
    without replacement, ``dp_x``, ``dp_y`` their pixel centres in [0, 256] across the box;
    ``dp_masks`` the 14 coarse parts as RLE of 256 x 256 masks over the box (``[]`` for an absent
    part). None when no body pixel has a part."""
    part = dp[..., _I]
    on_body = body & (part > 0)
    rows, cols = np.nonzero(on_body)
    if not rows.size:
        return None
    take = np.sort(rng.choice(rows.size, size=min(points, rows.size), replace=False))
    rows, cols = rows[take], cols[take]
    x0, y0, w, h = bbox
    values = dp[rows, cols]
    fields: dict[str, Any] = {
        "dp_x": [round(float(x), 3) for x in (cols + 0.5 - x0) * DP_MASK_SIZE / w],
        "dp_y": [round(float(y), 3) for y in (rows + 0.5 - y0) * DP_MASK_SIZE / h],
        "dp_I": [float(i) for i in values[:, _I]],
        "dp_U": [round(float(u), 6) for u in values[:, _U]],
        "dp_V": [round(float(v), 6) for v in values[:, _V]],
        "hamgen_dp_template": np.round(values[:, _TEMPLATE], 6).tolist(),
    }
    # Nearest pixel of each of the box's 256 x 256 cells (cell centres mapped into the box).
    grid = (np.arange(DP_MASK_SIZE) + 0.5) / DP_MASK_SIZE
    ys = np.clip(np.floor(y0 + grid * h).astype(int), 0, body.shape[0] - 1)
    xs = np.clip(np.floor(x0 + grid * w).astype(int), 0, body.shape[1] - 1)
    fine = np.where(on_body, part, 0).astype(np.int64)[np.ix_(ys, xs)]
    if fine.max() >= len(COARSE_OF_PART):
        raise CocoExportError(f"DensePose part {int(fine.max())} is not one of DensePose's 24")
    coarse = COARSE_OF_PART[fine]
    fields["dp_masks"] = [encode_rle(coarse == k) if (coarse == k).any() else []
                          for k in range(1, len(COARSE_PART_NAMES) + 1)]
    return fields


# ------------------------------------------------------------------ the export

@dataclasses.dataclass
class CocoExportSummary:
    """What one dataset's export wrote and left out."""

    split: str
    annotations_path: Path
    images_dir: Path | None
    images: int = 0
    annotations: int = 0
    crowd: int = 0  # persons below the size threshold, written as iscrowd 1 (ignored by evaluation)
    small_skipped: int = 0  # persons below the threshold, not written (small="skip")
    hidden: int = 0  # persons of the record with no pixel in the view
    densepose: int = 0  # annotations with DensePose points

    def text(self) -> str:
        return (f"{self.split}: {self.images} images, {self.annotations} person annotations "
                f"({self.crowd} small as iscrowd, {self.densepose} with DensePose); skipped "
                f"{self.hidden} hidden and {self.small_skipped} small -> {self.annotations_path}")


class _JsonArrayFile:
    """A JSON array written one element at a time to a temporary file."""

    def __init__(self, folder: Path) -> None:
        self.file = tempfile.TemporaryFile("w+", dir=folder, encoding="utf-8")  # noqa: SIM115
        self.count = 0

    def add(self, obj: dict[str, Any]) -> None:
        text = json.dumps(obj, separators=(",", ":"), allow_nan=False)  # NaN is not JSON
        self.file.write(("," if self.count else "") + text)
        self.count += 1

    def copy_to(self, out) -> None:
        self.file.seek(0)
        out.write("[")
        shutil.copyfileobj(self.file, out)
        out.write("]")

    def close(self) -> None:
        self.file.close()


def _view_indices(sample: SceneSample, views: Sequence[str] | None) -> list[int]:
    names = [v["name"] for v in sample.view_records]
    if views is None:
        return list(range(len(names)))
    picked = []
    for view in views:
        if view in names:
            picked.append(names.index(view))
        elif view.isdigit() and int(view) < len(names):
            picked.append(int(view))
        else:
            raise CocoExportError(f"{sample.key}: no view {view!r} (it has {', '.join(names)})")
    return sorted(set(picked))


def _header(manifest: dict[str, Any], split: str, layout: KeypointLayout) -> dict[str, Any]:
    info = {"description": f"hamgen dataset {manifest.get('name', split)} as COCO",
            "version": FORMAT, "hamgen_split": split,
            "hamgen_recipe_sha256": manifest.get("recipe_sha256"),
            "hamgen_part_names": manifest.get("part_names"),
            "hamgen_template_box": manifest.get("template_box")}
    category = {"id": PERSON_CATEGORY_ID, "name": "person", "supercategory": "person",
                "keypoints": list(COCO_KEYPOINT_NAMES),
                "skeleton": [list(edge) for edge in COCO_SKELETON],
                "hamgen_foot_keypoints": list(layout.foot_names),
                "hamgen_dp_coarse_parts": list(COARSE_PART_NAMES)}
    return {"info": info, "licenses": [], "categories": [category]}


class _Exporter:
    """One dataset's export: images and annotations appended scene by scene."""

    def __init__(self, summary: CocoExportSummary, layout: KeypointLayout, *, views, images: ImageMode,
                 min_pixels: int, small: SmallMode, dp_points: int) -> None:
        self.summary = summary
        self.layout = layout
        self.views, self.images_mode = views, images
        self.min_pixels, self.small, self.dp_points = min_pixels, small, dp_points
        folder = summary.annotations_path.parent
        self.keys: set[str] = set()  # scene keys seen: one image file per scene and view
        self.image_list = _JsonArrayFile(folder)
        self.annotation_list = _JsonArrayFile(folder)

    def add_scene(self, sample: SceneSample, shard: str) -> None:
        if sample.key in self.keys:
            raise CocoExportError(f"{shard}: {sample.key} appears twice in the dataset")
        self.keys.add(sample.key)
        try:
            self._add_views(sample, shard)
        except (CocoExportError, ShardFormatError):
            raise
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise CocoExportError(f"{shard}: {sample.key}: unusable scene record or map ({exc!r})") from exc

    def _add_views(self, sample: SceneSample, shard: str) -> None:
        record = sample.record
        names = [v["name"] for v in sample.view_records]
        bad = [n for n in names if not isinstance(n, str) or not SAFE_NAME.fullmatch(n)]
        if bad or len(set(names)) != len(names):
            raise CocoExportError(f"{shard}: {sample.key}: view names must be distinct and of letters, "
                                  f"digits, - and _ (got {names!r})")
        for i in _view_indices(sample, self.views):
            meta = sample.view_records[i]
            view = sample.view(i, linear=False)
            self.summary.images += 1
            image_id = self.summary.images
            file_name = f"{sample.key}_{view.name}.png"
            member = view_member(view.name, RGB_MEMBER)
            image = {"id": image_id, "file_name": file_name, "width": int(view.rgb.shape[1]),
                     "height": int(view.rgb.shape[0]), "hamgen_scene": sample.index,
                     "hamgen_view": view.name, "hamgen_K": meta.get("K"),
                     "hamgen_cam2world": meta.get("cam2world"), "hamgen_shard": shard}
            if self.images_mode == "link":
                image["hamgen_member"] = f"{sample.key}.{member}"
            else:
                atomic_write_bytes(self.summary.images_dir / file_name, sample.members[member])
            self.image_list.add(image)
            for person in record.get("persons", []):
                self._add_person(record, sample, i, view, person, image_id)

    def _add_person(self, record, sample: SceneSample, view_index: int, view: ViewData,
                    person: dict[str, Any], image_id: int) -> None:
        pid = int(person["id"])
        mask = view.inst == pid
        area = int(mask.sum())
        if area == 0:
            self.summary.hidden += 1
            return
        small = area < self.min_pixels
        if small and self.small == "skip":
            self.summary.small_skipped += 1
            return
        points = person.get("keypoints2d", {}).get(view.name)
        if points is None or len(points) <= max(self.layout.coco + self.layout.foot):
            raise CocoExportError(f"{sample.key} person {pid}: no keypoints2d for view {view.name}")
        keypoints, labelled = coco_keypoints(points, self.layout.coco)
        foot, _ = coco_keypoints(points, self.layout.foot)
        body = view.body == pid
        bbox = mask_bbox(mask)
        self.summary.annotations += 1
        self.summary.crowd += int(small)
        annotation = {"id": self.summary.annotations, "image_id": image_id,
                      "category_id": PERSON_CATEGORY_ID, "segmentation": encode_rle(mask),
                      "area": area, "bbox": bbox, "iscrowd": int(small), "keypoints": keypoints,
                      "num_keypoints": labelled, "hamgen_person": pid,
                      "hamgen_body_segmentation": encode_rle(body), "hamgen_body_area": int(body.sum()),
                      "hamgen_foot_keypoints": foot}
        seed = int(record.get("seed", sample.index))
        rng = Seeds(seed).rng("export", "coco", "densepose", view_index, pid)
        dp = densepose_fields(body, view.dp, bbox, rng, self.dp_points) if self.dp_points else None
        if dp is not None:
            self.summary.densepose += 1
            annotation.update(dp)
        self.annotation_list.add(annotation)

    def finish(self, header: dict[str, Any]) -> None:
        head = json.dumps(header, separators=(",", ":"))
        with atomic_open(self.summary.annotations_path, "w", encoding="utf-8") as out:
            out.write(head[:-1] + ',"images":')
            self.image_list.copy_to(out)
            out.write(',"annotations":')
            self.annotation_list.copy_to(out)
            out.write("}\n")

    def close(self) -> None:
        self.image_list.close()
        self.annotation_list.close()


def _progress(total: int, enabled: bool, desc: str):
    from tqdm import tqdm

    return tqdm(total=total, unit="scene", desc=desc, disable=not enabled, dynamic_ncols=True,
                mininterval=1.0, file=sys.stderr)


def _samples(dataset: Path) -> Iterator[tuple[str, SceneSample]]:
    for path in shard_paths(dataset):
        for sample in iter_samples(path):
            yield path.name, sample


def export_dataset(dataset: str | Path, out: str | Path, *, split: str | None = None,
                   views: Sequence[str] | None = None, images: ImageMode = "copy",
                   min_pixels: int = DEFAULT_MIN_PIXELS, small: SmallMode = "crowd",
                   dp_points: int = DEFAULT_DP_POINTS, progress: bool = False) -> CocoExportSummary:
    """Export one hamgen dataset to ``out/annotations/<split>.json`` (``split`` defaults to the
    dataset folder's name) and, with ``images="copy"``, its RGB views to ``out/images/<split>/``
    (the PNG bytes of the shard). ``images="link"`` writes no pixels: each image names its shard
    and tar member (``hamgen_shard``, ``hamgen_member``). ``views``: view names or indices
    (default all). A person with fewer than ``min_pixels`` instance pixels is written with
    ``iscrowd`` 1 (``small="crowd"``, COCO's ignore region) or left out (``"skip"``); one with
    none in a view is left out. ``dp_points``: DensePose points per person (0: no DensePose)."""
    dataset, out = Path(dataset), Path(out)
    if images not in ("copy", "link"):
        raise CocoExportError(f"images must be copy or link, got {images!r}")
    if small not in ("crowd", "skip"):
        raise CocoExportError(f"small must be crowd or skip, got {small!r}")
    if min_pixels < 0 or dp_points < 0:
        raise CocoExportError("min_pixels and dp_points must be >= 0")
    manifest = load_manifest(dataset)
    split = split or dataset.resolve().name
    layout = KeypointLayout.from_joint_names(manifest.get("joint_names"))
    (out / "annotations").mkdir(parents=True, exist_ok=True)
    images_dir = out / "images" / split if images == "copy" else None
    if images_dir is not None:
        images_dir.mkdir(parents=True, exist_ok=True)
    summary = CocoExportSummary(split, out / "annotations" / f"{split}.json", images_dir)
    exporter = _Exporter(summary, layout, views=views, images=images, min_pixels=min_pixels,
                         small=small, dp_points=dp_points)
    try:
        with _progress(int(manifest.get("scenes", 0)) or None, progress, split) as bar:
            for shard, sample in _samples(dataset):
                exporter.add_scene(sample, shard)
                bar.update()
        exporter.finish(_header(manifest, split, layout))
    finally:
        exporter.close()
    return summary


def export_coco(datasets: Sequence[str | Path], out: str | Path, **options) -> list[CocoExportSummary]:
    """Export each dataset (one per split, named after its folder) into ``out``; ``options`` as
    :func:`export_dataset`. Two datasets of one folder name are an error."""
    splits = [Path(d).resolve().name for d in datasets]
    twice = sorted({s for s in splits if splits.count(s) > 1})
    if twice:
        raise CocoExportError(f"two datasets would both be split {', '.join(twice)}: rename a folder")
    return [export_dataset(d, out, split=s, **options) for d, s in zip(datasets, splits)]
