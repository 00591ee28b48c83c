"""The prior's kinds within an activity put the body where their names say (posed bare body,
the person facing -Y, Z up): a walker talking to a companion turns the head to them and a
walker's two hands can both be busy (the held thing in the hand that holds it); a bend can lift
with the knees; a kneeler can kneel upright with the hands ahead; a reach can go up with both
hands; a stretch can be a lunge or the back arched; a sitter can sprawl with the knees far
apart."""

from __future__ import annotations

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import motions, poses, prior
from datagen.people.poses import angles_motion, clip_angles, family_angles, to_axis_angle
from datagen.people.props import held
from datagen.people.retarget import Motion, upright_root

NOSE, LEFT_EAR, RIGHT_EAR, LEFT_SHOULDER, RIGHT_SHOULDER = 0, 3, 4, 5, 6
LEFT_WRIST, RIGHT_WRIST, LEFT_HIP, RIGHT_HIP = 9, 10, 11, 12
LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE = 13, 14, 15, 16


@pytest.fixture(scope="module")
def poser():
    body = body_model()
    return motions.BodyPoser(body, {k: 0.5 for k in body.phenotype_labels})


def _posed(poser, angles) -> np.ndarray:
    """(23, 3) joints of prior angles, upright (not leaned to balance)."""
    return poser.joints(Motion(upright_root(0.0)[None], to_axis_angle(angles)[None],
                               np.zeros((1, 3)), 30.0, source="test"))


def _draws(activity: str, stance_key: str, kind: str, count: int, seed: int = 0):
    """``count`` (angles, choices) of ``activity`` whose ``choices[stance_key]`` is ``kind``,
    from at most 60 draws per wanted one."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(60 * count):
        angles, choices = prior.sample_prior_angles(rng, activity)
        if choices.get(stance_key) == kind:
            out.append((angles, choices))
            if len(out) == count:
                break
    assert len(out) == count, f"{activity}: too few {kind!r} draws"
    return out


def _yaw(v: np.ndarray) -> float:
    return float(np.degrees(np.arctan2(v[1], v[0])))


def _head_turn(j: np.ndarray) -> float:
    """Degrees the face (ears' midpoint to the nose) is turned from where the chest faces
    (square to the shoulders), about the vertical; ``j`` (23, 3)."""
    face = j[NOSE] - j[[LEFT_EAR, RIGHT_EAR]].mean(axis=0)
    chest = _yaw(j[LEFT_SHOULDER] - j[RIGHT_SHOULDER]) - 90.0  # left is +X facing -Y
    return abs((_yaw(face) - chest + 180.0) % 360.0 - 180.0)


def test_a_walker_talking_to_a_companion_turns_the_head_round_to_them(poser):
    """Some walkers talk to someone beside them: the face turned well round from the chest
    (the median over 40 degrees, each over 25), further than those who look ahead or glance
    aside."""
    turns = {"companion": [], "ahead": []}
    for angles, choices in _draws("walking", "gaze", "companion", 10) + \
            _draws("walking", "gaze", "ahead", 10):
        turns[choices["gaze"]].append(_head_turn(_posed(poser, angles)))
    assert min(turns["companion"]) > 25.0 and np.median(turns["companion"]) > 40.0
    assert np.median(turns["companion"]) > np.median(turns["ahead"]) + 15.0


def test_a_walkers_two_hands_can_both_be_busy_and_the_held_thing_is_in_its_hand():
    """A walker with a cup or a phone in one hand may have the other hand in a pocket (or
    talking, at the face; never both hands at the head); the thing held is in the hand whose
    gesture holds it."""
    rng = np.random.default_rng(4)
    both = 0
    for _ in range(400):
        angles, choices = prior.sample_prior_angles(rng, "walking")
        arms = {side: choices[f"{side}_arm"] for side in ("left", "right")}
        if choices["accent"] in prior.ONE_HAND_WALKING and "swing" not in arms.values():
            both += 1
        assert not set(prior.AT_THE_HEAD) <= set(arms.values()), choices
        holding = [s for s, g in arms.items() if g in prior.HOLDING_WALKING]
        if len(holding) == 1 and choices["accent"] not in ("box", "texting"):
            holds = held(choices | {"activity": "walking"}, to_axis_angle(angles))
            assert [h.hand for h in holds] == holding, choices
    assert both >= 20  # about 40 of 400


def test_a_bend_with_the_knees_bent_lowers_the_hips(poser):
    """Lifting with the knees: the knees bent 25 degrees or more and the hips nearer the ankles
    than in a straight-legged bend (the median by more than 4 cm)."""
    def hip_height_and_knee(draws):
        heights, knees = [], []
        for angles, _ in draws:
            j = _posed(poser, angles)
            heights.append(j[[LEFT_HIP, RIGHT_HIP], 2].mean() - j[[LEFT_ANKLE, RIGHT_ANKLE], 2].mean())
            thigh, shin = j[LEFT_KNEE] - j[LEFT_HIP], j[LEFT_ANKLE] - j[LEFT_KNEE]
            knees.append(np.degrees(np.arccos(thigh @ shin / np.linalg.norm(thigh)
                                              / np.linalg.norm(shin))))
        return np.array(heights), np.array(knees)
    lift_h, lift_k = hip_height_and_knee(_draws("bending", "stance", "lift", 10))
    bend_h, bend_k = hip_height_and_knee(_draws("bending", "stance", "bend", 10))
    assert np.all(lift_k > 22.0) and np.median(bend_k) < 15.0
    assert np.median(bend_h) - np.median(lift_h) > 0.04


def test_a_kneeler_can_kneel_upright_with_the_hands_ahead(poser):
    """Kneeling upright (talking to a child, at a low shelf): the torso within 20 degrees of
    upright and both wrists ahead of the chest, above the hips."""
    for angles, _ in _draws("kneeling", "accent", "front", 8):
        j = _posed(poser, angles)
        chest, hips = j[[LEFT_SHOULDER, RIGHT_SHOULDER]].mean(axis=0), j[[LEFT_HIP, RIGHT_HIP]].mean(axis=0)
        torso = chest - hips
        assert np.degrees(np.arccos(torso[2] / np.linalg.norm(torso))) < 20.0
        wrists = j[[LEFT_WRIST, RIGHT_WRIST]]
        assert np.all(wrists[:, 1] < chest[1] - 0.08) and np.all(wrists[:, 2] > hips[2])


def test_a_reach_can_go_up_with_both_hands(poser):
    """Both hands up to a high shelf (a box onto it, a cupboard's doors): both wrists over 5 cm
    above the shoulders, the higher one above the eyes."""
    for angles, _ in _draws("reaching", "stance", "both_high", 6):
        j = _posed(poser, angles)
        wrists = j[[LEFT_WRIST, RIGHT_WRIST], 2]
        assert np.all(wrists > j[[LEFT_SHOULDER, RIGHT_SHOULDER], 2].max() + 0.05)
        assert wrists.max() > j[[1, 2], 2].mean()


def test_a_sprawled_sitter_has_the_knees_far_apart(poser, monkeypatch):
    """"wide" sitting legs: the knees over 35 cm apart, where "flat" legs keep them under 30
    (the median)."""
    def knees_apart(legs: str) -> list[float]:
        monkeypatch.setattr(poses, "SITTING_LEGS", {legs: 1.0})
        rng = np.random.default_rng(2)
        out = []
        for _ in range(10):
            j = poser.joints(angles_motion("sitting", clip_angles(family_angles("sitting", rng)),
                                           0.0, 1, 30.0))
            out.append(float(abs(j[LEFT_KNEE, 0] - j[RIGHT_KNEE, 0])))
        return out
    wide, flat = knees_apart("wide"), knees_apart("flat")
    assert min(wide) > 0.35 and np.median(flat) < 0.3


def test_a_lunge_stretch_stands_with_the_feet_far_apart_the_back_heel_up(poser):
    """A lunge that balances: the feet over 25 cm apart front to back, the front knee bent
    over 40 degrees, the back heel off the floor (on its toes)."""
    rng = np.random.default_rng(1)
    lunges = 0
    for _ in range(200):
        motion = prior.prior_pose(rng, activity="stretching")
        if motion.meta["stance"] != "lunge":
            continue
        motion, ok = prior.lean_to_balance(motion, poser, poser.body.faces)
        if not ok:
            continue
        lunges += 1
        j = poser.joints(motion)
        front, back = (LEFT_ANKLE, RIGHT_ANKLE) if j[LEFT_ANKLE, 1] < j[RIGHT_ANKLE, 1] else \
            (RIGHT_ANKLE, LEFT_ANKLE)
        assert j[back, 1] - j[front, 1] > 0.25  # the person faces -Y
        hip, knee = front - 4, front - 2
        thigh, shin = j[knee] - j[hip], j[front] - j[knee]
        assert np.degrees(np.arccos(thigh @ shin / np.linalg.norm(thigh)
                                    / np.linalg.norm(shin))) > 40.0
        floor = j[17:, 2].min()
        heel = 21 if back == LEFT_ANKLE else 22
        assert j[heel, 2] - floor > 0.04
        if lunges == 4:
            break
    assert lunges == 4


def test_a_back_arch_stretch_puts_the_hands_behind_and_the_head_back(poser):
    """Hands on the small of the back: the wrists behind the hip joints (the median over 3 cm;
    the chest's twist and the shoulders' set bring some to the sides), below the shoulders; the
    face turned up (the nose above the ears)."""
    behind = []
    for angles, _ in _draws("stretching", "stance", "back_arch", 8):
        j = _posed(poser, angles)
        wrists = j[[LEFT_WRIST, RIGHT_WRIST]]
        behind += list(wrists[:, 1] - j[[LEFT_HIP, RIGHT_HIP], 1].mean())  # the person faces -Y
        assert np.all(wrists[:, 2] < j[[LEFT_SHOULDER, RIGHT_SHOULDER], 2].min())
        assert j[NOSE, 2] > j[[LEFT_EAR, RIGHT_EAR], 2].mean()
    assert np.median(behind) > 0.03


def test_a_walker_with_both_feet_down_steps_out_as_in_a_walk_not_a_shuffle(poser):
    """Both knees about straight (both feet down, between the steps): the ankles a step apart
    along the walking direction, as a slow walk's (~0.3 of the stature, ~0.45 m here) in nine
    of ten; the old strolls from 8 degrees of thigh swing put one in ten under 0.24 m, so close
    to a standing pose that a walker's nearest pose was someone standing."""
    rng = np.random.default_rng(0)
    steps = []
    while len(steps) < 40:
        angles, _ = prior.sample_prior_angles(rng, "walking")
        if angles["left_knee"][0] < 20 and angles["right_knee"][0] < 20:
            j = _posed(poser, angles)
            steps.append(abs(j[LEFT_ANKLE, 1] - j[RIGHT_ANKLE, 1]))
    assert np.percentile(steps, 10) >= 0.3, np.percentile(steps, 10)


def test_a_library_sitter_records_its_legs_torso_and_arms(poser):
    """The sitting family's choices are in the pose's meta and say what the body does: a leg
    crossed over the other puts one knee over 10 cm above the other (the medians; of flat legs
    4 cm), a sitter leaning forward has the shoulders further ahead of the hips than one
    reclined, and a cup drawn for a hand is held in that hand."""
    rng = np.random.default_rng(3)
    knees, ahead, cups = {}, {}, 0
    for _ in range(160):
        motion = poses.library_pose("sitting", rng)
        meta = motion.meta
        assert meta["torso"] in poses.SITTING_TORSO and meta["arms"] in poses.SITTING_HOLDS
        assert meta["legs"] in poses.SITTING_LEGS
        j = poser.joints(motion)
        knees.setdefault(meta["legs"], []).append(abs(j[LEFT_KNEE, 2] - j[RIGHT_KNEE, 2]))
        # The person faces -Y: ahead is -Y.
        ahead.setdefault(meta["torso"], []).append(
            j[[LEFT_HIP, RIGHT_HIP], 1].mean() - j[[LEFT_SHOULDER, RIGHT_SHOULDER], 1].mean())
        cup_hands = [s for s in ("left", "right") if meta[f"{s}_arm"] == "cup"]
        if meta["arms"] == "own" and cup_hands:  # one cup at most, in a hand that holds one
            cups += 1
            assert [h.hand for h in held(meta, motion.body[0], "right")
                    if h.kind == "cup"] == cup_hands[:1]
    assert np.median(knees["crossed"]) > 0.1 and np.median(knees["flat"]) < 0.06
    assert min(ahead["forward_rest"]) > max(ahead["reclined"])
    assert cups >= 3


def test_a_lounging_sitter_may_sprawl_or_cross_the_legs(poser, monkeypatch):
    """Lounging (reclined far back) is not only legs ahead: among 40 lounging sitters some
    sprawl (the knees over 30 cm apart, every one of them) and some cross a leg over the other
    (a knee over 9 cm above the other, the median)."""
    monkeypatch.setattr(poses, "SITTING_TORSO", {"lounging": 1.0})
    rng = np.random.default_rng(6)
    legs = {}
    for _ in range(40):
        motion = poses.library_pose("sitting", rng)
        j = poser.joints(motion)
        legs.setdefault(motion.meta["legs"], []).append(
            (abs(j[LEFT_KNEE, 0] - j[RIGHT_KNEE, 0]), abs(j[LEFT_KNEE, 2] - j[RIGHT_KNEE, 2])))
    assert len(legs.get("wide", [])) >= 2 and len(legs.get("crossed", [])) >= 2
    assert min(apart for apart, _ in legs["wide"]) > 0.3
    assert np.median([up for _, up in legs["crossed"]]) > 0.09


def test_a_sitters_arm_over_the_backrest_goes_out_and_back(poser, monkeypatch):
    """"arm_over_back": one arm along the top of the backrest: its wrist over 30 cm out to the
    side of its shoulder, at most 8 cm ahead of it and no lower than 35 cm under it (sitting
    upright),
    where a hand in the lap is ahead and low."""
    monkeypatch.setattr(poses, "SITTING_HOLDS", {"arm_over_back": 1.0})
    monkeypatch.setattr(poses, "SITTING_TORSO", {"upright": 1.0})
    rng = np.random.default_rng(8)
    for _ in range(8):
        motion = poses.library_pose("sitting", rng)
        side = "left" if motion.meta["left_arm"] == "over_back" else "right"
        assert motion.meta[f"{side}_arm"] == "over_back"
        assert motion.meta["right_arm" if side == "left" else "left_arm"] != "over_back"
        j = poser.joints(motion)
        shoulder, wrist = (LEFT_SHOULDER, LEFT_WRIST) if side == "left" else \
            (RIGHT_SHOULDER, RIGHT_WRIST)
        out = j[wrist] - j[shoulder]
        assert abs(out[0]) > 0.3 and out[1] > -0.08 and out[2] > -0.35  # faces -Y


def _segment_projection(points: np.ndarray, start: np.ndarray, end: np.ndarray):
    """(t (N,), distance (N,)) of ``points`` (N, 3) from the segment ``start``->``end``: how far
    along it (0..1) their nearest point is, and how far from it they are."""
    d = end - start
    t = np.clip((points - start) @ d / (d @ d), 0.0, 1.0)
    return t, np.linalg.norm(points - (start + t[:, None] * d), axis=1)


def test_every_crossed_sitter_rests_the_top_thigh_on_the_other(poser, monkeypatch):
    """Of 30 sitters with a leg crossed over the other, every one (not the median) has the top
    knee over 10 cm above the other (a thigh's thickness) and the top thigh's far half no more
    than 3 cm into the lower thigh (a round thigh as thick as the bare body's at rest, where
    soft tissue gives); before, variation left some knees level, one thigh through the other."""
    monkeypatch.setattr(poses, "SITTING_LEGS", {"crossed": 1.0})
    monkeypatch.setattr(poses, "LOUNGING_LEGS", {"crossed": 1.0})
    rest_joints, rest_vertices = poser(angles_motion("standing", poses.empty_angles(), 0.0, 1, 30.0))
    thighs = {}  # hip joint: (its far half's vertices, bin edges along it, radius per bin)
    for hip, other in ((LEFT_HIP, RIGHT_HIP), (RIGHT_HIP, LEFT_HIP)):
        t, r = _segment_projection(rest_vertices, rest_joints[hip], rest_joints[hip + 2])
        _, r_other = _segment_projection(rest_vertices, rest_joints[other], rest_joints[other + 2])
        own = np.flatnonzero((t > 0.3) & (t < 0.95) & (r < 0.12) & (r < r_other))
        edges = np.linspace(0.3, 0.95, 8)
        bins = np.digitize(t[own], edges) - 1
        thighs[hip] = (own, edges, np.array([np.percentile(r[own][bins == b], 25)
                                             for b in range(len(edges) - 1)]))
    rng = np.random.default_rng(0)
    rises, depths = [], []
    for _ in range(30):
        motion = poses.library_pose("sitting", rng)
        assert motion.meta["legs"] == "crossed"
        j, v = poser(motion)
        top, low = (LEFT_HIP, RIGHT_HIP) if j[LEFT_KNEE, 2] > j[RIGHT_KNEE, 2] else (RIGHT_HIP, LEFT_HIP)
        rises.append(j[top + 2, 2] - j[low + 2, 2])
        own, edges, radius = thighs[low]
        t, dist = _segment_projection(v[thighs[top][0]], j[low], j[low + 2])
        inside = radius[np.clip(np.digitize(t, edges) - 1, 0, len(radius) - 1)] - dist
        depths.append(float(np.max(inside[(t > 0.3) & (t < 0.95)], initial=-1.0)))
    assert min(rises) > 0.1, np.round(sorted(rises)[:5], 3)
    assert max(depths) < 0.03, np.round(sorted(depths)[-5:], 3)
