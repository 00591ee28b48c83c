"""Multi-view inference: images -> one human-aware 3D scene (``hamtrain infer``).

Stages (each timed in :attr:`Reconstruction.timings`):

1. ``pairs``: the two-view network on every pair of the scene graph (:mod:`training.fusion.pairs`),
   in batches;
2. ``alignment``: all pairwise pointmaps into one frame, cameras estimated
   (:func:`training.fusion.alignment.global_align`);
3. ``fusion``: person IDs made consistent across pairs, DensePose and body masks fused per image,
   every 3D point labelled (:mod:`training.fusion.instances`, :mod:`training.fusion.semantics`);
4. ``fitting``: Anny fitted to each person's body points (:mod:`training.fitting`).

Images are brought to the model's resolution by the training loader's resize + centre crop
(``training.data.geometry``), so known intrinsics are adjusted the same way. The model is any
module following the output contract of ``docs/training.md``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image

from datagen.atomic import atomic_write_bytes, atomic_write_json
from training.data.geometry import crop_resize_plan
from training.fitting import AnnyFitter, FitResult
from training.fusion.alignment import Alignment, PairPrediction, global_align
from training.fusion.export import (
    contact_sheet,
    write_cameras,
    write_glb,
    write_ply,
    write_png,
)
from training.fusion.instances import Association, associate, from_logits
from training.fusion.pairs import pair_graph
from training.fusion.semantics import (
    LabelledPoints,
    ViewSemantics,
    fuse_views,
    label_points,
)

MIN_FIT_POINTS = 50


@dataclasses.dataclass
class Reconstruction:
    """A reconstructed scene (N images at the model resolution H x W; world = image 0's camera).

    ``rgb`` (N,H,W,3) uint8; ``alignment`` cameras, depth, points; ``association`` person IDs;
    ``densepose`` (N,H,W,3) and ``body_prob`` (N,H,W) fused; ``points`` the labelled cloud;
    ``persons`` person ID -> Anny fit; ``skipped_persons`` ID -> why it was not fitted;
    ``timings`` stage -> seconds.
    """

    names: list[str]
    rgb: np.ndarray
    alignment: Alignment
    association: Association
    densepose: np.ndarray
    body_prob: np.ndarray
    points: LabelledPoints
    persons: dict[int, FitResult]
    skipped_persons: dict[int, str]
    timings: dict[str, float]
    pairs: list[tuple[int, int]]


def model_resolution(config: dict[str, Any]) -> tuple[int, int]:
    """(W, H) the model was trained at (the first of ``config["data"]["resolutions"]``)."""
    try:
        w, h = config["data"]["resolutions"][0]
    except (KeyError, IndexError, TypeError, ValueError):
        raise ValueError("checkpoint config has no data.resolutions; pass the resolution explicitly") from None
    return int(w), int(h)


def load_images(paths: list[str | Path], resolution: tuple[int, int],
                intrinsics: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Read images and bring them to ``resolution`` (W, H) as the loader does: uniform resize to
    cover, then centre crop. Returns uint8 (N, H, W, 3) and, if ``intrinsics`` (one 3x3 per image,
    at the image's own size) are given, the adjusted ones (N, 3, 3)."""
    out, Ks = [], []
    for n, path in enumerate(paths):
        try:
            with Image.open(path) as im:
                rgb = np.asarray(im.convert("RGB"))
        except (OSError, ValueError) as exc:
            raise ValueError(f"{path}: not a readable image ({exc})") from exc
        plan = crop_resize_plan((rgb.shape[1], rgb.shape[0]), resolution)
        out.append(plan.resample_rgb(rgb))
        if intrinsics is not None:
            Ks.append(plan.intrinsics(np.asarray(intrinsics[n], np.float64)))
    return np.stack(out), (np.stack(Ks) if intrinsics is not None else None)


def _view_batch(rgb: np.ndarray, idx: list[int], names: list[str]) -> dict[str, Any]:
    img = torch.from_numpy(rgb[idx]).permute(0, 3, 1, 2).float() / 127.5 - 1.0
    h, w = rgb.shape[1:3]
    return {"img": img.contiguous(), "true_shape": torch.tensor([[h, w]] * len(idx)),
            "instance": [names[i] for i in idx]}


def _np(t: torch.Tensor) -> np.ndarray:
    return t.detach().float().cpu().numpy()


@torch.no_grad()
def run_pairs(model: torch.nn.Module, rgb: np.ndarray, names: list[str], pairs: list[tuple[int, int]],
              batch_size: int = 4) -> list[dict[str, np.ndarray]]:
    """The network on each ordered pair; per pair a dict of numpy arrays (H, W[, C]):
    ``pts_i``, ``pts_j`` (both in image i's frame), ``conf_i``, ``conf_j``, ``dp_i``, ``dp_j``,
    ``body_i``, ``body_j`` (probabilities), ``inst_logits`` (Q, 2), ``inst_masks`` (Q, 2, H, W)."""
    out = []
    for start in range(0, len(pairs), batch_size):
        chunk = pairs[start:start + batch_size]
        v1 = _view_batch(rgb, [i for i, _ in chunk], names)
        v2 = _view_batch(rgb, [j for _, j in chunk], names)
        p1, p2 = model(v1, v2)
        for b in range(len(chunk)):
            out.append({
                "pts_i": _np(p1["pts3d"][b]), "pts_j": _np(p2["pts3d_in_other_view"][b]),
                "conf_i": _np(p1["conf"][b]), "conf_j": _np(p2["conf"][b]),
                "dp_i": _np(p1["densepose"][b]), "dp_j": _np(p2["densepose"][b]),
                "body_i": _np(torch.sigmoid(p1["body_logit"][b])), "body_j": _np(torch.sigmoid(p2["body_logit"][b])),
                "inst_logits": _np(p1["inst_logits"][b]), "inst_masks": _np(p1["inst_masks"][b]),
            })
    return out


def reconstruct(model: torch.nn.Module, rgb: np.ndarray, names: list[str] | None = None, *,
                graph: str = "complete", window: int = 2, ref: int = 0, batch_size: int = 4,
                known_K: np.ndarray | None = None, align_iters: int = 300, min_conf: float = 1.0,
                fit: bool = True, fit_iters: tuple[int, int] = (150, 40), fitter: AnnyFitter | None = None,
                min_score: float = 0.5) -> Reconstruction:
    """Reconstruct a scene from images ``rgb`` (N, H, W, 3) uint8 at the model's resolution."""
    n = len(rgb)
    names = names or [f"v{k:02d}" for k in range(n)]
    h, w = rgb.shape[1:3]
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    pairs = pair_graph(n, graph, window=window, ref=ref)
    outs = run_pairs(model, rgb, names, pairs, batch_size)
    timings["pairs"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    preds = [PairPrediction(i, j, o["pts_i"], o["pts_j"], o["conf_i"], o["conf_j"]) for (i, j), o in zip(pairs, outs)]
    alignment = global_align(preds, n, known_K=known_K, iters=align_iters)
    timings["alignment"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    dets = [from_logits(i, j, o["inst_logits"], o["inst_masks"], min_score) for (i, j), o in zip(pairs, outs)]
    association = associate(dets, n, (h, w))
    sem = []
    for (i, j), o in zip(pairs, outs):
        sem.append(ViewSemantics(i, o["dp_i"], o["body_i"], o["conf_i"]))
        if j != i:
            sem.append(ViewSemantics(j, o["dp_j"], o["body_j"], o["conf_j"]))
    densepose, body_prob = fuse_views(sem, n)
    points = label_points(alignment.pts3d, rgb, alignment.conf, association.labels, body_prob, densepose, min_conf)
    timings["fusion"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    persons: dict[int, FitResult] = {}
    skipped: dict[int, str] = {}
    ids = sorted(int(p) for p in np.unique(association.labels) if p > 0)
    if fit and ids:
        fitter = fitter or AnnyFitter()
        for pid in ids:
            body_pts = points.of_person(pid)
            if len(body_pts) < MIN_FIT_POINTS:
                skipped[pid] = f"{len(body_pts)} body points (< {MIN_FIT_POINTS})"
                continue
            try:
                persons[pid] = fitter.fit(body_pts.xyz, body_pts.template, weights=np.log(body_pts.conf) + 1e-3,
                                          iters=fit_iters)
            except ValueError as exc:
                skipped[pid] = str(exc)
    timings["fitting"] = time.perf_counter() - t0
    timings["total"] = sum(timings.values())
    return Reconstruction(names=names, rgb=rgb, alignment=alignment, association=association,
                          densepose=densepose, body_prob=body_prob, points=points, persons=persons,
                          skipped_persons=skipped, timings=timings, pairs=pairs)


def _mesh_bytes(fit: FitResult, file_type: str) -> bytes:
    return fit.mesh().export(file_type=file_type)


def write_reconstruction(rec: Reconstruction, out_dir: str | Path) -> list[Path]:
    """Write ``points.ply``, ``points.glb``, ``cameras.json``, ``views.png``, ``persons.json`` and
    ``person-NN.glb`` / ``person-NN.ply`` (fitted meshes) to ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    al = rec.alignment
    h, w = rec.rgb.shape[1:3]
    paths = [write_ply(out / "points.ply", rec.points), write_glb(out / "points.glb", rec.points),
             write_cameras(out / "cameras.json", rec.names, al.K, al.cam2world, (h, w)),
             write_png(out / "views.png", contact_sheet(rec.rgb, al.depth, al.conf, rec.association.labels,
                                                         rec.body_prob, rec.densepose))]
    persons = []
    for pid, fit in sorted(rec.persons.items()):
        for ext in ("glb", "ply"):
            path = out / f"person-{pid:02d}.{ext}"
            atomic_write_bytes(path, _mesh_bytes(fit, ext))
            paths.append(path)
        persons.append({"id": pid, "joints3d": fit.joints.tolist(), "phenotype": fit.phenotype,
                        "residual_m": fit.residual, "mesh": f"person-{pid:02d}.glb",
                        "points": int((rec.points.person == pid).sum())})
    from datagen.humans import body_model  # joint names, the same model the fit used

    atomic_write_json(out / "persons.json", {
        "joint_names": body_model().joint_names if rec.persons else [],
        "persons": persons, "skipped": {str(k): v for k, v in rec.skipped_persons.items()},
        "timings_s": rec.timings, "pairs": len(rec.pairs)})
    paths.append(out / "persons.json")
    return paths


def read_intrinsics(path: str | Path, n_images: int) -> list[np.ndarray]:
    """Known intrinsics from JSON: a list of 3x3 matrices, or ``{"views": [{"K": ...}, ...]}`` (the
    format of ``cameras.json`` and of the dataset's scene records), one per image, at each image's
    own size."""
    try:
        data = json.loads(Path(path).read_text())
        Ks = [v["K"] for v in data["views"]] if isinstance(data, dict) else data
        Ks = [np.asarray(K, np.float64) for K in Ks]
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: not an intrinsics file ({exc})") from exc
    if len(Ks) != n_images or any(K.shape != (3, 3) for K in Ks):
        raise ValueError(f"{path}: expected {n_images} 3x3 matrices, got {len(Ks)}")
    return Ks


def infer(ckpt: str | Path, images: list[str | Path], out_dir: str | Path, *,
          intrinsics: str | Path | None = None, resolution: tuple[int, int] | None = None,
          **kwargs: Any) -> Reconstruction:
    """``hamtrain infer``: load a checkpoint, reconstruct ``images``, write the outputs."""
    from training.engine import load_model

    if len(images) < 1:
        raise ValueError("infer: no images")
    model, config = load_model(ckpt)
    resolution = resolution or model_resolution(config)
    Ks = read_intrinsics(intrinsics, len(images)) if intrinsics else None
    rgb, known_K = load_images(images, resolution, Ks)
    names = [Path(p).stem for p in images]
    rec = reconstruct(model, rgb, names, known_K=known_K, **kwargs)
    write_reconstruction(rec, out_dir)
    return rec


__all__ = [
    "Reconstruction",
    "add_infer_parser",
    "infer",
    "load_images",
    "model_resolution",
    "read_intrinsics",
    "reconstruct",
    "run_infer",
    "run_pairs",
    "write_reconstruction",
]


def add_infer_parser(sub) -> None:
    i = sub.add_parser(
        "infer", help="reconstruct a human-aware 3D scene from images",
        description="Run the network on image pairs, align all pointmaps into one frame, fuse person IDs, "
                    "DensePose and body masks, fit Anny to each person. Writes OUT/points.ply, OUT/points.glb, "
                    "OUT/cameras.json, OUT/views.png, OUT/persons.json and OUT/person-NN.{glb,ply}.")
    i.add_argument("images", nargs="+", metavar="IMAGE", help="images of one scene (any size; resized like training)")
    i.add_argument("--ckpt", required=True, metavar="CKPT", help="checkpoint written by hamtrain fit")
    i.add_argument("--out", required=True, metavar="DIR", help="output directory")
    i.add_argument("--graph", choices=("complete", "swin", "oneref"), default="complete",
                   help="pair graph: all pairs, a sliding window, or one reference image (default complete)")
    i.add_argument("--window", type=int, default=2, help="sliding-window size (default 2)")
    i.add_argument("--ref", type=int, default=0, help="reference image of the oneref graph (default 0)")
    i.add_argument("--batch-size", type=int, default=4, help="pairs per network batch (default 4)")
    i.add_argument("--intrinsics", metavar="JSON", help="known intrinsics: cameras.json-style {'views': [{'K'}]} "
                                                        "or a list of 3x3, at the images' own sizes")
    i.add_argument("--align-iters", type=int, default=300, metavar="N", help="global alignment steps (default 300)")
    i.add_argument("--min-conf", type=float, default=1.0, help="drop points with lower confidence (default 1.0)")
    i.add_argument("--no-fit", action="store_true", help="skip Anny fitting")


def run_infer(args) -> int:
    from training.engine.checkpoint import CheckpointError

    try:
        rec = infer(args.ckpt, args.images, args.out, intrinsics=args.intrinsics, graph=args.graph,
                    window=args.window, ref=args.ref, batch_size=args.batch_size, align_iters=args.align_iters,
                    min_conf=args.min_conf, fit=not args.no_fit)
    except (CheckpointError, ValueError) as exc:
        print(f"hamtrain infer: error: {exc}", file=sys.stderr)
        return 1
    print(json.dumps({"out": str(args.out), "points": len(rec.points), "persons": sorted(rec.persons),
                      "timings_s": {k: round(v, 3) for k, v in rec.timings.items()}}))
    return 0
