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
__all__ = ["ARM_GESTURES", "FAMILIES", "JOINT_LIMITS", "STANDING_FAMILIES", "angles_motion",
           "arm_gesture", "clip_angles", "empty_angles", "family_angles", "library_motion",
           "library_pose", "pick", "sample_angles", "side_mirror", "to_axis_angle"]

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


Span = tuple[float, float]

# One arm's gestures, left-side degrees: the shoulder's (x twist, y swing, z raise) ranges and the
# elbow's flexion range; the right arm mirrors. Hand positions checked on the posed body: "face"
# puts the wrist at the chin, "phone" beside the ear, "head" behind the head, "cup" 30 cm in front
# of the chest, "talk" forearm forward at the waist, "clasp" the hand in front of the belly at the
# body's midline (both arms: hands together), "reach_high" the hand above the head and a little
# ahead (a high shelf), "knee" the hand towards the knee of someone bent or crouching, "open" the
# forearm forward and out with the palm open (explaining), "chest" the hand on the chest, "belly"
# the forearm across the belly, "high" the hand in front of the shoulder (a point made), "aside"
# the arm ahead and out at the waist (a door handle, a light switch), "hug" the forearm in front at knee height of
# someone sitting on the floor (arms round the knees), "gesture" a hand anywhere in front of the body
# between the waist and the chin (talking with the hands: the span of "talk", "open" and "high").
# Both arms alike hold something (no prop is built): "carry" a box at the chest in both arms (the
# hands 20-50 cm apart, 26-35 cm ahead), "book" a book open in both hands in front of the lower
# chest, "photo" a phone held out in both hands at face height (36-45 cm ahead, the hands
# together) to take a photo or read.
ARM_GESTURES: dict[str, tuple[Span, Span, Span, Span]] = {
    "down": ((-25, 25), (-32, 22), (-86, -62), (-50, 0)),
    "forward": ((-40, 40), (-100, -45), (-45, 10), (-80, 0)),
    "raised": ((-30, 30), (-40, 10), (35, 90), (-70, 0)),
    "overhead": ((-40, 40), (-60, -10), (70, 95), (-110, 0)),
    "side": ((-30, 30), (-20, 15), (-45, 20), (-60, 0)),
    "pointing": ((-20, 20), (-95, -30), (-40, 25), (-15, 0)),
    "folded": ((55, 80), (-35, -15), (-72, -58), (-125, -100)),
    "face": ((-30, 10), (-60, -25), (-50, -20), (-145, -120)),
    "phone": ((-5, 20), (-85, -70), (-85, -75), (-150, -138)),
    "head": ((-100, -80), (5, 30), (30, 50), (-150, -125)),
    "cup": ((-15, 10), (-30, -5), (-78, -62), (-115, -80)),
    "wave": ((-100, -75), (-20, 0), (5, 30), (-100, -75)),
    "hip": ((75, 100), (-5, 20), (-58, -42), (-110, -80)),
    "pocket": ((-10, 25), (5, 25), (-82, -70), (-50, -25)),
    "behind": ((-20, 20), (15, 45), (-80, -62), (-95, -40)),
    "reach_low": ((-20, 20), (-75, -40), (-75, -50), (-25, 0)),
    "lap": ((-10, 10), (-35, -10), (-75, -60), (-75, -35)),
    "talk": ((-30, 30), (-50, 0), (-82, -55), (-110, -45)),
    "clasp": ((45, 75), (-30, -15), (-72, -60), (-100, -70)),
    "reach_high": ((-20, 20), (-35, -10), (60, 90), (-30, 0)),
    "knee": ((-15, 15), (-60, -30), (-75, -55), (-50, -20)),
    "open": ((-35, -5), (-50, -5), (-80, -50), (-100, -45)),
    "chest": ((20, 45), (-45, -20), (-65, -50), (-140, -120)),
    "belly": ((60, 85), (-30, -10), (-78, -65), (-105, -80)),
    "high": ((-25, 5), (-75, -30), (-70, -40), (-140, -95)),
    "aside": ((-20, 20), (-60, -20), (-50, -20), (-30, 0)),
    "hug": ((10, 40), (-75, -45), (-65, -45), (-70, -35)),
    "gesture": ((-40, 30), (-65, 5), (-82, -40), (-135, -25)),
    "carry": ((0, 25), (-35, -20), (-70, -60), (-100, -80)),
    "book": ((20, 45), (-45, -25), (-70, -55), (-125, -100)),
    "photo": ((-5, 10), (-90, -80), (-45, -35), (-60, -35)),
}
# Calm gestures for the library's families (the prior draws from all of them).
CALM_ARMS = {"down": 3.0, "hip": 0.8, "pocket": 0.8, "folded": 0.8, "behind": 0.4, "cup": 0.6,
             "face": 0.4, "phone": 0.3}
# A sitter's arms, each its own (no hand raised above the head, no wave: with the torso back that
# reads as falling); "head" (a hand behind the head) only on an upright or turned torso.
SITTING_ARMS = {"lap": 1.0, "folded": 0.5, "face": 0.8, "cup": 0.8, "phone": 0.5, "forward": 1.0,
                "head": 0.3, "hip": 0.4, "pointing": 0.3, "talk": 1.0, "clasp": 0.4, "side": 0.3,
                "gesture": 1.0, "belly": 0.4, "open": 0.4, "knee": 0.5}
# Both of a sitter's arms at once, or "own" (a gesture per arm of SITTING_ARMS): arms crossed, a
# phone in both hands low (the head bent to it), a book, hands clasped in the lap or behind the
# head (leaning back in the chair), or one arm along the top of the backrest (the other its own
# gesture).
SITTING_HOLDS = {"own": 4.0, "crossed": 0.7, "texting": 1.0, "book": 0.4, "clasped": 0.5,
                 "hands_behind_head": 0.25, "arm_over_back": 0.6}
# The arm along the backrest, left-side degrees: the upper arm out to the side a little below
# the horizontal and swung back (shoulder x twist, y swing, z raise), the elbow a little bent
# (posed: the wrist 30-60 cm out from the shoulder, not ahead of it, about at its height).
_ARM_OVER_BACK = ((-10.0, 15.0), (10.0, 30.0), (-15.0, 0.0), (-20.0, -5.0))
_SITTING_HOLD = {"crossed": "folded", "texting": "cup", "book": "book", "clasped": "clasp",
                 "hands_behind_head": "head"}


def pick(rng: np.random.Generator, weights: dict[str, float]) -> str:
    """One name of ``weights`` (relative weights, not all zero)."""
    names = list(weights)
    w = np.array([weights[n] for n in names], dtype=float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def arm_gesture(a: dict[str, np.ndarray], side: str, gesture: str,
                rng: np.random.Generator) -> None:
    """Set ``side``'s shoulder, elbow and wrist (left-side angles: the caller mirrors the right
    side) to a random pose of ``gesture`` (:data:`ARM_GESTURES`), in place."""
    if gesture not in ARM_GESTURES:
        raise ValueError(f"unknown gesture {gesture!r} (known: {', '.join(ARM_GESTURES)})")
    sx, sy, sz, elbow = ARM_GESTURES[gesture]
    u = rng.uniform
    a[f"{side}_shoulder"] = np.array([u(*sx), u(*sy), u(*sz)])
    a[f"{side}_elbow"] = np.array([0.0, u(*elbow), 0.0])
    a[f"{side}_wrist"] = np.array([u(-30, 30), u(-20, 20), u(-40, 40)])


def _calm_arms(a: dict[str, np.ndarray], rng: np.random.Generator,
               sides: tuple[str, ...] = ("left", "right")) -> dict[str, str]:
    """A gesture of :data:`CALM_ARMS` for each of ``sides``, in place; returns
    ``{"<side>_arm": gesture}``."""
    gestures = {}
    for side in sides:
        gestures[f"{side}_arm"] = pick(rng, CALM_ARMS)
        arm_gesture(a, side, gestures[f"{side}_arm"], rng)
    return gestures


def _look_around(a: dict[str, np.ndarray], rng: np.random.Generator) -> None:
    """A head turn and a little torso twist on top of a family's pose."""
    u = rng.uniform
    a["spine2"] = a["spine2"] + np.array([0.0, u(-12, 12), u(-6, 6)])
    a["neck"] = a["neck"] + np.array([u(-10, 20), u(-35, 35), u(-10, 10)])
    a["head"] = a["head"] + np.array([u(-15, 15), u(-25, 25), u(-12, 12)])


# How a sitter's legs rest: left-side ranges of the hip (x, y, z) and knee flexion and ankle x
# per leg; "one_forward" stretches one leg (the other "flat"), "independent" draws each leg's,
# "crossed" puts one thigh over the other (the other "flat"), "ankles_crossed" stretches both
# legs forward with the feet crossed, "sideways" swings both knees to one side (sitting turned
# on the seat, the chest still to the front). (Legs stretched far out float: the pelvis does not
# slide down and tilt back here.)
# (One ankle on the other knee needs more turn of the thigh about its own axis than
# JOINT_LIMITS allow.)
SITTING_LEGS = {"flat": 1.4, "apart": 1.0, "forward": 1.0, "one_forward": 1.0, "tucked": 1.0,
                "independent": 2.4, "crossed": 0.6, "ankles_crossed": 1.0, "sideways": 1.0,
                "wide": 0.6}
# "wide": the thighs swung out, the knees far apart over the feet (sprawled on a sofa).
_SIT_LEG: dict[str, tuple[Span, Span, Span, Span, Span]] = {
    "flat": ((-95, -80), (-10, 10), (0, 16), (70, 105), (-10, 15)),
    "apart": ((-95, -80), (-20, 5), (15, 32), (65, 100), (-10, 15)),
    "wide": ((-92, -78), (12, 20), (0, 12), (65, 100), (-10, 15)),
    "forward": ((-85, -70), (-10, 10), (0, 14), (20, 60), (5, 30)),
    "tucked": ((-90, -75), (-10, 10), (0, 14), (105, 130), (15, 40)),
}
# The leg on top: the thigh raised by the other's thickness and swung across it (hip y), turned
# out (hip z) so the shin hangs down beside the other shin's outer side rather than swinging back
# out under its own thigh (the knee over the other knee, the ankle ~5 cm beyond it; posed).
_CROSSING_LEG = ((-120, -110), (-35, -28), (10, 25), (70, 85), (5, 25))
# How far up the top thigh rests over the lower one, as the sine of its elevation over the
# other's: thighs of one length, so its knee is that times the thigh's length above the other
# knee (an adult's ~0.42 m thigh: ~12 cm, about a thigh's thickness; a child's less).
_CROSSED_RISE = 0.28
# In thigh lengths: the hips' width (the mean body at rest) and how far a crossed sitter's top
# thigh may press into the lower one (soft tissue gives: ~2 cm for an adult).
_HIP_WIDTH = 0.45
_LEAST_CROSSING = -12.0  # hip y (left side) the top thigh keeps at least: still swung across
_THIGH_GIVE = 0.06
_ANKLES_CROSSED = ((-82, -72), (-5, 5), (-10, -5), (30, 55), (5, 25))
# How a sitter holds the torso: upright, elbows on the knees, reclined (slouching back), turned
# to a neighbour (the chest and head twisted towards one side), leaning on one elbow (bent to
# the side), lounging (reclined further, the legs forward with the ankles crossed or not).
SITTING_TORSO = {"upright": 1.8, "forward_rest": 1.0, "reclined": 0.9, "turned": 1.6,
                 "side_lean": 0.6, "lounging": 0.6}
# A lounging sitter's legs (:data:`SITTING_LEGS`' names): out ahead, the ankles crossed or not,
# sprawled with the knees far apart, one leg out, or one crossed over the other.
LOUNGING_LEGS = {"forward": 1.0, "ankles_crossed": 1.0, "wide": 0.8, "one_forward": 0.8,
                 "crossed": 0.5}


def _sitting_legs(a: dict[str, np.ndarray], legs: str, rng: np.random.Generator) -> None:
    """A sitter's legs (:data:`SITTING_LEGS`), in place (left-side angles for either leg)."""
    u = rng.uniform
    lead = "left" if rng.random() < 0.5 else "right"
    own = pick(rng, {k: 1.0 for k in _SIT_LEG})  # legs apart: each leg its own way
    # Sideways: both thighs swing the same way (for the leg on that side outwards, hip y > 0).
    swing = u(15, 32)
    for side in ("left", "right"):
        if legs == "independent":
            kind = own if side == lead else pick(rng, {k: 1.0 for k in _SIT_LEG})
        elif legs == "one_forward":
            kind = "forward" if side == lead else "flat"
        elif legs == "crossed":
            kind = "crossing" if side == lead else "flat"
        elif legs == "sideways":
            kind = "flat"
        else:
            kind = legs
        hx, hy, hz, knee, ankle = {"crossing": _CROSSING_LEG,
                                   "ankles_crossed": _ANKLES_CROSSED}.get(kind) or _SIT_LEG[kind]
        # Each thigh turned its own way a little (a sprawled sitter's stay out).
        twist = {"crossing": 0.0, "ankles_crossed": 0.0, "wide": u(-6, 6)}.get(kind, u(-20, 20))
        hip_y = u(*hy) + twist
        if legs == "sideways":
            hip_y = swing * (1.0 if side == lead else -1.0) + u(-6, 6)
        a[f"{side}_hip"] = np.array([u(*hx), hip_y, u(*hz)])
        a[f"{side}_knee"] = np.array([u(*knee), 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([u(*ankle), u(-10, 10), u(-10, 10)])
    if legs == "sideways":
        # The pelvis stays square to the seat here: a chest that faces the front turns against
        # the knees (spine y > 0 turns it to the left).
        back = -swing * u(0.4, 0.9) * (1.0 if lead == "left" else -1.0)
        for joint, share in (("spine1", 0.4), ("spine2", 0.3), ("spine3", 0.3)):
            a[joint] = a[joint] + np.array([0.0, back * share, 0.0])


def _sitting(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """Legs (:data:`SITTING_LEGS`), a torso (:data:`SITTING_TORSO`), a head that keeps the gaze
    about level whatever the torso does, and arms (:data:`SITTING_HOLDS`,
    :data:`SITTING_ARMS`), hands above the seat. Returns the choices ``{"legs", "torso",
    "arms", "left_arm", "right_arm"}`` (the hold, or "own"; each arm's gesture, "on_knee" for a
    forearm on a knee, "on_elbow" for the elbow a sitter leans on)."""
    u = rng.uniform
    torso = pick(rng, SITTING_TORSO)
    legs = pick(rng, LOUNGING_LEGS if torso == "lounging" else SITTING_LEGS)
    _sitting_legs(a, legs, rng)
    turn = 1.0 if rng.random() < 0.5 else -1.0  # which way a turned or leaning sitter goes
    head_turn = u(-55, 55)
    if torso == "forward_rest":  # elbows on the knees
        bend = [u(25, 40), u(8, 18), u(0, 8)]
        twist, side_bend = u(-20, 20), u(-12, 12)
    elif torso == "reclined":
        bend = [u(-14, -4), u(-8, 0), u(-4, 0)]
        twist, side_bend = u(-20, 20), u(-12, 12)
    elif torso == "lounging":  # further back, the legs out
        bend = [u(-20, -12), u(-12, -5), u(-8, 0)]
        twist, side_bend = u(-12, 12), u(-8, 8)
    elif torso == "turned":  # towards a neighbour: the chest well round, the head further
        bend = [u(0, 20), u(-4, 10), u(-4, 6)]
        twist, side_bend = turn * u(25, 55), u(-10, 10)
        head_turn = turn * u(15, 45)
    elif torso == "side_lean":  # on one elbow (an armrest, the sofa's back)
        bend = [u(-4, 14), u(-4, 8), u(-4, 6)]
        twist, side_bend = u(-15, 15), turn * u(12, 24)
    else:
        bend = [u(-2, 30), u(-5, 12), u(-4, 6)]
        twist, side_bend = u(-30, 30), u(-18, 18)
    for joint, flex, share_twist, share_side in (("spine1", bend[0], 0.4, 0.5),
                                                 ("spine2", bend[1], 0.3, 0.3),
                                                 ("spine3", bend[2], 0.3, 0.2)):
        a[joint] = a[joint] + np.array([flex, twist * share_twist, side_bend * share_side])
    # The eyes stay about level: the head bends forward about as much as the back leans back
    # (a reclined sitter with the head back too reads as falling), and up over a forward lean.
    gaze = -sum(bend) * u(0.6, 1.0) + u(-8, 18)
    a["neck"] = np.array([gaze * 0.6, head_turn * 0.55, u(-12, 12)])
    a["head"] = np.array([gaze * 0.4, head_turn * 0.45, u(-12, 12)])
    hold = pick(rng, SITTING_HOLDS)
    if hold == "hands_behind_head" and torso not in ("upright", "reclined", "turned"):
        hold = "own"
    if hold == "arm_over_back" and torso in ("forward_rest", "side_lean"):
        hold = "own"  # that arm rests elsewhere
    # The arm along the backrest: on the side a turned sitter turns to (that shoulder comes
    # back against the backrest, the chest open to someone there), else either.
    over = None
    if hold == "arm_over_back":
        over = ("left" if turn > 0 else "right") if torso == "turned" else (
            "left" if rng.random() < 0.5 else "right")
    gestures = {}
    for side in ("left", "right"):
        if side == over:
            sx, sy, sz, elbow = _ARM_OVER_BACK
            # Swung back from the hips' way, not the chest's: the backrest is behind the
            # pelvis (the chest's twist, y > 0 to the left, brings the right shoulder ahead).
            swing = u(*sy) + (twist if side == "right" else -twist)
            a[f"{side}_shoulder"] = np.array([u(*sx), swing, u(*sz)])
            a[f"{side}_elbow"] = np.array([0.0, u(*elbow), 0.0])
            a[f"{side}_wrist"] = np.array([u(-20, 10), u(-15, 15), -u(10, 35)])  # hanging
            gestures[side] = "over_back"
            continue
        gesture = _SITTING_HOLD.get(hold) or pick(rng, SITTING_ARMS)
        if gesture == "head" and hold in ("own", "arm_over_back") and torso not in (
                "upright", "turned"):
            gesture = "lap"
        arm_gesture(a, side, gesture, rng)
        gestures[side] = gesture
    if hold in ("texting", "book"):  # looking down at it
        a["neck"] = a["neck"] + np.array([u(12, 25), -head_turn * 0.4, 0.0])
    if torso == "forward_rest":  # forearms on the knees, or a chin on a hand
        chin = "left" if rng.random() < 0.5 else "right"
        for side in ("left", "right"):
            if hold != "texting" and side == chin and rng.random() < 0.3:
                arm_gesture(a, side, "face", rng)
                gestures[side] = "face"
                continue
            a[f"{side}_shoulder"] = np.array([u(-10, 10), u(-60, -35), u(-72, -55)])
            a[f"{side}_elbow"] = np.array([0.0, u(-100, -70), 0.0])
            gestures[side] = "on_knee"
    elif torso == "side_lean":  # the elbow down on the side it leans to
        side = "right" if turn > 0 else "left"
        a[f"{side}_shoulder"] = np.array([u(-15, 15), u(-30, 0), u(-65, -45)])
        a[f"{side}_elbow"] = np.array([0.0, u(-110, -70), 0.0])
        gestures[side] = "on_elbow"
    # A turn on top of the knees' counter-turn can pass the spine's limits (the sided joints
    # are still left-side angles here: they are clipped once mirrored).
    a.update(clip_angles({j: a[j] for j in ("spine1", "spine2", "spine3", "neck", "head")}))
    return {"legs": legs, "torso": torso, "arms": hold, "left_arm": gestures["left"],
            "right_arm": gestures["right"]}


# Lying on the back, a side or the front; per leg on the back and per arm (left-side angles).
LYING_POSITIONS = {"back": 2.1, "side": 0.9, "front": 0.55}
LYING_LEGS = {"straight": 2.0, "knee_up": 1.2, "both_up": 0.6, "ankles_crossed": 0.6}
LYING_ARMS = {"along": 2.0, "belly": 1.0, "head": 0.5, "pillow": 0.4}
# On the front: flat (asleep, the head turned to rest a cheek on the pillow) or propped on the
# forearms with the chest up (reading, a phone), the shins lying or raised.
LYING_FRONT = {"flat": 1.0, "propped": 1.0}
LYING_FRONT_SHINS = {"down": 1.5, "one_up": 0.8, "both_up": 0.8}
LEG_NOISE_LYING_DEG = 1.0  # a lier's bends towards the surface vary little (see below)
UPPER_NOISE_SCALE = 2.0  # the upper body's variation against the legs' (``noise_deg``)
_LEG_JOINTS = ("hip", "knee", "ankle", "foot")
# The Euler axes per joint (left/right alike) that turn a lier's limbs or back into the surface
# (a shoulder's twist turns the elbow's flexion towards it).
_LYING_SURFACE_AXES = {"hip": (0,), "knee": (0,), "ankle": (0,), "spine1": (0,), "spine2": (0,),
                       "spine3": (0,), "neck": (0,), "head": (0,), "collar": (0, 1),
                       "shoulder": (0, 1), "elbow": (0,)}
# On the front the spine's twist too (it lifts a shoulder off the surface), and the elbows'
# flexion (a propped lier's forearms lie on the surface: a hand lower lifts the elbows).
_LYING_FRONT_SURFACE_AXES = {**_LYING_SURFACE_AXES, "spine1": (0, 1), "spine2": (0, 1),
                             "spine3": (0, 1), "elbow": (0, 1)}


def _lying_leg(a: dict[str, np.ndarray], side: str, knee: float, rng: np.random.Generator,
               adduct: float = 0.0) -> None:
    """A leg of a body on its back whose foot rests on the surface: the hip flexes half the
    knee (thigh and shin about equally long) and the ankle points the sole flat."""
    a[f"{side}_hip"] = np.array([-knee / 2, rng.uniform(-8, 8), rng.uniform(0, 8) - adduct])
    a[f"{side}_knee"] = np.array([knee, 0.0, 0.0])
    a[f"{side}_ankle"] = np.array([min(knee / 2, 40.0) if knee > 45.0 else 0.0, 0.0, 0.0])


def _lying_arm(a: dict[str, np.ndarray], side: str, rng: np.random.Generator) -> None:
    u = rng.uniform
    kind = pick(rng, LYING_ARMS)
    if kind == "along":  # on the surface beside the body
        a[f"{side}_shoulder"] = np.array([u(-5, 5), u(-8, 0), -u(65, 84)])
        a[f"{side}_elbow"] = np.array([0.0, -u(0, 20), 0.0])
    elif kind == "belly":  # the upper arm turned in so the forearm lies across the belly
        a[f"{side}_shoulder"] = np.array([u(65, 90), u(-20, -10), u(-70, -60)])
        a[f"{side}_elbow"] = np.array([0.0, -u(80, 95), 0.0])
    elif kind == "head":  # the hand under the head, the elbow out on the surface
        a[f"{side}_shoulder"] = np.array([u(-100, -80), u(-20, -5), u(30, 50)])
        a[f"{side}_elbow"] = np.array([0.0, -u(125, 150), 0.0])
    else:  # "pillow": the arm up on the pillow above the head, the elbow bent
        a[f"{side}_shoulder"] = np.array([u(-100, -80), u(-10, 5), u(70, 90)])
        a[f"{side}_elbow"] = np.array([0.0, -u(50, 90), 0.0])


def _lying_front(a: dict[str, np.ndarray], rng: np.random.Generator) -> float:
    """On the front (:data:`LYING_FRONT`): flat with the head turned to one side and the arms
    up beside the head or along the body, or propped on both forearms with the chest and head
    raised and the hands together ahead of the face; the shins lying or raised
    (:data:`LYING_FRONT_SHINS`). Returns the roll (180)."""
    u = rng.uniform
    kind = pick(rng, LYING_FRONT)
    shins = pick(rng, LYING_FRONT_SHINS) if kind == "propped" else "down"
    raised = "left" if rng.random() < 0.5 else "right"
    for side in ("left", "right"):
        # The thighs on the surface (a hip's flexion would push the knee into it); a raised
        # shin turns up about the knee, the foot pointed.
        a[f"{side}_hip"] = np.array([u(-4, 2), u(-10, 10), u(0, 10)])
        up = shins == "both_up" or (shins == "one_up" and side == raised)
        a[f"{side}_knee"] = np.array([u(50, 100) if up else u(0, 12), 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([u(30, 45), 0.0, 0.0])  # the instep on the surface
    if kind == "propped":
        # The back arched up over the forearms; the upper arms down to the surface under the
        # shoulders (the chest's perpendicular tilts towards the head with the arch: the arms
        # swing back from it by about as much), the forearms ahead on it towards each other.
        arch = u(19, 25)
        for side in ("left", "right"):
            a[f"{side}_shoulder"] = np.array([u(-10, 10), -(90.0 - arch * u(0.8, 1.0)),
                                              -u(20, 40)])
            a[f"{side}_elbow"] = np.array([0.0, -u(110, 130), 0.0])
        a["spine1"] = np.array([-0.45 * arch, 0.0, 0.0])
        a["spine2"] = np.array([-0.3 * arch, 0.0, 0.0])
        a["spine3"] = np.array([-0.25 * arch, 0.0, 0.0])
        a["neck"] = np.array([-u(5, 20), u(-15, 15), 0.0])
        a["head"] = np.array([u(0, 15), u(-10, 10), u(-8, 8)])
        return 180.0
    turn = u(55, 80) * (1.0 if rng.random() < 0.5 else -1.0)  # a cheek on the pillow
    a["neck"] = np.array([u(-5, 5), 0.55 * turn, 0.0])
    a["head"] = np.array([u(-5, 5), 0.45 * turn, u(-8, 8)])
    for side in ("left", "right"):
        if rng.random() < 0.6:  # up beside the head on the pillow, the elbow bent (the upper
            # arm swung forward, down to the surface from the shoulder ~10 cm over it)
            a[f"{side}_shoulder"] = np.array([u(-100, -80), -u(8, 18), u(10, 40)])
            a[f"{side}_elbow"] = np.array([0.0, -u(60, 100), 0.0])
        else:  # along the body, the palm up: the upper arm turned so the elbow bends in the
            # surface's plane (unturned, it would push the hand into the surface)
            a[f"{side}_shoulder"] = np.array([u(80, 100), u(0, 8), -u(65, 84)])
            a[f"{side}_elbow"] = np.array([0.0, -u(0, 15), 0.0])
    return 180.0


def _lying(a: dict[str, np.ndarray], rng: np.random.Generator) -> float:
    """A lying pose (angles in place); returns its roll: 0 on the back, +90 on the left side,
    -90 on the right side, 180 on the front."""
    u = rng.uniform
    position = pick(rng, LYING_POSITIONS)
    if position == "front":
        return _lying_front(a, rng)
    if position == "side":
        down = "left" if rng.random() < 0.5 else "right"
        up = "right" if down == "left" else "left"
        # Curled a little: both legs drawn forward, the top one further, resting on the other.
        a[f"{down}_hip"] = np.array([-u(15, 45), u(-8, 8), u(0, 8)])
        a[f"{down}_knee"] = np.array([u(20, 70), 0.0, 0.0])
        a[f"{up}_hip"] = np.array([-u(30, 75), u(-8, 8), -u(5, 15)])
        a[f"{up}_knee"] = np.array([u(40, 95), 0.0, 0.0])
        a["spine1"] = np.array([u(5, 25), u(-10, 10), 0.0])
        a["spine2"] = np.array([u(0, 10), 0.0, 0.0])
        # The lower arm forward under the pillow or the face, the upper on the hip or in front.
        a[f"{down}_shoulder"] = np.array([u(-10, 10), -u(60, 95), u(-30, -10)])
        a[f"{down}_elbow"] = np.array([0.0, -u(10, 45), 0.0])
        arm_gesture(a, up, pick(rng, {"down": 1.0, "hip": 0.5}), rng)
        a["neck"] = np.array([u(0, 20), u(-15, 15), 0.0])
        return 90.0 if down == "left" else -90.0
    legs = pick(rng, LYING_LEGS)
    bent = "left" if rng.random() < 0.5 else "right"
    for side in ("left", "right"):
        if legs == "both_up" or (legs == "knee_up" and side == bent):
            _lying_leg(a, side, u(60, 110), rng)
        else:
            # Relaxed: the knee a little bent, the heel on the surface.
            _lying_leg(a, side, u(8, 25), rng, adduct=u(8, 14) if legs == "ankles_crossed" else 0.0)
    for side in ("left", "right"):
        _lying_arm(a, side, rng)
    a["neck"] = np.array([u(5, 15), u(-30, 30), 0.0])  # the head raised, on a pillow
    a["head"] = np.array([u(0, 10), u(-20, 20), u(-10, 10)])
    return 0.0


def family_angles(family: str, rng: np.random.Generator,
                  phase: float | None = None) -> dict[str, np.ndarray]:
    """Base Euler angles (deg) per SMPL body joint for one pose of ``family`` (no noise yet);
    ``phase`` in [0, 1) sets where in its cycle a walking/waving pose is. The number of draws
    does not depend on ``phase`` (a clip redraws the same pose at each phase)."""
    return _family_pose(family, rng, phase)[0]


def _family_pose(family: str, rng: np.random.Generator, phase: float | None = None,
                 ) -> tuple[dict[str, np.ndarray], float, dict[str, str]]:
    """:func:`family_angles`, the roll (degrees about the body's long axis) of a lying pose:
    0 on the back, +-90 on a side, 180 on the front, and the family's recorded choices (a
    sitter's legs, torso and arms: :func:`_sitting`; a standing one's arms; empty for the
    other families)."""
    pose_family(family)  # an unknown name is a ValueError naming the families
    a = empty_angles()
    roll = 0.0
    choices: dict[str, str] = {}
    ph = float(rng.uniform(0, 1) if phase is None else phase)
    u = rng.uniform
    if family == "standing":
        choices = _calm_arms(a, rng)
        # Straight legs, both soles on the floor (the library does not level the feet: the
        # prior's stances bend a knee).
        stance = u(0, 8)
        a["left_hip"] = np.array([u(-5, 3), u(-10, 10), stance])
        a["right_hip"] = np.array([u(-5, 3), u(-10, 10), stance])
        _look_around(a, rng)
    elif family == "walking":
        s = np.sin(2 * np.pi * ph)
        swing_l, swing_r = max(0.0, np.sin(2 * np.pi * ph - 0.6)), max(0.0, -np.sin(2 * np.pi * ph - 0.6))
        stride = u(16, 32)
        a["left_hip"] = np.array([-stride * s - 5, 0.0, 2.0])
        a["right_hip"] = np.array([stride * s - 5, 0.0, 2.0])
        a["left_knee"] = np.array([8 + 45 * swing_l, 0.0, 0.0])
        a["right_knee"] = np.array([8 + 45 * swing_r, 0.0, 0.0])
        a["left_ankle"] = np.array([8 * s, 0.0, 0.0])
        a["right_ankle"] = np.array([-8 * s, 0.0, 0.0])
        arm = u(12, 25)
        a["left_shoulder"] = np.array([0.0, arm * s, -u(68, 78)])
        a["right_shoulder"] = np.array([0.0, arm * s, -u(68, 78)])
        a["left_elbow"] = np.array([0.0, -15 - 10 * max(0.0, -s), 0.0])
        a["right_elbow"] = np.array([0.0, -15 - 10 * max(0.0, s), 0.0])
        a["spine1"] = np.array([3.0, 4 * s, 0.0])
        if rng.random() < 0.35:  # one hand busy: a phone, a cup, a pocket
            side = "left" if rng.random() < 0.5 else "right"
            arm_gesture(a, side, pick(rng, {"cup": 1.0, "phone": 0.6, "pocket": 1.0,
                                            "face": 0.4}), rng)
        _look_around(a, rng)
    elif family == "sitting":
        choices = _sitting(a, rng)
    elif family == "crouching":
        _both(a, "hip", (-u(100, 120), 0.0, u(10, 25)))
        _both(a, "knee", (u(115, 140), 0.0, 0.0))
        _both(a, "ankle", (-u(15, 28), 0.0, 0.0))
        a["spine1"] = np.array([u(15, 35), 0.0, 0.0])
        a["spine2"] = np.array([u(5, 15), 0.0, 0.0])
        a["neck"] = np.array([-u(10, 25), 0.0, 0.0])
        for side in ("left", "right"):
            arm_gesture(a, side, pick(rng, {"reach_low": 2.0, "forward": 1.0, "lap": 1.0,
                                            "down": 0.5}), rng)
        _look_around(a, rng)
    elif family == "reaching":
        side = "left" if rng.random() < 0.5 else "right"
        other = "right" if side == "left" else "left"
        _calm_arms(a, rng, (other,))
        a[f"{side}_shoulder"] = np.array([0.0, -u(40, 100), u(-25, 60)])
        a[f"{side}_elbow"] = np.array([0.0, -u(0, 25), 0.0])
        a["spine1"] = np.array([u(0, 15), u(-15, 15), u(-10, 10)])
        _look_around(a, rng)
    elif family == "waving":
        side = "left" if rng.random() < 0.5 else "right"
        other = "right" if side == "left" else "left"
        _calm_arms(a, rng, (other,))
        # Upper arm out to the side, twisted so the elbow flexes upwards; the forearm sways.
        a[f"{side}_shoulder"] = np.array([-90.0, u(-20, 0), u(5, 30)])
        a[f"{side}_elbow"] = np.array([0.0, -u(75, 100), 0.0])
        a[f"{side}_wrist"] = np.array([0.0, 0.0, 25 * np.sin(2 * np.pi * ph)])
        a[f"{side}_shoulder"][0] += 20 * np.sin(2 * np.pi * ph)
        _look_around(a, rng)
    elif family == "leaning":
        for side in ("left", "right"):
            arm_gesture(a, side, pick(rng, {"down": 2.0, "reach_low": 1.0, "forward": 1.0,
                                            "behind": 0.5, "hip": 0.5}), rng)
        a["spine1"] = np.array([u(5, 35), u(-15, 15), u(-15, 15)])
        a["spine2"] = np.array([u(0, 15), 0.0, u(-8, 8)])
        a["left_hip"] = np.array([u(-20, 0), 0.0, u(0, 10)])
        a["right_hip"] = np.array([u(-20, 0), 0.0, u(0, 10)])
        _look_around(a, rng)
    elif family == "lying":
        roll = _lying(a, rng)
    # Right joints were written as left-side angles above; mirror them.
    for joint in list(a):
        if joint.startswith("right_"):
            a[joint] = a[joint] * np.array([1.0, -1.0, -1.0])
    return a, roll, choices


def to_axis_angle(angles: dict[str, np.ndarray]) -> np.ndarray:
    """(21, 3) axis-angle of joints 1..21 from per-joint Euler degrees (left-side conventions
    already mirrored for the right joints)."""
    # One batched conversion: scipy's per-call overhead, not the arithmetic, was the cost of
    # 21 single ones (the same numbers either way).
    euler = np.stack([np.asarray(angles[joint], dtype=float) for joint in sk.BODY_JOINTS[1:]])
    return Rotation.from_euler("xyz", euler, degrees=True).as_rotvec()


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
    return _sample_pose(family, rng, phase, noise_deg, offsets)[0]


def _sample_pose(family: str, rng: np.random.Generator, phase: float | None, noise_deg: float,
                 offsets: dict[str, tuple[float, float, float]] | None,
                 ) -> tuple[dict[str, np.ndarray], float, dict[str, str]]:
    """:func:`sample_angles`, the pose's roll and its choices (:func:`_family_pose`)."""
    angles, roll, choices = _family_pose(family, rng, phase)
    noisy = {}
    for joint, v in angles.items():
        noise = rng.normal(0.0, noise_deg, 3)
        if not joint.endswith(_LEG_JOINTS):
            # The upper body varies more: the legs carry the weight or rest on something.
            noise *= UPPER_NOISE_SCALE
        if family == "lying":
            # The bends that would push a lier's back, legs or arms into the surface (and so
            # lift the rest off it) vary little.
            surface = _LYING_FRONT_SURFACE_AXES if roll == 180.0 else _LYING_SURFACE_AXES
            for axis in surface.get(joint.split("_", 1)[-1], ()):
                noise[axis] = rng.normal(0.0, LEG_NOISE_LYING_DEG)
        noisy[joint] = v + noise
    for joint, delta in (offsets or {}).items():
        delta = np.asarray(delta, dtype=float)
        if roll == 180.0 and joint in ("neck", "head"):
            # A head raised on a pillow bends forward on the back and back on the front.
            delta = delta * np.array([-1.0, 1.0, 1.0])
        noisy[joint] = noisy[joint] + delta
    out = clip_angles(noisy)
    if choices.get("legs") == "crossed":
        _rest_crossed_thigh(out, angles)
    return out, roll, choices


def side_mirror(side: str) -> np.ndarray:
    """(3,) what turns ``side``'s Euler degrees into left-side ones and back: the right side
    mirrors y and z."""
    return np.array([1.0, -1.0, -1.0]) if side == "right" else np.ones(3)


def _thigh_direction(hip: np.ndarray) -> np.ndarray:
    """(3,) the unit hip->knee direction for hip Euler degrees ``hip`` (3,), in SMPL's parent
    frame (X the body's left, Y up, Z ahead; the thigh hangs along -Y at rest)."""
    return Rotation.from_euler("xyz", hip, degrees=True).apply([0.0, -1.0, 0.0])


def _thigh_radius(t: np.ndarray) -> np.ndarray:
    """A thigh's radius in thigh lengths at ``t`` (any shape) along its hip->knee line (0 at
    the hip): the 25th percentile of the mean rest body's thigh vertices' distance from it."""
    return 0.2 - 0.075 * t


def _thighs_gap(top_hip: np.ndarray, low_hip: np.ndarray, top_side: str) -> float:
    """The least gap, in thigh lengths, between the distal part of a crossed sitter's top
    thigh and the lower thigh, as round thighs (:func:`_thigh_radius`) (negative: one thigh in the
    other); hip Euler degrees as posed (the right side mirrored)."""
    side = 1.0 if top_side == "left" else -1.0
    top0 = np.array([side * _HIP_WIDTH / 2.0, 0.0, 0.0])
    low0 = -top0
    top_dir, low_dir = _thigh_direction(top_hip), _thigh_direction(low_hip)
    t = np.linspace(0.4, 1.0, 13)[:, None]
    points = top0 + t * top_dir
    s = np.clip((points - low0) @ low_dir, 0.0, 1.0)[:, None]
    dist = np.linalg.norm(points - (low0 + s * low_dir), axis=1)
    return float(np.min(dist - _thigh_radius(t[:, 0]) - _thigh_radius(s[:, 0])))


def _rest_crossed_thigh(angles: dict[str, np.ndarray], base: dict[str, np.ndarray]) -> None:
    """Put a crossed sitter's top thigh on the other knee after the variation, in place: the
    top leg (the more flexed hip of ``base``, the pose before variation) stays swung across
    (hip y of :data:`_CROSSING_LEG`), its thigh rises over the other's by
    :data:`_CROSSED_RISE` and clears it (:func:`_thighs_gap`): by more hip flexion, then less
    turn-out (which lowers a thigh swung across), then less swing across, last less flexion of
    the lower hip, all within :data:`JOINT_LIMITS`; the knee bends the more the hip flexed more,
    the shin still hanging. Without this the variation left some top knees level with the other
    and one thigh through the other."""
    top = "left" if base["left_hip"][0] < base["right_hip"][0] else "right"
    low = "right" if top == "left" else "left"
    mirror = side_mirror(top)
    (x_lo, _), _, (z_lo, _) = JOINT_LIMITS["hip"]
    hip = angles[f"{top}_hip"] * mirror  # left-side angles
    hip[1] = min(hip[1], _CROSSING_LEG[1][1])  # across the other thigh
    low_mirror = side_mirror(low)
    low_hip = angles[f"{low}_hip"] * low_mirror
    for _ in range(150):  # 1-degree steps: a few dozen at most
        rise = _thigh_direction(hip * mirror)[1] - _thigh_direction(low_hip * low_mirror)[1]
        if rise >= _CROSSED_RISE and _thighs_gap(hip * mirror, low_hip * low_mirror,
                                                 top) >= -_THIGH_GIVE:
            break
        if hip[0] > x_lo:
            hip[0] = max(hip[0] - 1.0, x_lo)
        elif hip[2] > max(z_lo, 0.0):
            hip[2] = max(hip[2] - 1.0, max(z_lo, 0.0))
        elif hip[1] < _LEAST_CROSSING:
            hip[1] += 1.0
        else:
            low_hip[0] += 1.0
    # The shin keeps hanging as drawn: the knee bends as much more as the hip flexed more.
    raised = angles[f"{top}_hip"][0] - hip[0]
    angles[f"{top}_knee"] = angles[f"{top}_knee"] + np.array([raised, 0.0, 0.0])
    angles[f"{top}_hip"] = hip * mirror
    angles[f"{low}_hip"] = low_hip * low_mirror


def library_pose(family: str, rng: np.random.Generator, yaw: float = 0.0,
                 phase: float | None = None, noise_deg: float = 4.0,
                 offsets: dict[str, tuple[float, float, float]] | None = None) -> Motion:
    """One frame of ``family`` with per-joint random variation, upright (lying: on the back or
    a side) and turned by ``yaw`` about +Z; a sitter's choices (legs, torso, arms) are in its
    meta (:func:`_sitting`)."""
    angles, roll, choices = _sample_pose(family, rng, phase, noise_deg, offsets)
    return angles_motion(family, angles, yaw, 1, 30.0, roll=roll, choices=choices)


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
    roll = 0.0
    for t in range(frames):
        phase = (phase0 + rate * t / fps) % 1.0
        # The same base draws every frame (same child seed): only the phase moves.
        angles, roll, _ = _family_pose(family, np.random.default_rng(base_seed), phase)
        wobble = np.sin(2 * np.pi * (phase0 + 0.25 * t / fps))
        angles = {j: v + offsets[j] + wobble * sway[j] for j, v in angles.items()}
        body.append(to_axis_angle(clip_angles(angles)))
    motion = angles_motion(family, None, yaw, frames, fps, roll=roll)
    motion.body = np.stack(body)
    return motion


def angles_motion(family: str, angles: dict[str, np.ndarray] | None, yaw: float, frames: int,
                  fps: float, roll: float = 0.0, choices: dict[str, str] | None = None,
                  ) -> Motion:
    """``frames`` frames of ``angles`` (or zeros) as a :class:`Motion`; a lying pose is turned
    by ``roll`` degrees about its long axis (+90: on the left side) before ``yaw``.
    ``choices``: what the pose's family chose (:func:`_family_pose`), kept in its meta."""
    meta = {"family": family, **(choices or {})}
    if family == "lying":
        # SMPL canonical with identity root lies on its back, head towards world +Y.
        root = (Rotation.from_rotvec([0.0, 0.0, yaw])
                * Rotation.from_euler("y", roll, degrees=True)).as_rotvec()
        meta["lying"] = {0.0: "back", 90.0: "left_side", -90.0: "right_side", 180.0: "front"}[roll]
    else:
        root = upright_root(yaw)
    body = to_axis_angle(angles)[None] if angles is not None else np.zeros((frames, 21, 3))
    return Motion(root_orient=np.tile(root, (frames, 1)), body=np.repeat(body, 1, axis=0),
                  trans=np.zeros((frames, 3)), fps=fps, source=f"library:{family}",
                  meta=meta)
