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
  leg with the pelvis over it, a foot ahead, behind, to the side or crossed over, a knee turned
  in, toes touching ahead, both knees soft, heels close with the feet turned out), arms
  (:data:`ARM_PAIRS`: a two-arm hold such as arms crossed, both hands in the pockets, a hand at
  the chin over a forearm across the belly, explaining with both hands, or one calm gesture per
  arm from :data:`STANDING_ARMS`), a torso bend, side bend and twist, a head turn that follows
  the chest a little, and at most one striking element (:data:`ACCENTS`: a twist, a head turned
  over the shoulder, a pointing or raised hand, a hand behind the head, looking up, leaning in);
- **walking**: a moment of a stride (often one foot off the floor), a stroll to a brisk walk,
  sometimes turning mid-stride (the swinging foot, chest and head lead), the arms swinging
  against the legs or the hands busy (:data:`WALKING_HANDS`; sometimes both, each its own),
  sometimes the head turned round to a companion walking beside;
- **reaching** up to a shelf with one hand or both (sometimes on tiptoe), ahead to a counter or
  out to the side (a door handle), **bending** to pick something up or look into a low drawer
  (the legs straight, or the knees bent with the back flatter; the chest sometimes turned to
  something beside the feet), **crouching** (a deep squat, or tying a shoe; the hands low, on
  the knees or ahead), **kneeling** on one knee (a hand on the knee, both hands low, or upright
  with the hands busy ahead; never a child: :func:`suits`), **waving**, **stretching** (arms up,
  hands behind the head, a side stretch, the back arched, a lunge): each that activity's one
  striking element;
- **floor_sitting** (:data:`FLOOR_SITS`): on the floor with the knees up, the legs out or one
  knee up, the legs settled until the soles rest on the floor (:func:`settle_on_floor`).

Everything is clipped to :data:`~datagen.people.poses.JOINT_LIMITS`. Balance is a property of the
posed body, not of the angles, so it is tested after posing (:func:`holds_up`): the centre of
mass over the support polygon of the feet, both feet on the floor (:func:`balanced`; a walker:
:func:`balanced_in_stride`), or for a floor sitter over the buttocks' contact, the buttocks the
lowest point (:func:`seated_on_floor`); a caller redraws a pose that does not hold up
(:mod:`datagen.people.motions`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial import ConvexHull, Delaunay, QhullError

from datagen.people import skeleton as sk
from datagen.people.phenotypes import age_years
from datagen.people.pose_kernels import volume_moments
from datagen.people.poses import (
    arm_gesture,
    clip_angles,
    empty_angles,
    pick,
    to_axis_angle,
)
from datagen.people.retarget import Motion, upright_root
from datagen.people.rotations import composed_rotvec, euler_rotvec, rotvec_euler

# What a person does, relative weights; every activity but standing is its pose's one striking
# element. Crouching and kneeling topple more often, so their share among balanced poses is
# lower still (bench/pose_diversity.py prints it): a minority, as in real rooms.
ACTIVITIES = {"standing": 3.0, "walking": 1.6, "reaching": 1.2, "bending": 1.4,
              "crouching": 0.55, "kneeling": 0.3, "waving": 0.35, "stretching": 0.3,
              "floor_sitting": 0.7}
# How a standing person's legs carry the weight (both feet on the floor).
STANCES = {"relaxed": 2.6, "neutral": 0.8, "weight_shift": 2.2, "foot_forward": 1.3,
           "back_step": 0.8, "wide": 0.7, "crossed": 0.45, "side_step": 0.6, "knee_in": 0.45,
           "toe_point": 0.4, "soft_knees": 0.5, "turned_out": 0.5, "hip_out": 0.9}
# Stances with a free leg (the one not carrying most of the weight) that may rest with its knee
# bent forward and its heel up, the toes on the floor (:func:`_heel_up`), this often.
FREE_LEG_STANCES = ("relaxed", "neutral", "weight_shift", "foot_forward", "side_step", "hip_out")
HEEL_UP_PROB = 0.3
MAX_STAND_HIP_DEG = 44.0  # a standing thigh forward at most this (more reads as a raised knee)
# Calm gestures of one arm (:data:`~datagen.people.poses.ARM_GESTURES`) for someone standing.
STANDING_ARMS = {"down": 1.6, "pocket": 1.0, "hip": 0.9, "behind": 0.5, "cup": 0.9, "talk": 1.4,
                 "phone": 0.35, "face": 0.45, "clasp": 0.3, "open": 0.6, "chest": 0.25,
                 "belly": 0.35, "high": 0.35, "gesture": 1.5}
# Two-arm holds of a standing person (both arms at once), or "own": a gesture per arm. The
# gestures per hold: the same for both arms, or (one arm, the other).
ARM_PAIRS = {"own": 6.0, "crossed": 1.0, "pockets": 0.6, "hips": 0.3, "behind": 0.5,
             "clasped": 0.5, "texting": 0.7, "talking": 0.6, "thinking": 0.5,
             "explaining": 0.6, "box": 0.5, "book": 0.45, "photo": 0.4}
_PAIR_GESTURE = {"crossed": "folded", "pockets": "pocket", "hips": "hip", "behind": "behind",
                 "clasped": "clasp", "texting": "cup", "talking": "talk",
                 "thinking": ("face", "belly"), "explaining": ("open", "high"), "box": "carry",
                 "book": "book", "photo": "photo"}
# Where someone holding a thing looks (head tilt, degrees, forward > 0): down at a phone held low
# or a book, at a phone held out, over a carried box.
_HOLD_TILT = {"texting": (20.0, 35.0), "book": (20.0, 38.0), "photo": (-5.0, 12.0),
              "box": (-8.0, 12.0)}
# A standing pose's one striking element, if any: a deep twist, the head turned over the
# shoulder, a pointing or raised hand, a hand behind the head, looking up (at a shelf, a
# picture), leaning in (to a table, to listen).
ACCENTS = {"none": 3.6, "twist": 0.7, "head": 0.9, "point": 0.5, "raised": 0.25,
           "hand_on_head": 0.25, "look_up": 0.3, "lean_in": 0.5}
# Accents that take one arm (the gesture they give it): never while both hands hold something
# (:data:`BOTH_HANDS_HOLDS`), nor a head turned away or looking up.
ARM_ACCENTS = {"point": "pointing", "raised": "raised", "hand_on_head": "head"}
BOTH_HANDS_HOLDS = ("texting", "box", "book", "photo")
# Gestures that lift a hand above the shoulder (never with a bend).
RAISED_GESTURES = ("raised", "overhead", "wave", "head", "reach_high")
# How someone stretches after sitting long (:func:`_stretching`).
STRETCHES = {"arms_up": 1.0, "hands_behind_head": 1.0, "side_stretch": 0.6, "back_arch": 0.6,
             "lunge": 0.6}
# How someone sits on the floor: knees drawn up (feet flat), legs stretched out, one knee up and
# the other leg flat. (Legs crossed or folded to one side need more turn of the thigh about its
# own axis than JOINT_LIMITS allow.)
FLOOR_SITS = {"knees_up": 1.0, "legs_out": 0.8, "one_knee_up": 0.8}
# Where someone reaches: up to a shelf with one hand or both, ahead to a counter, out to the
# side (a door handle, a switch). (Down to the floor is bending.)
REACHES = {"reach_high": 1.0, "both_high": 0.4, "reach_ahead": 0.8, "reach_side": 0.6}
# How someone bends: to pick something up with one or both hands, a hand on a knee, or over a
# table or a counter (hips folded 15-45 degrees, the hands on the top ahead). "table" is drawn
# with weight 0: placement does not yet put the person at a table, and over free floor the pose
# reads as bending over nothing.
BENDS = {"one": 1.5, "both": 1.0, "knee": 0.8, "table": 0.0}
BENT_KNEE_BEND_PROB = 0.35  # bending to the floor with the knees bent, the back flatter
BEND_ASIDE_PROB = 0.35  # picking up something beside the feet: the chest turned to it
# How someone is down low: a squat (half to full depth), staggered (one foot ahead flat, the back
# heel up and that knee lower), or tying a shoe.
CROUCHES = {"squat": 1.6, "staggered": 1.0, "shoe": 0.6}
# What a kneeler's hands do: one on the front knee, both low (a shoe, something on the floor),
# or ahead at the chest with the torso upright (talking to a child, at a low shelf), each of
# those arms its own (KNEEL_FRONT_ARMS).
KNEELS = {"knee": 1.0, "low": 0.7, "front": 0.7}
KNEEL_FRONT_ARMS = {"forward": 1.0, "talk": 1.0, "cup": 0.6, "knee": 0.6, "gesture": 0.8}
# A squatter's arms, each its own: a hand at the floor, on a knee, in the lap, round the knees,
# or ahead at what is in front of the feet (a low drawer, a child, a box on the floor).
CROUCH_ARMS = {"reach_low": 2.0, "knee": 1.0, "lap": 0.6, "hug": 0.4, "forward": 0.8}
NOISE_DEG = 8.0  # Gaussian variation per arm joint and axis on top of the choices
AXIAL_NOISE_DEG = 6.0  # the same for the spine, neck and head (their totals are capped)
LEG_NOISE_DEG = 4.0  # the same for the hips and the knees' flexion
LEG_JOINTS = ("hip", "knee", "ankle", "foot")
MAX_BACK_BEND_DEG = 12.0  # the torso's backward bend in total (spine joints)
CHILD_YEARS = 18.0  # below this age a body is a child's (:func:`suits`)

# Anny's COCO-23 keypoints: the six foot points follow the COCO-17.
LEFT_FOOT = (17, 19, 21)  # big toe, small toe, heel
RIGHT_FOOT = (18, 20, 22)
FEET_ON_FLOOR_M = 0.03  # both feet's lowest keypoints within this of the floor
BALANCE_MARGIN_M = 0.01  # the centre of mass may lie this far outside the support polygon
# How far ahead of the support polygon's centre a standing body's centre of mass rests (the
# weight back on the heels < 0 or forward on the balls of the feet > 0): drawn per pose.
WEIGHT_AHEAD_M = (-0.03, 0.045)
STRIDE_MARGIN_M = 0.05  # the same for a walker (:func:`balanced_in_stride`)
SWING_FOOT_M = 0.25  # a walker's lifted foot at most this high (its lowest keypoint)
# A floor sitter's buttocks (the body below the hip joints and within SEAT_RADIUS_M of their midpoint)
# at most FLOOR_SEAT_M above the lowest point: they carry the weight, not a foot or a hand
# (:func:`seated_on_floor`); the soles (within FOOT_RADIUS_M of the ankles) rest as low.
SEAT_RADIUS_M = 0.2
FLOOR_SEAT_M = 0.02
FOOT_RADIUS_M = 0.16
FLOOR_CONTACT_M = 0.03  # vertices this close to the lowest one touch the floor


def _sides(rng: np.random.Generator) -> tuple[str, str]:
    """(lead, other): a random leg or arm first."""
    return ("left", "right") if rng.random() < 0.5 else ("right", "left")


def _stance(a: dict[str, np.ndarray], stance: str, rng: np.random.Generator,
            ) -> tuple[float, str]:
    """A standing person's legs (left-side angles for either leg; the caller mirrors the right
    side). Returns the side bend (degrees, > 0 to the right) that goes with it (a weight shift
    drops the free hip and the shoulders tilt back over the standing leg) and the free leg's
    side (the leg carrying less of the weight; either for an even stance)."""
    u = rng.uniform
    lead, other = _sides(rng)
    sway = 0.0
    if stance == "relaxed":  # each foot anywhere within a comfortable reach of the other
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-18, 12), u(-10, 15), u(-2, 12)])
            a[f"{side}_knee"] = np.array([u(0, 14), 0.0, 0.0])
    elif stance == "neutral":
        width = u(0, 8)
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-5, 3), u(-8, 8), width + u(-2, 2)])
            a[f"{side}_knee"] = np.array([u(0, 8), 0.0, 0.0])
    elif stance == "weight_shift":  # the weight on the lead leg, the pelvis over it
        a[f"{lead}_hip"] = np.array([u(-4, 3), u(-8, 8), -u(0, 4)])
        a[f"{other}_hip"] = np.array([-u(4, 18), u(-15, 25), u(3, 12)])
        a[f"{other}_knee"] = np.array([u(5, 20), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(0, 8), 0.0, 0.0])
        sway = u(3, 9) * (-1.0 if lead == "left" else 1.0)
    elif stance == "foot_forward":  # one foot ahead, often turned out, the other leg behind
        # Both legs slope (the pelvis between the feet), so neither knee bends much to level
        # the feet: a back leg straight under the pelvis would fold into a half squat.
        ahead = u(6, 28)
        a[f"{lead}_hip"] = np.array([-ahead, u(0, 28), u(0, 12)])
        a[f"{lead}_knee"] = np.array([u(0, 8), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([-u(0, 8), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([ahead * u(0.4, 0.8), u(-8, 14), u(0, 7)])
        a[f"{other}_knee"] = np.array([u(0, 8), 0.0, 0.0])
    elif stance == "back_step":  # one foot behind on its ball
        a[f"{lead}_hip"] = np.array([u(8, 24), u(-10, 14), u(0, 9)])
        a[f"{lead}_knee"] = np.array([u(10, 32), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([u(15, 32), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(-8, 2), u(-8, 10), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(0, 12), 0.0, 0.0])
    elif stance == "wide":  # feet well apart, weight even
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-6, 2), u(-5, 18), u(8, 16)])
            a[f"{side}_knee"] = np.array([u(0, 8), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([0.0, 0.0, -u(6, 12)])
    elif stance == "crossed":  # the free foot crossed over in front, on its toes
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(0, 5)])
        a[f"{other}_hip"] = np.array([-u(3, 12), u(-15, 5), -u(8, 14)])
        a[f"{other}_knee"] = np.array([u(8, 22), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(10, 25), 0.0, 0.0])
    elif stance == "side_step":  # one foot stepped out to the side
        a[f"{lead}_hip"] = np.array([u(-8, 4), u(-5, 15), u(12, 22)])
        a[f"{lead}_knee"] = np.array([u(0, 6), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([0.0, 0.0, -u(6, 12)])
        a[f"{other}_hip"] = np.array([u(-6, 4), u(-8, 8), u(0, 6)])
        a[f"{other}_knee"] = np.array([u(0, 10), 0.0, 0.0])
        sway = u(0, 5) * (1.0 if lead == "left" else -1.0)
    elif stance == "knee_in":  # the weight on one leg, the other knee bent forward and in
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(2, 8)])
        a[f"{other}_hip"] = np.array([-u(10, 25), u(-20, 0), -u(0, 8)])
        a[f"{other}_knee"] = np.array([u(20, 40), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(15, 30), 0.0, 0.0])
    elif stance == "toe_point":  # the free leg's toes touching the floor ahead or aside
        a[f"{lead}_hip"] = np.array([u(-4, 4), u(-8, 8), u(0, 6)])
        a[f"{other}_hip"] = np.array([-u(8, 22), u(-5, 22), u(2, 15)])
        a[f"{other}_knee"] = np.array([u(0, 10), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(20, 35), 0.0, 0.0])
    elif stance == "soft_knees":  # both knees soft, the hips back a little (at a counter)
        for side in ("left", "right"):
            knee = u(12, 28)
            a[f"{side}_hip"] = np.array([-knee * u(0.5, 0.8), u(-8, 12), u(2, 10)])
            a[f"{side}_knee"] = np.array([knee, 0.0, 0.0])
    elif stance == "turned_out":  # heels close, both feet turned out (a resting stance)
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([u(-6, 3), u(18, 35), u(0, 6)])
            a[f"{side}_knee"] = np.array([u(0, 8), 0.0, 0.0])
    elif stance == "hip_out":  # the pelvis pushed out over the standing leg, the other loose
        a[f"{lead}_hip"] = np.array([u(-4, 2), u(-8, 10), -u(5, 10)])
        a[f"{other}_hip"] = np.array([-u(0, 12), u(-10, 25), u(8, 18)])
        a[f"{other}_knee"] = np.array([u(8, 25), 0.0, 0.0])
        sway = u(4, 10) * (-1.0 if lead == "left" else 1.0)
    else:
        raise ValueError(f"unknown stance {stance!r} (known: {', '.join(STANCES)})")
    # Where the feet stand within the stance's shape: one a little ahead and the other behind
    # (the legs slope either way, the pelvis stays between the feet), closer in or further out,
    # each turned in or out; and the pelvis turned over the planted feet (to someone or
    # something aside: both thighs turn the same way, so their left-side angles oppose).
    step, pelvis = u(-14, 14), u(-18, 18)
    for side, way in (("left", 1.0), ("right", -1.0)):
        a[f"{side}_hip"] = a[f"{side}_hip"] + np.array([way * step + u(-4, 4),
                                                        u(-8, 18) + way * pelvis, u(-2, 6)])
        a[f"{side}_hip"][0] = max(a[f"{side}_hip"][0], -MAX_STAND_HIP_DEG)
        a[f"{side}_knee"] = a[f"{side}_knee"] + np.array([u(0, 8), 0.0, 0.0])
    return sway, other


def _heel_up(a: dict[str, np.ndarray], side: str, rng: np.random.Generator) -> None:
    """The free leg resting: its knee bent forward, its heel up and the toes on the floor (the
    feet are levelled after posing: :func:`level_feet`)."""
    u = rng.uniform
    knee = u(15, 32)  # the thigh forward about as much: the shin about upright, on the ball
    a[f"{side}_hip"] = a[f"{side}_hip"] + np.array([-knee * u(0.75, 0.95), 0.0, 0.0])
    # A foot already placed ahead keeps the thigh below a raised knee's (MAX_STAND_HIP_DEG).
    a[f"{side}_hip"][0] = max(a[f"{side}_hip"][0], -MAX_STAND_HIP_DEG)
    a[f"{side}_knee"] = a[f"{side}_knee"] + np.array([knee, 0.0, 0.0])
    a[f"{side}_ankle"] = np.array([u(4, 14), 0.0, 0.0])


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


# What a walker's hands do: swing, or one or both busy.
WALKING_HANDS = {"none": 2.0, "phone": 0.6, "cup": 0.5, "pocket": 0.6, "texting": 0.5,
                 "talk": 0.5, "pockets": 0.3, "behind": 0.2, "face": 0.2, "box": 0.35}
# Both hands of a walker busy at once, each its own (a cup in one, the other in a pocket; a hand
# talking, the other holding a phone at the ear): this often when one is. A hand holding a thing
# (a phone, a cup) goes with a hand in a pocket only: the held thing's hand is told by the more
# bent elbow (datagen/people/props.py).
ONE_HAND_WALKING = ("phone", "cup", "pocket", "talk", "face")
HOLDING_WALKING = ("phone", "cup")
AT_THE_HEAD = ("phone", "face")  # never both hands (a walker holding the head reads as in pain)
SECOND_HAND_PROB = 0.35
# A walker talking to someone walking beside them: the head turned well round to them and the
# chest a little (the rest look ahead, or glance aside), this often.
WALK_TALK_PROB = 0.25


def _walk(a: dict[str, np.ndarray], rng: np.random.Generator,
          ) -> tuple[str, float, str, str]:
    """A moment of a walking cycle at a random phase (most of a cycle one foot is off the
    floor); the arms swing against the legs, or the hands are busy (:data:`WALKING_HANDS`; a
    busy hand's other one busy too with :data:`SECOND_HAND_PROB`). A walker turning
    mid-stride turns the swinging foot the way it goes. Returns what the hands do, the turn
    (degrees, > 0 to the left, 0 when walking straight on) and the left and right arm's gesture
    ("swing" for a swinging arm)."""
    u = rng.uniform
    phase = u(0, 1)
    # The thighs' swing either way of their mean: a slow walk to a brisk one (under ~14 degrees
    # the feet stay closer than a slow walk's step, ~0.3 of the stature, and the walker reads as
    # someone standing).
    stride = u(14, 32)
    swing_knee = u(30, 65)
    turn = _sign(rng) * u(10, 35) if rng.random() < 0.4 else 0.0
    for side, offset in (("left", 0.0), ("right", 0.5)):
        a[f"{side}_hip"] = np.array([0.0, u(-6, 10), u(-1, 7)])
        _gait_leg(a, side, (phase + offset) % 1.0, stride, swing_knee)
    if turn:  # the leg that swings (bent knee) turns out to where the walker goes
        side = "left" if a["left_knee"][0] > a["right_knee"][0] else "right"
        a[f"{side}_hip"] = a[f"{side}_hip"] + np.array([0.0, turn if side == "left" else -turn,
                                                        0.0])
    swing = stride * u(0.2, 1.4)  # arms hardly swinging to swinging well past the legs
    for side, offset in (("left", 0.0), ("right", 0.5)):
        # An arm swings back while its own leg is ahead (shoulder y > 0: back); each arm a
        # little its own (one swings more, one elbow more bent).
        back = np.cos(2 * np.pi * (phase + offset))
        a[f"{side}_shoulder"] = np.array([u(-8, 8), swing * back * u(0.7, 1.3), -u(74, 86)])
        a[f"{side}_elbow"] = np.array([0.0, -u(5, 35) - 20.0 * max(-back, 0.0), 0.0])
        a[f"{side}_wrist"] = np.array([u(-10, 10), u(-10, 10), u(-15, 15)])
    a["spine2"] = np.array([0.0, 5.0 * np.cos(2 * np.pi * phase), 0.0])
    busy = pick(rng, WALKING_HANDS)
    arms = {"left": "swing", "right": "swing"}
    if busy in ("texting", "pockets", "behind", "box"):
        for side in arms:
            arms[side] = {"texting": "cup", "pockets": "pocket", "box": "carry"}.get(busy, busy)
    elif busy != "none":
        side, other = _sides(rng)
        arms[side] = busy
        if rng.random() < SECOND_HAND_PROB:
            arms[other] = "pocket" if busy in HOLDING_WALKING else pick(rng, {
                g: WALKING_HANDS[g] for g in ONE_HAND_WALKING
                if g != busy and not (busy in AT_THE_HEAD and g in AT_THE_HEAD)})
    for side, gesture in arms.items():
        if gesture != "swing":
            arm_gesture(a, side, gesture, rng)
    return busy, turn, arms["left"], arms["right"]


def _arms(a: dict[str, np.ndarray], rng: np.random.Generator) -> tuple[str, str, str]:
    """A standing person's arms: a two-arm hold of :data:`ARM_PAIRS` or a gesture per arm of
    :data:`STANDING_ARMS`. Returns (the hold or "own", left gesture, right gesture)."""
    hold = pick(rng, ARM_PAIRS)
    if hold == "own":
        gestures = [pick(rng, STANDING_ARMS), pick(rng, STANDING_ARMS)]
    else:
        both = _PAIR_GESTURE[hold]
        gestures = list(both) if isinstance(both, tuple) else [both, both]
        if rng.random() < 0.5:
            gestures.reverse()
    for side, gesture in zip(("left", "right"), gestures, strict=True):
        arm_gesture(a, side, gesture, rng)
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
    roll = u(-12, 12)  # the head tipped to one side (listening, reading something aslant)
    a["neck"] = a["neck"] + np.array([tilt * 0.6, turn * 0.55, roll * 0.5 + u(-3, 3)])
    a["head"] = a["head"] + np.array([tilt * 0.4, turn * 0.45, roll * 0.5 + u(-4, 4)])


def _posture(a: dict[str, np.ndarray], rng: np.random.Generator) -> None:
    """How a person carries the head and shoulders whatever they do: the head pushed forward or
    held back (the neck bends, the head bends back to keep the gaze), the shoulders shrugged or
    dropped and rounded forward or pulled back, each side a little its own."""
    u = rng.uniform
    forward = u(-8, 22)
    a["neck"] = a["neck"] + np.array([forward, 0.0, 0.0])
    a["head"] = a["head"] + np.array([-0.8 * forward, 0.0, 0.0])
    shrug, rounded = u(-6, 14), u(-12, 8)
    for side in ("left", "right"):
        a[f"{side}_collar"] = a[f"{side}_collar"] + np.array([0.0, rounded + u(-4, 4),
                                                              shrug + u(-4, 4)])


def _sign(rng: np.random.Generator) -> float:
    return 1.0 if rng.random() < 0.5 else -1.0


def _standing(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    u = rng.uniform
    stance = pick(rng, STANCES)
    sway, free = _stance(a, stance, rng)
    heel = stance in FREE_LEG_STANCES and rng.random() < HEEL_UP_PROB
    if heel:
        _heel_up(a, free, rng)
    hold, left, right = _arms(a, rng)
    accent = pick(rng, ACCENTS)
    if hold in BOTH_HANDS_HOLDS and (accent in ARM_ACCENTS or accent in ("head", "look_up")):
        accent = "none"  # both hands hold the thing, the eyes on it
    twist = _sign(rng) * u(32, 45) if accent == "twist" else u(-26, 26)
    # The head turns with the chest a little, then on its own.
    turn = _sign(rng) * u(50, 75) if accent == "head" else float(
        np.clip(0.3 * twist + u(-40, 40), -45.0, 45.0))
    if hold in _HOLD_TILT:  # a phone held low or a book is looked at
        tilt = u(*_HOLD_TILT[hold])
    elif accent == "look_up":
        tilt = -u(25, 40)
    else:  # from looking up at a face or a shelf to down at the floor ahead
        tilt = u(-22, 34)
    if accent in ARM_ACCENTS:
        side = "left" if rng.random() < 0.5 else "right"
        gesture = ARM_ACCENTS[accent]
        arm_gesture(a, side, gesture, rng)
        left, right = (gesture, right) if side == "left" else (left, gesture)
    flex = u(22, 35) if accent == "lean_in" else u(-8, 26)
    _spine(a, flex, twist, sway + u(-12, 12))
    _head(a, tilt - (0.5 * flex if accent == "lean_in" else 0.0), turn, rng)
    return {"stance": stance, "arms": hold, "left_arm": left, "right_arm": right,
            "accent": accent, "free_foot": "heel_up" if heel else "flat"}


def _reaching(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """Reaching (:data:`REACHES`): one hand or both up to a shelf (sometimes on tiptoe), one
    ahead to a counter or out to the side (a door handle, a switch: the chest turned to it);
    the other hand calm or steadying the body."""
    u = rng.uniform
    sway, _ = _stance(a, pick(rng, {"neutral": 1.0, "foot_forward": 1.0, "weight_shift": 0.6,
                                    "side_step": 0.4}), rng)
    side, other = _sides(rng)
    kind = pick(rng, REACHES)
    twist = u(-15, 15)
    if kind in ("reach_high", "both_high"):
        arm_gesture(a, side, "reach_high", rng)
        if kind == "both_high":  # both hands up: a box onto a shelf, a cupboard's door
            arm_gesture(a, other, "reach_high", rng)
            twist = u(-8, 8)
        if rng.random() < 0.4:  # on the balls of both feet
            for leg in ("left", "right"):
                a[f"{leg}_ankle"] = a[f"{leg}_ankle"] + np.array([u(15, 30), 0.0, 0.0])
        _head(a, -u(10, 30), u(-15, 15), rng)
    elif kind == "reach_ahead":
        arm_gesture(a, side, "forward", rng)
        _head(a, u(0, 20), u(-20, 20), rng)
    else:  # the chest turns towards the reaching hand (twist > 0 turns to the left)
        arm_gesture(a, side, "aside", rng)
        twist = u(10, 25) * (1.0 if side == "left" else -1.0)
        _head(a, u(-5, 15), twist * u(0.8, 1.5), rng)
    steady = {"down": 2.0, "hip": 0.5, "cup": 0.5, "pocket": 0.4}
    if kind in ("reach_high", "reach_ahead"):  # steadying the body on the counter or shelf
        steady["forward"] = 0.7
    if kind != "both_high":
        arm_gesture(a, other, pick(rng, steady), rng)
    flex = {"reach_high": u(-4, 10), "both_high": u(-6, 6)}.get(kind, u(0, 22))
    _spine(a, flex, twist, sway + u(-10, 10))
    return {"stance": kind, "left_arm": "", "right_arm": "", "accent": "reach"}


def _bending(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """Bent at the hips (:data:`BENDS`) to pick something up or look into a low drawer (one or
    both hands low or one on a knee), or over a table or a counter (the hands on its top):
    the knees a little bent, the feet apart or one ahead."""
    u = rng.uniform
    lead, other = _sides(rng)
    hands = pick(rng, BENDS)
    # How far the hips fold: over a table or a counter less than down to the floor; someone
    # lifting with the knees bent folds the hips further and keeps the back flatter.
    depth = u(15, 45) if hands == "table" else u(30, 55)
    knees = u(0, 10)
    lift = hands != "table" and rng.random() < BENT_KNEE_BEND_PROB
    if lift:
        knees = u(25, 55)
        depth += knees * u(0.4, 0.7)
    width = u(0, 14)
    ahead = u(0, 18) if rng.random() < 0.4 else 0.0
    for side in ("left", "right"):
        a[f"{side}_hip"] = np.array([-depth - (ahead if side == lead else 0.0), u(-8, 14),
                                     width + u(-2, 2)])
        a[f"{side}_knee"] = np.array([knees, 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([u(0, 8), 0.0, 0.0])
    if hands == "table":  # both hands on the top ahead, or one (the other arm on it too, or not)
        _spine(a, u(5, 30), u(-20, 20), u(-8, 8))
        _head(a, u(-10, 20), u(-30, 30), rng)
        for side in (lead, other):
            gesture = "forward" if side == lead or rng.random() < 0.6 else pick(
                rng, {"down": 1.0, "hip": 0.5, "cup": 0.5})
            arm_gesture(a, side, gesture, rng)
            if gesture == "forward":  # down on the top ahead, the arm about straight
                a[f"{side}_shoulder"] = np.array([u(-15, 15), -u(55, 85), -u(50, 72)])
                a[f"{side}_elbow"] = np.array([0.0, -u(0, 35), 0.0])
        return {"stance": "bend_over", "left_arm": "", "right_arm": "", "accent": hands}
    # What is picked up lies ahead or beside the feet: the chest turns to it, the head with it.
    twist = _sign(rng) * u(18, 32) if rng.random() < BEND_ASIDE_PROB else u(-15, 15)
    _spine(a, u(10, 30) if lift else u(25, 45), twist, u(-8, 8))
    _head(a, -u(5, 20), 0.5 * twist + u(-20, 20), rng)  # looking at what the hands do
    arm_gesture(a, lead, "reach_low", rng)
    arm_gesture(a, other, {"one": "down", "both": "reach_low", "knee": "knee"}[hands], rng)
    return {"stance": "lift" if lift else "bend", "left_arm": "", "right_arm": "",
            "accent": hands}


def _both_hands_low(a: dict[str, np.ndarray], rng: np.random.Generator) -> None:
    """Both hands down at something low (a shoe, a thing on the floor)."""
    for side in ("left", "right"):
        arm_gesture(a, side, "reach_low", rng)


def _crouching(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """Down low (:data:`CROUCHES`): a squat from half to full depth, the knees together or
    apart, heels down or on the balls of the feet; staggered (one foot flat ahead, the back
    heel up and that knee lower); or tying a shoe (one foot ahead, both hands at it). A
    squatter's hands are low, on the knees, in the lap or round the knees, each its own."""
    u = rng.uniform
    lead, other = _sides(rng)
    kind = pick(rng, CROUCHES)
    depth = u(0, 1)  # half (0) to full (1) squat
    spread = u(0, 38)  # the knees together or well apart
    heels_up = rng.random() < 0.4  # on the balls of the feet, or heels down
    for side in ("left", "right"):
        ahead = 0.0
        if side == lead:
            ahead = u(15, 30) if kind == "shoe" else u(0, 20)
        a[f"{side}_hip"] = np.array([-(70 + 40 * depth) - ahead, u(-15, 15),
                                     spread + u(-6, 6)])
        a[f"{side}_knee"] = np.array([85 + 50 * depth + u(-8, 8), 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([u(10, 30) if heels_up else -u(10, 25), 0.0, 0.0])
    if kind == "staggered":
        # The lead foot flat ahead, the back one a half step behind on its ball, that knee
        # about as high as the front one (a back knee near the floor reads as half-kneeling).
        a[f"{lead}_hip"] = np.array([-u(85, 110), u(-10, 15), u(5, 25)])
        a[f"{lead}_knee"] = np.array([u(85, 115), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([-u(5, 22), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([-u(80, 100), u(-10, 15), u(5, 20)])
        a[f"{other}_knee"] = np.array([u(100, 125), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(20, 35), 0.0, 0.0])
    flex = {"shoe": u(20, 38), "staggered": u(15, 35)}.get(kind, u(5, 40) - 10 * depth)
    _spine(a, flex, u(-18, 18), u(-10, 10))
    _head(a, -u(0, 15) if kind == "shoe" else u(-30, 10), u(-40, 40), rng)
    if kind == "shoe":
        _both_hands_low(a, rng)
    else:
        for side in ("left", "right"):
            arm_gesture(a, side, pick(rng, CROUCH_ARMS), rng)
    return {"stance": kind, "left_arm": "", "right_arm": "",
            "accent": "shoe" if kind == "shoe" else "crouch"}


def _kneeling(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """On one knee (:data:`KNEELS`): the front foot flat, the back leg's toes tucked; a hand on
    the front knee, both hands low (at the front shoe, at something on the floor), or the torso
    upright with the hands busy ahead at the chest (a child, a low shelf)."""
    u = rng.uniform
    lead, other = _sides(rng)
    a[f"{lead}_hip"] = np.array([-u(80, 96), u(-10, 12), u(2, 14)])
    a[f"{lead}_knee"] = np.array([u(85, 100), 0.0, 0.0])
    a[f"{lead}_ankle"] = np.array([u(-5, 5), 0.0, 0.0])
    a[f"{other}_hip"] = np.array([u(0, 10), u(-8, 10), u(2, 10)])
    a[f"{other}_knee"] = np.array([u(95, 108), 0.0, 0.0])
    a[f"{other}_ankle"] = np.array([-u(15, 22), 0.0, 0.0])
    hands = pick(rng, KNEELS)
    flex = {"low": u(20, 35), "knee": u(5, 25), "front": u(-5, 10)}[hands]
    _spine(a, flex, u(-25, 25) if hands == "front" else u(-12, 12), u(-6, 6))
    _head(a, {"low": -u(0, 15), "knee": -u(0, 20), "front": u(-20, 15)}[hands], u(-30, 30), rng)
    if hands == "low":
        _both_hands_low(a, rng)
    elif hands == "knee":
        arm_gesture(a, lead, "knee", rng)  # a hand on the front knee
        arm_gesture(a, other, pick(rng, {"reach_low": 1.0, "down": 1.0, "knee": 0.4}), rng)
    else:
        for side in (lead, other):
            arm_gesture(a, side, pick(rng, KNEEL_FRONT_ARMS), rng)
    return {"stance": "kneel", "left_arm": "", "right_arm": "",
            "accent": {"low": "low", "knee": "kneel", "front": "front"}[hands]}


def _waving(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    u = rng.uniform
    sway, _ = _stance(a, pick(rng, {"neutral": 1.0, "weight_shift": 1.0, "foot_forward": 0.6,
                                    "relaxed": 0.6}), rng)
    side, other = _sides(rng)
    arm_gesture(a, side, "wave", rng)
    arm_gesture(a, other, pick(rng, {"down": 2.0, "cup": 0.6, "pocket": 0.6, "hip": 0.4}), rng)
    _spine(a, u(-5, 8), u(-15, 15), sway + u(-6, 6))
    _head(a, u(-10, 10), u(-25, 25), rng)
    return {"stance": "wave", "left_arm": "", "right_arm": "", "accent": "wave"}


def _stretching(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """A stretch after sitting long (:data:`STRETCHES`): both arms up overhead, both hands
    behind the head with the elbows out, one arm over the head with the body bending away from
    it, both hands on the small of the back with the chest and head back, or a lunge (the front
    knee bent over the foot, the back leg straight behind on its toes, the hands on the front
    knee or the hips)."""
    u = rng.uniform
    kind = pick(rng, STRETCHES)
    side, other = _sides(rng)
    if kind == "lunge":
        # The back thigh behind the pelvis and the front one ahead: the feet are levelled after
        # posing by the back knee (:func:`level_feet`), which bends it a little more.
        a[f"{side}_hip"] = np.array([-u(45, 65), u(-5, 15), u(2, 10)])
        a[f"{side}_knee"] = np.array([u(50, 75), 0.0, 0.0])
        a[f"{side}_ankle"] = np.array([-u(5, 15), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([u(15, 28), u(-5, 10), u(2, 8)])
        a[f"{other}_knee"] = np.array([u(0, 15), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(25, 40), 0.0, 0.0])
        hands = pick(rng, {"knee": 1.0, "hip": 1.0})
        for arm in ("left", "right"):
            arm_gesture(a, arm, hands, rng)
        _spine(a, u(-5, 12), u(-10, 10), u(-5, 5))
        _head(a, u(-10, 15), u(-20, 20), rng)
        return {"stance": kind, "left_arm": "", "right_arm": "", "accent": "stretch"}
    sway, _ = _stance(a, pick(rng, {"neutral": 1.0, "wide": 0.8, "relaxed": 0.6}), rng)
    if kind == "back_arch":  # hands on the small of the back, the chest and head back
        for arm in ("left", "right"):
            arm_gesture(a, arm, "behind", rng)
            # The upper arm swung well back, the elbow bent: the palm on the back, not behind it.
            a[f"{arm}_shoulder"] = np.array([u(-5, 15), u(50, 58), -u(64, 74)])
            a[f"{arm}_elbow"] = np.array([0.0, -u(70, 100), 0.0])
        _spine(a, -u(8, 12), u(-8, 8), sway + u(-5, 5))
        _head(a, -u(15, 30), u(-15, 15), rng)
    elif kind == "arms_up":
        for arm in ("left", "right"):
            arm_gesture(a, arm, "reach_high", rng)
        _spine(a, u(-8, 2), u(-8, 8), sway + u(-5, 5))
        _head(a, -u(5, 20), u(-15, 15), rng)
    elif kind == "hands_behind_head":
        for arm in ("left", "right"):
            arm_gesture(a, arm, "head", rng)
        _spine(a, u(-8, 8), u(-20, 20), sway + u(-8, 8))
        _head(a, -u(0, 15), u(-25, 25), rng)
    else:  # the side bend goes away from the raised arm (z > 0: to the right)
        arm_gesture(a, side, "reach_high", rng)
        arm_gesture(a, other, pick(rng, {"hip": 1.0, "down": 1.0}), rng)
        away = 1.0 if side == "left" else -1.0
        _spine(a, u(-4, 6), u(-8, 8), away * u(12, 22))
        _head(a, u(-5, 10), u(-15, 15), rng)
    return {"stance": kind, "left_arm": "", "right_arm": "", "accent": "stretch"}


def _floor_sitting(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    """Sitting on the floor (:data:`FLOOR_SITS`): the buttocks carry the weight, the legs rest
    on the floor (:func:`settle_on_floor`), the hands on the knees, in the lap or round the knees
    (:func:`seated_on_floor` tests it on the posed body)."""
    u = rng.uniform
    legs = pick(rng, FLOOR_SITS)
    lead, other = _sides(rng)
    lean = u(-2, 15)  # the torso's forward bend over the pelvis
    if legs == "knees_up":  # feet flat on the floor in front, knees up, each its own
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([-u(108, 124), u(-10, 10), u(0, 25)])
            a[f"{side}_knee"] = np.array([u(55, 100), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([-u(5, 20), 0.0, 0.0])
        arms = pick(rng, {"hug": 1.2, "knee": 0.8, "lap": 0.4})
        lean = u(10, 25) if arms == "hug" else u(-2, 12)
    elif legs == "legs_out":  # legs stretched out, the ankles crossed or apart
        for side in ("left", "right"):
            a[f"{side}_hip"] = np.array([-u(80, 92), u(-10, 15), u(0, 18)])
            a[f"{side}_knee"] = np.array([u(0, 30), 0.0, 0.0])
            a[f"{side}_ankle"] = np.array([u(10, 30), 0.0, 0.0])
        arms = pick(rng, {"lap": 1.0, "knee": 0.6})
        lean = u(5, 20)
    else:  # one_knee_up: one foot flat with the knee up, the other leg flat on the floor
        a[f"{lead}_hip"] = np.array([-u(112, 124), u(-10, 10), u(5, 20)])
        a[f"{lead}_knee"] = np.array([u(65, 90), 0.0, 0.0])
        a[f"{lead}_ankle"] = np.array([-u(5, 20), 0.0, 0.0])
        a[f"{other}_hip"] = np.array([-u(80, 92), u(10, 35), u(5, 20)])
        a[f"{other}_knee"] = np.array([u(10, 70), 0.0, 0.0])
        a[f"{other}_ankle"] = np.array([u(10, 30), 0.0, 0.0])
        arms = pick(rng, {"knee": 1.0, "hug": 0.6, "lap": 0.6})
    for side in ("left", "right"):
        gesture = arms
        if arms == "knee" and side != lead and rng.random() < 0.5:
            gesture = "lap"
        arm_gesture(a, side, gesture, rng)
    _spine(a, lean, u(-22, 22), u(-8, 8))
    _head(a, u(-12, 22), u(-45, 45), rng)
    return {"stance": legs, "left_arm": "", "right_arm": "", "accent": "floor"}


def _walking(a: dict[str, np.ndarray], rng: np.random.Generator) -> dict[str, str]:
    u = rng.uniform
    busy, turn, left, right = _walk(a, rng)
    # A turning walker's chest and head lead into the turn; one talking to a companion beside
    # turns the head well round to them (not while looking at a phone held low).
    talking = busy != "texting" and rng.random() < WALK_TALK_PROB
    aside = _sign(rng)
    _spine(a, u(-3, 14), turn * 0.5 + (aside * u(8, 18) if talking else u(-14, 14)), u(-6, 6))
    tilt = u(20, 35) if busy == "texting" else u(-12, 20)
    head_turn = aside * u(45, 70) if talking else float(np.clip(turn * 0.8 + u(-35, 35),
                                                                -45.0, 45.0))
    _head(a, tilt, head_turn, rng)
    return {"stance": "turning" if turn else "stride", "left_arm": left, "right_arm": right,
            "accent": busy, "gaze": "companion" if talking else "ahead"}


_COMPOSE = {"standing": _standing, "walking": _walking, "reaching": _reaching,
            "bending": _bending, "crouching": _crouching, "kneeling": _kneeling,
            "waving": _waving, "stretching": _stretching, "floor_sitting": _floor_sitting}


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
    _posture(a, rng)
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
    # Where over the feet the weight rests (:func:`lean_to_balance` leans the body to it).
    ahead = round(float(rng.uniform(*WEIGHT_AHEAD_M)), 3)
    return Motion(root_orient=upright_root(yaw)[None], body=to_axis_angle(angles)[None],
                  trans=np.zeros((1, 3)), fps=30.0, source="prior",
                  meta={"family": "prior", **choices, "weight_ahead_m": ahead})


def suits(motion: Motion, phenotype: dict[str, float]) -> bool:
    """Whether a prior pose suits a person of ``phenotype`` (Anny values): a child does not
    kneel."""
    young = age_years(float(phenotype.get("age", 0.5))) < CHILD_YEARS
    return not (young and motion.meta.get("activity") == "kneeling")


def centre_of_mass(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(3,) the centroid of the volume a closed triangle mesh encloses (signed tetrahedra
    against the origin); Anny's vertices crowd the face and hands, so their plain mean is not
    the body's mass centre. ``vertices`` (V, 3), ``faces`` (F, 3)."""
    # One compiled pass over the faces, the numbers of the numpy form bit for bit
    # (tests/test_pose_kernels.py).
    total, moment = volume_moments(np.asarray(vertices, np.float64), faces, np.getbufsize())
    if abs(total) < 1e-9:
        return vertices.mean(axis=0)
    return moment / total


def support_polygon(joints: np.ndarray) -> np.ndarray:
    """(K, 2) the floor points carrying the weight: the foot keypoints within a few cm of
    the lowest one. ``joints`` (23, 3)."""
    feet = joints[list(LEFT_FOOT + RIGHT_FOOT)]
    return feet[feet[:, 2] - feet[:, 2].min() < FEET_ON_FLOOR_M + 0.02][:, :2]


def feet_on_floor(joints: np.ndarray) -> bool:
    """Both feet's lowest keypoints within :data:`FEET_ON_FLOOR_M` of each other."""
    left, right = joints[list(LEFT_FOOT)][:, 2].min(), joints[list(RIGHT_FOOT)][:, 2].min()
    return abs(float(left - right)) <= FEET_ON_FLOOR_M


def balanced(joints: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
             com: np.ndarray | None = None) -> bool:
    """Whether a posed body stands: both feet on the floor (:func:`feet_on_floor`) and the
    centre of mass over the support polygon of the feet (:func:`support_polygon`), within
    :data:`BALANCE_MARGIN_M`. ``joints`` (23, 3), ``vertices`` (V, 3), Z up; ``com`` (3,): the
    vertices' :func:`centre_of_mass` when the caller has it."""
    if not feet_on_floor(joints):
        return False
    com = centre_of_mass(vertices, faces) if com is None else com
    return _inside_hull(support_polygon(joints), com[:2], BALANCE_MARGIN_M)


def balanced_in_stride(joints: np.ndarray, vertices: np.ndarray, faces: np.ndarray,
                       com: np.ndarray | None = None) -> bool:
    """Whether a walker's posed body holds up in mid-stride: the centre of mass over the foot (or
    feet) on the floor (:func:`support_polygon`), within :data:`STRIDE_MARGIN_M` (walking is
    falling forward and catching it: the mass centre runs a little ahead of the support), and
    the other foot, when lifted, at most :data:`SWING_FOOT_M` above the floor. Arguments as
    :func:`balanced`."""
    left, right = joints[list(LEFT_FOOT)][:, 2].min(), joints[list(RIGHT_FOOT)][:, 2].min()
    if abs(float(left - right)) > SWING_FOOT_M:
        return False
    com = centre_of_mass(vertices, faces) if com is None else com
    return _inside_hull(support_polygon(joints), com[:2], STRIDE_MARGIN_M)


def _seat_bottom(joints: np.ndarray, vertices: np.ndarray) -> float:
    """Height of the lowest point of the buttocks: the vertices below the hip joints within
    :data:`SEAT_RADIUS_M` of their midpoint. ``joints`` (23, 3), ``vertices`` (V, 3), Z up."""
    hips = joints[[11, 12]].mean(axis=0)
    near = (np.linalg.norm(vertices - hips, axis=1) < SEAT_RADIUS_M) & (vertices[:, 2] < hips[2])
    return float(vertices[near, 2].min()) if near.any() else float(hips[2])


def seated_on_floor(joints: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether a posed body sits on the floor: its buttocks at most :data:`FLOOR_SEAT_M` above
    the lowest point (they carry the weight, not a foot or a hand) and its centre of mass over
    the floor contact (the vertices within :data:`FLOOR_CONTACT_M` of the lowest one), within
    :data:`BALANCE_MARGIN_M`. Arguments as :func:`balanced`."""
    floor = float(vertices[:, 2].min())
    if _seat_bottom(joints, vertices) - floor > FLOOR_SEAT_M:
        return False
    contact = vertices[vertices[:, 2] - floor < FLOOR_CONTACT_M][::7, :2]
    com = centre_of_mass(vertices, faces)
    return _inside_hull(_hull_points(contact), com[:2], BALANCE_MARGIN_M)


def holds_up(motion: Motion, joints: np.ndarray, vertices: np.ndarray,
             faces: np.ndarray, com: np.ndarray | None = None) -> bool:
    """The balance test of ``motion``'s activity: :func:`balanced_in_stride` for a walker,
    :func:`seated_on_floor` for a floor sitter, :func:`balanced` for everyone else; ``com``
    as :func:`balanced` takes it."""
    activity = motion.meta.get("activity")
    if activity == "floor_sitting":
        return seated_on_floor(joints, vertices, faces)
    test = balanced_in_stride if activity == "walking" else balanced
    return test(joints, vertices, faces, com)


def _hull_points(points: np.ndarray) -> np.ndarray:
    """The corners of the convex hull of ``points`` (N, 2) (all of them when degenerate)."""
    if len(points) < 4:
        return points
    try:
        return points[ConvexHull(points).vertices]
    except QhullError:
        return points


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
# A standing person's lower leg is levelled to a knee flexion of at most this in all (degrees):
# the lower leg of a weight shift, hip-out or foot-forward stance is the one carrying the weight,
# and bending it further to bring the free foot down stood over half of the standing draws in a
# half squat (the more bent knee's median 46 degrees, bench/standing_knees.py); a draw that does
# not level within it is redrawn.
STANDING_MAX_KNEE_DEG = 35.0


def _with_body(motion: Motion, body: np.ndarray, root: np.ndarray | None = None,
               **meta: float) -> Motion:
    return Motion(motion.root_orient if root is None else root, body, motion.trans, motion.fps,
                  motion.hands, motion.source, {**motion.meta, **meta})


def _flex(body: np.ndarray, joint: str, degrees_x: float) -> None:
    """Add ``degrees_x`` about a joint's x axis (flexion), in place; ``body`` (1, 21, 3)."""
    k = sk.BODY_JOINTS.index(joint) - 1
    euler = rotvec_euler(body[0, k], "xyz", degrees=True)
    euler[0] += degrees_x
    body[0, k] = euler_rotvec("xyz", euler, degrees=True)


def _foot_gap(joints: np.ndarray) -> float:
    """Height of the left foot's lowest keypoint above the right's."""
    return float(joints[list(LEFT_FOOT)][:, 2].min() - joints[list(RIGHT_FOOT)][:, 2].min())


def level_feet(motion: Motion, pose: Callable[[Motion], tuple[np.ndarray, np.ndarray]],
               iterations: int = 5) -> Motion:
    """Bend the knee of the leg that reaches lower (with the hip flexing half as much, so the
    shin keeps its slope) until both feet reach the floor together, by secant steps on the
    knee angle (a standing person's to :data:`STANDING_MAX_KNEE_DEG` of flexion at most);
    ``pose`` as in :func:`lean_to_balance`."""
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
    limit = MAX_LEVEL_KNEE_DEG
    if motion.meta.get("activity") == "standing":
        knee = float(rotvec_euler(base[0, sk.BODY_JOINTS.index(f"{side}_knee") - 1], "xyz",
                                  degrees=True)[0])
        limit = max(0.0, STANDING_MAX_KNEE_DEG - knee)
    k0, g0, k1 = 0.0, sign * gap, min(10.0, limit)
    best, best_gap = motion, abs(gap)
    for _ in range(iterations):
        cand = bent(k1)
        g1 = sign * _foot_gap(joints_of(cand))
        if abs(g1) < best_gap:
            best, best_gap = cand, abs(g1)
        if abs(g1) <= FOOT_LEVEL_M or g1 == g0:
            break
        k0, g0, k1 = k1, g1, float(np.clip(k1 - g1 * (k1 - k0) / (g1 - g0), 0.0, limit))
    return best


def settle_on_floor(motion: Motion, pose: Callable[[Motion], tuple[np.ndarray, np.ndarray]],
                    iterations: int = 5) -> Motion:
    """A floor sitter's legs resting on the floor: each hip flexes more or less (secant steps,
    the knee as drawn) until the leg's sole (the vertices within :data:`FOOT_RADIUS_M` of the
    ankle) reaches as low as the buttocks (:func:`_seat_bottom`); ``pose`` as in :func:`lean_to_balance`."""
    joints_of = getattr(pose, "joints", None) or (lambda m: pose(m)[0])
    joints, verts = pose(motion)
    seat = _seat_bottom(joints, verts)
    for side, foot, ankle in (("left", list(LEFT_FOOT), 15), ("right", list(RIGHT_FOOT), 16)):
        # The sole's lowest point under the lowest keypoint (the foot turns little with the hip).
        sole = float(joints[foot, 2].min() - verts[np.linalg.norm(
            verts - joints[ankle], axis=1) < FOOT_RADIUS_M, 2].min())
        base = motion.body.copy()
        d0, g0, d1 = 0.0, float(joints_of(motion)[foot, 2].min() - sole - seat), -8.0
        best, best_gap = motion, abs(g0)
        for _ in range(iterations):
            if best_gap <= FOOT_LEVEL_M:
                break
            body = base.copy()
            _flex(body, f"{side}_hip", d1)
            cand = _with_body(motion, body)
            g1 = float(joints_of(cand)[foot, 2].min() - sole - seat)
            if abs(g1) < best_gap:
                best, best_gap = cand, abs(g1)
            if g1 == g0:
                break
            d0, g0, d1 = d1, g1, float(np.clip(d1 - g1 * (d1 - d0) / (g1 - g0), -40.0, 40.0))
        motion = best
    return motion


def lean_to_balance(motion: Motion, pose: Callable[[Motion], tuple[np.ndarray, np.ndarray]],
                    faces: np.ndarray, iterations: int = 2) -> tuple[Motion, bool]:
    """``motion`` (one upright frame) with its feet levelled (:func:`level_feet`) and leaned
    forward or back about the feet until its centre of mass is over the support polygon's
    centre, or the motion's ``weight_ahead_m`` ahead of it (:data:`WEIGHT_AHEAD_M`; not a
    walker's), the ankles flexing by the same angle so the feet stay flat (a squat pushes the hips
    back and the chest forward). ``pose(motion) -> (joints (23, 3), vertices (V, 3))`` poses the
    body in the local frame (facing -Y, Z up). Returns the result and whether it holds up
    (:func:`holds_up`; False too for a pose that does not :func:`suits` the body of ``pose``, when
    that has a ``rest`` body: a kneeling child); the lean is at most :data:`MAX_LEAN_DEG`. A
    floor sitter is not leaned: its legs are settled on the floor (:func:`settle_on_floor`)."""
    rest = getattr(pose, "rest", None)
    if rest is not None and not suits(motion, rest.phenotype):
        return motion, False
    if motion.meta.get("activity") == "floor_sitting":  # the buttocks carry it: nothing to lean
        motion = settle_on_floor(motion, pose)
        joints, verts = pose(motion)
        return motion, seated_on_floor(joints, verts, faces)
    # A walker keeps one foot off the floor in most of the cycle: its feet are not levelled,
    # and it holds up by :func:`balanced_in_stride`.
    walking = motion.meta.get("activity") == "walking"
    level = (lambda m, _pose: m) if walking else level_feet
    ahead = 0.0 if walking else float(motion.meta.get("weight_ahead_m", 0.0))
    total, side_total = 0.0, 0.0
    last = None  # (motion, joints, vertices, centre of mass) as last posed
    for _ in range(iterations):
        motion = level(motion, pose)
        joints, verts = pose(motion)
        com = centre_of_mass(verts, faces)
        last = (motion, joints, verts, com)
        # The person faces -Y: weight ahead is a target further along -Y.
        target = support_polygon(joints).mean(axis=0) - np.array([0.0, ahead])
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
        root = composed_rotvec([alpha, 0.0, 0.0], [0.0, gamma, 0.0], motion.root_orient[0])[None]
        motion = _with_body(motion, body, root, lean_deg=round(float(np.degrees(total)), 2),
                            side_lean_deg=round(float(np.degrees(side_total)), 2))
    motion = level(motion, pose)  # the last lean may have lifted a foot
    if last is not None and last[0] is motion:  # unchanged since it was posed: the same body
        return motion, holds_up(*last[:3], faces, last[3])
    joints, verts = pose(motion)
    return motion, holds_up(motion, joints, verts, faces)
