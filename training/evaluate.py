"""``hamtrain eval``: the paper's metrics on held-out hamgen scenes with known ground truth.

Each scene's views are brought to the model's resolution (the loader's resize + centre crop, with
``K`` adjusted), reconstructed by :func:`training.infer.reconstruct` (all pairs, global alignment,
fusion, Anny fitting), and compared with the ground truth:

- multi-view depth: ``rel`` and ``tau`` (inlier ratio at 1.03) per view after median scaling
  (robustmvd), averaged over views;
- relative pose over all view pairs: RRA@15, RTA@15, mAA(30) (CO3D protocol);
- cameras: TE / s-TE (metres), AE (degrees), CCA@10 / s-CCA@10 (HSfM protocol,
  :mod:`training.metrics.cameras`);
- persons: predicted persons matched to true ones by the Hungarian algorithm on instance-mask IoU
  pooled over the views; fitted COCO-23 joints against the scene record's ``joints3d`` (in a
  video scene, where people move, those of the frame the first view shows):
  W-MPJPE (after the Sim(3) that aligns the predicted camera centres to the true ones: our
  reconstructions are up to scale), GA-MPJPE, PA-MPJPE (:mod:`training.metrics.persons`);
- human heads: instance IoU (scene-consistent IDs over all views), body-mask IoU, and DensePose
  error (metres on the template) on the true body pixels.

``--untrained`` adds a column for the same architecture freshly initialised, ``--oracle`` one for
ground-truth pair predictions (:class:`training.fusion.oracle.OracleModel`): what alignment,
fusion and fitting lose even when the network is perfect.

Per-scene numbers and the means (NaN-aware: a scene without persons adds no person metric) go to
``eval.json``; ``eval.md`` is the Markdown table.
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch

from datagen.atomic import atomic_write_bytes, atomic_write_json
from datagen.dataset.format import TEMPLATE_CHANNELS
from datagen.dataset.shards import ShardFormatError, iter_dataset
from training.data.geometry import crop_resize_plan
from training.fitting import AnnyFitter
from training.fusion.geometry import umeyama
from training.fusion.oracle import OracleModel
from training.infer import Reconstruction, model_resolution, reconstruct
from training.metrics import (
    camera_metrics,
    densepose_error,
    depth_metrics,
    instance_iou,
    iou_matrix,
    mask_iou,
    match_by_overlap,
    person_metrics,
    relative_pose_metrics,
)

# (key, label, better) in table order; better: "low" or "high".
TABLE_ROWS = [
    ("depth_rel", "depth rel", "low"), ("depth_tau", "depth τ@1.03", "high"),
    ("RRA@15", "RRA@15", "high"), ("RTA@15", "RTA@15", "high"), ("mAA(30)", "mAA(30)", "high"),
    ("TE", "TE (m)", "low"), ("s-TE", "s-TE (m)", "low"), ("AE", "AE (°)", "low"),
    ("CCA@10", "CCA@10", "high"), ("s-CCA@10", "s-CCA@10", "high"),
    ("W-MPJPE", "W-MPJPE (m, Sim(3) world)", "low"), ("GA-MPJPE", "GA-MPJPE (m)", "low"),
    ("PA-MPJPE", "PA-MPJPE (m)", "low"),
    ("instance_iou", "instance IoU", "high"), ("body_iou", "body-mask IoU", "high"),
    ("densepose_err", "DensePose error (m)", "low"),
    ("persons_found", "persons matched / true", "high"), ("persons_fitted", "persons fitted / true", "high"),
    ("seconds", "seconds per scene", "low"),
]


def iter_scenes(data_dir: str | Path, resolution: tuple[int, int], max_scenes: int | None = None
                ) -> Iterator[dict[str, Any]]:
    """Ground truth of each scene at ``resolution`` (W, H): ``key``, ``names``, ``rgb`` (N,H,W,3)
    uint8, ``depth`` (N,H,W), ``K`` (N,3,3), ``cam2world`` (N,4,4), ``inst`` (N,H,W), ``body``
    (N,H,W) bool, ``dp`` (N,H,W,3), ``joints`` person id -> (23, 3) world."""
    samples = iter_dataset(data_dir)
    for sample in samples if max_scenes is None else itertools.islice(samples, max_scenes):
        metas = sample.view_records
        views = [sample.view(i, dp_channels=TEMPLATE_CHANNELS, linear=False) for i in range(len(metas))]
        gt: dict[str, list] = {k: [] for k in ("rgb", "depth", "K", "cam2world", "inst", "body", "dp")}
        for meta, view in zip(metas, views):
            h, w = view.depth.shape
            plan = crop_resize_plan((w, h), resolution)
            gt["rgb"].append(plan.resample_rgb(view.rgb))
            gt["depth"].append(plan.resample_nearest(view.depth).astype(np.float64))
            gt["K"].append(plan.intrinsics(np.asarray(meta["K"], np.float64)))
            gt["cam2world"].append(np.asarray(meta["cam2world"], np.float64))
            gt["inst"].append(plan.resample_nearest(view.inst).astype(np.int64))
            gt["body"].append(plan.resample_nearest(view.body) > 0)
            gt["dp"].append(plan.resample_nearest(view.template).astype(np.float64))
        out = {k: np.stack(v) for k, v in gt.items()}
        out["depth"] = np.where(np.isfinite(out["depth"]), out["depth"], 0.0)
        out["key"] = sample.key
        out["names"] = [v.name for v in views]
        frame = int(metas[0].get("frame", 0)) if metas else 0
        out["joints"] = {int(p["id"]): joints_at_frame(p, frame) for p in sample.record.get("persons", [])}
        yield out


def joints_at_frame(person: dict[str, Any], frame: int) -> np.ndarray:
    """(23, 3) world joints of a scene record's person as video frame ``frame`` shows them: its
    ``frames`` entry of that frame when it moves (the last one past its clip), else ``joints3d``."""
    frames = person.get("frames") or []
    if not frames:
        return np.asarray(person["joints3d"], np.float64)
    by_frame = {int(f["frame"]): f for f in frames}
    chosen = by_frame.get(frame, frames[min(frame, len(frames) - 1)])
    return np.asarray(chosen["joints3d"], np.float64)


def nanmean(values: list[float]) -> float:
    vals = [v for v in values if v is not None and not math.isnan(v)]
    return float(np.mean(vals)) if vals else float("nan")


def scene_metrics(rec: Reconstruction, gt: dict[str, Any]) -> dict[str, float]:
    """All metrics of one reconstructed scene against its ground truth (see the module docstring)."""
    al = rec.alignment
    m: dict[str, float] = {}
    depth = [depth_metrics(al.depth[n], gt["depth"][n]) for n in range(len(al.depth))]
    m["depth_rel"] = nanmean([d["rel"] for d in depth])
    m["depth_tau"] = nanmean([d["tau"] for d in depth])
    m.update({k: v for k, v in relative_pose_metrics(al.cam2world, gt["cam2world"]).items()
              if k in ("RRA@15", "RTA@15", "mAA(30)")})
    m.update(camera_metrics(al.cam2world, gt["cam2world"]))
    labels = rec.association.labels
    m["instance_iou"] = instance_iou(labels, gt["inst"])
    m["body_iou"] = mask_iou((rec.body_prob > 0.5) & (labels > 0), gt["body"])
    m["densepose_err"] = densepose_error(rec.densepose, gt["dp"], gt["body"])
    # Persons: match by pooled mask IoU, then joints of the matched, fitted persons.
    overlap, pids, gids = iou_matrix(labels, gt["inst"])
    matches = [(pids[r], gids[c]) for r, c in match_by_overlap(overlap)]
    true_ids = [g for g in gt["joints"] if (gt["inst"] == g).any()]
    fitted = [(p, g) for p, g in matches if p in rec.persons and g in gt["joints"]]
    m["persons_found"] = len(matches) / len(true_ids) if true_ids else float("nan")
    m["persons_fitted"] = len(fitted) / len(true_ids) if true_ids else float("nan")
    if fitted:
        pred = np.stack([rec.persons[p].joints for p, _ in fitted])
        true = np.stack([gt["joints"][g] for _, g in fitted])
        world = umeyama(al.cam2world[:, :3, 3], gt["cam2world"][:, :3, 3])
        m.update(person_metrics(pred, true, world_sim=world))
    else:
        m.update({"W-MPJPE": float("nan"), "GA-MPJPE": float("nan"), "PA-MPJPE": float("nan")})
    return m


def oracle_for(gt: dict[str, Any]) -> OracleModel:
    """The ground-truth stand-in network of one scene (:class:`training.fusion.oracle.OracleModel`)."""
    queries = max(8, len(gt["joints"]), int(gt["inst"].max()))
    return OracleModel(gt["names"], gt["depth"], gt["K"], gt["cam2world"], gt["inst"], gt["body"], gt["dp"],
                       queries=queries)


def evaluate_model(model: torch.nn.Module | None, data_dir: str | Path, resolution: tuple[int, int], *,
                   max_scenes: int | None = None, fitter: AnnyFitter | None = None, log=None,
                   **kwargs: Any) -> dict[str, Any]:
    """Reconstruct and score every scene (or the first ``max_scenes``); ``kwargs`` go to
    :func:`training.infer.reconstruct`. ``model=None`` uses each scene's :func:`oracle_for` (the
    pipeline's error floor). Returns ``{"scenes": [...], "mean": {...}}``."""
    fit = kwargs.get("fit", True)
    fitter = fitter or (AnnyFitter() if fit else None)
    scenes = []
    for gt in iter_scenes(data_dir, resolution, max_scenes):
        t0 = time.perf_counter()
        net = model if model is not None else oracle_for(gt)
        rec = reconstruct(net, gt["rgb"], gt["names"], fitter=fitter, **kwargs)
        metrics = scene_metrics(rec, gt)
        metrics["seconds"] = time.perf_counter() - t0
        scenes.append({"scene": gt["key"], "views": len(gt["names"]), "persons": len(gt["joints"]),
                       "metrics": metrics, "timings_s": rec.timings})
        if log is not None:
            log(f"{gt['key']}: " + ", ".join(f"{k}={v:.3g}" for k, v in metrics.items()))
    if not scenes:
        raise ShardFormatError(f"{data_dir}: no scenes to evaluate")
    keys = scenes[0]["metrics"].keys()
    mean = {k: nanmean([s["metrics"][k] for s in scenes]) for k in keys}
    return {"scenes": scenes, "mean": mean}


def markdown_table(results: dict[str, dict[str, Any]]) -> str:
    """One row per metric, one column per evaluated model (``name -> evaluate_model result``)."""
    names = list(results)
    lines = ["| metric | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key, label, better in TABLE_ROWS:
        cells = []
        for n in names:
            v = results[n]["mean"].get(key, float("nan"))
            cells.append("n/a" if v is None or math.isnan(v) else f"{v:.3g}")
        lines.append(f"| {label} {'↓' if better == 'low' else '↑'} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def untrained_like(model: torch.nn.Module, config: dict[str, Any], seed: int = 0) -> torch.nn.Module:
    """The checkpoint's architecture with freshly initialised weights (the baseline column)."""
    from training.engine.checkpoint import model_config_of
    from training.model.hamst3r import build_model

    return build_model(model_config_of(config), seed=seed).eval()


def add_eval_parser(sub) -> None:
    e = sub.add_parser(
        "eval", help="the paper's metrics on held-out hamgen scenes",
        description="Reconstruct every held-out scene (all pairs, global alignment, fusion, Anny fitting) and "
                    "score depth, relative pose, cameras, persons (MPJPE), instance masks and DensePose. "
                    "Writes OUT/eval.json and OUT/eval.md.")
    e.add_argument("--ckpt", required=True, metavar="CKPT", help="checkpoint written by hamtrain fit")
    e.add_argument("--data", required=True, metavar="DIR", help="held-out hamgen dataset directory")
    e.add_argument("--out", default=None, metavar="DIR", help="output directory (default: next to CKPT, eval/)")
    e.add_argument("--max-scenes", type=int, default=None, metavar="N", help="evaluate the first N scenes")
    e.add_argument("--untrained", action="store_true",
                   help="also evaluate the same architecture freshly initialised (a second table column)")
    e.add_argument("--oracle", action="store_true",
                   help="also evaluate ground-truth pair predictions (the pipeline's error floor, a column)")
    e.add_argument("--align-iters", type=int, default=300, metavar="N", help="global alignment steps (default 300)")
    e.add_argument("--fit-iters", default="150,40", metavar="A,B",
                   help="Anny fitting steps: pose stage, joint stage (default 150,40)")
    e.add_argument("--no-fit", action="store_true", help="skip body fitting (no MPJPE)")
    e.add_argument("--threads", type=int, default=None, help="torch threads for the network")


def _fit_iters(text: str) -> tuple[int, int]:
    try:
        a, b = (int(x) for x in text.split(","))
    except ValueError:
        raise ValueError(f"--fit-iters must look like 150,40, got {text!r}") from None
    return a, b


def run_eval(args: argparse.Namespace) -> int:
    from training.engine.checkpoint import CheckpointError, load_model

    try:
        if args.threads:
            torch.set_num_threads(args.threads)
        model, config = load_model(args.ckpt)
        resolution = model_resolution(config)
        out = Path(args.out) if args.out else Path(args.ckpt).resolve().parent / "eval"
        kwargs = {"align_iters": args.align_iters, "fit": not args.no_fit, "fit_iters": _fit_iters(args.fit_iters)}
        fitter = AnnyFitter() if kwargs["fit"] else None
        log = lambda s: print(s, file=sys.stderr)
        results = {"trained": evaluate_model(model, args.data, resolution, max_scenes=args.max_scenes,
                                             fitter=fitter, log=log, **kwargs)}
        if args.untrained:
            results["untrained"] = evaluate_model(untrained_like(model, config), args.data, resolution,
                                                  max_scenes=args.max_scenes, fitter=fitter, log=log, **kwargs)
        if args.oracle:
            results["oracle (GT pairs)"] = evaluate_model(None, args.data, resolution, max_scenes=args.max_scenes,
                                                          fitter=fitter, log=log, **kwargs)
    except (CheckpointError, ShardFormatError, ValueError) as exc:
        print(f"hamtrain eval: error: {exc}", file=sys.stderr)
        return 1
    out.mkdir(parents=True, exist_ok=True)
    meta = {"ckpt": str(args.ckpt), "data": str(args.data), "resolution": list(resolution),
            "loadavg": list(os.getloadavg()), "settings": {k: v for k, v in kwargs.items()}}
    atomic_write_json(out / "eval.json", {"meta": meta, **results})
    table = markdown_table(results)
    atomic_write_bytes(out / "eval.md", table.encode())
    print(table)
    return 0
