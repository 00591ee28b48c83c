"""The paper's evaluation metrics: multi-view depth, relative and absolute camera pose, person
joints, instance masks and DensePose. Pure numpy functions; see each module's docstring."""

from training.metrics.cameras import (
                                      camera_metrics,
                                      mean_average_accuracy,
                                      relative_pose_errors,
                                      relative_pose_metrics,
)
from training.metrics.depth import depth_metrics, median_scale
from training.metrics.masks import densepose_error, instance_iou, iou_matrix, mask_iou
from training.metrics.persons import match_by_overlap, mpjpe, person_metrics

__all__ = ["camera_metrics", "densepose_error", "depth_metrics", "instance_iou", "iou_matrix", "mask_iou",
           "match_by_overlap", "mean_average_accuracy", "median_scale", "mpjpe", "person_metrics",
           "relative_pose_errors", "relative_pose_metrics"]
