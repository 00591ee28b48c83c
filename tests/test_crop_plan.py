"""CropPlan: the intrinsics it gives agree with the pixels its resampling moves."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic import box_cameras, intrinsics, ray_hits, render_view

from training.data.geometry import CropPlan, crop_resize_plan

W, H = 96, 64


def project(X: np.ndarray, K: np.ndarray, cam2world: np.ndarray) -> np.ndarray:
    """World points (..., 3) -> pixel coordinates (..., 2) in the ``K`` convention."""
    world2cam = np.linalg.inv(cam2world)
    cam = X @ world2cam[:3, :3].T + world2cam[:3, 3]
    uvw = cam @ K.T
    return uvw[..., :2] / uvw[..., 2:]


@pytest.mark.parametrize("out_wh, zoom, shift", [
    ((84, 56), 1.0, (0.5, 0.5)),  # shrink, centre crop
    ((112, 70), 1.3, (0.2, 0.7)),  # enlarge, off-centre crop
    ((56, 56), 1.0, (0.0, 1.0)),  # another aspect ratio, corner crop
    ((140, 98), 1.1, (1.0, 0.0)),
])
def test_plan_intrinsics_map_world_points_to_the_pixels_resampling_puts_them(out_wh, zoom, shift):
    """Every output pixel shows (by nearest resampling) some source pixel; that pixel's world
    point, projected with the plan's K, lands on the output pixel up to half a source pixel
    (scale / 2)."""
    K = intrinsics(W, H)
    T = box_cameras(0, 1)[0]
    _, pts, _ = ray_hits(K, T, W, H, ceiling=True)
    plan = crop_resize_plan((W, H), out_wh, zoom=zoom, shift=shift)
    assert (plan.out_w, plan.out_h) == out_wh
    pixel_index = np.arange(H * W).reshape(H, W)
    src = plan.resample_nearest(pixel_index)
    assert src.shape == (out_wh[1], out_wh[0]) and src.dtype == pixel_index.dtype
    uv = project(pts.reshape(-1, 3)[src], plan.intrinsics(K), T)
    v, u = np.mgrid[0:out_wh[1], 0:out_wh[0]]
    assert np.abs(uv[..., 0] - u).max() <= plan.scale_x / 2 + 1e-6
    assert np.abs(uv[..., 1] - v).max() <= plan.scale_y / 2 + 1e-6


def test_a_pure_crop_is_exact():
    """Scale 1: the plan's image is the cropped image and K moves by the offset, exactly."""
    K = intrinsics(W, H)
    T = box_cameras(0, 1)[0]
    view = render_view("v00", K, T, W, H, ceiling=True)
    plan = crop_resize_plan((W, H), (80, H), shift=(0.25, 0.75))  # covering needs no resize
    assert plan == CropPlan(1.0, 1.0, W, H, 4, 0, 80, H)
    np.testing.assert_array_equal(plan.resample_rgb(view.rgb), view.rgb[:, 4:84])
    np.testing.assert_array_equal(plan.resample_nearest(view.inst), view.inst[:, 4:84])
    K2 = plan.intrinsics(K)
    np.testing.assert_allclose(K2, K - np.array([[0, 0, 4], [0, 0, 0], [0, 0, 0]]))
    _, pts, _ = ray_hits(K, T, W, H, ceiling=True)
    v, u = np.mgrid[0:H, 0:80]
    np.testing.assert_allclose(project(pts[:, 4:84], K2, T), np.stack([u, v], -1), atol=1e-6)


def test_rgb_resampling_keeps_the_picture_where_k_says():
    """After an enlarging crop, the RGB of a person (a flat-coloured rectangle) is where the
    plan's K projects the person's centre."""
    K = intrinsics(W, H)
    T = box_cameras(0, 1)[0]
    view = render_view("v00", K, T, W, H, ceiling=True)
    plan = crop_resize_plan((W, H), (112, 84), zoom=1.2, shift=(0.3, 0.6))
    rgb = plan.resample_rgb(view.rgb)
    inst = plan.resample_nearest(view.inst)
    assert rgb.shape == (84, 112, 3) and rgb.dtype == np.uint8
    _, pts, _ = ray_hits(K, T, W, H, ceiling=True)
    on = view.inst == 1
    centre = pts[on].mean(axis=0)
    u, v = np.rint(project(centre, plan.intrinsics(K), T)).astype(int)
    assert inst[v, u] == 1
    np.testing.assert_allclose(rgb[v, u], view.rgb[on][0], atol=2)
