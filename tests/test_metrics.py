"""Each metric on a hand-made case with a known answer."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from training.metrics import (
    camera_metrics,
    densepose_error,
    depth_metrics,
    instance_iou,
    mask_iou,
    mean_average_accuracy,
    person_metrics,
    relative_pose_metrics,
)


def test_depth_rel_and_tau_after_median_alignment():
    gt = np.array([[1.0, 2.0], [4.0, 0.0]])  # 0 = no ground truth, ignored
    pred = 3.0 * np.array([[1.0, 2.0], [4.4, 7.0]])
    m = depth_metrics(pred, gt)
    assert m["scale"] == pytest.approx(1 / 3)
    assert m["rel"] == pytest.approx(0.1 / 3)  # only the 4 m pixel is off, by 10 %
    assert m["tau"] == pytest.approx(2 / 3)
    raw = depth_metrics(pred, gt, align=False)
    assert raw["rel"] == pytest.approx(np.mean([2.0, 2.0, 2.3]))


def cameras_on_circle(n=3):
    c2w = np.tile(np.eye(4), (n, 1, 1))
    for k in range(n):
        a = 2 * np.pi * k / n
        c2w[k, :3, :3] = Rotation.from_euler("z", a).as_matrix()
        c2w[k, :3, 3] = [2 * np.cos(a), 2 * np.sin(a), 1.0]
    return c2w


def test_relative_pose_metrics_perfect_up_to_similarity():
    gt = cameras_on_circle(4)
    S = np.eye(4)
    S[:3, :3] = 2.5 * Rotation.from_rotvec([0.3, -0.2, 1.0]).as_matrix()
    S[:3, 3] = [1, 2, 3]
    pred = S @ gt
    pred[:, :3, :3] /= 2.5  # keep rotations orthonormal: a similarity of the world
    m = relative_pose_metrics(pred, gt)
    assert m["RRA@15"] == 1 and m["RTA@15"] == 1 and m["mAA(30)"] == pytest.approx(1.0)
    c = camera_metrics(pred, gt)
    assert c["s-TE"] == pytest.approx(0, abs=1e-9) and c["AE"] == pytest.approx(0, abs=1e-6)
    assert c["TE"] > 0.5  # SE(3) alignment cannot undo the scale of 2.5
    assert c["s-CCA@10"] == 1


def test_one_camera_rotated_20_degrees():
    gt = cameras_on_circle(3)
    pred = gt.copy()
    pred[2, :3, :3] = pred[2, :3, :3] @ Rotation.from_euler("x", 20, degrees=True).as_matrix()
    m = relative_pose_metrics(pred, gt)
    assert m["RRA@15"] == pytest.approx(1 / 3)  # pairs (0, 2) and (1, 2) are 20 degrees off
    assert m["RTA@15"] == 1  # camera 2 is always the second camera: its centre did not move
    assert m["mAA(30)"] == pytest.approx((20 * (1 / 3) + 10 * 1) / 30)
    c = camera_metrics(pred, gt)
    assert c["AE"] == pytest.approx(40 / 3) and c["TE"] == pytest.approx(0, abs=1e-9)


def test_translation_direction_error_and_maa_bins():
    gt = cameras_on_circle(2)
    pred = gt.copy()
    pred[1, :3, 3] = gt[0, :3, 3] + Rotation.from_euler("z", 10, degrees=True).apply(gt[1, :3, 3] - gt[0, :3, 3])
    m = relative_pose_metrics(pred, gt)
    assert m["trans_err_deg"] == pytest.approx(10)
    assert mean_average_accuracy(np.array([0.0]), np.array([10.0])) == pytest.approx(20 / 30)


def test_camera_centre_accuracy_threshold():
    gt = cameras_on_circle(8)  # largest centre distance = 4 m -> CCA@10 threshold 0.4 m
    pred = gt.copy()
    pred[0, :3, 3] += [0, 0, 0.8]  # pulls the SE(3) fit by ~0.1 m, stays the only outlier
    c = camera_metrics(pred, gt)
    assert c["CCA@10"] == pytest.approx(7 / 8)
    assert c["s-CCA@10"] == pytest.approx(7 / 8)


def test_person_metrics_world_group_procrustes():
    rng = np.random.default_rng(0)
    gt = rng.normal(size=(2, 23, 3))
    shifted = gt + [0.1, 0.0, 0.0]
    m = person_metrics(shifted, gt)
    assert m["W-MPJPE"] == pytest.approx(0.1) and m["GA-MPJPE"] == pytest.approx(0, abs=1e-9)
    assert m["PA-MPJPE"] == pytest.approx(0, abs=1e-9)
    apart = gt + np.array([[[0.2, 0, 0]], [[-0.2, 0, 0]]])  # persons moved apart: group fit cannot fix it
    m = person_metrics(apart, gt)
    assert m["GA-MPJPE"] > 0.05 and m["PA-MPJPE"] == pytest.approx(0, abs=1e-9)
    back = (np.eye(3), np.array([-0.1, 0, 0]))
    assert person_metrics(shifted, gt, world_sim=(1.0, *back))["W-MPJPE"] == pytest.approx(0, abs=1e-12)


def test_instance_iou_with_swapped_ids_and_a_missed_person():
    gt = np.zeros((4, 4), int)
    gt[:2, :2] = 1
    gt[2:, 2:] = 2
    gt[0, 3] = 3
    pred = np.zeros_like(gt)
    pred[:2, :2] = 7  # person 1, perfect, other ID
    pred[2:, 2] = 5  # half of person 2
    assert instance_iou(pred, gt) == pytest.approx((1.0 + 0.5 + 0.0) / 3)
    assert np.isnan(instance_iou(pred, np.zeros_like(gt)))


def test_densepose_error_in_template_metres_and_mask_iou():
    gt = np.full((2, 2, 3), 0.5)
    pred = gt.copy()
    pred[..., 0] += 0.1  # 0.1 of the 1.2 m template width
    body = np.array([[True, False], [True, True]])
    assert densepose_error(pred, gt, body) == pytest.approx(0.12)
    assert mask_iou(body, np.ones((2, 2), bool)) == pytest.approx(0.75)
