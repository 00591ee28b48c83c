"""How varied a set of poses is: nearest-neighbour MPJPE over canonicalised COCO-23 joints.

Each person's joints are moved so the hips' midpoint is the origin, turned about +Z so the hip
line (right hip -> left hip) points along +X (yaw-aligned, so where someone faces in the room
does not count), and scaled to a 1.7 m stature (a child's pose is not new for being small). The
distance between two poses is the mean joint distance (MPJPE); a set's diversity is the median
over people of the distance to their nearest other person. Also how far a pose bends its knees
(:func:`more_bent_knee_deg`).
"""

from __future__ import annotations

import numpy as np

LEFT_HIP, RIGHT_HIP = 11, 12  # COCO indices
REFERENCE_STATURE_M = 1.7


def canonical_joints(joints: np.ndarray, stature_m: float) -> np.ndarray:
    """(23, 3) world joints (Z up) -> root-, yaw- and scale-normalised joints (23, 3)."""
    j = np.asarray(joints, dtype=float)
    root = (j[LEFT_HIP] + j[RIGHT_HIP]) / 2.0
    j = j - root
    hip = j[LEFT_HIP] - j[RIGHT_HIP]
    angle = np.arctan2(hip[1], hip[0])
    c, s = np.cos(-angle), np.sin(-angle)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (j @ rot.T) * (REFERENCE_STATURE_M / max(stature_m, 0.3))


def nearest_neighbour_mpjpe(poses: np.ndarray) -> np.ndarray:
    """(N,) each canonical pose's MPJPE (metres) to its nearest other pose; ``poses`` (N, J, 3),
    N >= 2."""
    p = np.asarray(poses, dtype=float)
    if len(p) < 2:
        raise ValueError("nearest_neighbour_mpjpe needs at least two poses")
    dist = np.linalg.norm(p[:, None] - p[None], axis=-1).mean(axis=-1)
    np.fill_diagonal(dist, np.inf)
    return dist.min(axis=1)


LEGS = ((11, 13, 15), (12, 14, 16))  # COCO-23 (hip, knee, ankle), left and right


def more_bent_knee_deg(joints: np.ndarray) -> float:
    """The more bent knee's flexion (degrees, 0 = straight) of COCO-23 ``joints`` (23, 3): the
    larger angle between thigh (hip -> knee) and shin (knee -> ankle)."""
    out = []
    for hip, knee, ankle in LEGS:
        thigh, shin = joints[knee] - joints[hip], joints[ankle] - joints[knee]
        cos = np.dot(thigh, shin) / (np.linalg.norm(thigh) * np.linalg.norm(shin))
        out.append(float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
    return max(out)
