"""Held-out evaluation of the learning signal: depth error and instance-mask IoU.

- ``depth_absrel``: per pair, view 1's predicted depth (z of ``pred1["pts3d"]``) median-scaled to
  the ground truth over valid pixels (the network predicts normalised scale), then
  ``mean |d - d*| / d*``; averaged over pairs.
- ``regr``: DUSt3R's normalised 3D error over both views (as in training, unweighted).
- ``inst_iou``: per pair, ground-truth persons (union over both views) matched one-to-one to
  queries (Hungarian on IoU of the binarised two-view masks ``sigmoid > 0.5``); the mean IoU over
  persons (an unmatched person counts 0); averaged over pairs with persons.
- ``fg_iou``: IoU of the union of masks of queries with ``p_human > 0.5`` against the union of
  persons (both views).
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment

from training.data.stream import collate_views
from training.losses.regression import regression_errors
from training.losses.segmentation import targets_of


def pair_metrics(view1: dict, view2: dict, pred1: dict, pred2: dict, b: int) -> dict[str, float]:
    out: dict[str, float] = {}
    valid = view1["valid_mask"][b].bool()
    gt = view1["depthmap"][b].double()
    pr = pred1["pts3d"][b, ..., 2].double()
    ok = valid & (pr > 1e-6)
    if ok.sum() > 10:
        scale = torch.median(gt[ok]) / torch.median(pr[ok])
        out["depth_absrel"] = float(((pr[ok] * scale - gt[ok]).abs() / gt[ok]).mean())
    tgt, ids = targets_of(view1["instances"][b], view2["instances"][b])
    masks = pred1["inst_masks"][b].float().sigmoid() > 0.5  # Q x 2 x H x W
    prob = pred1["inst_logits"][b].float().softmax(-1)[:, 0]
    gt_fg = tgt.sum(0) > 0 if ids else torch.zeros_like(masks[0])
    pr_fg = masks[prob > 0.5].any(0) if (prob > 0.5).any() else torch.zeros_like(masks[0])
    union = (gt_fg | pr_fg).sum()
    if union > 0:
        out["fg_iou"] = float((gt_fg & pr_fg).sum() / union)
    if ids:
        t = tgt.bool().flatten(1)  # K x 2HW
        m = masks.flatten(1)  # Q x 2HW
        inter = (m[:, None] & t[None]).sum(-1).double()
        uni = (m[:, None] | t[None]).sum(-1).double()
        iou = (inter / uni.clamp(min=1)).numpy()
        r, c = linear_sum_assignment(-iou)
        out["inst_iou"] = float(iou[r, c].sum() / len(ids))
    return out


@torch.no_grad()
def evaluate_pairs(model: torch.nn.Module, pairs: list[tuple[dict, dict]], device: torch.device,
                   batch_size: int = 4) -> dict[str, float]:
    """Means of :func:`pair_metrics` (and ``regr``) over ``pairs`` (uncollated view dicts)."""
    was_training = model.training
    model.eval()
    acc: dict[str, list[float]] = {}
    for s in range(0, len(pairs), batch_size):
        chunk = pairs[s:s + batch_size]
        v1 = collate_views([p[0] for p in chunk])
        v2 = collate_views([p[1] for p in chunk])
        v1 = {k: (v.to(device) if torch.is_tensor(v) else v) for k, v in v1.items()}
        v2 = {k: (v.to(device) if torch.is_tensor(v) else v) for k, v in v2.items()}
        p1, p2 = model(v1, v2)
        p1 = {k: (v.cpu() if torch.is_tensor(v) else v) for k, v in p1.items()}
        p2 = {k: v.cpu() for k, v in p2.items()}
        v1 = {k: (v.cpu() if torch.is_tensor(v) else v) for k, v in v1.items()}
        v2 = {k: (v.cpu() if torch.is_tensor(v) else v) for k, v in v2.items()}
        e1, e2, m1, m2 = regression_errors(v1, v2, p1, p2)
        for b in range(len(chunk)):
            n = m1[b].sum() + m2[b].sum()
            if n > 0:
                acc.setdefault("regr", []).append(float((e1[b][m1[b]].sum() + e2[b][m2[b]].sum()) / n))
            for k, v in pair_metrics(v1, v2, p1, p2, b).items():
                acc.setdefault(k, []).append(v)
    model.train(was_training)
    return {k: float(np.mean(v)) for k, v in acc.items()} | {"pairs": float(len(pairs))}
