"""DensePose regression (L2 on body pixels) and body-mask BCE, per sample, over both views.

Inputs: ``pred{1,2}["densepose"]`` B x H x W x 3 in [0, 1], ``pred{1,2}["body_logit"]`` B x H x W;
ground truth ``view{1,2}["densepose"]`` B x H x W x 3 (template coordinates), ``body_mask``
B x H x W bool (the bare body, the paper's "SMPL projection").
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from training.losses.common import masked_mean_per_sample


def densepose_loss(view1: dict, view2: dict, pred1: dict, pred2: dict) -> torch.Tensor:
    """``L_dp`` per sample (B): mean over the body pixels of both views of
    ``||P_dp - P_gt||_2^2`` (squared distance summed over the 3 coordinates); 0 without body pixels."""
    errs, masks = [], []
    for view, pred in ((view1, pred1), (view2, pred2)):
        errs.append(((pred["densepose"].float() - view["densepose"].float()) ** 2).sum(-1).flatten(1))
        masks.append(view["body_mask"].bool().flatten(1))
    return masked_mean_per_sample(torch.cat(errs, 1), torch.cat(masks, 1))


def body_mask_loss(view1: dict, view2: dict, pred1: dict, pred2: dict) -> torch.Tensor:
    """``L_mask`` per sample (B): binary cross-entropy of ``body_logit`` against ``body_mask``,
    averaged over all pixels of both views."""
    terms = [F.binary_cross_entropy_with_logits(pred["body_logit"].float(), view["body_mask"].float(),
                                                reduction="none").flatten(1).mean(1)
             for view, pred in ((view1, pred1), (view2, pred2))]
    return 0.5 * (terms[0] + terms[1])
