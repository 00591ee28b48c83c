"""2D keypoints with visibility: COCO-23 joints projected into each view, depth-tested against
the rendered depth.

visible = 2 when the joint projects inside the image and nothing of the scene lies in front of
it: its camera depth is at most the rendered depth at its pixel plus ``SURFACE_TOLERANCE_M``
(the joints sit inside the body, up to ~12 cm under the skin at the hips and shoulders, so the
person's own skin right in front of a joint does not hide it); 1 = inside the image but occluded
(by another person, furniture, or the person's own body farther than the tolerance, e.g. the far
shoulder seen from the side); 0 = behind the camera or outside the image.
"""

from __future__ import annotations

import numpy as np

from datagen.spec import CameraSpec

SURFACE_TOLERANCE_M = 0.12


def keypoint_visibility(cam: CameraSpec, joints: np.ndarray, depth: np.ndarray,
                        tolerance: float = SURFACE_TOLERANCE_M) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (J, 2) and visibility (J,) in {0, 1, 2} of world joints (J, 3) in a
    view whose planar depth map (H, W) has 0 where nothing was hit."""
    uv, z = cam.project(np.asarray(joints, dtype=float))
    vis = np.zeros(len(uv), dtype=np.int64)
    with np.errstate(invalid="ignore"):
        iu, iv = np.rint(uv[:, 0]), np.rint(uv[:, 1])
    inside = (z > 0) & (iu >= 0) & (iu < cam.width) & (iv >= 0) & (iv < cam.height)
    iu = np.where(inside, iu, 0).astype(int)
    iv = np.where(inside, iv, 0).astype(int)
    d = depth[iv, iu]
    clear = (d <= 0) | (z <= d + tolerance)
    vis[inside] = np.where(clear[inside], 2, 1)
    return uv, vis


def keypoints2d(persons, cameras: list[CameraSpec], depths: list[np.ndarray],
                ) -> dict[int, dict[str, list]]:
    """Per person id, per view name: [[u, v, visible], ...] for the 23 joints."""
    out: dict[int, dict[str, list]] = {p.id: {} for p in persons}
    for cam, depth in zip(cameras, depths):
        for person in persons:
            uv, vis = keypoint_visibility(cam, person.joints3d, depth)
            out[person.id][cam.name] = [[round(float(u), 3), round(float(v), 3), int(k)]
                                        for (u, v), k in zip(uv, vis)]
    return out
