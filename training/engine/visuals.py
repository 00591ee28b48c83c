"""Prediction-vs-ground-truth panels (uint8 images) for TensorBoard and preview PNGs."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import torch
from PIL import Image

from datagen.atomic import atomic_write_bytes
from datagen.dataset.preview import colorize, colorize_labels
from training.data.stream import collate_views
from training.engine.trainer import to_device


def predicted_instances(pred1: dict, b: int, view: int, threshold: float = 0.5) -> np.ndarray:
    """Per-pixel instance labels (H x W int, 0 = none, k = query k-1) of sample ``b``, view
    ``view`` (0/1): queries whose human probability exceeds ``threshold`` compete per pixel by
    ``p_human * sigmoid(mask)``; a pixel is labelled when that score exceeds 0.5 * ``threshold``."""
    prob = pred1["inst_logits"][b].float().softmax(-1)[:, 0]  # Q
    masks = pred1["inst_masks"][b, :, view].float().sigmoid()  # Q x H x W
    score = prob[:, None, None] * masks
    score[prob <= threshold] = 0.0
    best, arg = score.max(0)
    return torch.where(best > 0.5 * threshold, arg + 1, torch.zeros_like(arg)).cpu().numpy()


def panel_row(view: dict, pred: dict, pred1: dict, b: int, which: int) -> np.ndarray:
    """One row H x 7W x 3: image | GT depth | predicted depth (z) | GT instances | predicted
    instances | GT DensePose | predicted DensePose (where the predicted body mask is on).
    ``which`` = 0 for view 1 (pred = pred1), 1 for view 2 (pred = pred2; its depth is the z of
    view 2's points in view 1's frame, so only the pattern is comparable)."""
    img = ((view["img"][b].permute(1, 2, 0).float().cpu().numpy() + 1) * 127.5).clip(0, 255).astype(np.uint8)
    valid = view["valid_mask"][b].cpu().numpy().astype(bool)
    pts = pred["pts3d" if which == 0 else "pts3d_in_other_view"][b].float().detach().cpu().numpy()
    gt_inst = view["instances"][b].cpu().numpy()
    body_pred = (pred["body_logit"][b].float().detach().cpu().numpy() > 0)
    dp_gt = (view["densepose"][b].float().cpu().numpy() * 255).clip(0, 255).astype(np.uint8)
    dp_pr = (pred["densepose"][b].float().detach().cpu().numpy() * 255).clip(0, 255).astype(np.uint8)
    dp_pr = np.where(body_pred[..., None], dp_pr, 0).astype(np.uint8)
    with torch.no_grad():
        inst_pr = predicted_instances(pred1, b, which)
    return np.concatenate([
        img, colorize(view["depthmap"][b].float().cpu().numpy(), valid),
        colorize(pts[..., 2], valid if valid.any() else None),
        colorize_labels(gt_inst), colorize_labels(inst_pr), dp_gt, dp_pr,
    ], axis=1)


def panel(view1: dict, view2: dict, pred1: dict, pred2: dict, b: int = 0) -> np.ndarray:
    """Both views of sample ``b`` stacked: 2H x 7W x 3 uint8."""
    return np.concatenate([panel_row(view1, pred1, pred1, b, 0), panel_row(view2, pred2, pred1, b, 1)], axis=0)


def write_previews(model: torch.nn.Module, pairs: list[tuple[dict, dict]], out_dir: Path,
                   device: torch.device) -> list[Path]:
    """``out_dir/pair-NN.png``: the :func:`panel` of each of ``pairs`` (uncollated view dicts),
    predicted in eval mode; each file written atomically."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    was = model.training
    model.eval()
    with torch.no_grad():
        for k, (a, b) in enumerate(pairs):
            v1, v2 = to_device(collate_views([a]), device), to_device(collate_views([b]), device)
            p1, p2 = model(v1, v2)
            buf = io.BytesIO()
            Image.fromarray(panel(v1, v2, p1, p2, 0)).save(buf, format="PNG")
            path = out_dir / f"pair-{k:02d}.png"
            atomic_write_bytes(path, buf.getvalue())
            paths.append(path)
    model.train(was)
    return paths
