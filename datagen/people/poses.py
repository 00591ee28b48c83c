"""A built-in pose library that needs no licence: pose families as SMPL joint angles.

Each family is a function of a few parameters (a walking phase, which arm reaches...) giving
Euler angles per SMPL body joint, plus random variation clipped to :data:`JOINT_LIMITS`. Poses are
SMPL-layout :class:`~datagen.people.retarget.Motion` records, so they go through exactly the
retargeting that AMASS clips take.

Angles are degrees in the SMPL joint frames (x = body left, y = up, z = forward at rest),
composed extrinsically x, then y, then z, for the LEFT joint; the right joint mirrors (y and z
negated). Signs, left side: hip x < 0 flexes the thigh forward, z > 0 abducts; knee x > 0 flexes;
ankle x > 0 points the toes down; spine/neck/head x > 0 bends forward, z > 0 leans to the right;
shoulder z < 0 lowers the arm from the T-pose, y < 0 swings it forward; elbow y < 0 flexes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from datagen.people import skeleton as sk
from datagen.people.catalogue import FAMILIES, STANDING_FAMILIES, pose_family
from datagen.people.retarget import Motion, upright_root

# FAMILIES (every family) and STANDING_FAMILIES (upright: the feet carry the weight): the
# catalogue's names, importable from here too.
__all__ = ["FAMILIES", "JOINT_LIMITS", "STANDING_FAMILIES", "angles_motion", "clip_angles",
           "empty_angles", "family_angles", "library_motion", "library_pose", "sample_angles",
           "to_axis_angle"]

# (min, max) degrees per axis (x, y, z), left side; unspecified joints are kept within +-15.
JOINT_LIMITS: dict[str, tuple[tuple[float, float], ...]] = {
    "hip": ((-125.0, 30.0), (-40.0, 40.0), (-30.0, 45.0)),
    "knee": ((0.0, 150.0), (-5.0, 5.0), (-5.0, 5.0)),
    "ankle": ((-30.0, 45.0), (-15.0, 15.0), (-15.0, 15.0)),
    "foot": ((-20.0, 20.0), (-5.0, 5.0), (-5.0, 5.0)),
    "spine1": ((-20.0, 45.0), (-30.0, 30.0), (-25.0, 25.0)),
    "spine2": ((-15.0, 30.0), (-25.0, 25.0), (-20.0, 20.0)),
    "spine3": ((-15.0, 30.0), (-25.0, 25.0), (-20.0, 20.0)),
    "neck": ((-30.0, 40.0), (-50.0, 50.0), (-30.0, 30.0)),
    "head": ((-30.0, 30.0), (-40.0, 40.0), (-25.0, 25.0)),
    "collar": ((-10.0, 10.0), (-15.0, 15.0), (-10.0, 25.0)),
    "shoulder": ((-100.0, 100.0), (-110.0, 60.0), (-85.0, 95.0)),
    "elbow": ((-10.0, 10.0), (-150.0, 0.0), (-10.0, 10.0)),
    "wrist": ((-40.0, 40.0), (-30.0, 30.0), (-60.0, 60.0)),
}


def _limit_key(joint: str) -> str:
    return joint.split("_", 1)[1] if joint.startswith(("left_", "right_")) else joint


def empty_angles() -> dict[str, np.ndarray]:
    return {j: np.zeros(3) for j in sk.BODY_JOINTS[1:]}


def _both(angles: dict[str, np.ndarray], joint: str, xyz: tuple[float, float, float],
          right: tuple[float, float, float] | None = None) -> None:
    angles[f"left_{joint}"] = np.array(xyz, dtype=float)
    angles[f"right_{joint}"] = np.array(xyz if right is None else right, dtype=float)


def _arms_down(a: dict[str, np.ndarray], rng: np.random.Generator, spread: float = 0.0) -> None:
    for side in ("left", "right"):
        a[f"{side}_shoulder"] = np.array([0.0, rng.uniform(-12, 6), -rng.uniform(72, 84) + spread])
        a[f"{side}_elbow"] = np.array([0.0, -rng.uniform(5, 35), 0.0])


def family_angles(family: str, rng: np.random.Generator,
                  phase: float | None = None) -> dict[str, np.ndarray]:
    """Base Euler angles (deg) per SMPL body joint for one pose of ``family`` (no noise yet);
    ``phase`` in [0, 1) sets where in its cycle a walking/waving pose is."""
    pose_family(family)  # an unknown name is a ValueError naming the families
    a = empty_angles()
    ph = float(rng.uniform(0, 1) if phase is None else phase)
    if family == "standing":
        _arms_down(a, rng)
        stance = rng.uniform(0, 6)
        a["left_hip"] = np.array([rng.uniform(-5, 3), 0.0, stance])
        a["right_hip"] = np.array([rng.uniform(-5, 3), 0.0, stance])
        if rng.random() < 0.3:  # hands on hips / folded forearms
            for side in ("left", "right"):
                a[f"{side}_shoulder"] = np.array([0.0, rng.uniform(-25, 10), -rng.uniform(45, 60)])
                a[f"{side}_elbow"] = np.array([0.0, -rng.uniform(70, 110), 0.0])
    elif family == "walking":
        s = np.sin(2 * np.pi * ph)
        swing_l, swing_r = max(0.0, np.sin(2 * np.pi * ph - 0.6)), max(0.0, -np.sin(2 * np.pi * ph - 0.6))
        stride = rng.uniform(18, 28)
        a["left_hip"] = np.array([-stride * s - 5, 0.0, 2.0])
        a["right_hip"] = np.array([stride * s - 5, 0.0, 2.0])
        a["left_knee"] = np.array([8 + 45 * swing_l, 0.0, 0.0])
        a["right_knee"] = np.array([8 + 45 * swing_r, 0.0, 0.0])
        a["left_ankle"] = np.array([8 * s, 0.0, 0.0])
        a["right_ankle"] = np.array([-8 * s, 0.0, 0.0])
        arm = rng.uniform(12, 25)
        a["left_shoulder"] = np.array([0.0, arm * s, -rng.uniform(68, 78)])
        a["right_shoulder"] = np.array([0.0, arm * s, -rng.uniform(68, 78)])
        a["left_elbow"] = np.array([0.0, -15 - 10 * max(0.0, -s), 0.0])
        a["right_elbow"] = np.array([0.0, -15 - 10 * max(0.0, s), 0.0])
        a["spine1"] = np.array([3.0, 4 * s, 0.0])
    elif family == "sitting":
        _both(a, "hip", (-rng.uniform(80, 95), 0.0, rng.uniform(2, 12)))
        a["left_knee"] = np.array([rng.uniform(75, 105), 0.0, 0.0])
        a["right_knee"] = np.array([rng.uniform(75, 105), 0.0, 0.0])
        a["spine1"] = np.array([rng.uniform(-8, 8), 0.0, 0.0])
        for side in ("left", "right"):
            a[f"{side}_shoulder"] = np.array([0.0, -rng.uniform(10, 35), -rng.uniform(60, 75)])
            a[f"{side}_elbow"] = np.array([0.0, -rng.uniform(35, 75), 0.0])
    elif family == "crouching":
        _both(a, "hip", (-rng.uniform(100, 120), 0.0, rng.uniform(10, 25)))
        _both(a, "knee", (rng.uniform(115, 140), 0.0, 0.0))
        _both(a, "ankle", (-rng.uniform(15, 28), 0.0, 0.0))
        a["spine1"] = np.array([rng.uniform(15, 35), 0.0, 0.0])
        a["spine2"] = np.array([rng.uniform(5, 15), 0.0, 0.0])
        a["neck"] = np.array([-rng.uniform(10, 25), 0.0, 0.0])
        for side in ("left", "right"):
            a[f"{side}_shoulder"] = np.array([0.0, -rng.uniform(30, 60), -rng.uniform(50, 70)])
            a[f"{side}_elbow"] = np.array([0.0, -rng.uniform(20, 60), 0.0])
    elif family == "reaching":
        _arms_down(a, rng)
        side = "left" if rng.random() < 0.5 else "right"
        a[f"{side}_shoulder"] = np.array([0.0, -rng.uniform(50, 100), rng.uniform(-20, 25)])
        a[f"{side}_elbow"] = np.array([0.0, -rng.uniform(0, 25), 0.0])
        a["spine1"] = np.array([rng.uniform(0, 12), 0.0, 0.0])
    elif family == "waving":
        _arms_down(a, rng)
        side = "left" if rng.random() < 0.5 else "right"
        # Upper arm out to the side, twisted so the elbow flexes upwards; the forearm sways.
        a[f"{side}_shoulder"] = np.array([-90.0, rng.uniform(-20, 0), rng.uniform(5, 30)])
        a[f"{side}_elbow"] = np.array([0.0, -rng.uniform(75, 100), 0.0])
        a[f"{side}_wrist"] = np.array([0.0, 0.0, 25 * np.sin(2 * np.pi * ph)])
        a[f"{side}_shoulder"][0] += 20 * np.sin(2 * np.pi * ph)
    elif family == "leaning":
        _arms_down(a, rng)
        a["spine1"] = np.array([rng.uniform(5, 25), rng.uniform(-15, 15), rng.uniform(-15, 15)])
        a["spine2"] = np.array([rng.uniform(0, 12), 0.0, rng.uniform(-8, 8)])
        a["left_hip"] = np.array([rng.uniform(-10, 0), 0.0, rng.uniform(0, 8)])
        a["right_hip"] = np.array([rng.uniform(-10, 0), 0.0, rng.uniform(0, 8)])
    elif family == "lying":
        _arms_down(a, rng, spread=rng.uniform(0, 15))
        _both(a, "hip", (-rng.uniform(0, 10), 0.0, rng.uniform(0, 10)))
        a["left_knee"] = np.array([rng.uniform(0, 40), 0.0, 0.0])
    # Right joints were written as left-side angles above; mirror them.
    for joint in list(a):
        if joint.startswith("right_"):
            a[joint] = a[joint] * np.array([1.0, -1.0, -1.0])
    return a


def to_axis_angle(angles: dict[str, np.ndarray]) -> np.ndarray:
    """(21, 3) axis-angle of joints 1..21 from per-joint Euler degrees (left-side conventions
    already mirrored for the right joints)."""
    out = np.zeros((sk.NUM_BODY - 1, 3))
    for i, joint in enumerate(sk.BODY_JOINTS[1:]):
        out[i] = Rotation.from_euler("xyz", angles[joint], degrees=True).as_rotvec()
    return out


def clip_angles(angles: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {}
    for joint, xyz in angles.items():
        lim = JOINT_LIMITS.get(_limit_key(joint), ((-15.0, 15.0),) * 3)
        lo, hi = np.array([a for a, _ in lim]), np.array([b for _, b in lim])
        if joint.startswith("right_"):  # limits are for the left side: mirror y and z
            lo, hi = np.where([True, False, False], lo, -hi), np.where([True, False, False], hi, -lo)
        out[joint] = np.clip(xyz, lo, hi)
    return out


def sample_angles(family: str, rng: np.random.Generator, phase: float | None = None,
                  noise_deg: float = 4.0, offsets: dict[str, tuple[float, float, float]] | None = None,
                  ) -> dict[str, np.ndarray]:
    """Euler degrees per SMPL body joint: the family's pose plus per-joint Gaussian variation
    and ``offsets`` (degrees added per joint, e.g. a less bent knee to reach the floor), clipped
    to :data:`JOINT_LIMITS`."""
    angles = family_angles(family, rng, phase)
    angles = {j: v + rng.normal(0.0, noise_deg, 3) for j, v in angles.items()}
    for joint, delta in (offsets or {}).items():
        angles[joint] = angles[joint] + np.asarray(delta, dtype=float)
    return clip_angles(angles)


def library_pose(family: str, rng: np.random.Generator, yaw: float = 0.0,
                 phase: float | None = None, noise_deg: float = 4.0,
                 offsets: dict[str, tuple[float, float, float]] | None = None) -> Motion:
    """One frame of ``family`` with per-joint random variation, upright (lying: on the back)
    and turned by ``yaw`` about +Z."""
    return angles_motion(family, sample_angles(family, rng, phase, noise_deg, offsets), yaw, 1, 30.0)


def library_motion(family: str, rng: np.random.Generator, frames: int, fps: float = 30.0,
                   yaw: float = 0.0) -> Motion:
    """A smooth short clip in place: the family's cycle (walking ~0.9 strides/s, waving ~1.5 Hz)
    or a slow sway, with a fixed per-clip variation so consecutive frames differ smoothly."""
    if frames < 1:
        raise ValueError("frames must be >= 1")
    rate = pose_family(family).cycle_hz
    phase0 = float(rng.uniform(0, 1))
    base_seed = int(rng.integers(2**63))
    offsets = {j: rng.normal(0.0, 3.0, 3) for j in sk.BODY_JOINTS[1:]}
    sway = {j: rng.normal(0.0, 1.5, 3) for j in sk.BODY_JOINTS[1:]}
    body = []
    for t in range(frames):
        phase = (phase0 + rate * t / fps) % 1.0
        # The same base draws every frame (same child seed): only the phase moves.
        angles = family_angles(family, np.random.default_rng(base_seed), phase)
        wobble = np.sin(2 * np.pi * (phase0 + 0.25 * t / fps))
        angles = {j: v + offsets[j] + wobble * sway[j] for j, v in angles.items()}
        body.append(to_axis_angle(clip_angles(angles)))
    motion = angles_motion(family, None, yaw, frames, fps)
    motion.body = np.stack(body)
    return motion


def angles_motion(family: str, angles: dict[str, np.ndarray] | None, yaw: float, frames: int,
            fps: float) -> Motion:
    if family == "lying":
        # SMPL canonical with identity root lies on its back, head towards world +Y.
        root = Rotation.from_rotvec([0.0, 0.0, yaw]).as_rotvec()
    else:
        root = upright_root(yaw)
    body = to_axis_angle(angles)[None] if angles is not None else np.zeros((frames, 21, 3))
    return Motion(root_orient=np.tile(root, (frames, 1)), body=np.repeat(body, 1, axis=0),
                  trans=np.zeros((frames, 3)), fps=fps, source=f"library:{family}",
                  meta={"family": family})
