"""MASt3R's matching loss: InfoNCE over ground-truth correspondences, confidence weighted
(``ConfMatchingLoss(MatchingLoss(InfoNCE(mode='proper', temperature=0.05)), alpha, confmode='mean')``).

Correspondences come from the ground truth: a valid pixel of view 1 whose world point projects
into view 2 onto a pixel whose depth agrees (relative tolerance, i.e. not occluded) matches that
pixel. Inputs: view dicts (``pts3d`` B x H x W x 3 world, ``camera_pose`` B x 4 x 4 cam2world,
``camera_intrinsics`` B x 3 x 3, ``depthmap`` B x H x W, ``valid_mask`` B x H x W) and predictions
(``desc`` B x H x W x D unit norm, ``desc_conf`` B x H x W >= 1).
"""

from __future__ import annotations

import torch

from training.losses.common import invert_pose, sample_generator, transform_points


def gt_correspondences(view1: dict, view2: dict, b: int, *, depth_tol: float = 0.03) -> tuple[torch.Tensor, torch.Tensor]:
    """Ground-truth matches of sample ``b``: flat pixel indices ``(idx1 M, idx2 M)`` (row-major,
    ``v * W + u``), each view-2 pixel used at most once (the first view-1 pixel in raster order
    that reaches it), so InfoNCE has no duplicated positives."""
    h, w = view1["valid_mask"].shape[-2:]
    valid1 = view1["valid_mask"][b].reshape(-1).bool()
    pts = view1["pts3d"][b].reshape(-1, 3).double()
    world2cam2 = invert_pose(view2["camera_pose"][b:b + 1].double())
    cam = transform_points(world2cam2, pts[None])[0]
    z = cam[:, 2]
    K = view2["camera_intrinsics"][b].double()
    safe_z = torch.where(z > 1e-6, z, torch.ones_like(z))
    u = torch.round(K[0, 0] * cam[:, 0] / safe_z + K[0, 1] * cam[:, 1] / safe_z + K[0, 2])
    v = torch.round(K[1, 1] * cam[:, 1] / safe_z + K[1, 2])
    inside = valid1 & (z > 1e-6) & (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
    idx1 = torch.nonzero(inside).squeeze(1)
    idx2 = (v[idx1] * w + u[idx1]).long()
    d2 = view2["depthmap"][b].reshape(-1).double()[idx2]
    ok = view2["valid_mask"][b].reshape(-1).bool()[idx2] & ((d2 - z[idx1]).abs() <= depth_tol * z[idx1])
    idx1, idx2 = idx1[ok], idx2[ok]
    if idx2.numel():
        # keep the first view-1 pixel per view-2 pixel
        order = torch.argsort(idx2 * (idx1.numel() + 1) + torch.arange(idx2.numel(), device=idx2.device))
        idx1, idx2 = idx1[order], idx2[order]
        first = torch.ones_like(idx2, dtype=torch.bool)
        first[1:] = idx2[1:] != idx2[:-1]
        idx1, idx2 = idx1[first], idx2[first]
    return idx1, idx2


def infonce_proper(d1: torch.Tensor, d2: torch.Tensor, temperature: float) -> torch.Tensor:
    """Symmetric ('proper') InfoNCE: descriptors d1, d2 (M x D, row i of each a positive pair)
    -> per-pair loss M: ``-log softmax_row(S)[i,i] - log softmax_col(S)[i,i]`` with
    ``S = d1 d2^T / temperature``."""
    sim = (d1 @ d2.T) / temperature
    diag = torch.arange(sim.shape[0], device=sim.device)
    return -(torch.log_softmax(sim, dim=1)[diag, diag] + torch.log_softmax(sim, dim=0)[diag, diag])


def matching_loss(view1: dict, view2: dict, pred1: dict, pred2: dict, *, temperature: float = 0.05,
                  alpha: float = 10.0, max_matches: int = 1024, depth_tol: float = 0.03,
                  with_conf: bool = True) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Per sample ``b``: draw up to ``max_matches`` ground-truth matches (with the sample's
    generator, see :func:`~training.losses.common.sample_generator`), InfoNCE them
    (:func:`infonce_proper`), weight by the mean descriptor confidence ``c = (c1 + c2) / 2``:
    ``mean(c * l - alpha * log c)`` (``with_conf``) or ``mean(l)``.

    Returns ``(loss B, details)``; ``details["matches"]`` B (pairs used; a sample with fewer
    than 2 matches has loss 0)."""
    bsz = view1["img"].shape[0]
    losses, counts = [], []
    for b in range(bsz):
        idx1, idx2 = gt_correspondences(view1, view2, b, depth_tol=depth_tol)
        if idx1.numel() > max_matches:
            pick = torch.randperm(idx1.numel(), generator=sample_generator(view1, b, 11))[:max_matches]
            idx1, idx2 = idx1[pick.to(idx1.device)], idx2[pick.to(idx2.device)]
        counts.append(idx1.numel())
        if idx1.numel() < 2:
            losses.append(pred1["desc"][b].sum() * 0.0)
            continue
        d1 = pred1["desc"][b].reshape(-1, pred1["desc"].shape[-1])[idx1].float()
        d2 = pred2["desc"][b].reshape(-1, pred2["desc"].shape[-1])[idx2].float()
        nce = infonce_proper(d1, d2, temperature)
        if with_conf:
            c = 0.5 * (pred1["desc_conf"][b].reshape(-1)[idx1] + pred2["desc_conf"][b].reshape(-1)[idx2]).float()
            losses.append((c * nce - alpha * torch.log(c)).mean())
        else:
            losses.append(nce.mean())
    return torch.stack(losses), {"matches": torch.tensor(counts, dtype=torch.float32)}
