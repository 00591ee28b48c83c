"""MASt3R's matching loss: InfoNCE over ground-truth correspondences, confidence weighted
(``ConfMatchingLoss(MatchingLoss(InfoNCE(mode='proper', temperature=0.05)), alpha, confmode='mean')``).

Correspondences come from the ground truth: a valid pixel of view 1 whose world point projects
into view 2 onto a pixel whose depth agrees (relative tolerance, i.e. not occluded) matches that
pixel. Inputs: view dicts (``pts3d`` B x H x W x 3 world, ``camera_pose`` B x 4 x 4 cam2world,
``camera_intrinsics`` B x 3 x 3, ``depthmap`` B x H x W, ``valid_mask`` B x H x W; optional
mast3r ``corres`` B x N x 2 and ``valid_corres`` B x N, used instead when present) and predictions
(``desc`` B x H x W x D unit norm, ``desc_conf`` B x H x W > 0). MASt3R's ``nneg`` padding: see
:func:`padded_correspondences`.
"""

from __future__ import annotations

import math

import torch

from training.losses.common import (
    invert_pose,
    reduce_parts,
    sample_generator,
    transform_points,
)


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


def view_correspondences(view1: dict, view2: dict, b: int
                         ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None:
    """Sample ``b``'s correspondences as the views carry them (MASt3R's dataset keys:
    ``corres`` B x N x 2 pixel (x, y) in each view, ``valid_corres`` B x N bool, the rows
    without a match being padded negatives): flat pixel indices ``(idx1 N, idx2 N)`` and
    ``valid N``; None when the views carry none (no key, N = 0, or NaN placeholders)."""
    if "corres" not in view1 or "corres" not in view2:
        return None
    c1, c2 = view1["corres"][b], view2["corres"][b]
    if c1.numel() == 0 or (c1.is_floating_point() and bool(torch.isnan(c1).any())):
        return None
    w1, w2 = view1["valid_mask"].shape[-1], view2["valid_mask"].shape[-1]
    c1, c2 = c1.long(), c2.long()
    idx1 = c1[:, 1] * w1 + c1[:, 0]
    idx2 = c2[:, 1] * w2 + c2[:, 0]
    valid = view1["valid_corres"][b].bool() if "valid_corres" in view1 else torch.ones_like(idx1, dtype=torch.bool)
    return idx1, idx2, valid.to(idx1.device)


def padded_correspondences(view1: dict, view2: dict, b: int, *, n_corres: int, nneg: float | None,
                           depth_tol: float, generator: torch.Generator
                           ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The correspondences of sample ``b`` that InfoNCE uses: ``(idx1 N, idx2 N, valid N)``.

    ``nneg`` None: up to ``n_corres`` ground-truth matches (:func:`gt_correspondences`, drawn at
    random when there are more), all valid. ``nneg`` a fraction: MASt3R's ``n_corres`` /
    ``nneg`` rule: ``N = n_corres`` rows, at most ``int(n_corres * (1 - nneg))`` of them matches
    and the rest (more when there are fewer matches) *negatives*: pixels drawn at random among
    those of each view that have no match, ``valid`` false. Negatives only enlarge the
    softmax denominators; fewer rows only when the views lack non-matching pixels."""
    idx1, idx2 = gt_correspondences(view1, view2, b, depth_tol=depth_tol)
    m = idx1.numel()
    if nneg is None:
        if m > n_corres:
            pick = torch.randperm(m, generator=generator)[:n_corres].to(idx1.device)
            idx1, idx2 = idx1[pick], idx2[pick]
        return idx1, idx2, torch.ones_like(idx1, dtype=torch.bool)
    hw1, hw2 = view1["valid_mask"][b].numel(), view2["valid_mask"][b].numel()
    n_pos = min(m, int(n_corres * (1 - nneg)))
    n_neg = min(n_corres - n_pos, hw1 - m, hw2 - m)
    n_pos = min(m, n_corres - n_neg)  # too few negatives: more matches, as MASt3R does
    negatives = []
    for idx, hw in ((idx1, hw1), (idx2, hw2)):  # every matched pixel, before the draw below
        free = torch.ones(hw, dtype=torch.bool, device=idx.device)
        free[idx] = False
        cand = torch.nonzero(free).squeeze(1)
        negatives.append(cand[torch.randperm(cand.numel(), generator=generator)[:n_neg].to(cand.device)])
    if n_pos < m:
        pick = torch.randperm(m, generator=generator)[:n_pos].to(idx1.device)
        idx1, idx2 = idx1[pick], idx2[pick]
    valid = torch.cat([torch.ones(n_pos, dtype=torch.bool), torch.zeros(n_neg, dtype=torch.bool)]).to(idx1.device)
    return torch.cat([idx1, negatives[0]]), torch.cat([idx2, negatives[1]]), valid


def infonce_proper(d1: torch.Tensor, d2: torch.Tensor, temperature: float, valid: torch.Tensor | None = None,
                   eps: float = 1e-8) -> torch.Tensor:
    """Symmetric ('proper') InfoNCE: descriptors d1, d2 (N x D, row i of each a pair) -> the
    loss of each valid pair (``valid`` N bool, default all): ``-log max(softmax_row(S)[i,i], eps)
    - log max(softmax_col(S)[i,i], eps)`` with ``S = d1 d2^T / temperature`` over all N rows
    and columns (the invalid ones are negatives: denominators only). ``eps`` is MASt3R's
    clip."""
    sim = (d1 @ d2.T) / temperature
    pos = sim.diagonal()
    floor = math.log(eps) if eps > 0 else -math.inf
    # log-softmax at the diagonal only: no N x N log-probability matrix is kept
    per = -((pos - torch.logsumexp(sim, dim=1)).clamp(min=floor) + (pos - torch.logsumexp(sim, dim=0)).clamp(min=floor))
    return per if valid is None else per[valid]


def matching_parts(view1: dict, view2: dict, pred1: dict, pred2: dict, *, temperature: float = 0.05,
                   alpha: float = 10.0, max_matches: int = 1024, depth_tol: float = 0.03,
                   with_conf: bool = True, nneg: float | None = None
                   ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    """The per-match loss ``c * l - alpha * log c`` (``with_conf``, ``c = (c1 + c2) / 2`` the
    mean descriptor confidence, ``l`` InfoNCE by :func:`infonce_proper`) or ``l``, summed per
    sample over its matches: ``(sums 1 x B, counts 1 x B, details)`` (reduce with
    :func:`~training.losses.common.reduce_parts`).

    The correspondences are the views' own when they carry ``corres`` (:func:`view_correspondences`),
    else drawn by :func:`padded_correspondences` (``max_matches`` is its ``n_corres``) with the
    sample's generator (:func:`~training.losses.common.sample_generator`). A sample with no
    match, or with a single row in all, adds nothing. ``details["matches"]`` B: matches used."""
    bsz = view1["img"].shape[0]
    sums, counts = [], []
    for b in range(bsz):
        given = view_correspondences(view1, view2, b)
        if given is None:
            given = padded_correspondences(view1, view2, b, n_corres=max_matches, nneg=nneg, depth_tol=depth_tol,
                                           generator=sample_generator(view1, b, 11))
        idx1, idx2, valid = given
        n_valid = int(valid.sum())
        if n_valid == 0 or idx1.numel() < 2:
            sums.append(pred1["desc"][b].sum() * 0.0)
            counts.append(0)
            continue
        d1 = pred1["desc"][b].reshape(-1, pred1["desc"].shape[-1])[idx1].float()
        d2 = pred2["desc"][b].reshape(-1, pred2["desc"].shape[-1])[idx2].float()
        nce = infonce_proper(d1, d2, temperature, valid)
        if with_conf:
            c = 0.5 * (pred1["desc_conf"][b].reshape(-1)[idx1[valid]]
                       + pred2["desc_conf"][b].reshape(-1)[idx2[valid]]).float()
            nce = c * nce - alpha * torch.log(c)
        sums.append(nce.sum())
        counts.append(n_valid)
    count_t = torch.tensor(counts, dtype=torch.float32)
    return (torch.stack(sums)[None], count_t.to(sums[0].device)[None],
            {"matches": count_t})


def matching_loss(view1: dict, view2: dict, pred1: dict, pred2: dict, *, temperature: float = 0.05,
                  alpha: float = 10.0, max_matches: int = 1024, depth_tol: float = 0.03,
                  with_conf: bool = True, nneg: float | None = None
                  ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """MASt3R's matching loss per sample: the mean over the sample's matches of
    :func:`matching_parts`' per-match loss. Returns ``(loss B, details)``;
    ``details["matches"]`` B (matches used; a sample without has loss 0)."""
    sums, counts, details = matching_parts(view1, view2, pred1, pred2, temperature=temperature, alpha=alpha,
                                           max_matches=max_matches, depth_tol=depth_tol, with_conf=with_conf,
                                           nneg=nneg)
    return reduce_parts(sums, counts, "per_sample"), details
