"""DUSt3R's confidence-weighted 3D regression loss (``ConfLoss(Regr3D(L21, norm_mode='avg_dis'))``).

Notation: B batch, H x W pixels. Ground truth comes from the loader's view dicts
(``pts3d`` B x H x W x 3 world, ``camera_pose`` B x 4 x 4 cam2world, ``valid_mask`` B x H x W);
predictions from :class:`training.model.PairNet` (``pts3d`` / ``pts3d_in_other_view``
B x H x W x 3 in view 1's frame, ``conf`` B x H x W).
"""

from __future__ import annotations

import torch


def transform_points(T: torch.Tensor, pts: torch.Tensor) -> torch.Tensor:
    """Apply B x 4 x 4 rigid transforms to B x H x W x 3 points."""
    R, t = T[:, :3, :3], T[:, :3, 3]
    return torch.einsum("bij,bhwj->bhwi", R, pts) + t[:, None, None, :]


def invert_pose(T: torch.Tensor) -> torch.Tensor:
    """Inverse of B x 4 x 4 rigid transforms ``[R t; 0 1]`` -> ``[R^T -R^T t; 0 1]``."""
    R, t = T[:, :3, :3], T[:, :3, 3:]
    out = torch.zeros_like(T)
    out[:, :3, :3] = R.transpose(1, 2)
    out[:, :3, 3:] = -R.transpose(1, 2) @ t
    out[:, 3, 3] = 1.0
    return out


def gt_in_view1(view1: dict, view2: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """Ground-truth world pointmaps of both views moved into view 1's camera frame
    (``inverse(view1.camera_pose)``): two B x H x W x 3 tensors (float64 for the transform)."""
    world2cam1 = invert_pose(view1["camera_pose"].double())
    return (transform_points(world2cam1, view1["pts3d"].double()),
            transform_points(world2cam1, view2["pts3d"].double()))


def avg_dis_factor(pts1: torch.Tensor, pts2: torch.Tensor, valid1: torch.Tensor,
                   valid2: torch.Tensor) -> torch.Tensor:
    """Per-sample mean distance to the origin over the valid pixels of both views: B, clamped
    at 1e-8 (norm_mode 'avg_dis')."""
    d1 = torch.where(valid1, pts1.norm(dim=-1), 0.0)
    d2 = torch.where(valid2, pts2.norm(dim=-1), 0.0)
    n = valid1.flatten(1).sum(1) + valid2.flatten(1).sum(1)
    total = d1.flatten(1).sum(1) + d2.flatten(1).sum(1)
    return (total / (n + 1e-8)).clamp(min=1e-8)


def normalize_pair(pts1: torch.Tensor, pts2: torch.Tensor, valid1: torch.Tensor,
                   valid2: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Both pointmaps divided by their joint :func:`avg_dis_factor`; returns (pts1, pts2, factor B)."""
    f = avg_dis_factor(pts1, pts2, valid1, valid2)
    return pts1 / f[:, None, None, None], pts2 / f[:, None, None, None], f


def regression_errors(view1: dict, view2: dict, pred1: dict, pred2: dict) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-pixel Euclidean errors (B x H x W each) between the normalised prediction and the
    normalised ground truth (both in view 1's frame), and the valid masks (B x H x W bool)."""
    valid1, valid2 = view1["valid_mask"].bool(), view2["valid_mask"].bool()
    gt1, gt2 = gt_in_view1(view1, view2)
    gt1, gt2, _ = normalize_pair(gt1, gt2, valid1, valid2)
    pr1, pr2 = pred1["pts3d"], pred2["pts3d_in_other_view"]
    pr1, pr2, _ = normalize_pair(pr1, pr2, valid1, valid2)
    err1 = (pr1 - gt1.to(pr1.dtype)).norm(dim=-1)
    err2 = (pr2 - gt2.to(pr2.dtype)).norm(dim=-1)
    return err1, err2, valid1, valid2


def _masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean of ``x`` over ``mask`` (any shape); 0 (keeping the graph) when nothing is valid."""
    n = mask.sum()
    return torch.where(mask, x, torch.zeros_like(x)).sum() / n.clamp(min=1)


def conf_regr3d_loss(view1: dict, view2: dict, pred1: dict, pred2: dict,
                     alpha: float = 0.2) -> tuple[torch.Tensor, dict[str, float]]:
    """DUSt3R's confidence loss. Per view ``v``:
    ``L_v = mean over valid pixels of (conf * err - alpha * log(conf))``; the loss is
    ``L_1 + L_2`` (the per-view means summed, as DUSt3R does).

    Returns the scalar loss (differentiable) and details: ``regr1``/``regr2``/``regr`` (unweighted
    mean errors per view and over both), ``conf1``/``conf2`` (mean confidences),
    ``conf_loss1``/``conf_loss2``, ``valid_frac``.
    """
    err1, err2, valid1, valid2 = regression_errors(view1, view2, pred1, pred2)
    c1, c2 = pred1["conf"], pred2["conf"]
    l1 = _masked_mean(c1 * err1 - alpha * torch.log(c1), valid1)
    l2 = _masked_mean(c2 * err2 - alpha * torch.log(c2), valid2)
    loss = l1 + l2
    with torch.no_grad():
        n = (valid1.sum() + valid2.sum()).clamp(min=1)
        details = {
            "regr1": float(_masked_mean(err1, valid1)),
            "regr2": float(_masked_mean(err2, valid2)),
            "regr": float((err1[valid1].sum() + err2[valid2].sum()) / n),
            "conf1": float(_masked_mean(c1, valid1)),
            "conf2": float(_masked_mean(c2, valid2)),
            "conf_loss1": float(l1),
            "conf_loss2": float(l2),
            "valid_frac": float(n / (valid1.numel() + valid2.numel())),
        }
    return loss, details
