"""A parametric pose prior that needs no licence: poses of people indoors, drawn over the joint
limits.

The library families (:mod:`datagen.people.poses`) are eight poses with jitter; real people in
rooms stand in far more ways, but calmly: chatting with the weight on one leg, hands in pockets or
on the hips, arms crossed, holding a phone or a cup, gesturing at chest height, walking, reaching
to a shelf, bending to pick something up, crouching to tie a shoe. The prior first draws what the
person does (:data:`ACTIVITIES`, recorded as the motion's ``activity``), then composes independent
plausible parts, each a range of SMPL joint angles (degrees, the conventions of
:mod:`datagen.people.poses`: left side, the right side mirrored):

- **standing**: a stance of the legs (:data:`STANCES`: feet together or apart, the weight on one
  leg with the other knee relaxed, a foot ahead, behind, to the side or crossed over, a knee
  turned in, toes touching ahead), arms (:data:`ARM_PAIRS`: a two-arm hold such as arms crossed
  or both hands in the pockets, or one calm gesture per arm from :data:`STANDING_ARMS`), a small
  torso bend, side bend and twist, a head turn, and at most one striking element
  (:data:`ACCENTS`: a twist, a head turned over the shoulder, a pointing or raised hand, a hand
  behind the head);
- **walking**: a stride between heel strike and toe-off (both feet on the floor), the arms
  swinging against the legs or one hand busy (a phone, a cup, a pocket);
- **reaching** up to a shelf or ahead to a counter (sometimes on tiptoe), **bending** to pick
  something up, **crouching** (a deep squat, hands low), **kneeling** on one knee (never a
  child: :func:`suits`), **waving**: each that activity's one striking element.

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
from datagen.people.phenotypes import age_years
from datagen.people.poses import (
    arm_gesture,
    clip_angles,
    empty_angles,
    pick,
    to_axis_angle,
)
from datagen.people.retarget import Motion, upright_root

# What a person does, relative weights; every activity but standing is its pose's one striking
# element. Crouching and kneeling topple more often, so their share among balanced poses is
# lower still (bench/pose_diversity.py prints it): a minority, as in real rooms.
ACTIVITIES = {"standing": 4.6, "walking": 1.8, "reaching": 0.9, "bending": 1.0,
              "crouching": 0.5, "kneeling": 0.25, "waving": 0.25}
# How a standing person's legs carry the weight (both feet on the floor).
STANCES = {"relaxed": 3.0, "neutral": 1.0, "weight_shift": 2.2, "foot_forward": 1.3, "back_step": 0.8,
           "wide": 0.7, "crossed": 0.45, "side_step": 0.6, "knee_in": 0.45, "toe_point": 0.4}
# Calm gestures of one arm (:data:`~datagen.people.poses.ARM_GESTURES`) for someone standing.
STANDING_ARMS = {"down": 1.6, "pocket": 1.0, "hip": 0.9, "behind": 0.5, "cup": 0.9, "talk": 1.6,
                 "phone": 0.35, "face": 0.45, "clasp": 0.3}
# Two-arm holds of a standing person (both arms at once), or "own": a gesture per arm.
ARM_PAIRS = {"own": 6.0, "crossed": 1.1, "pockets": 0.6, "hips": 0.3, "behind": 0.5,
             "clasped": 0.6, "texting": 0.8, "talking": 0.6}
_PAIR_GESTURE = {"crossed": "folded", "pockets": "pocket", "hips": "hip", "behind": "behind",
                 "clasped": "clasp", "texting": "cup", "talking": "talk"}
# A standing pose's one striking element, if any.
ACCENTS = {"none": 4.0, "twist": 0.7, "head": 0.9, "point": 0.5, "raised": 0.25,
           "hand_on_head": 0.25}
# Gestures that lift a hand above the shoulder (never with a bend).
RAISED_GESTURES = ("raised", "overhead", "wave", "head", "reach_high")
NOISE_DEG = 6.0  # Gaussian variation per arm joint and axis on top of the choices
AXIAL_NOISE_DEG = 4.0  # the same for the spine, neck and head (their totals are capped)
LEG_NOISE_DEG = 4.0  # the same for the hips and the knees' flexion
LEG_JOINTS = ("hip", "knee", "ankle", "foot")
MAX_BACK_BEND_DEG = 12.0  # the torso's backward bend in total (spine joints)
CHILD_YEARS = 18.0  # below this age a body is a child's (:func:`suits`)

# Anny's COCO-23 keypoints: the six foot points follow the COCO-17.
LEFT_FOOT = (17, 19, 21)  # big toe, small toe, heel
RIGHT_FOOT = (18, 20, 22)
FEET_ON_FLOOR_M = 0.03  # both feet's lowest keypoints within this of the floor
BALANCE_MARGIN_M = 0.01  # the centre of mass may lie this far outside the support polygon
STRIDE_MARGIN_M = 0.05  # the same for a walker (:func:`balanced_in_stride`)
SWING_FOOT_M = 0.25  # a walker's lifted foot at most this high (its lowest keypoint)


def _sides(rng: np.random.Generator) -> tuple[str, str]:
    """(lead, other): a random leg or arm first."""
    return ("left", "right") if rng.random() < 0.5 else ("right", "left")


def _stance(a: dict[str, np.ndarray], stance: str, rng: np.random.Generator) -> None:
    """A standing person's legs (left-side angles for either leg; the caller mirrors the right
    side)."""
    u = rng.uniform
    lead, other = _sides(rng)
    if stance == "relaxed":  # each foot anywhere within a comfortable reach of the other
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-10, 6), u(-10, 15), u(0, 7)])
            a[f"{side}_knee"] = np.array([u(0, 8), 0.0, 0.0])
    elif stance == "neutral":
        width = u(0, 8)
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-5, 3), u(-8, 8), width + u(-2, 2)])
            a[f"{side}_knee"] = np.array([u(0, 8), 0.0, 0.0])
    elif stance == "weight_shift":  # the weight on the lead leg, the other knee relaxed
        a[f"{lead}_hip"] = np.array([u(-4, 3), u(-8, 8), u(0, 5)])
        a[f"{other}_hip"] = np.array([-u(4, 18), u(-15, 20), u(3, 12)])
        a[f"{other}_knee"] = np.array([u(8, 30), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(0, 15), 0.0, 0.0])
    elif stance == "foot_forward":  # one foot ahead, often turned out
        a[f"{lead}_hip"] = np.array([-u(12, 28), u(0, 25), u(0, 10)])
        a[f"{lead}_knee"] = np.array([u(0, 12), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([-u(0, 8), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(0, 10), u(-8, 12), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(0, 12), 0.0, 0.0])
    elif stance == "back_step":  # one foot behind on its ball
        a[f"{lead}_hip"] = np.array([u(8, 22), u(-10, 12), u(0, 8)])
        a[f"{lead}_knee"] = np.array([u(10, 30), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([u(15, 32), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(-8, 2), u(-8, 10), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(0, 12), 0.0, 0.0])
    elif stance == "wide":  # feet well apart, weight even
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-6, 2), u(-5, 15), u(8, 14)])
            a[f"{side}_knee"] = np.array([u(0, 6), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([0.0, 0.0, -u(6, 12)])
    elif stance == "crossed":  # the free foot crossed over in front, on its toes
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(0, 5)])
        a[f"{other}_hip"] = np.array([-u(3, 12), u(-15, 5), -u(8, 14)])
        a[f"{other}_knee"] = np.array([u(8, 22), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(10, 25), 0.0, 0.0])
    elif stance == "side_step":  # one foot stepped out to the side
        a[f"{lead}_hip"] = np.array([u(-8, 4), u(-5, 15), u(12, 20)])
        a[f"{lead}_knee"] = np.array([u(0, 6), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([0.0, 0.0, -u(6, 12)])
        a[f"{other}_hip"] = np.array([u(-6, 4), u(-8, 8), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(0, 10), 0.0, 0.0])
    elif stance == "knee_in":  # the weight on one leg, the other knee bent forward and in
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(2, 8)])
        a[f"{other}_hip"] = np.array([-u(10, 25), u(-20, 0), -u(0, 8)])
        a[f"{other}_knee"] = np.array([u(20, 40), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(15, 30), 0.0, 0.0])
    elif stance == "toe_point":  # the free leg's toes touching the floor ahead or aside
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(0, 6)])
        a[f"{other}_hip"] = np.array([-u(8, 20), u(-5, 20), u(2, 14)])
        a[f"{other}_knee"] = np.array([u(0, 10), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(20, 35), 0.0, 0.0])
    else:
        raise ValueError(f"unknown stance {stance!r} (known: {', '.join(STANCES)})")
    for side in ("left", "right"):  # each foot turned in or out a little
        a[f"{side}_hip"] = a[f"{side}_hip"] + np.array([0.0, u(-8, 15), 0.0])


def _bump(phase: float, centre: float, width: float) -> float:
    """A smooth bump of height 1 at ``centre`` on the gait cycle [0, 1) (wrapping round)."""
    d = (phase - centre + 0.5) % 1.0 - 0.5
    return float(np.exp(-0.5 * (d / width) ** 2))


def _gait_leg(a: dict[str, np.ndarray], side: str, phase: float, stride: float,
              swing_knee: float) -> None:
    """One leg at ``phase`` of its gait cycle (0: its heel strikes ahead; 0-0.6 it carries the
    weight, pushing off near 0.6; then it swings through with the knee bent)."""
    hip_flex = stride * np.cos(2 * np.pi * phase) + 4.0
    knee = 5.0 + 12.0 * _bump(phase, 0.15, 0.07) + swing_knee * _bump(phase, 0.72, 0.09)
    ankle = 16.0 * _bump(phase, 0.6, 0.06) - 6.0 * _bump(phase, 0.0, 0.06)
    a[f"{side}_hip"] = np.array([-hip_flex, a[f"{side}_hip"][1], a[f"{side}_hip"][2]])
    a[f"{side}_knee"] = np.array([knee, 0.0, 0.0])
    a[f"{side}_ankle"] = np.array([ankle, 0.0, 0.0])


def _walk(a: dict[str, np.ndarray], rng: np.random.Generator) -> str:
    """A moment of a walking cycle at a random phase (most of a cycle one foot is off the
    floor); the arms swing against the legs, or one hand is busy (a phone, a cup, a pocket).
    Returns what the hands do."""
    u = rng.uniform
    phase = u(0, 1)
    stride = u(15, 26)  # the thighs' swing either way of their mean
    swing_knee = u(40, 60)
    for side, offset in (("left", 0.0), ("right", 0.5)):
        a[f"{side}_hip"] = np.array([0.0, u(-6, 6), u(0, 5)])
        _gait_leg(a, side, (phase + offset) % 1.0, stride, swing_knee)
    swing = stride * u(0.6, 1.1)
    for side, offset in (("left", 0.0), ("right", 0.5)):
        # An arm swings back while its own leg is ahead (shoulder y > 0: back).
        back = np.cos(2 * np.pi * (phase + offset))
        a[f"{side}_shoulder"] = np.array([u(-8, 8), swing * back, -u(78, 86)])
        a[f"{side}_elbow"] = np.array([0.0, -u(10, 20) - 20.0 * max(-back, 0.0), 0.0])
        a[f"{side}_wrist"] = np.array([u(-10, 10), u(-10, 10), u(-15, 15)])
    a["spine2"] = np.array([0.0, 5.0 * np.cos(2 * np.pi * phase), 0.0])
    busy = pick(rng, {"none": 2.0, "phone": 0.6, "cup": 0.5, "pocket": 0.6, "texting": 0.5})
    if busy == "texting":
        for side in ("left", "right"):
            arm_gesture(a, side, "cup", rng)
    elif busy != "none":
        arm_gesture(a, _sides(rng)[0], busy, rng)
    return busy


def _arms(a: dict[str, np.ndarray], rng: np.random.Generator) -> tuple[str, str, str]:
    """A standing person's arms: a two-arm hold of :data:`ARM_PAIRS` or a gesture per arm of
    :data:`STANDING_ARMS`. Returns (the hold or "own", left gesture, right gesture)."""
    hold = pick(rng, ARM_PAIRS)
    gestures = []
    for side in ("left", "right"):
        gesture = pick(rng, STANDING_ARMS) if hold == "own" else _PAIR_GESTURE[hold]
        arm_gesture(a, side, gesture, rng)
        gestures.append(gesture)
    return hold, gestures[0], gestures[1]


def _spine(a: dict[str, np.ndarray], flex: float, twist: float, side: float) -> None:
    """A forward bend, twist and side bend (degrees in total) spread over the spine joints."""
    for joint, share_flex, share_twist, share_side in (("spine1", 0.5, 0.3, 0.5),
                                                       ("spine2", 0.3, 0.35, 0.3),
                                                       ("spine3", 0.2, 0.35, 0.2)):
        a[joint] = a[joint] + np.array([flex * share_flex, twist * share_twist, side * share_side])


def _head(a: dict[str, np.ndarray], tilt: float, turn: float, rng: np.random.Generator) -> None:
    """The head's tilt (forward > 0) and turn (degrees in total) over neck and head."""
    u = rng.uniform
    a["neck"] = a["neck"] + np.array([tilt * 0.6, turn * 0.55, u(-6, 6)])
    a["head"] = a["head"] + np.array([tilt * 0.4, turn * 0.45, u(-8, 8)])


def _sign(rng: np.random.Generator) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


def _standing(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    u = rng.uniform
    stance = pick(rng, STANCES)
    _stance(a, stance, rng)
    hold, left, right = _arms(a, rng)
    accent = pick(rng, ACCENTS)
    twist = _sign(rng) * u(32, 45) if accent == "twist" else u(-20, 20)
    turn = _sign(rng) * u(50, 75) if accent == "head" else u(-45, 45)
    tilt = u(20, 35) if hold == "texting" else u(-15, 22)  # a phone held low is looked at
    if accent in ("point", "raised", "hand_on_head"):
        side = "left" if rng.random() < 0.5 else "right"
        gesture = {"point": "pointing", "raised": "raised", "hand_on_head": "head"}[accent]
        arm_gesture(a, side, gesture, rng)
        left, right = (gesture, right) if side == "left" else (left, gesture)
    _spine(a, u(-8, 16), twist, u(-10, 10))
    _head(a, tilt, turn, rng)
    return {"stance": stance, "arms": hold, "left_arm": left, "right_arm": right,
            "accent": accent}


def _reaching(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """One hand up to a shelf (sometimes on tiptoe) or ahead to a counter; the other calm or
    steadying the body on the furniture."""
    u = rng.uniform
    _stance(a, pick(rng, {"neutral": 1.0, "foot_forward": 1.0, "weight_shift": 0.6}), rng)
    side, other = _sides(rng)
    high = rng.random() < 0.6
    if high:
        arm_gesture(a, side, "reach_high", rng)
        if rng.random() < 0.4:  # on the balls of both feet
            for leg in ("left", "right"):
                a[f"{leg}_ankle"] = a[f"{leg}_ankle"] + np.array([u(15, 30), 0.0, 0.0])
        _head(a, -u(10, 25), u(-15, 15), rng)
    else:
        arm_gesture(a, side, "forward", rng)
        _head(a, u(0, 15), u(-20, 20), rng)
    arm_gesture(a, other, pick(rng, {"down": 2.0, "hip": 0.5, "forward": 0.7, "cup": 0.5}), rng)
    _spine(a, u(-4, 10) if high else u(0, 20), u(-15, 15), u(-10, 10))
    return {"stance": "reach_high" if high else "reach_ahead", "left_arm": "", "right_arm": "",
            "accent": "reach"}


def _bending(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """Bent at the hips to pick something up or look into a low drawer: the knees a little
    bent, one or both hands low, or one on a knee."""
    u = rng.uniform
    lead, other = _sides(rng)
    depth = u(30, 55)  # how far the hips fold; the back rounds over them
    knees = u(0, 10)
    for side in ("left", "right"):
        a[f"{side}_hip"] = np.array([-depth, u(-8, 8), u(0, 6)])
        a[f"{side}_knee"] = np.array([knees, 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([u(0, 8), 0.0, 0.0])
    _spine(a, u(25, 45), u(-12, 12), u(-6, 6))
    _head(a, -u(5, 20), u(-20, 20), rng)  # looking at what the hands do
    hands = pick(rng, {"one": 1.5, "both": 1.0, "knee": 0.8})
    arm_gesture(a, lead, "reach_low", rng)
    arm_gesture(a, other, {"one": "down", "both": "reach_low", "knee": "knee"}[hands], rng)
    return {"stance": "bend", "left_arm": "", "right_arm": "", "accent": hands}


def _crouching(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """A deep squat with the heels down (tying a shoe, picking something up), hands low."""
    u = rng.uniform
    lead, _ = _sides(rng)
    heels_up = rng.random() < 0.4  # on the balls of the feet, or heels down
    for side in ("left", "right"):
        ahead = u(0, 20) if side == lead else 0.0
        a[f"{side}_hip"] = np.array([-u(90, 115) - ahead, u(-15, 15), u(8, 30)])
        a[f"{side}_knee"] = np.array([u(110, 140), 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([u(10, 30) if heels_up else -u(15, 28), 0.0, 0.0])
    _spine(a, u(15, 35), u(-10, 10), u(-6, 6))
    _head(a, -u(5, 25), u(-25, 25), rng)
    for side in ("left", "right"):
        arm_gesture(a, side, pick(rng, {"reach_low": 2.0, "knee": 1.0}), rng)
    return {"stance": "squat", "left_arm": "", "right_arm": "", "accent": "crouch"}


def _kneeling(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """On one knee: the front foot flat, the back leg's toes tucked; hands low or on the knee."""
    u = rng.uniform
    lead, other = _sides(rng)
    a[f"{lead}_hip"] = np.array([-u(84, 94), u(-10, 10), u(2, 12)])
    a[f"{lead}_knee"] = np.array([u(85, 96), 0.0, 0.0])
    a[f"{lead}_ankle"] = np.array([u(-5, 5), 0.0, 0.0])
    a[f"{other}_hip"] = np.array([u(0, 8), u(-8, 8), u(2, 8)])
    a[f"{other}_knee"] = np.array([u(95, 105), 0.0, 0.0])
    a[f"{other}_ankle"] = np.array([-u(15, 22), 0.0, 0.0])
    _spine(a, u(5, 25), u(-10, 10), u(-6, 6))
    _head(a, -u(0, 20), u(-25, 25), rng)
    arm_gesture(a, lead, "knee", rng)  # a hand on the front knee
    arm_gesture(a, other, pick(rng, {"reach_low": 1.0, "down": 1.0}), rng)
    return {"stance": "kneel", "left_arm": "", "right_arm": "", "accent": "kneel"}


def _waving(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    u = rng.uniform
    _stance(a, pick(rng, {"neutral": 1.0, "weight_shift": 1.0, "foot_forward": 0.6}), rng)
    side, other = _sides(rng)
    arm_gesture(a, side, "wave", rng)
    arm_gesture(a, other, pick(rng, {"down": 2.0, "cup": 0.6, "pocket": 0.6, "hip": 0.4}), rng)
    _spine(a, u(-5, 8), u(-12, 12), u(-6, 6))
    _head(a, u(-10, 10), u(-20, 20), rng)
    return {"stance": "wave", "left_arm": "", "right_arm": "", "accent": "wave"}


def _walking(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    u = rng.uniform
    busy = _walk(a, rng)
    _spine(a, u(0, 8), u(-8, 8), u(-4, 4))
    _head(a, u(20, 35) if busy == "texting" else u(-8, 12), u(-30, 30), rng)
    return {"stance": "stride", "left_arm": "", "right_arm": "", "accent": busy}


_COMPOSE = {"standing": _standing, "walking": _walking, "reaching": _reaching,
            "bending": _bending, "crouching": _crouching, "kneeling": _kneeling,
            "waving": _waving}


def sample_prior_angles(rng: np.random.Generator,
                        activity: str | None = None) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Euler degrees per SMPL body joint (right joints mirrored) and the choices made:
    ``{"activity", "stance", "left_arm", "right_arm", "accent"}`` (standing also ``"arms"``, the
    two-arm hold); ``activity`` (one of :data:`ACTIVITIES`) is drawn unless given."""
    if activity is not None and activity not in ACTIVITIES:
        raise ValueError(f"unknown activity {activity!r} (known: {', '.join(ACTIVITIES)})")
    a = empty_angles()
    activity = activity or pick(rng, ACTIVITIES)
    choices = {"activity": activity, **_COMPOSE[activity](a, rng)}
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
    back = sum(a[j][0] for j in ("spine1", "spine2", "spine3"))
    if back < -MAX_BACK_BEND_DEG:  # the back bends back little: spread the excess back out
        for j in ("spine1", "spine2", "spine3"):
            a[j] = a[j] + np.array([(-MAX_BACK_BEND_DEG - back) / 3.0, 0.0, 0.0])
    return clip_angles(a), choices


def prior_pose(rng: np.random.Generator, yaw: float = 0.0, activity: str | None = None) -> Motion:
    """One upright frame of the prior (not yet tested for balance: see :func:`balanced`); its
    ``meta["activity"]`` is what the person does (:data:`ACTIVITIES`; drawn unless given, e.g.
    ``"standing"`` for someone leaning on a wall)."""
    angles, choices = sample_prior_angles(rng, activity)
    return Motion(root_orient=upright_root(yaw)[None], body=to_axis_angle(angles)[None],
                  trans=np.zeros((1, 3)), fps=30.0, source="prior",
                  meta={"family": "prior", **choices})


def suits(motion: Motion, phenotype: dict[str, float]) -> bool:
    """Whether a prior pose suits a person of ``phenotype`` (Anny values): a child does not
    kneel."""
    young = age_years(float(phenotype.get("age", 0.5))) < CHILD_YEARS
    return not (young and motion.meta.get("activity") == "kneeling")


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


def balanced_in_stride(joints: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether a walker's posed body holds up in mid-stride: the centre of mass over the foot (or
    feet) on the floor (:func:`support_polygon`), within :data:`STRIDE_MARGIN_M` (walking is
    falling forward and catching it: the mass centre runs a little ahead of the support), and
    the other foot, when lifted, at most :data:`SWING_FOOT_M` above the floor. Arguments as
    :func:`balanced`."""
    left, right = joints[list(LEFT_FOOT)][:, 2].min(), joints[list(RIGHT_FOOT)][:, 2].min()
    if abs(float(left - right)) > SWING_FOOT_M:
        return False
    com = centre_of_mass(vertices, faces)
    return _inside_hull(support_polygon(joints), com[:2], STRIDE_MARGIN_M)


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
    :func:`balanced` (False too for a pose that does not :func:`suits` the body of ``pose``, when
    that has a ``rest`` body: a kneeling child); the lean is at most :data:`MAX_LEAN_DEG`."""
    rest = getattr(pose, "rest", None)
    if rest is not None and not suits(motion, rest.phenotype):
        return motion, False
    # A walker keeps one foot off the floor in most of the cycle: its feet are not levelled,
    # and it holds up by :func:`balanced_in_stride`.
    walking = motion.meta.get("activity") == "walking"
    level = (lambda m, _pose: m) if walking else level_feet
    holds = balanced_in_stride if walking else balanced
    total, side_total = 0.0, 0.0
    for _ in range(iterations):
        motion = level(motion, pose)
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
    motion = level(motion, pose)  # the last lean may have lifted a foot
    joints, verts = pose(motion)
    return motion, holds(joints, verts, faces)
