"""``hamgen stats``: what a dataset holds, as a table and a plot.

Per scene: persons, views, camera baselines (distance between every two camera centres),
co-visibility (``record["covisibility"]`` when the generator wrote it, else computed from depth).
Per view: depth range, share of pixels without depth, visible person pixels; per person and view:
its visible pixels.
"""

from __future__ import annotations

import dataclasses
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from datagen.atomic import atomic_write_bytes
from datagen.dataset.format import (
    ShardFormatError,
)
from datagen.dataset.shards import SceneSample, iter_samples, load_manifest, shard_paths
from datagen.geometry import reprojection_agreement

CAMERA_KEYS = ("K", "cam2world")


@dataclasses.dataclass
class Stats:
    shards: int = 0
    scenes: int = 0
    views: int = 0
    # One value per scene, view, person-in-view or camera pair (see the module docstring).
    series: dict[str, list[float]] = dataclasses.field(default_factory=lambda: {
        "persons per scene": [], "views per scene": [],
        "person pixels per view (%)": [], "pixels per visible person": [],
        "depth min (m)": [], "depth max (m)": [], "no-depth pixels (%)": [],
        "camera baseline (m)": [], "co-visibility": []})
    covisibility_source: str = "none"

    def add_scene(self, record: dict[str, Any], views) -> None:
        self.scenes += 1
        self.views += len(views)
        s = self.series
        ids = [int(p["id"]) for p in record.get("persons", [])]
        s["persons per scene"].append(len(ids))
        s["views per scene"].append(len(views))
        for view in views:
            inst, depth = view.inst, view.depth
            s["person pixels per view (%)"].append(100.0 * float((inst > 0).mean()))
            counts = np.bincount(inst.ravel().astype(np.int64), minlength=max(ids, default=0) + 1)
            s["pixels per visible person"] += [float(counts[i]) for i in ids
                                               if i < len(counts) and counts[i] > 0]
            valid = depth[depth > 0]
            if valid.size:
                s["depth min (m)"].append(float(valid.min()))
                s["depth max (m)"].append(float(valid.max()))
            s["no-depth pixels (%)"].append(100.0 * float((depth <= 0).mean()))
        centres = np.array([np.asarray(v["cam2world"], float)[:3, 3]
                            for v in record.get("views", [])]).reshape(-1, 3)
        n = len(centres)
        for i in range(n):
            for j in range(i + 1, n):
                s["camera baseline (m)"].append(float(np.linalg.norm(centres[i] - centres[j])))
        matrix = record.get("covisibility")
        if matrix is not None:
            self.covisibility_source = "scene records"
        elif n > 1:
            matrix = _covisibility_from_depth(record, views)
            self.covisibility_source = "computed from depth"
        if matrix is not None:
            m = np.asarray(matrix, float)
            s["co-visibility"] += m[~np.eye(len(m), dtype=bool)].tolist()

    def table(self) -> str:
        lines = [(f"{self.shards} shard(s), {self.scenes} scene(s), {self.views} view(s); "
                  f"co-visibility: {self.covisibility_source}"),
                 (f"{'quantity':<28}{'n':>7}{'mean':>10}{'min':>10}{'p5':>10}{'median':>10}"
                  f"{'p95':>10}{'max':>10}")]
        for name, values in self.series.items():
            if not values:
                lines.append(f"{name:<28}{0:>7}" + f"{'-':>10}" * 6)
                continue
            a = np.asarray(values, float)
            p5, p50, p95 = np.percentile(a, [5, 50, 95])
            lines.append(f"{name:<28}{a.size:>7}{a.mean():>10.3g}{a.min():>10.3g}{p5:>10.3g}"
                         f"{p50:>10.3g}{p95:>10.3g}{a.max():>10.3g}")
        return "\n".join(lines)

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"shards": self.shards, "scenes": self.scenes, "views": self.views,
                               "covisibility_source": self.covisibility_source}
        for name, values in self.series.items():
            a = np.asarray(values, float)
            out[name] = ({"n": int(a.size), "mean": float(a.mean()), "min": float(a.min()),
                          "median": float(np.median(a)), "max": float(a.max())}
                         if a.size else {"n": 0})
        return out


def _covisibility_from_depth(record: dict[str, Any], views, stride: int = 4) -> np.ndarray:
    """(N, N): share of view i's depth pixels (on a ``stride`` grid) that view j sees too,
    for datasets written before the scene records carried ``covisibility``."""
    n = len(views)
    cams = [(np.asarray(r["K"], float), np.asarray(r["cam2world"], float))
            for r in record["views"]]
    out = np.eye(n)
    for i in range(n):
        h, w = views[i].depth.shape
        v, u = np.mgrid[0:h:stride, 0:w:stride]
        for j in range(n):
            if i == j:
                continue
            result = reprojection_agreement(views[i].depth, *cams[i], views[j].depth, *cams[j],
                                            u.ravel(), v.ravel())
            out[i, j] = result.agree / result.sampled if result.sampled else 0.0
    return out


def _decode_with_cameras(sample: SceneSample):
    """The decoded scene; a view record without a camera is a :class:`ShardFormatError`."""
    for i, view in enumerate(sample.view_records):
        lacking = [k for k in CAMERA_KEYS if k not in view]
        if lacking:
            raise ShardFormatError(f"{sample.key}: view {i} ({view['name']}) has no {', '.join(lacking)}")
    return sample.decode()


def dataset_stats(out_dir: str | Path, max_scenes: int | None = None) -> Stats:
    out = Path(out_dir)
    stats = Stats()
    for path in shard_paths(out):
        stats.shards += 1
        for sample in iter_samples(path):
            if max_scenes is not None and stats.scenes >= max_scenes:
                return stats
            scene = _decode_with_cameras(sample)
            stats.add_scene(scene.record, scene.views)
    return stats


def plot(stats: Stats, title: str = "") -> bytes:
    """PNG bytes: one histogram per series."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(stats.series)
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.9 * rows))
    for ax, name in zip(axes.ravel(), names):
        values = np.asarray(stats.series[name], float)
        if values.size:
            integer = name in ("persons per scene", "views per scene")
            bins = (np.arange(values.min() - 0.5, values.max() + 1.5) if integer
                    else min(30, max(5, values.size // 3)))
            ax.hist(values, bins=bins, color="#3b7dd8", edgecolor="white")
            ax.axvline(np.median(values), color="#d83b3b", lw=1)
        else:
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(f"{name} (n={values.size})", fontsize=9)
        ax.tick_params(labelsize=8)
    for ax in axes.ravel()[len(names):]:
        ax.axis("off")
    fig.suptitle(title or f"{stats.scenes} scenes, {stats.views} views", fontsize=11)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def write_stats(out_dir: str | Path, plot_path: str | Path | None = None,
                json_path: str | Path | None = None, max_scenes: int | None = None) -> Stats:
    stats = dataset_stats(out_dir, max_scenes)
    if plot_path is not None:
        name = load_manifest(out_dir).get("name", "")
        Path(plot_path).parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(plot_path, plot(stats, f"{name}: {stats.scenes} scenes, "
                                                  f"{stats.views} views"))
    if json_path is not None:
        atomic_write_bytes(json_path, (json.dumps(stats.summary(), indent=2) + "\n").encode())
    return stats
