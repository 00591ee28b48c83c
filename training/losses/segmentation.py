"""Two-view instance segmentation loss in Mask2Former's style, with matcher and criterion apart.

A query predicts a class (0 = human, 1 = no-object) and one mask per view; a ground-truth person
is one target with a mask in each view (empty where they are not seen). :class:`HungarianMatcher`
assigns queries to persons *jointly over both views* (mask costs on points sampled in both
views); :class:`SetCriterion` then applies cross-entropy (no-object weight 0.1) to every query
and sigmoid BCE + dice to the matched masks on importance-sampled points, for the final
prediction and each auxiliary one (deep supervision).

Shapes per sample: ``logits`` Q x 2, ``masks`` Q x 2 x H x W (logits), targets ``masks``
K x 2 x H x W (float 0/1). Batched inputs: ``pred1["inst_logits"]`` B x Q x 2,
``pred1["inst_masks"]`` B x Q x 2 x H x W, ``view{1,2}["instances"]`` B x H x W person ids (0 = none).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from scipy.optimize import linear_sum_assignment

from training.losses.common import sample_generator


def point_sample(masks: torch.Tensor, coords: torch.Tensor) -> torch.Tensor:
    """Bilinear samples of ``masks`` (M x V x H x W) at normalised points ``coords``
    (M x V x P x 2, (x, y) in [0, 1], pixel-area convention) -> M x V x P."""
    m, v, h, w = masks.shape
    grid = (2.0 * coords - 1.0).reshape(m * v, 1, -1, 2)
    out = F.grid_sample(masks.reshape(m * v, 1, h, w).float(), grid.to(masks.device, torch.float32),
                        mode="bilinear", align_corners=False)
    return out.reshape(m, v, -1)


def targets_of(inst1: torch.Tensor, inst2: torch.Tensor) -> tuple[torch.Tensor, list[int]]:
    """Person masks of one sample from its two H x W id maps: K x 2 x H x W float (K persons
    seen in either view, ascending id) and their ids."""
    ids = torch.unique(torch.cat([inst1.reshape(-1), inst2.reshape(-1)]))
    ids = [int(i) for i in ids if i > 0]
    if not ids:
        return inst1.new_zeros((0, 2, *inst1.shape), dtype=torch.float32), []
    idt = torch.tensor(ids, device=inst1.device)[:, None, None]
    return torch.stack([(inst1[None] == idt), (inst2[None] == idt)], dim=1).float(), ids


def batch_sigmoid_ce(inputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Pairwise mean BCE: inputs Q x P logits, targets K x P in {0,1} -> Q x K."""
    p = inputs.shape[1]
    pos = F.binary_cross_entropy_with_logits(inputs, torch.ones_like(inputs), reduction="none")
    neg = F.binary_cross_entropy_with_logits(inputs, torch.zeros_like(inputs), reduction="none")
    return (pos @ targets.T + neg @ (1 - targets).T) / p


def batch_dice(inputs: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Pairwise dice loss: inputs Q x P logits, targets K x P -> Q x K."""
    s = inputs.sigmoid()
    num = 2 * s @ targets.T
    den = s.sum(-1)[:, None] + targets.sum(-1)[None, :]
    return 1 - (num + 1) / (den + 1)


class HungarianMatcher:
    """Minimum-cost assignment of queries to persons (scipy ``linear_sum_assignment``).

    Cost = ``cost_class * (-p_human) + cost_mask * BCE + cost_dice * dice``, the mask terms on
    ``points`` uniformly random points per view, the same points for every query and target, the
    two views' points concatenated (so a query is matched to a person over both views)."""

    def __init__(self, cost_class: float = 2.0, cost_mask: float = 5.0, cost_dice: float = 5.0,
                 points: int = 1024) -> None:
        self.cost_class, self.cost_mask, self.cost_dice, self.points = cost_class, cost_mask, cost_dice, points

    @torch.no_grad()
    def cost(self, logits: torch.Tensor, masks: torch.Tensor, tgt: torch.Tensor,
             generator: torch.Generator) -> torch.Tensor:
        """Q x K cost matrix (logits Q x 2, masks Q x 2 x H x W, tgt K x 2 x H x W)."""
        q, k = masks.shape[0], tgt.shape[0]
        coords = torch.rand((1, 2, self.points, 2), generator=generator)
        pm = point_sample(masks, coords.expand(q, -1, -1, -1)).reshape(q, -1)
        tm = point_sample(tgt, coords.expand(k, -1, -1, -1)).reshape(k, -1)
        prob = logits.float().softmax(-1)[:, 0]
        return (self.cost_class * -prob[:, None] + self.cost_mask * batch_sigmoid_ce(pm, tm)
                + self.cost_dice * batch_dice(pm, tm))

    @torch.no_grad()
    def __call__(self, logits: torch.Tensor, masks: torch.Tensor, tgt: torch.Tensor,
                 generator: torch.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``(query indices, target indices)``, sorted by target index; empty when K = 0."""
        if tgt.shape[0] == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        c = self.cost(logits, masks, tgt, generator).cpu().numpy()
        # a diverged prediction must reach the trainer's non-finite guard, not crash scipy here
        c = np.nan_to_num(c, nan=1e8, posinf=1e8, neginf=-1e8)
        rows, cols = linear_sum_assignment(c)
        order = np.argsort(cols)
        return rows[order].astype(np.int64), cols[order].astype(np.int64)


def importance_points(masks: torch.Tensor, points: int, generator: torch.Generator,
                      oversample: float = 3.0, importance: float = 0.75) -> torch.Tensor:
    """Mask2Former's uncertainty point sampling: per mask and view, draw ``oversample * points``
    random points, keep the ``importance * points`` most uncertain (logit nearest 0), fill with
    random ones. masks M x V x H x W logits -> coords M x V x points x 2."""
    m, v = masks.shape[:2]
    n_over = int(points * oversample)
    cand = torch.rand((m, v, n_over, 2), generator=generator)
    with torch.no_grad():
        unc = -point_sample(masks.detach(), cand).abs()  # M x V x n_over
    n_imp = int(importance * points)
    top = unc.topk(n_imp, dim=-1).indices.cpu()
    picked = torch.gather(cand, 2, top[..., None].expand(-1, -1, -1, 2))
    rest = torch.rand((m, v, points - n_imp, 2), generator=generator)
    return torch.cat([picked, rest], dim=2)


class SetCriterion:
    """Per-sample loss of one prediction given the matching: ``weight_ce * CE`` over all Q
    queries (class weights human 1, no-object ``eos_coef``) ``+ weight_mask * BCE + weight_dice *
    dice`` over matched masks on importance-sampled points (both views' points pooled per mask),
    the mask terms averaged over the K persons."""

    def __init__(self, matcher: HungarianMatcher, *, weight_ce: float = 2.0, weight_mask: float = 5.0,
                 weight_dice: float = 5.0, eos_coef: float = 0.1, points: int = 1024,
                 oversample: float = 3.0, importance: float = 0.75) -> None:
        self.matcher = matcher
        self.weight_ce, self.weight_mask, self.weight_dice = weight_ce, weight_mask, weight_dice
        self.eos_coef, self.points = eos_coef, points
        self.oversample, self.importance = oversample, importance

    def single(self, logits: torch.Tensor, masks: torch.Tensor, tgt: torch.Tensor,
               generator: torch.Generator) -> tuple[torch.Tensor, dict[str, float]]:
        """Loss of one sample's prediction (logits Q x 2, masks Q x 2 x H x W) against targets
        K x 2 x H x W: a scalar and its parts."""
        qi, ti = self.matcher(logits, masks, tgt, generator)
        target_cls = torch.ones(logits.shape[0], dtype=torch.long, device=logits.device)
        target_cls[torch.as_tensor(qi, device=logits.device)] = 0
        weight = torch.tensor([1.0, self.eos_coef], device=logits.device)
        ce = F.cross_entropy(logits.float(), target_cls, weight=weight)
        if len(qi) == 0:
            zero = masks.sum() * 0.0
            return self.weight_ce * ce + zero, {"ce": float(ce.detach()), "bce": 0.0, "dice": 0.0}
        src = masks[torch.as_tensor(qi, device=masks.device)]
        tg = tgt[torch.as_tensor(ti, device=tgt.device)]
        coords = importance_points(src, self.points, generator, self.oversample, self.importance)
        ps = point_sample(src, coords).reshape(len(qi), -1)
        pt = point_sample(tg, coords).reshape(len(qi), -1)
        bce = F.binary_cross_entropy_with_logits(ps, pt, reduction="none").mean(1).sum() / len(ti)
        s = ps.sigmoid()
        dice = (1 - (2 * (s * pt).sum(1) + 1) / (s.sum(1) + pt.sum(1) + 1)).sum() / len(ti)
        loss = self.weight_ce * ce + self.weight_mask * bce + self.weight_dice * dice
        return loss, {"ce": float(ce.detach()), "bce": float(bce.detach()), "dice": float(dice.detach())}


def segmentation_loss(view1: dict, view2: dict, pred1: dict, criterion: SetCriterion,
                      deep_supervision: bool = True) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """Per-sample segmentation loss B: the final prediction's :meth:`SetCriterion.single` plus,
    with ``deep_supervision``, that of every ``pred1["aux"]`` entry. Details (B each): ``ce``,
    ``bce``, ``dice`` of the final prediction, ``persons`` (K)."""
    bsz = pred1["inst_logits"].shape[0]
    layers = [pred1] + (list(pred1.get("aux", [])) if deep_supervision else [])
    losses, parts = [], {"ce": [], "bce": [], "dice": [], "persons": []}
    for b in range(bsz):
        tgt, ids = targets_of(view1["instances"][b], view2["instances"][b])
        total = 0.0
        for li, layer in enumerate(layers):
            g = sample_generator(view1, b, 100 + li)
            loss, info = criterion.single(layer["inst_logits"][b], layer["inst_masks"][b], tgt, g)
            total = total + loss
            if li == 0:
                for k in ("ce", "bce", "dice"):
                    parts[k].append(info[k])
        parts["persons"].append(float(len(ids)))
        losses.append(total)
    return torch.stack(losses), {k: torch.tensor(v) for k, v in parts.items()}
