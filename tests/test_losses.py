"""Each loss on hand-made cases with known values; matcher invariance to query order."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from training.losses import (
    HAMSt3RLoss,
    HungarianMatcher,
    LossConfig,
    SetCriterion,
    body_mask_loss,
    conf_regression_loss,
    densepose_loss,
    gt_correspondences,
    infonce_proper,
    matching_loss,
    segmentation_loss,
)
from training.losses.segmentation import batch_dice, targets_of
from training.losses.terms import TERMS

H, W = 6, 8


def grid_points(z: float = 2.0) -> torch.Tensor:
    """1 x H x W x 3 points of a fronto-parallel plane at depth z seen by K below."""
    v, u = torch.meshgrid(torch.arange(H, dtype=torch.float64), torch.arange(W, dtype=torch.float64), indexing="ij")
    x = (u - (W - 1) / 2) / 4.0 * z
    y = (v - (H - 1) / 2) / 4.0 * z
    return torch.stack([x, y, torch.full_like(x, z)], -1)[None]


K = torch.tensor([[[4.0, 0, (W - 1) / 2], [0, 4.0, (H - 1) / 2], [0, 0, 1]]], dtype=torch.float64)


def view(pts, pose=None, valid=None, **extra):
    pose = torch.eye(4, dtype=torch.float64)[None] if pose is None else pose
    valid = torch.ones(pts.shape[:3], dtype=torch.bool) if valid is None else valid
    # world points = pose applied to camera points
    world = torch.einsum("bij,bhwj->bhwi", pose[:, :3, :3], pts) + pose[:, None, None, :3, 3]
    return {"img": torch.zeros(pts.shape[0], 3, H, W), "pts3d": world.float(), "camera_pose": pose.float(),
            "valid_mask": valid, "camera_intrinsics": K.float().expand(pts.shape[0], -1, -1),
            "depthmap": pts[..., 2].float(), **extra}


# ----------------------------------------------------------------------------------- regression

def test_conf_regression_known_values():
    p = grid_points()
    v1, v2 = view(p), view(p)
    perfect1 = {"pts3d": p.float(), "conf": torch.full((1, H, W), 2.0)}
    perfect2 = {"pts3d_in_other_view": p.float(), "conf": torch.full((1, H, W), 2.0)}
    loss, det = conf_regression_loss(v1, v2, perfect1, perfect2, alpha=0.2)
    assert torch.allclose(loss, torch.tensor([2 * (-0.2 * math.log(2.0))]), atol=1e-5)
    assert float(det["regr"]) < 1e-6
    # a prediction twice as large is the same after 'avg_dis' normalisation ...
    loss2, _ = conf_regression_loss(v1, v2, {"pts3d": 2 * p.float(), "conf": perfect1["conf"]},
                                    {"pts3d_in_other_view": 2 * p.float(), "conf": perfect2["conf"]})
    assert torch.allclose(loss, loss2, atol=1e-5)
    # ... but not with metric scale: then the error is |2x - x| / f = |x| / f, mean = 1 per view
    loss3, det3 = conf_regression_loss(v1, v2, {"pts3d": 2 * p.float(), "conf": torch.ones(1, H, W)},
                                       {"pts3d_in_other_view": 2 * p.float(), "conf": torch.ones(1, H, W)},
                                       metric_scale=True)
    assert abs(float(det3["regr"]) - 1.0) < 1e-5 and abs(float(loss3) - 2.0) < 1e-5
    # a known offset: +0.1 f along x on every pixel -> error 0.1 per pixel with conf 1
    gt = p.float()
    f = float(gt.norm(dim=-1).mean())
    off = gt + torch.tensor([0.1 * f, 0, 0])
    one = torch.ones(1, H, W)
    # normalising the offset prediction by its own factor changes it slightly: use metric mode
    _, det4 = conf_regression_loss(v1, v2, {"pts3d": off, "conf": one}, {"pts3d_in_other_view": off, "conf": one},
                                   metric_scale=True)
    assert abs(float(det4["regr"]) - 0.1) < 1e-5


def test_regression_uses_view1_frame():
    """GT in world coordinates with a moved camera 1: the prediction must be in camera 1's frame."""
    p = grid_points()
    pose = torch.eye(4, dtype=torch.float64)[None]
    pose[0, :3, 3] = torch.tensor([1.0, -2.0, 0.5])
    v1, v2 = view(p, pose), view(p, pose)
    pr = {"pts3d": p.float(), "conf": torch.ones(1, H, W)}
    _, det = conf_regression_loss(v1, v2, pr, {"pts3d_in_other_view": p.float(), "conf": torch.ones(1, H, W)})
    assert float(det["regr"]) < 1e-5


# ----------------------------------------------------------------------------------- matching

def test_gt_correspondences_identity_and_occlusion():
    p = grid_points()
    v1, v2 = view(p), view(p)
    i1, i2 = gt_correspondences(v1, v2, 0)
    assert torch.equal(i1, i2) and i1.numel() == H * W
    # view 2 sees a wall nearer than view 1's points: all occluded
    v2b = view(grid_points(1.0))
    v2b["pts3d"] = v2["pts3d"]
    v2b["depthmap"] = torch.full((1, H, W), 1.0)
    i1, _ = gt_correspondences(v1, v2b, 0)
    assert i1.numel() == 0


def test_infonce_known_value_and_perfect_descriptors():
    d = torch.eye(3)
    t = 0.5
    # rows: exp(2) on the diagonal, exp(0) twice elsewhere -> -log(e^2 / (e^2 + 2)) per direction
    expected = 2 * -math.log(math.exp(2) / (math.exp(2) + 2))
    assert torch.allclose(infonce_proper(d, d, t), torch.full((3,), expected), atol=1e-6)
    p = grid_points()
    v1, v2 = view(p, rng_seed=torch.tensor([3])), view(p)
    good = F.normalize(torch.randn(1, H, W, 24, generator=torch.Generator().manual_seed(0)), dim=-1)
    conf = torch.ones(1, H, W)
    lg, det = matching_loss(v1, v2, {"desc": good, "desc_conf": conf}, {"desc": good, "desc_conf": conf},
                            with_conf=False, temperature=0.05)
    bad = F.normalize(torch.randn(1, H, W, 24, generator=torch.Generator().manual_seed(1)), dim=-1)
    lb, _ = matching_loss(v1, v2, {"desc": good, "desc_conf": conf}, {"desc": bad, "desc_conf": conf},
                          with_conf=False, temperature=0.05)
    assert float(det["matches"][0]) == H * W and float(lg) < 0.5 < float(lb)
    # confidence weighting: c * l - alpha log c with c = 2
    lc, _ = matching_loss(v1, v2, {"desc": good, "desc_conf": 2 * conf}, {"desc": good, "desc_conf": 2 * conf},
                          alpha=10.0)
    assert torch.allclose(lc, 2 * lg - 10 * math.log(2.0), atol=1e-4)


# ----------------------------------------------------------------------------------- segmentation

def two_person_targets(h=16, w=16):
    a = torch.zeros(h, w, dtype=torch.long)
    b = torch.zeros(h, w, dtype=torch.long)
    a[2:8, 2:8] = 1
    a[10:14, 9:15] = 2
    b[3:9, 8:14] = 1  # person 1 moved in view 2; person 2 not seen there
    return a, b


def test_targets_join_both_views():
    a, b = two_person_targets()
    tgt, ids = targets_of(a, b)
    assert ids == [1, 2] and tgt.shape == (2, 2, 16, 16)
    assert int(tgt[1, 1].sum()) == 0 and int(tgt[0, 1].sum()) == 36


def test_matcher_and_loss_invariant_to_query_order():
    a, b = two_person_targets()
    tgt, _ = targets_of(a, b)
    g = torch.Generator().manual_seed(0)
    q = 5
    masks = torch.randn(q, 2, 16, 16, generator=g)
    masks[3] = (tgt[0] * 2 - 1) * 8  # query 3 is person 1, query 0 is person 2
    masks[0] = (tgt[1] * 2 - 1) * 8
    logits = torch.randn(q, 2, generator=g)
    matcher = HungarianMatcher(points=200)
    rows, cols = matcher(logits, masks, tgt, torch.Generator().manual_seed(1))
    assert dict(zip(cols.tolist(), rows.tolist())) == {0: 3, 1: 0}
    crit = SetCriterion(matcher, points=200)
    loss, _ = crit.single(logits, masks, tgt, torch.Generator().manual_seed(2))
    perm = torch.tensor([4, 2, 0, 1, 3])
    rows_p, cols_p = matcher(logits[perm], masks[perm], tgt, torch.Generator().manual_seed(1))
    assert perm[torch.as_tensor(rows_p)].tolist() == rows.tolist() and cols_p.tolist() == cols.tolist()
    loss_p, _ = crit.single(logits[perm], masks[perm], tgt, torch.Generator().manual_seed(2))
    assert torch.allclose(loss, loss_p, atol=1e-5)


def test_segmentation_known_values():
    # no persons: only CE, every query no-object; logits (0, 0) -> CE = log 2 (weights cancel)
    empty = torch.zeros(16, 16, dtype=torch.long)
    tgt, _ = targets_of(empty, empty)
    crit = SetCriterion(HungarianMatcher(points=64), points=64)
    loss, info = crit.single(torch.zeros(4, 2), torch.zeros(4, 2, 16, 16), tgt, torch.Generator().manual_seed(0))
    assert abs(float(loss) - 2.0 * math.log(2)) < 1e-6 and info["bce"] == 0.0
    # a perfect prediction: confident classes and masks -> near zero
    a, b = two_person_targets()
    tgt, _ = targets_of(a, b)
    masks = torch.full((3, 2, 16, 16), -20.0)
    masks[:2] = (tgt * 2 - 1) * 20
    logits = torch.tensor([[10.0, -10], [10.0, -10], [-10.0, 10]])
    loss, info = crit.single(logits, masks, tgt, torch.Generator().manual_seed(0))
    assert info["ce"] < 1e-3
    # importance sampling picks edge points, where bilinear sampling blurs even a perfect mask,
    # so compare with the inverted masks instead of expecting 0
    wrong, _ = crit.single(logits, -masks, tgt, torch.Generator().manual_seed(0))
    assert float(loss) < 0.25 * float(wrong)
    # dice of identical masks ~ 0; of disjoint ~ 1
    m = torch.tensor([[20.0, 20, -20, -20]])
    assert float(batch_dice(m, torch.tensor([[1.0, 1, 0, 0]]))) < 1e-3
    assert float(batch_dice(m, torch.tensor([[0.0, 0, 1, 1]]))) > 0.6
    # deep supervision adds one term per auxiliary prediction
    pred = {"inst_logits": logits[None], "inst_masks": torch.zeros(1, 3, 2, 16, 16)}
    pred["aux"] = [dict(pred), dict(pred)]
    views = ({"instances": a[None], "rng_seed": torch.tensor([0])}, {"instances": b[None]})
    one, _ = segmentation_loss(*views, pred, crit, deep_supervision=False)
    three, _ = segmentation_loss(*views, pred, crit, deep_supervision=True)
    assert 2.7 < float(three / one) < 3.3  # three equal predictions (points differ per layer)


# ----------------------------------------------------------------------------------- densepose, body

def test_densepose_and_body_known_values():
    body = torch.zeros(1, H, W, dtype=torch.bool)
    body[0, :2] = True
    gt = {"densepose": torch.zeros(1, H, W, 3), "body_mask": body}
    pred = {"densepose": torch.full((1, H, W, 3), 0.5), "body_logit": torch.zeros(1, H, W)}
    assert torch.allclose(densepose_loss(gt, gt, pred, pred), torch.tensor([0.75]))
    pred_off = {"densepose": torch.where(body[..., None], 0.0, 0.9).expand(1, H, W, 3), "body_logit": torch.zeros(1, H, W)}
    assert float(densepose_loss(gt, gt, pred_off, pred_off)) == 0.0  # off-body pixels are ignored
    assert torch.allclose(body_mask_loss(gt, gt, pred, pred), torch.tensor([math.log(2)]))


def test_total_respects_flags_and_is_a_mean_of_samples():
    """Zeroed flags remove a term; the loss of a batch is the mean of its samples' losses."""
    p = grid_points().expand(2, -1, -1, -1).contiguous()
    a, b = two_person_targets(H, W)
    body = a > 0
    sup = {"pts3d": torch.tensor([True, True]), "match": torch.tensor([True, True]), "seg": torch.tensor([True, False]),
           "densepose": torch.tensor([True, False]), "body": torch.tensor([True, False])}
    extra = {"instances": torch.stack([a, a]), "body_mask": torch.stack([body, body]),
             "densepose": torch.rand(2, H, W, 3, generator=torch.Generator().manual_seed(0)),
             "supervise": sup, "rng_seed": torch.tensor([5, 6])}
    v1 = view(p, torch.eye(4, dtype=torch.float64)[None].expand(2, -1, -1), **extra)
    v2 = view(p, torch.eye(4, dtype=torch.float64)[None].expand(2, -1, -1), **{**extra, "instances": torch.stack([b, b])})
    g = torch.Generator().manual_seed(3)
    pred1 = {"pts3d": p.float() * 1.1, "conf": torch.rand(2, H, W, generator=g) + 1,
             "desc": F.normalize(torch.randn(2, H, W, 24, generator=g), dim=-1), "desc_conf": torch.ones(2, H, W) * 1.5,
             "densepose": torch.rand(2, H, W, 3, generator=g), "body_logit": torch.randn(2, H, W, generator=g),
             "inst_logits": torch.randn(2, 4, 2, generator=g), "inst_masks": torch.randn(2, 4, 2, H, W, generator=g)}
    pred2 = {"pts3d_in_other_view": p.float() * 0.9, **{k: pred1[k] for k in ("conf", "desc", "desc_conf", "densepose", "body_logit")}}
    crit = HAMSt3RLoss(LossConfig(seg_points=32, match_max=32))
    total, det = crit(v1, v2, pred1, pred2)
    terms, _ = crit.per_sample(v1, v2, pred1, pred2)
    assert set(crit.weights) == set(terms) == set(TERMS)  # the criterion weights exactly the named terms
    assert {k for k in det if k.startswith("loss_")} == {f"loss_{t}" for t in TERMS}
    no_dp, _ = HAMSt3RLoss(LossConfig(seg_points=32, match_max=32, lambda_dp=0.0)).per_sample(v1, v2, pred1, pred2)
    assert set(no_dp) == set(TERMS) - {"densepose"}  # a zero weight skips its term
    manual = sum(crit.weights[k] * (sup[k].float() * terms[k]).sum() / 2 for k in terms)
    assert torch.allclose(total, manual, rtol=1e-6)
    assert abs(det["loss_seg"] - crit.weights["seg"] * float(terms["seg"][0]) / 2) < 1e-6

    def sub(d, i):
        return {k: (sub(v, i) if isinstance(v, dict) else v[i:i + 1]) for k, v in d.items()}

    halves = [crit(sub(v1, i), sub(v2, i), sub(pred1, i), sub(pred2, i), batch_total=2)[0] for i in range(2)]
    assert torch.allclose(total, halves[0] + halves[1], rtol=1e-5)
    assert np.isfinite(det["total"])


# ----------------------------------------------------------------------------------- sky, pooling, negatives

def test_sky_loss_supervises_only_the_confidence_of_sky_pixels():
    """MASt3R's Regr3D sky loss: sky pixels (no valid depth) count with the error fixed at
    sky_loss_value, so their confidence is pushed down and their points get no gradient."""
    p = grid_points()
    valid = torch.ones(1, H, W, dtype=torch.bool)
    valid[0, :2] = False
    sky = ~valid
    v1, v2 = view(p, valid=valid, sky_mask=sky), view(p, valid=valid, sky_mask=sky)
    pts = (p.float() * 1.1).requires_grad_()
    conf = torch.full((1, H, W), 2.0, requires_grad=True)
    pred1, pred2 = {"pts3d": pts, "conf": conf}, {"pts3d_in_other_view": p.float(), "conf": conf}
    base, _ = conf_regression_loss(v1, v2, pred1, pred2)
    loss, _ = conf_regression_loss(v1, v2, pred1, pred2, sky_loss_value=2.0)
    n_valid, n_sky = int(valid.sum()), int(sky.sum())
    sky_term = 2.0 * 2.0 - 0.2 * math.log(2.0)
    # each view's mean now runs over valid + sky pixels, the sky ones at the fixed value
    err1 = float(conf_regression_loss(v1, v2, pred1, {"pts3d_in_other_view": p.float(), "conf": conf})[0].detach())
    expected = ((err1 - (-0.2 * math.log(2.0))) * n_valid + sky_term * n_sky) / (n_valid + n_sky) \
        + (-0.2 * math.log(2.0) * n_valid + sky_term * n_sky) / (n_valid + n_sky)
    assert float(loss) == pytest.approx(expected, rel=1e-5) and float(loss) > float(base)
    loss.sum().backward()
    assert torch.all(pts.grad[0, :2] == 0) and torch.any(pts.grad[0, 2:] != 0)
    assert torch.all(conf.grad[0, :2] > 0)  # lower confidence there lowers the loss
    # sky_mask on valid pixels is ignored, and views without sky_mask have none
    everywhere = view(p, valid=valid, sky_mask=torch.ones_like(valid))
    assert float(conf_regression_loss(v1, everywhere, pred1, pred2, sky_loss_value=2.0)[0]) == pytest.approx(
        float(loss), rel=1e-6)
    assert float(conf_regression_loss(view(p, valid=valid), view(p, valid=valid), pred1, pred2,
                                      sky_loss_value=2.0)[0]) == pytest.approx(float(base), rel=1e-6)


def two_samples_with_different_counts():
    p = grid_points().expand(2, -1, -1, -1).contiguous()
    valid = torch.ones(2, H, W, dtype=torch.bool)
    valid[1, : H - 1] = False  # sample 1 keeps one row of valid pixels
    eye = torch.eye(4, dtype=torch.float64)[None].expand(2, -1, -1)
    g = torch.Generator().manual_seed(4)
    v1, v2 = view(p, eye, valid), view(p, eye, valid)
    pred1 = {"pts3d": p.float() + 0.1 * torch.randn(2, H, W, 3, generator=g), "conf": 1 + torch.rand(2, H, W, generator=g)}
    pred2 = {"pts3d_in_other_view": p.float() + 0.1 * torch.randn(2, H, W, 3, generator=g),
             "conf": 1 + torch.rand(2, H, W, generator=g)}
    return v1, v2, pred1, pred2


def test_pooled_reduction_is_the_mean_over_all_valid_pixels():
    from training.losses.common import reduce_parts
    from training.losses.regression import conf_regression_parts

    v1, v2, pred1, pred2 = two_samples_with_different_counts()
    sums, counts, _ = conf_regression_parts(v1, v2, pred1, pred2)
    assert counts.tolist() == [[H * W, W], [H * W, W]]
    per = reduce_parts(sums, counts, "per_sample")
    pooled = reduce_parts(sums, counts, "pooled")
    assert torch.allclose(per, sums[0] / counts[0] + sums[1] / counts[1])
    assert float(pooled) == pytest.approx(float(sums[0].sum() / counts[0].sum() + sums[1].sum() / counts[1].sum()))
    assert abs(float(pooled) - float(per.mean())) > 1e-3  # the samples weigh by their pixel counts
    # through the criterion: raw_pts3d is the pooled mean, a flagged-off sample leaves it
    cfg = LossConfig(reduction="pooled", match_weight=0.0, lambda_seg=0.0, lambda_dp=0.0, lambda_mask=0.0)
    total, det = HAMSt3RLoss(cfg)(v1, v2, pred1, pred2)
    assert float(total) == pytest.approx(float(pooled), rel=1e-6) == det["raw_pts3d"]
    only0 = {**v1, "supervise": {"pts3d": torch.tensor([True, False])}}
    _, det0 = HAMSt3RLoss(cfg)(only0, v2, pred1, pred2)
    assert det0["raw_pts3d"] == pytest.approx(float(sums[0, 0] / counts[0, 0] + sums[1, 0] / counts[1, 0]), rel=1e-6)
    # a micro-batch of a larger batch contributes its share, as with per-sample averaging
    half, _ = HAMSt3RLoss(cfg)(v1, v2, pred1, pred2, batch_total=4)
    assert float(half) == pytest.approx(float(total) / 2, rel=1e-6)
    with pytest.raises(ValueError, match="unknown reduction"):
        reduce_parts(sums, counts, "median")


def test_padded_negatives_follow_mast3rs_counts_and_enlarge_the_denominators():
    from training.losses.matching import padded_correspondences

    p = grid_points()
    v1, v2 = view(p), view(p)
    valid = torch.ones(1, H, W, dtype=torch.bool)
    valid[0, :, : W // 2] = False  # half of each view without depth: 24 matches, 24 free pixels
    w1, w2 = view(p, valid=valid), view(p, valid=valid)
    idx1, idx2, ok = padded_correspondences(w1, w2, 0, n_corres=32, nneg=0.5, depth_tol=0.03,
                                            generator=torch.Generator().manual_seed(0))
    assert len(idx1) == 32 and int(ok.sum()) == 16  # int(32 * (1 - 0.5)) matches, 16 negatives
    assert set(idx1[~ok].tolist()).isdisjoint(set(gt_correspondences(w1, w2, 0)[0].tolist()))
    assert len(set(idx2[~ok].tolist())) == 16
    # too few matches: the negatives fill the rest; too few free pixels: more matches
    few = padded_correspondences(w1, w2, 0, n_corres=40, nneg=0.2, depth_tol=0.03,
                                 generator=torch.Generator().manual_seed(0))
    assert len(few[0]) == 40 and int(few[2].sum()) == 24
    full = padded_correspondences(v1, v2, 0, n_corres=40, nneg=0.5, depth_tol=0.03,
                                  generator=torch.Generator().manual_seed(0))
    assert len(full[0]) == 40 and int(full[2].sum()) == 40  # every pixel matches: no negatives exist
    # the same positives score worse with negatives in the softmax, and only positives count
    good = F.normalize(torch.randn(1, H, W, 24, generator=torch.Generator().manual_seed(0)), dim=-1)
    conf = torch.ones(1, H, W)
    pred = {"desc": good, "desc_conf": conf}
    plain, d_plain = matching_loss(w1, w2, pred, pred, with_conf=False, max_matches=16)
    padded, d_pad = matching_loss(w1, w2, pred, pred, with_conf=False, max_matches=32, nneg=0.5)
    assert float(d_plain["matches"][0]) == float(d_pad["matches"][0]) == 16
    assert float(padded) > float(plain)
    d = torch.eye(4)
    assert torch.allclose(infonce_proper(d, d, 0.5, torch.tensor([True, True, False, False])),
                          infonce_proper(d, d, 0.5)[:2])


def test_matching_uses_the_views_correspondences_when_they_carry_them():
    p = grid_points()
    good = F.normalize(torch.randn(1, H, W, 24, generator=torch.Generator().manual_seed(0)), dim=-1)
    pred = {"desc": good, "desc_conf": torch.ones(1, H, W)}
    corres = torch.tensor([[[0, 0], [3, 2], [7, 5], [1, 4]]])  # (x, y)
    shuffled = corres[:, [1, 0, 2, 3]]  # view 2's rows 0 and 1 swapped: two wrong pairs
    v1 = view(p, corres=corres, valid_corres=torch.tensor([[True, True, True, False]]))
    right, det = matching_loss(v1, view(p, corres=corres), pred, pred, with_conf=False)
    wrong, _ = matching_loss(v1, view(p, corres=shuffled), pred, pred, with_conf=False)
    assert float(det["matches"][0]) == 3 and float(wrong) > float(right)
    flat = corres[0, :, 1] * W + corres[0, :, 0]
    expected = infonce_proper(good[0].reshape(-1, 24)[flat], good[0].reshape(-1, 24)[flat], 0.05,
                              torch.tensor([True, True, True, False])).mean()
    assert float(right) == pytest.approx(float(expected), rel=1e-6)
    # mast3r's placeholder (0 rows, NaN) means: none given, use the ground truth
    none = view(p, corres=torch.full((1, 0, 2), float("nan")))
    _, d_gt = matching_loss(none, view(p, corres=torch.full((1, 0, 2), float("nan"))), pred, pred, max_matches=8)
    assert float(d_gt["matches"][0]) == 8


def test_loss_config_checks_the_new_keys():
    from datagen.schema import SchemaError

    with pytest.raises(SchemaError, match="match_nneg"):
        LossConfig(match_nneg=1.0).check("loss")
    with pytest.raises(SchemaError, match="sky_loss_value"):
        LossConfig(sky_loss_value=-1.0).check("loss")
    LossConfig(match_nneg=0.5, reduction="pooled", sky_loss_value=2.0).check("loss")
