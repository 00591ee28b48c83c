"""The SMPL / SMPL-H / SMPL-X kinematic tree and how it maps onto Anny's 104-bone rig.

Public knowledge only, no SMPL model file: the joint order and parents of the SMPL family, and the
directions of its rest (T-pose) bones. In the SMPL canonical frame (x = body left, y = up,
z = forward) every joint's local frame is aligned with the canonical axes at rest, so a pose is a
list of local rotations (axis-angle) composed down the tree.

Anny's rest frame is x = body left, y = body back, z = up, i.e. ``SMPL_TO_ANNY`` (+90 deg about x)
applied to SMPL canonical coordinates. Anny rests in an A-pose with bent elbows; SMPL in a T-pose.
"""

from __future__ import annotations

import numpy as np

# The 22 body joints shared by SMPL, SMPL-H and SMPL-X (AMASS order), then 15 joints per hand
# (SMPL-H / SMPL-X hand order: index, middle, pinky, ring, thumb; three segments each).
BODY_JOINTS = [
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist",
]
BODY_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]
NUM_BODY = len(BODY_JOINTS)  # 22
HAND_FINGERS = ["index", "middle", "pinky", "ring", "thumb"]
HAND_JOINTS = [f"{side}_{finger}{k}" for side in ("left", "right") for finger in HAND_FINGERS
               for k in (1, 2, 3)]
NUM_HAND = len(HAND_JOINTS)  # 30
ALL_JOINTS = BODY_JOINTS + HAND_JOINTS  # the 52 joints of SMPL-H


def _hand_parents() -> list[int]:
    parents = []
    for wrist in (20, 21):
        for f in range(5):
            first = NUM_BODY + len(parents)
            parents += [wrist, first, first + 1]
    return parents


ALL_PARENTS = BODY_PARENTS + _hand_parents()

# Rotation taking SMPL canonical coordinates (y up, z forward) to Anny's (z up, -y forward).
SMPL_TO_ANNY = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# SMPL joint -> the Anny bones that take its world rotation. Anny bones not listed follow their
# parent rigidly (pelvis.*, upperleg02 / lowerleg02 / upperarm02 / lowerarm02 twist bones,
# shoulder01, neck02/03, metacarpals, eyes, the outer toe segments).
_FINGER_TO_ANNY = {"thumb": 1, "index": 2, "middle": 3, "ring": 4, "pinky": 5}


def _anny_map() -> dict[str, int]:
    m = {"root": 0, "spine05": 3, "spine04": 3, "spine03": 6, "spine02": 9, "spine01": 9,
         "neck01": 12, "head": 15}
    for side, s in (("left", "L"), ("right", "R")):
        j = {name: i for i, name in enumerate(BODY_JOINTS)}
        m[f"upperleg01.{s}"] = j[f"{side}_hip"]
        m[f"lowerleg01.{s}"] = j[f"{side}_knee"]
        m[f"foot.{s}"] = j[f"{side}_ankle"]
        for toe in range(1, 6):
            m[f"toe{toe}-1.{s}"] = j[f"{side}_foot"]
        m[f"clavicle.{s}"] = j[f"{side}_collar"]
        m[f"upperarm01.{s}"] = j[f"{side}_shoulder"]
        m[f"lowerarm01.{s}"] = j[f"{side}_elbow"]
        m[f"wrist.{s}"] = j[f"{side}_wrist"]
        for finger, anny_finger in _FINGER_TO_ANNY.items():
            for k in (1, 2, 3):
                m[f"finger{anny_finger}-{k}.{s}"] = ALL_JOINTS.index(f"{side}_{finger}{k}")
    return m


ANNY_FROM_SMPL = _anny_map()

# Rest bone directions of the SMPL T-pose, in Anny's frame, for the bones whose Anny rest
# direction differs (arms, hands, legs); left side, the right side mirrors x. The second vector,
# where given, fixes the twist about the bone: for the arm bones it is the way the elbow flexes
# (forward), for the hand the pinky -> index direction (forward: palms down in the T-pose).
T_POSE_DIRECTIONS = {
    "clavicle": ((1.0, 0.0, 0.0), None),
    "upperarm01": ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    "lowerarm01": ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    "wrist": ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    "upperleg01": ((0.0, 0.0, -1.0), None),
    "lowerleg01": ((0.0, 0.0, -1.0), None),
}


def mirror_x(v: tuple[float, float, float] | None) -> np.ndarray | None:
    return None if v is None else np.array([-v[0], v[1], v[2]])


def frame_from(direction: np.ndarray, secondary: np.ndarray | None) -> np.ndarray | None:
    """Orthonormal 3x3 frame (columns) with the first axis along ``direction`` and the second in
    the plane of ``secondary``; None when ``secondary`` is missing or parallel."""
    a = np.asarray(direction, float) / np.linalg.norm(direction)
    if secondary is None:
        return None
    b = np.asarray(secondary, float) - a * np.dot(a, secondary)
    if np.linalg.norm(b) < 1e-6:
        return None
    b /= np.linalg.norm(b)
    return np.stack([a, b, np.cross(a, b)], axis=1)


def minimal_rotation(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """The smallest 3x3 rotation taking unit vector ``src`` to ``dst`` (Rodrigues)."""
    a = np.asarray(src, float) / np.linalg.norm(src)
    b = np.asarray(dst, float) / np.linalg.norm(dst)
    v, c = np.cross(a, b), float(np.dot(a, b))
    if c < -1.0 + 1e-9:  # opposite: any perpendicular axis
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)
