"""HAMSt3R losses; shapes documented in each module.

- :mod:`~training.losses.regression`: DUSt3R ConfLoss (``conf_regression_loss``)
- :mod:`~training.losses.matching`: MASt3R InfoNCE matching (``matching_loss``, ``gt_correspondences``)
- :mod:`~training.losses.segmentation`: ``HungarianMatcher``, ``SetCriterion``, ``segmentation_loss``
- :mod:`~training.losses.densepose`: ``densepose_loss``, ``body_mask_loss``
- :mod:`~training.losses.total`: ``HAMSt3RLoss`` / ``LossConfig`` (the weighted sum)
"""

from training.losses.densepose import body_mask_loss, densepose_loss
from training.losses.matching import gt_correspondences, infonce_proper, matching_loss
from training.losses.regression import conf_regression_loss
from training.losses.segmentation import (
    HungarianMatcher,
    SetCriterion,
    segmentation_loss,
)
from training.losses.terms import TERMS
from training.losses.total import HAMSt3RLoss, LossConfig

__all__ = [
    "TERMS",
    "HAMSt3RLoss",
    "HungarianMatcher",
    "LossConfig",
    "SetCriterion",
    "body_mask_loss",
    "conf_regression_loss",
    "densepose_loss",
    "gt_correspondences",
    "infonce_proper",
    "matching_loss",
    "segmentation_loss",
]
