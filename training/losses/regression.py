"""DUSt3R's confidence-weighted 3D regression (``ConfLoss(Regr3D(L21, norm_mode='avg_dis'))``).

Inputs: ground-truth view dicts (``pts3d`` B x H x W x 3 world, ``camera_pose`` B x 4 x 4
cam2world, ``valid_mask`` B x H x W, optional ``sky_mask`` B x H x W for MASt3R's sky loss) and predictions (``pred1["pts3d"]``,
``pred2["pts3d_in_other_view"]`` B x H x W x 3 in view 1's frame, ``conf`` B x H x W >= 1).
"""

from __future__ import annotations

import torch

from training.losses.common import (
    invert_pose,
    masked_mean_per_sample,
    reduce_parts,
    transform_points,
    view_sums,
)


def gt_in_view1(view1: dict, view2: dict) -> tuple[torch.Tensor, torch.Tensor]:
    """Ground-truth world pointmaps of both views in view 1's camera frame: 2 x (B x H x W x 3),
    computed in float64."""
    world2cam1 = invert_pose(view1["camera_pose"].double())
    return (transform_points(world2cam1, view1["pts3d"].double()),
            transform_points(world2cam1, view2["pts3d"].double()))


def avg_dis_factor(pts1: torch.Tensor, pts2: torch.Tensor, valid1: torch.Tensor,
                   valid2: torch.Tensor) -> torch.Tensor:
    """Per-sample mean distance to the origin over the valid pixels of both views (norm_mode
    'avg_dis'): B, clamped at 1e-8."""
    d1 = torch.where(valid1, pts1.norm(dim=-1), 0.0)
    d2 = torch.where(valid2, pts2.norm(dim=-1), 0.0)
    n = valid1.flatten(1).sum(1) + valid2.flatten(1).sum(1)
    return ((d1.flatten(1).sum(1) + d2.flatten(1).sum(1)) / n.clamp(min=1)).clamp(min=1e-8)


def regression_errors(view1: dict, view2: dict, pred1: dict, pred2: dict, metric_scale=False):
    """Per-pixel Euclidean errors (B x H x W each, view 1 and view 2) of the normalised
    prediction against the normalised ground truth, and the valid masks.

    ``metric_scale``: bool or a B bool tensor; where true the prediction is *not* normalised by
    its own factor but divided by the ground truth's (MASt3R's '?avg_dis': metric data teaches
    metric scale)."""
    valid1, valid2 = view1["valid_mask"].bool(), view2["valid_mask"].bool()
    gt1, gt2 = gt_in_view1(view1, view2)
    f_gt = avg_dis_factor(gt1, gt2, valid1, valid2)
    pr1, pr2 = pred1["pts3d"].float(), pred2["pts3d_in_other_view"].float()
    f_pr = avg_dis_factor(pr1, pr2, valid1, valid2)
    metric = torch.as_tensor(metric_scale, device=pr1.device).bool().expand(pr1.shape[0])
    f_pred = torch.where(metric, f_gt.to(f_pr.dtype), f_pr)[:, None, None, None]
    f_gt = f_gt[:, None, None, None]
    err1 = (pr1 / f_pred - (gt1 / f_gt).to(pr1.dtype)).norm(dim=-1)
    err2 = (pr2 / f_pred - (gt2 / f_gt).to(pr2.dtype)).norm(dim=-1)
    return err1, err2, valid1, valid2


def sky_pixels(view: dict, valid: torch.Tensor) -> torch.Tensor:
    """B x H x W: the view's ``sky_mask`` where it has no valid point (MASt3R's
    ``sky_mask & ~valid_mask``); all false for a view without ``sky_mask``."""
    sky = view.get("sky_mask")
    if sky is None:
        return torch.zeros_like(valid)
    return sky.to(valid.device).bool() & ~valid


def conf_regression_parts(view1: dict, view2: dict, pred1: dict, pred2: dict, *, alpha: float = 0.2,
                          metric_scale=False, sky_loss_value: float = 0.0
                          ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    """The per-pixel ConfLoss ``conf * err - alpha * log conf`` of both views, summed per sample
    over each view's supervised pixels: ``(sums 2 x B, counts 2 x B, details)`` (row 0 view 1,
    row 1 view 2; reduce with :func:`~training.losses.common.reduce_parts`).

    ``sky_loss_value > 0`` is MASt3R's ``Regr3D`` sky loss: the sky pixels
    (:func:`sky_pixels`) are supervised too, with the error fixed at ``sky_loss_value`` (so only
    their confidence learns: low where nothing can be predicted). Details (detached, B each):
    ``regr`` (unweighted mean error over the valid pixels of both views), ``conf`` (mean
    confidence there)."""
    err1, err2, valid1, valid2 = regression_errors(view1, view2, pred1, pred2, metric_scale)
    sums, counts, confs = [], [], []
    for err, valid, view, pred in ((err1, valid1, view1, pred1), (err2, valid2, view2, pred2)):
        conf = pred["conf"].float()
        mask = valid
        if sky_loss_value > 0:
            sky = sky_pixels(view, valid)
            err = torch.where(sky, torch.full_like(err, float(sky_loss_value)), err)
            mask = valid | sky
        s, n = view_sums(conf * err - alpha * torch.log(conf), mask)
        sums.append(s)
        counts.append(n)
        confs.append(conf)
    with torch.no_grad():
        both = torch.cat([err1.flatten(1), err2.flatten(1)], 1)
        vboth = torch.cat([valid1.flatten(1), valid2.flatten(1)], 1)
        details = {"regr": masked_mean_per_sample(both, vboth),
                   "conf": masked_mean_per_sample(torch.cat([c.flatten(1) for c in confs], 1), vboth)}
    return torch.stack(sums), torch.stack(counts), details


def conf_regression_loss(view1: dict, view2: dict, pred1: dict, pred2: dict, *, alpha: float = 0.2,
                         metric_scale=False, sky_loss_value: float = 0.0
                         ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """DUSt3R's ConfLoss, per sample: ``L_b = sum over views v of mean over the supervised
    pixels of (conf * err - alpha * log conf)`` (:func:`conf_regression_parts`; the valid pixels,
    and the sky ones with ``sky_loss_value > 0``).

    Returns ``(loss B, details)``; details (detached, B each): ``regr`` (unweighted mean error
    over both views), ``conf`` (mean confidence). A sample without valid pixels has loss 0."""
    sums, counts, details = conf_regression_parts(view1, view2, pred1, pred2, alpha=alpha,
                                                  metric_scale=metric_scale, sky_loss_value=sky_loss_value)
    return reduce_parts(sums, counts, "per_sample"), details
