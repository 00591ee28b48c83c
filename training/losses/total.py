"""The HAMSt3R training objective:
``L = L_MASt3R + lambda1 L_seg + lambda2 L_dp + lambda3 L_mask`` with
``L_MASt3R = L_regr + w_match L_match`` (MASt3R: ``ConfLoss(Regr3D(L21, '?avg_dis'), alpha=0.2) +
0.075 * ConfMatchingLoss(InfoNCE(proper, 0.05), alpha=10, 'mean')``), lambda = (0.01, 1, 1)
(the paper's supplementary material).

Every term is computed per sample and masked by the sample's supervision flags
(``view1["supervise"][term]``, B bools: generic multi-view data supervises only ``pts3d`` and
``match``), then averaged over the *whole* batch (a flagged-off sample counts as 0). So the loss
of a batch is the mean of independent per-sample losses, and splitting a batch over DDP
processes (which average gradients) gives the same gradients as one process on the whole batch.
``reduction: pooled`` offers the references' averaging instead for ``pts3d`` and ``match``: one
mean over every supervised pixel (match) of the batch, so dust3r / mast3r loss numbers can be
reproduced; it weighs a sample by its pixel (match) count and depends on how a batch is split.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import torch

from datagen.schema import SchemaError
from training.losses.common import reduce_parts, sample_flags
from training.losses.densepose import body_mask_loss, densepose_loss
from training.losses.matching import matching_parts
from training.losses.regression import conf_regression_parts
from training.losses.segmentation import (
    HungarianMatcher,
    SetCriterion,
    segmentation_loss,
)


@dataclasses.dataclass(frozen=True)
class LossConfig:
    """Weights and settings of :class:`HAMSt3RLoss`; the ``loss`` section of the training config."""

    alpha: float = 0.2                # ConfLoss
    metric_scale: bool = False        # MASt3R '?avg_dis' for all data (per-sample flag "metric" overrides)
    # per_sample: each sample's own means, then the batch mean; pooled: the references' mean over
    # every valid pixel / match of the batch (pts3d and match terms)
    reduction: Literal["per_sample", "pooled"] = "per_sample"
    sky_loss_value: float = 0.0       # MASt3R Regr3D's sky loss (2 there); 0 = sky unsupervised
    match_weight: float = 0.075
    match_temperature: float = 0.05
    match_alpha: float = 10.0
    match_max: int = 1024
    match_depth_tol: float = 0.03
    match_nneg: float | None = None   # MASt3R's nneg: pad to match_max rows with non-matching pixels
    lambda_seg: float = 0.01
    lambda_dp: float = 1.0
    lambda_mask: float = 1.0
    seg_cost_class: float = 2.0
    seg_cost_mask: float = 5.0
    seg_cost_dice: float = 5.0
    seg_eos_coef: float = 0.1
    seg_points: int = 1024
    seg_oversample: float = 3.0
    seg_importance: float = 0.75
    deep_supervision: bool = True

    def check(self, path: str) -> None:
        """Ranges (called by :func:`datagen.schema.build` with this section's key path)."""
        for key in ("match_weight", "lambda_seg", "lambda_dp", "lambda_mask", "seg_cost_class", "seg_cost_mask",
                    "seg_cost_dice", "seg_eos_coef", "match_depth_tol", "sky_loss_value"):
            if getattr(self, key) < 0:
                raise SchemaError(f"{path}.{key}: must be >= 0, got {getattr(self, key)}")
        for key in ("alpha", "match_temperature"):
            if getattr(self, key) <= 0:
                raise SchemaError(f"{path}.{key}: must be > 0, got {getattr(self, key)}")
        for key in ("match_max", "seg_points"):
            if getattr(self, key) < 1:
                raise SchemaError(f"{path}.{key}: must be >= 1, got {getattr(self, key)}")
        if self.match_nneg is not None and not 0.0 <= self.match_nneg < 1.0:
            raise SchemaError(f"{path}.match_nneg: must be in [0, 1) or null, got {self.match_nneg}")
        if self.seg_oversample < 1:
            raise SchemaError(f"{path}.seg_oversample: must be >= 1, got {self.seg_oversample}")
        if not 0.0 <= self.seg_importance <= 1.0:
            raise SchemaError(f"{path}.seg_importance: must be in [0, 1], got {self.seg_importance}")


class HAMSt3RLoss:
    """``loss(view1, view2, pred1, pred2) -> (total scalar, details)``; details are floats:
    each weighted term (``loss_<term>``), unweighted monitors (``regr``, ``conf``, ``matches``,
    ``seg_ce``/``seg_bce``/``seg_dice``) and ``total``."""

    def __init__(self, config: LossConfig = LossConfig()) -> None:
        self.config = c = config
        matcher = HungarianMatcher(c.seg_cost_class, c.seg_cost_mask, c.seg_cost_dice, c.seg_points)
        self.set_criterion = SetCriterion(matcher, weight_ce=c.seg_cost_class, weight_mask=c.seg_cost_mask,
                                          weight_dice=c.seg_cost_dice, eos_coef=c.seg_eos_coef,
                                          points=c.seg_points, oversample=c.seg_oversample,
                                          importance=c.seg_importance)
        self.weights = {"pts3d": 1.0, "match": c.match_weight, "seg": c.lambda_seg,
                        "densepose": c.lambda_dp, "body": c.lambda_mask}

    def parts(self, view1: dict, view2: dict, pred1: dict, pred2: dict
              ) -> tuple[dict[str, tuple[torch.Tensor, torch.Tensor]], dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """The terms with a non-zero weight, unweighted: ``(parts, terms, monitors)``. ``parts``
        holds the references' terms (``pts3d``, ``match``) as ``(sums G x B, counts G x B)``
        (:func:`~training.losses.common.reduce_parts`), ``terms`` the others per sample (B each)."""
        c = self.config
        metric = False
        if c.metric_scale:  # metric only where the data is metric too
            metric = torch.as_tensor(view1.get("is_metric_scale", True), device=view1["img"].device).bool()
        parts, terms, mon = {}, {}, {}
        s, n, d = conf_regression_parts(view1, view2, pred1, pred2, alpha=c.alpha, metric_scale=metric,
                                        sky_loss_value=c.sky_loss_value)
        parts["pts3d"] = (s, n)
        mon.update(d)
        if self.weights["match"]:
            s, n, d = matching_parts(view1, view2, pred1, pred2, temperature=c.match_temperature,
                                     alpha=c.match_alpha, max_matches=c.match_max, depth_tol=c.match_depth_tol,
                                     nneg=c.match_nneg)
            parts["match"] = (s, n)
            mon.update(d)
        if self.weights["seg"] and "inst_logits" in pred1:
            terms["seg"], d = segmentation_loss(view1, view2, pred1, self.set_criterion, c.deep_supervision)
            mon.update({f"seg_{k}": v for k, v in d.items()})
        if self.weights["densepose"]:
            terms["densepose"] = densepose_loss(view1, view2, pred1, pred2)
        if self.weights["body"]:
            terms["body"] = body_mask_loss(view1, view2, pred1, pred2)
        return parts, terms, mon

    def per_sample(self, view1: dict, view2: dict, pred1: dict, pred2: dict) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """Unweighted per-sample terms (B each) for the terms with a non-zero weight, and monitors."""
        parts, terms, mon = self.parts(view1, view2, pred1, pred2)
        per = {name: reduce_parts(s, n, "per_sample") for name, (s, n) in parts.items()}
        return per | terms, mon

    def __call__(self, view1: dict, view2: dict, pred1: dict, pred2: dict,
                 batch_total: int | None = None) -> tuple[torch.Tensor, dict[str, float]]:
        """Total loss: ``sum over terms of weight * sum_b flag_b * term_b / batch_total``
        (``batch_total`` defaults to this batch's size; pass the global batch size when a batch
        is a micro-batch of a larger one). With ``reduction: pooled`` the ``pts3d`` and ``match``
        terms are instead ``weight * pooled * B / batch_total``, ``pooled`` their mean over every
        supervised pixel / match of the flagged samples of this batch (the references' mean,
        taken per process as theirs is)."""
        parts, terms, mon = self.parts(view1, view2, pred1, pred2)
        bsz = view1["img"].shape[0]
        n = float(batch_total or bsz)
        total = 0.0
        details: dict[str, float] = {}
        pooled = self.config.reduction == "pooled"
        for name, (s, cnt) in parts.items():
            if pooled:
                flags = sample_flags(view1, name, bsz, s.device)
                raw = reduce_parts(s, cnt, "pooled", flags)
                # the batch's pooled mean, a share bsz / n of it when this is a micro-batch
                weighted = self.weights[name] * raw * (bsz / n)
                details[f"loss_{name}"] = float(weighted.detach())
                details[f"raw_{name}"] = float(raw.detach())
                total = total + weighted
            else:
                terms[name] = reduce_parts(s, cnt, "per_sample")
        for name, per in terms.items():
            flags = sample_flags(view1, name, bsz, per.device)
            weighted = self.weights[name] * (flags * per).sum() / n
            total = total + weighted
            details[f"loss_{name}"] = float(weighted.detach())
            nflag = float(flags.sum())
            details[f"raw_{name}"] = float((flags * per.detach()).sum() / nflag) if nflag else 0.0
        for k, v in mon.items():
            details[k] = float(v.float().mean())
        details["total"] = float(total.detach())
        return total, details
