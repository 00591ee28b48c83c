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
"""

from __future__ import annotations

import dataclasses

import torch

from datagen.schema import SchemaError
from training.losses.common import sample_flags
from training.losses.densepose import body_mask_loss, densepose_loss
from training.losses.matching import matching_loss
from training.losses.regression import conf_regression_loss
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
    match_weight: float = 0.075
    match_temperature: float = 0.05
    match_alpha: float = 10.0
    match_max: int = 1024
    match_depth_tol: float = 0.03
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
                    "seg_cost_dice", "seg_eos_coef", "match_depth_tol"):
            if getattr(self, key) < 0:
                raise SchemaError(f"{path}.{key}: must be >= 0, got {getattr(self, key)}")
        for key in ("alpha", "match_temperature"):
            if getattr(self, key) <= 0:
                raise SchemaError(f"{path}.{key}: must be > 0, got {getattr(self, key)}")
        for key in ("match_max", "seg_points"):
            if getattr(self, key) < 1:
                raise SchemaError(f"{path}.{key}: must be >= 1, got {getattr(self, key)}")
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

    def per_sample(self, view1: dict, view2: dict, pred1: dict, pred2: dict) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """Unweighted per-sample terms (B each) for the terms with a non-zero weight, and monitors."""
        c = self.config
        metric = False
        if c.metric_scale:  # metric only where the data is metric too
            metric = torch.as_tensor(view1.get("is_metric_scale", True), device=view1["img"].device).bool()
        terms, mon = {}, {}
        terms["pts3d"], d = conf_regression_loss(view1, view2, pred1, pred2, alpha=c.alpha, metric_scale=metric)
        mon.update(d)
        if self.weights["match"]:
            terms["match"], d = matching_loss(view1, view2, pred1, pred2, temperature=c.match_temperature,
                                              alpha=c.match_alpha, max_matches=c.match_max,
                                              depth_tol=c.match_depth_tol)
            mon.update(d)
        if self.weights["seg"] and "inst_logits" in pred1:
            terms["seg"], d = segmentation_loss(view1, view2, pred1, self.set_criterion, c.deep_supervision)
            mon.update({f"seg_{k}": v for k, v in d.items()})
        if self.weights["densepose"]:
            terms["densepose"] = densepose_loss(view1, view2, pred1, pred2)
        if self.weights["body"]:
            terms["body"] = body_mask_loss(view1, view2, pred1, pred2)
        return terms, mon

    def __call__(self, view1: dict, view2: dict, pred1: dict, pred2: dict,
                 batch_total: int | None = None) -> tuple[torch.Tensor, dict[str, float]]:
        """Total loss: ``sum over terms of weight * sum_b flag_b * term_b / batch_total``
        (``batch_total`` defaults to this batch's size; pass the global batch size when a batch
        is a micro-batch of a larger one)."""
        terms, mon = self.per_sample(view1, view2, pred1, pred2)
        bsz = view1["img"].shape[0]
        n = float(batch_total or bsz)
        total = 0.0
        details: dict[str, float] = {}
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
