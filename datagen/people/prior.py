"""A parametric pose prior that needs no licence: upright poses drawn over the joint limits.

The library families (:mod:`datagen.people.poses`) are eight poses with jitter; real people in
rooms stand in far more ways. The prior composes independent choices, each a range of SMPL
joint angles (degrees, the conventions of :mod:`datagen.people.poses`: left side, the right side
mirrored):

- a **stance** of the legs (neutral, weight on one leg, mid-step, wide, a forward bend, a half
  squat, a lunge, crossed ankles, on tiptoe, one foot's toes touching ahead, a deep squat,
  kneeling on one knee), which keeps both feet on the floor;
- a **torso** bend, side bend and twist and a **head** turn;
- a **gesture** per arm, drawn independently for the two arms from
  :data:`~datagen.people.poses.ARM_GESTURES` by :data:`GESTURES` (down, forward, raised,
  overhead, out to the side, pointing, folded, hand at the face, phone at the ear, hand behind
  the head, holding a cup, waving, hand on the hip, in the pocket, behind the back, reaching low).

Everything is clipped to :data:`~datagen.people.poses.JOINT_LIMITS`. Balance is a property of the
posed body, not of the angles, so it is tested after posing (:func:`balanced`): the centre of
mass over the support polygon of the feet, both feet on the floor; a caller redraws an
unbalanced pose (:mod:`datagen.people.motions`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import Delaunay, QhullError
from scipy.spatial.transform import Rotation

from datagen.people import skeleton as sk
from datagen.people.poses import (
    arm_gesture,
    clip_angles,
    empty_angles,
    pick,
    to_axis_angle,
)
from datagen.people.retarget import Motion, upright_root

# Stances that topple more often (a lunge, kneeling) are redrawn more often: their weights are
# higher so the poses that stand stay varied (bench/pose_diversity.py).
STANCES = {"neutral": 0.3, "weight_shift": 1.0, "step": 1.5, "wide": 0.9, "bend": 1.2,
           "half_squat": 0.8, "lunge": 1.4, "crossed": 0.7, "tiptoe": 0.3, "toe_point": 0.3,
           "squat": 0.7, "kneel": 1.3, "side_step": 0.6, "back_step": 1.0, "knee_in": 0.5}
NOISE_DEG = 9.0  # Gaussian variation per arm joint and axis on top of the choices
AXIAL_NOISE_DEG = 5.0  # the same for the spine, neck and head (their totals are capped)
LEG_NOISE_DEG = 6.0  # the same for the hips and the knees' flexion
LEG_JOINTS = ("hip", "knee", "ankle", "foot")
# Relative weights of the arm gestures (:data:`~datagen.people.poses.ARM_GESTURES`), per arm.
GESTURES = {"down": 0.6, "forward": 1.8, "raised": 1.0, "overhead": 0.4, "side": 1.5,
            "pointing": 1.0, "folded": 0.8, "face": 0.9, "phone": 0.6, "head": 0.5, "cup": 0.8,
            "wave": 0.4, "hip": 0.8, "pocket": 0.5, "behind": 0.6, "reach_low": 1.0, "talk": 1.2,
            "clasp": 0.6}
# Gestures that lift a hand above the shoulder: never combined with a deep bend.
RAISED_GESTURES = ("raised", "overhead", "wave", "head")
# At most one part of the axial body takes an extreme value per pose (no-one holds a deep bend
# with a twisted trunk and the head turned over the shoulder): the torso's forward bend, its
# twist, the head's turn, or none.
ACCENTS = {"none": 1.0, "bend": 1.0, "twist": 1.0, "head": 1.0}
MAX_BACK_BEND_DEG = 12.0  # the torso's backward bend in total (spine joints)

# Anny's COCO-23 keypoints: the six foot points follow the COCO-17.
LEFT_FOOT = (17, 19, 21)  # big toe, small toe, heel
RIGHT_FOOT = (18, 20, 22)
FEET_ON_FLOOR_M = 0.03  # both feet's lowest keypoints within this of the floor
BALANCE_MARGIN_M = 0.01  # the centre of mass may lie this far outside the support polygon


def _legs(a: dict[str, np.ndarray], stance: str, rng: np.random.Generator) -> None:
    u = rng.uniform
    lead = "left" if rng.random() < 0.5 else "right"
    other = "right" if lead == "left" else "left"
    # Written as left-side angles for either leg; the caller mirrors the right side.
    if stance == "neutral":
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-6, 4), u(-8, 8), u(0, 8)])
            a[f"{side}_knee"] = np.array([u(0, 10), 0.0, 0.0])
    elif stance == "weight_shift":
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-10, 10), u(2, 8)])
        a[f"{other}_hip"] = np.array([u(-25, -8), u(-20, 20), u(0, 10)])
        a[f"{other}_knee"] = np.array([u(10, 45), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(0, 20), 0.0, 0.0])
    elif stance == "step":
        stride = u(14, 45)
        a[f"{lead}_hip"] = np.array([-stride, u(-8, 8), u(0, 6)])
        a[f"{lead}_knee"] = np.array([u(2, 20), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([u(-10, 5), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([stride * u(0.6, 1.0), u(-8, 8), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(5, 30), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(5, 25), 0.0, 0.0])
    elif stance == "wide":
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-10, 2), u(-15, 15), u(12, 30)])
            a[f"{side}_knee"] = np.array([u(0, 25), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([0.0, 0.0, -u(8, 16)])
    elif stance == "bend":
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([-u(35, 60), u(-5, 5), u(2, 12)])
            a[f"{side}_knee"] = np.array([u(0, 25), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([u(5, 15), 0.0, 0.0])
        a["spine1"] = np.array([u(10, 30), 0.0, 0.0])
    elif stance == "half_squat":
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([-u(45, 80), u(-10, 10), u(8, 22)])
            a[f"{side}_knee"] = np.array([u(55, 95), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([-u(12, 28), 0.0, 0.0])
        a["spine1"] = np.array([u(15, 35), 0.0, 0.0])
    elif stance == "lunge":  # the front knee bent, the back leg long behind on its toes
        a[f"{lead}_hip"] = np.array([-u(38, 56), u(-10, 10), u(0, 12)])
        a[f"{lead}_knee"] = np.array([u(55, 72), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([-u(8, 16), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(24, 30), u(-10, 10), u(0, 10)])
        a[f"{other}_knee"] = np.array([u(25, 40), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(25, 35), 0.0, 0.0])
    elif stance == "crossed":
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-10, 10), u(0, 5)])
        a[f"{other}_hip"] = np.array([u(-15, -3), u(-20, 5), -u(8, 16)])
        a[f"{other}_knee"] = np.array([u(5, 25), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(5, 25), 0.0, 0.0])
    elif stance == "tiptoe":  # on the balls of both feet, reaching up or peering over
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-6, 4), u(-8, 8), u(0, 8)])
            a[f"{side}_knee"] = np.array([u(0, 10), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([u(20, 35), 0.0, 0.0])
    elif stance == "toe_point":  # one leg straight, the other's toes touching ahead or aside
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-10, 10), u(0, 6)])
        a[f"{other}_hip"] = np.array([-u(10, 30), u(-15, 15), u(0, 18)])
        a[f"{other}_knee"] = np.array([u(0, 12), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(25, 42), 0.0, 0.0])
    elif stance == "squat":  # a deep squat, heels down
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([-u(95, 120), u(-12, 12), u(10, 28)])
            a[f"{side}_knee"] = np.array([u(110, 135), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([-u(15, 28), 0.0, 0.0])
        a["spine1"] = np.array([u(15, 35), 0.0, 0.0])
    elif stance == "kneel":  # on one knee: the front foot flat, the back leg's toes tucked
        a[f"{lead}_hip"] = np.array([-u(84, 94), u(-10, 10), u(2, 12)])
        a[f"{lead}_knee"] = np.array([u(85, 96), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([u(-5, 5), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(0, 8), u(-8, 8), u(2, 8)])
        a[f"{other}_knee"] = np.array([u(95, 105), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([-u(15, 22), 0.0, 0.0])
    elif stance == "side_step":  # one foot stepped out to the side
        a[f"{lead}_hip"] = np.array([u(-8, 4), u(-10, 10), u(14, 28)])
        a[f"{lead}_knee"] = np.array([u(0, 15), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([0.0, 0.0, -u(6, 14)])
        a[f"{other}_hip"] = np.array([u(-6, 4), u(-10, 10), u(0, 8)])
        a[f"{other}_knee"] = np.array([u(0, 12), 0.0, 0.0])
    elif stance == "back_step":  # one foot behind on its ball
        a[f"{lead}_hip"] = np.array([u(8, 25), u(-12, 12), u(0, 8)])
        a[f"{lead}_knee"] = np.array([u(5, 30), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([u(15, 35), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(-8, 2), u(-10, 10), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(0, 12), 0.0, 0.0])
    elif stance == "knee_in":  # the weight on one leg, the other knee bent forward and in
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(2, 8)])
        a[f"{other}_hip"] = np.array([-u(15, 35), u(-25, 5), -u(0, 12)])
        a[f"{other}_knee"] = np.array([u(25, 55), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(20, 40), 0.0, 0.0])
    else:
        raise ValueError(f"unknown stance {stance!r} (known: {', '.join(STANCES)})")
    for side in ("left", "right"):  # feet turned in or out, legs a little apart or together
        a[f"{side}_hip"] = a[f"{side}_hip"] + np.array([0.0, u(-25, 25), u(-4, 8)])


def _torso_and_head(a: dict[str, np.ndarray], rng: np.random.Generator, stance_bend: bool,
                    raised_hand: bool) -> str:
    """Bend, side bend and twist of the torso spread over the three spine joints, the head's
    turn and tilt over neck and head; one of them may be extreme (:data:`ACCENTS`): never a deep
    bend on top of a stance that bends already or with a hand raised. The torso bends back by at
    most :data:`MAX_BACK_BEND_DEG`. Returns the accent."""
    u = rng.uniform
    accent = pick(rng, ACCENTS)
    if accent == "bend" and (stance_bend or raised_hand):
        accent = "none"
    if accent == "bend":
        flex = u(25, 55)
    else:
        flex = u(-MAX_BACK_BEND_DEG, 30) if not stance_bend else u(-5, 15)
    twist = (u(30, 55) * (1 if rng.random() < 0.5 else -1)) if accent == "twist" else u(-35, 35)
    side = u(-18, 18)
    turn = (u(45, 80) * (1 if rng.random() < 0.5 else -1)) if accent == "head" else u(-40, 40)
    # A forward-bent torso lifts the head to look ahead.
    tilt = u(-15, 25) - 0.4 * max(flex, 0.0)
    for joint, share_flex, share_twist, share_side in (("spine1", 0.5, 0.3, 0.5),
                                                       ("spine2", 0.3, 0.35, 0.3),
                                                       ("spine3", 0.2, 0.35, 0.2)):
        a[joint] = a[joint] + np.array([flex * share_flex, twist * share_twist, side * share_side])
    a["neck"] = np.array([tilt * 0.6, turn * 0.55, u(-10, 10)])
    a["head"] = np.array([tilt * 0.4, turn * 0.45, u(-12, 12)])
    return accent


def sample_prior_angles(rng: np.random.Generator) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Euler degrees per SMPL body joint (right joints mirrored) and the choices made:
    ``{"stance", "left_arm", "right_arm", "accent"}``."""
    a = empty_angles()
    stance = pick(rng, STANCES)
    _legs(a, stance, rng)
    choices = {"stance": stance}
    for side in ("left", "right"):
        gesture = pick(rng, GESTURES)
        arm_gesture(a, side, gesture, rng)
        choices[f"{side}_arm"] = gesture
    raised = any(choices[f"{side}_arm"] in RAISED_GESTURES for side in ("left", "right"))
    choices["accent"] = _torso_and_head(a, rng, a["spine1"][0] > 5.0, raised)
    for joint in list(a):
        if joint.startswith("right_"):
            a[joint] = a[joint] * np.array([1.0, -1.0, -1.0])
        axial = joint.startswith(("spine", "neck", "head"))
        noise = rng.normal(0.0, AXIAL_NOISE_DEG if axial else NOISE_DEG, 3)
        if joint.endswith(("hip", "knee")):  # a knee bends to level the feet again
            a[joint] = a[joint] + noise * LEG_NOISE_DEG / NOISE_DEG * (
                1.0 if joint.endswith("hip") else np.array([1.0, 0.0, 0.0]))
        elif not joint.endswith(LEG_JOINTS):  # the ankles keep the stance's: soles flat
            a[joint] = a[joint] + noise
    return clip_angles(a), choices


def prior_pose(rng: np.random.Generator, yaw: float = 0.0) -> Motion:
    """One upright frame of the prior (not yet tested for balance: see :func:`balanced`)."""
    angles, choices = sample_prior_angles(rng)
    return Motion(root_orient=upright_root(yaw)[None], body=to_axis_angle(angles)[None],
                  trans=np.zeros((1, 3)), fps=30.0, source="prior",
                  meta={"family": "prior", **choices})


def centre_of_mass(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(3,) the centroid of the volume a closed triangle mesh encloses (signed tetrahedra
    against the origin); Anny's vertices crowd the face and hands, so their plain mean is not
    the body's mass centre. ``vertices`` (V, 3), ``faces`` (F, 3)."""
    a, b, c = (vertices[faces[:, k]].astype(float) for k in range(3))
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    total = vol.sum()
    if abs(total) < 1e-9:
        return vertices.mean(axis=0)
    return ((a + b + c) / 4.0 * vol[:, None]).sum(axis=0) / total


def support_polygon(joints: np.ndarray) -> np.ndarray:
    """(K, 2) the floor points carrying the weight: the foot keypoints within a few cm of
    the lowest one. ``joints`` (23, 3)."""
    feet = joints[list(LEFT_FOOT + RIGHT_FOOT)]
    return feet[feet[:, 2] - feet[:, 2].min() < FEET_ON_FLOOR_M + 0.02][:, :2]


def feet_on_floor(joints: np.ndarray) -> bool:
    """Both feet's lowest keypoints within :data:`FEET_ON_FLOOR_M` of each other."""
    left, right = joints[list(LEFT_FOOT)][:, 2].min(), joints[list(RIGHT_FOOT)][:, 2].min()
    return abs(float(left - right)) <= FEET_ON_FLOOR_M


def balanced(joints: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether a posed body stands: both feet on the floor (:func:`feet_on_floor`) and the
    centre of mass over the support polygon of the feet (:func:`support_polygon`), within
    :data:`BALANCE_MARGIN_M`. ``joints`` (23, 3), ``vertices`` (V, 3), Z up."""
    if not feet_on_floor(joints):
        return False
    com = centre_of_mass(vertices, faces)
    return _inside_hull(support_polygon(joints), com[:2], BALANCE_MARGIN_M)


def _inside_hull(points: np.ndarray, p: np.ndarray, margin: float) -> bool:
    """Whether ``p`` (2,) lies within ``margin`` of the convex hull of ``points`` (N, 2)."""
    if len(points) >= 3:
        try:
            if Delaunay(points).find_simplex(p[None])[0] >= 0:
                return True
        except QhullError:  # degenerate (collinear) support: the distance test below
            pass
    # Distance to the hull's edges (or to the segment / point of a degenerate support).
    best = np.inf
    n = len(points)
    for i in range(n):
        for j in range(i, n):
            a, b = points[i], points[j]
            ab = b - a
            t = 0.0 if not ab.any() else float(np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0))
            best = min(best, float(np.linalg.norm(a + t * ab - p)))
    return best <= margin


MAX_LEAN_DEG = 25.0
MAX_SIDE_LEAN_DEG = 8.0  # the most the whole body tilts sideways about the feet
FOOT_LEVEL_M = 0.012  # the two feet's lowest keypoints end this close in height
MAX_LEVEL_KNEE_DEG = 110.0  # the most a knee bends to level the feet (a lunge's back leg)


def _with_body(motion: Motion, body: np.ndarray, root: np.ndarray | None = None,
               **meta: float) -> Motion:
    return Motion(motion.root_orient if root is None else root, body, motion.trans, motion.fps,
                  motion.hands, motion.source, {**motion.meta, **meta})


def _flex(body: np.ndarray, joint: str, degrees_x: float) -> None:
    """Add ``degrees_x`` about a joint's x axis (flexion), in place; ``body`` (1, 21, 3)."""
    k = sk.BODY_JOINTS.index(joint) - 1
    euler = Rotation.from_rotvec(body[0, k]).as_euler("xyz", degrees=True)
    euler[0] += degrees_x
    body[0, k] = Rotation.from_euler("xyz", euler, degrees=True).as_rotvec()


def _foot_gap(joints: np.ndarray) -> float:
    """Height of the left foot's lowest keypoint above the right's."""
    return float(joints[list(LEFT_FOOT)][:, 2].min() - joints[list(RIGHT_FOOT)][:, 2].min())


def level_feet(motion: Motion, pose: Callable[[Motion], tuple[np.ndarray, np.ndarray]],
               iterations: int = 5) -> Motion:
    """Bend the knee of the leg that reaches lower (with the hip flexing half as much, so the
    shin keeps its slope) until both feet reach the floor together, by secant steps on the
    knee angle; ``pose`` as in :func:`lean_to_balance`."""
    # A poser with a joints-only path (motions.BodyPoser.joints) skips skinning the mesh.
    joints_of = getattr(pose, "joints", None) or (lambda m: pose(m)[0])
    gap = _foot_gap(joints_of(motion))
    if abs(gap) <= FOOT_LEVEL_M:
        return motion
    side = "right" if gap > 0 else "left"  # the longer leg is the lower foot's
    base = motion.body.copy()

    def bent(knee_deg: float) -> Motion:
        body = base.copy()
        _flex(body, f"{side}_knee", knee_deg)
        _flex(body, f"{side}_hip", -knee_deg / 2)
        return _with_body(motion, body)

    sign = 1.0 if side == "right" else -1.0  # bending that leg lowers sign * gap
    k0, g0, k1 = 0.0, sign * gap, 10.0
    best, best_gap = motion, abs(gap)
    for _ in range(iterations):
        cand = bent(k1)
        g1 = sign * _foot_gap(joints_of(cand))
        if abs(g1) < best_gap:
            best, best_gap = cand, abs(g1)
        if abs(g1) <= FOOT_LEVEL_M or g1 == g0:
            break
        k0, g0, k1 = k1, g1, float(np.clip(k1 - g1 * (k1 - k0) / (g1 - g0), 0.0, MAX_LEVEL_KNEE_DEG))
    return best


def lean_to_balance(motion: Motion, pose: Callable[[Motion], tuple[np.ndarray, np.ndarray]],
                    faces: np.ndarray, iterations: int = 2) -> tuple[Motion, bool]:
    """``motion`` (one upright frame) with its feet levelled (:func:`level_feet`) and leaned
    forward or back about the feet until its centre of mass is over the support polygon's
    centre, the ankles flexing by the same angle so the feet stay flat (a squat pushes the hips
    back and the chest forward). ``pose(motion) -> (joints (23, 3), vertices (V, 3))`` poses the
    body in the local frame (facing -Y, Z up). Returns the result and whether it is
    :func:`balanced`; the lean is at most :data:`MAX_LEAN_DEG`."""
    total, side_total = 0.0, 0.0
    for _ in range(iterations):
        motion = level_feet(motion, pose)
        joints, verts = pose(motion)
        com = centre_of_mass(verts, faces)
        target = support_polygon(joints).mean(axis=0)
        height = float(com[2] - verts[:, 2].min())
        if height < 0.2:
            break
        # A forward lean (a positive turn about +X: the person faces -Y) moves the mass
        # centre by -height * sin(angle) along Y; a turn by gamma about +Y moves it by
        # height * sin(gamma) along X (a sideways tilt, levelled again by the knees).
        alpha = float(np.arcsin(np.clip((com[1] - target[1]) / height, -0.5, 0.5)))
        limit = np.radians(MAX_LEAN_DEG)
        alpha = float(np.clip(total + alpha, -limit, limit)) - total
        gamma = -float(np.arcsin(np.clip((com[0] - target[0]) / height, -0.3, 0.3)))
        side_limit = np.radians(MAX_SIDE_LEAN_DEG)
        gamma = float(np.clip(side_total + gamma, -side_limit, side_limit)) - side_total
        if abs(alpha) < np.radians(0.5) and abs(gamma) < np.radians(0.5):
            break
        total += alpha
        side_total += gamma
        body = motion.body.copy()
        for ankle in ("left_ankle", "right_ankle"):
            _flex(body, ankle, -np.degrees(alpha))  # the feet turn with the body: back to flat
        root = (Rotation.from_rotvec([alpha, 0.0, 0.0]) * Rotation.from_rotvec([0.0, gamma, 0.0])
                * Rotation.from_rotvec(motion.root_orient[0])).as_rotvec()[None]
        motion = _with_body(motion, body, root, lean_deg=round(float(np.degrees(total)), 2),
                            side_lean_deg=round(float(np.degrees(side_total)), 2))
    motion = level_feet(motion, pose)  # the last lean may have lifted a foot
    joints, verts = pose(motion)
    return motion, balanced(joints, verts, faces)
