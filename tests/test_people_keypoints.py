"""Depth-tested 2D keypoint visibility."""

import numpy as np

from datagen.people.keypoints import (
    SURFACE_TOLERANCE_M,
    keypoint_visibility,
    keypoints2d,
)
from datagen.spec import CameraSpec, intrinsics, look_at_cam2world


def _camera():
    c2w = look_at_cam2world(np.array([0.0, -3.0, 1.0]), np.array([0.0, 0.0, 1.0]))
    return CameraSpec("v00", 64, 48, intrinsics(64, 48, 60.0), c2w)


def test_visible_occluded_and_out_of_frame():
    cam = _camera()
    joints = np.array([[0.0, 0.0, 1.0],    # centre, 3 m away
                       [0.3, 0.0, 1.0],    # right of it, behind an occluder
                       [0.0, 0.05, 1.2],   # just under a surface (inside the body)
                       [9.0, 0.0, 1.0],    # far outside the image
                       [0.0, -5.0, 1.0]])  # behind the camera
    uv, _ = cam.project(joints)
    depth = np.zeros((48, 64), np.float32)
    iu, iv = np.rint(uv[:3]).astype(int).T
    depth[iv[0], iu[0]] = 3.5  # the wall behind the first joint
    depth[iv[1], iu[1]] = 2.0  # something 1 m in front of the second
    depth[iv[2], iu[2]] = 3.05 - SURFACE_TOLERANCE_M / 2  # its own skin, a few cm in front
    _, vis = keypoint_visibility(cam, joints, depth)
    assert vis.tolist() == [2, 1, 2, 0, 0]
    depth[iv[0], iu[0]] = 0.0  # nothing hit: nothing in front either
    assert keypoint_visibility(cam, joints[:1], depth)[1].tolist() == [2]


def test_keypoints2d_layout():
    class P:
        id = 3
        joints3d = np.array([[0.0, 0.0, 1.0]] * 23)

    out = keypoints2d([P()], [_camera()], [np.zeros((48, 64), np.float32)])
    rows = out[3]["v00"]
    assert len(rows) == 23 and rows[0][2] == 2 and abs(rows[0][0] - 31.5) < 1e-6
