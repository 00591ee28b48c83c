"""The pose prior's choices and the library's composed families: every stance and gesture is
drawn and stays within the joint limits, the prior never combines the extremes no-one holds,
sitters keep their thighs on the seat, liers on the back rest their legs on the surface, gestures
put the hand where their name says (posed bare body)."""

from __future__ import annotations

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import motions, prior
from datagen.people.poses import (
    ARM_GESTURES,
    angles_motion,
    arm_gesture,
    clip_angles,
    empty_angles,
    family_angles,
    library_pose,
    to_axis_angle,
)
from datagen.people.pose_stats import more_bent_knee_deg
from datagen.people.prior import (
    ACTIVITIES,
    ARM_PAIRS,
    AXIAL_NOISE_DEG,
    BENDS,
    CROUCHES,
    MAX_BACK_BEND_DEG,
    RAISED_GESTURES,
    STANCES,
    STANDING_ARMS,
    lean_to_balance,
    prior_pose,
    sample_prior_angles,
    seated_on_floor,
    suits,
)
from datagen.people.retarget import Motion, upright_root


def _within_limits(angles: dict[str, np.ndarray]) -> bool:
    return all(np.allclose(clip_angles({j: v})[j], v) for j, v in angles.items())


def test_every_activity_stance_and_gesture_is_drawn_within_joint_limits():
    rng = np.random.default_rng(0)
    activities, stances, gestures, holds, crouches = set(), set(), set(), set(), set()
    bends = set()
    for _ in range(600):
        angles, choices = sample_prior_angles(rng)
        assert _within_limits(angles)
        activities.add(choices["activity"])
        if choices["activity"] == "standing":
            stances.add(choices["stance"])
            holds.add(choices["arms"])
            gestures |= {choices["left_arm"], choices["right_arm"]}
        elif choices["activity"] == "crouching":
            crouches.add(choices["stance"])
        elif choices["activity"] == "bending":
            bends.add(choices["accent"])
    assert activities == set(ACTIVITIES) and stances == set(STANCES) and holds == set(ARM_PAIRS)
    assert crouches == set(CROUCHES) and bends == {k for k, w in BENDS.items() if w > 0}
    assert set(STANDING_ARMS) <= gestures <= set(ARM_GESTURES)
    with pytest.raises(ValueError, match="unknown activity 'juggling'"):
        sample_prior_angles(rng, "juggling")


def test_a_bend_over_a_table_folds_the_hips_less_than_to_the_floor(monkeypatch):
    """The "table" bend (weight 0 in the default draws until placement puts it at a table)
    folds the hips 15-45 degrees and puts the hands ahead."""
    monkeypatch.setattr(prior, "BENDS", {"table": 1.0})
    rng = np.random.default_rng(3)
    for _ in range(20):
        angles, choices = sample_prior_angles(rng, "bending")
        assert choices["accent"] == "table"
        assert max(angles["left_hip"][0], angles["right_hip"][0]) > -60.0


def test_a_standing_pose_has_at_most_one_striking_element(monkeypatch):
    """Standing people stand: the legs of a stance (no squat or kneel: those are labelled
    crouching and kneeling), calm arms, and at most one of a raised hand, a deep twist or a head
    turned over the shoulder."""
    # Without the Gaussian variation the choices show in the angles.
    monkeypatch.setattr(prior, "NOISE_DEG", 1e-9)
    monkeypatch.setattr(prior, "AXIAL_NOISE_DEG", 0.0)
    monkeypatch.setattr(prior, "LEG_NOISE_DEG", 0.0)
    rng = np.random.default_rng(5)
    for _ in range(300):
        angles, choices = sample_prior_angles(rng, "standing")
        raised = sum(g in RAISED_GESTURES + ("pointing",)
                     for g in (choices["left_arm"], choices["right_arm"]))
        twist = abs(sum(angles[j][1] for j in ("spine1", "spine2", "spine3"))) > 26.0
        turn = abs(angles["neck"][1] + angles["head"][1]) > 47.5
        assert raised + twist + turn <= 1, choices
        for side in ("left", "right"):
            assert angles[f"{side}_hip"][0] > -45.0 and angles[f"{side}_knee"][0] < 60.0
    # Squatting and kneeling are their own activities, and a minority.
    crouch = ACTIVITIES["crouching"] + ACTIVITIES["kneeling"]
    assert crouch / sum(ACTIVITIES.values()) < 0.1


def test_a_child_does_not_kneel():
    body = body_model()
    child = {**{k: 0.5 for k in body.phenotype_labels}, "age": 0.25}  # ~8 years
    poser = motions.BodyPoser(body, child)
    rng = np.random.default_rng(6)
    kneel = prior_pose(rng)
    while kneel.meta["activity"] != "kneeling":
        kneel = prior_pose(rng)
    assert not suits(kneel, child) and suits(kneel, {**child, "age": 0.6})
    assert not lean_to_balance(kneel, poser, body.faces)[1]


def test_sitting_family_keeps_the_thighs_on_the_seat():
    rng = np.random.default_rng(1)
    knees = []
    for _ in range(200):
        a = family_angles("sitting", rng)
        for side in ("left", "right"):
            # Thighs about level, on the seat (a crossed leg's raised by the other thigh).
            assert -120.0 <= a[f"{side}_hip"][0] <= -70.0
            knees.append(a[f"{side}_knee"][0])
        assert _within_limits(a)
    # The legs rest in different ways: stretched forward and tucked under the seat.
    assert min(knees) < 40.0 and max(knees) > 110.0


def test_sitters_turn_swing_their_knees_aside_and_never_raise_a_hand_over_the_head():
    """Sitters turn the chest to a neighbour and swing their knees to one side, and no hand
    goes over the head (a hand up with the torso back reads as falling): a wrist at most 7 cm
    above the eyes (a hand behind the head)."""
    poser = _poser()
    rng = np.random.default_rng(3)
    turned = aside = 0
    for _ in range(150):
        joints = poser.joints(angles_motion("sitting", clip_angles(family_angles("sitting", rng)),
                                            0.0, 1, 30.0))
        assert joints[[9, 10], 2].max() < joints[[1, 2], 2].mean() + 0.07
        shoulders, hips = joints[5] - joints[6], joints[11] - joints[12]
        turn = np.degrees(np.arctan2(shoulders[1], shoulders[0]) - np.arctan2(hips[1], hips[0]))
        turned += abs(turn) > 35.0
        aside += abs(joints[[13, 14], 0].mean() - joints[[11, 12], 0].mean()) > 0.12
    assert turned >= 8 and aside >= 6  # about 16 and 12 of 150


def _poser():
    body = body_model()
    return motions.BodyPoser(body, {k: 0.5 for k in body.phenotype_labels})


def _wrist_and_head(gesture: str, poser) -> tuple[np.ndarray, np.ndarray]:
    a = empty_angles()
    arm_gesture(a, "left", gesture, np.random.default_rng(2))
    a["right_shoulder"] = np.array([0.0, 0.0, 75.0])  # the right arm down, out of the way
    motion = Motion(upright_root(0.0)[None], to_axis_angle(clip_angles(a))[None],
                    np.zeros((1, 3)), 30.0, source="test")
    joints, _ = poser(motion)
    return joints[9], joints  # COCO left wrist


def test_gestures_put_the_hand_where_they_say():
    body = body_model()
    poser = motions.BodyPoser(body, {k: 0.5 for k in body.phenotype_labels})
    wrist, joints = _wrist_and_head("phone", poser)
    assert np.linalg.norm(wrist - joints[3]) < 0.22  # beside the left ear
    wrist, joints = _wrist_and_head("cup", poser)
    shoulder = joints[5]
    # In front of the chest (the person faces -Y), below the shoulder.
    assert wrist[1] < shoulder[1] - 0.15 and shoulder[2] - 0.35 < wrist[2] < shoulder[2]
    wrist, joints = _wrist_and_head("hip", poser)
    # On the hip: beside the waist, the elbow out to the side.
    assert abs(wrist[0] - joints[11][0]) < 0.12 and 0.0 < wrist[2] - joints[11][2] < 0.25
    assert joints[7][0] > joints[5][0] + 0.05
    with pytest.raises(ValueError, match="unknown gesture 'juggling'"):
        arm_gesture(empty_angles(), "left", "juggling", np.random.default_rng(0))


def _both_wrists(gesture: str, poser) -> np.ndarray:
    """(23, 3) joints of a body holding ``gesture`` with both arms (mirrored)."""
    a = empty_angles()
    for side in ("left", "right"):
        arm_gesture(a, side, gesture, np.random.default_rng(3))
    a["right_shoulder"] *= np.array([1.0, -1.0, -1.0])
    a["right_elbow"] *= np.array([1.0, -1.0, -1.0])
    a["right_wrist"] *= np.array([1.0, -1.0, -1.0])
    motion = Motion(upright_root(0.0)[None], to_axis_angle(clip_angles(a))[None],
                    np.zeros((1, 3)), 30.0, source="test")
    return poser(motion)[0]


def test_holding_gestures_put_both_hands_round_the_thing_held():
    """A box in both arms at the chest, a book in both hands, a phone held out for a photo at
    face height with the hands together (the person faces -Y)."""
    poser = _poser()
    j = _both_wrists("carry", poser)
    chest, apart = j[[5, 6]].mean(axis=0), np.linalg.norm(j[9] - j[10])
    assert 0.18 < apart < 0.6 and np.all(j[[9, 10], 1] < chest[1] - 0.2)
    assert np.all(j[[9, 10], 2] < chest[2]) and np.all(j[[9, 10], 2] > j[11, 2] + 0.15)
    j = _both_wrists("book", poser)
    assert np.linalg.norm(j[9] - j[10]) < 0.35 and np.all(j[[9, 10], 1] < j[5, 1] - 0.1)
    j = _both_wrists("photo", poser)
    assert np.linalg.norm(j[9] - j[10]) < 0.3 and np.all(j[[9, 10], 1] < j[5, 1] - 0.3)
    assert np.all(np.abs(j[[9, 10], 2] - j[0, 2]) < 0.2)  # about as high as the nose


def test_a_resting_free_leg_keeps_its_toes_on_the_floor_with_the_heel_up():
    poser = _poser()
    rng = np.random.default_rng(11)
    ok = False
    while not ok:  # a resting leg's pose that stands
        motion = prior_pose(rng, activity="standing")
        if motion.meta["free_foot"] == "heel_up":
            motion, ok = lean_to_balance(motion, poser, poser.body.faces)
    joints = poser.joints(motion)
    left, right = joints[[17, 19, 21]], joints[[18, 20, 22]]  # toes and heel per foot
    # Both feet reach the floor.
    assert abs(left[:, 2].min() - right[:, 2].min()) <= prior.FEET_ON_FLOOR_M
    # One heel lifted off the floor, higher than the other's.
    floor = min(left[:, 2].min(), right[:, 2].min())
    heels = sorted([left[2, 2] - floor, right[2, 2] - floor])
    assert heels[1] > heels[0] + 0.02 and heels[1] > 0.06


def test_prior_caps_the_extremes_no_one_holds():
    rng = np.random.default_rng(3)
    noise = 4 * AXIAL_NOISE_DEG * np.sqrt(3)  # the spine joints' summed variation, 4 sd
    for _ in range(300):
        angles, choices = sample_prior_angles(rng)
        back = sum(angles[j][0] for j in ("spine1", "spine2", "spine3"))
        assert back >= -MAX_BACK_BEND_DEG - noise  # never bent far back
        if {choices["left_arm"], choices["right_arm"]} & set(RAISED_GESTURES):
            assert choices["accent"] != "bend"  # a raised hand is no deep bend's


def test_lying_on_the_back_rests_the_legs_on_the_surface():
    poser = _poser()
    rng = np.random.default_rng(4)
    backs = 0
    while backs < 6:
        motion = library_pose("lying", rng)
        if motion.meta["lying"] != "back":
            continue
        backs += 1
        joints, verts = poser(motion)
        floor = verts[:, 2].min()
        # Both heels on the surface (knees may be drawn up), no hand held up in the air.
        assert np.all(joints[[21, 22], 2] - floor < 0.10)
        assert np.all(joints[[9, 10], 2] - floor < 0.35)


def test_lying_on_the_front_rests_the_pelvis_and_a_propped_lier_raises_the_chest():
    """A lier may lie on the front (placement's pillow raise bends the head back there): the
    pelvis and thighs on the surface, the chest flat on it asleep, or raised on the forearms
    (reading, a phone) with the elbows down on the surface and the face well above it."""
    poser = _poser()
    rng = np.random.default_rng(4)
    kinds = {"flat": 0, "propped": 0}
    elbows = []  # a propped lier's lower elbow over the surface
    for _ in range(400):
        offsets = {"neck": (20.0, 0.0, 0.0), "head": (10.0, 0.0, 0.0)}
        motion = library_pose("lying", rng, offsets=offsets)
        if motion.meta["lying"] != "front":
            continue
        joints, verts = poser(motion)
        floor = verts[:, 2].min()
        height = joints[:, 2] - floor
        # Face down: the nose ahead of the chest's front, i.e. towards the surface.
        assert height[[11, 12]].max() < 0.22  # the hip joints (~11 cm deep resting on it)
        propped = height[0] > 0.22
        kinds["propped" if propped else "flat"] += 1
        if propped:
            assert height[[5, 6]].min() > 0.22  # the shoulders up over the elbows
            elbows.append(height[[7, 8]].min())
        else:
            assert height[[5, 6]].max() < 0.2  # the chest on the surface
        if sum(kinds.values()) == 16:
            break
    assert min(kinds.values()) >= 3, kinds
    # An elbow down on the surface (the joint ~5 cm over it), at most ~10 cm off it.
    assert np.median(elbows) < 0.06 and max(elbows) < 0.12, elbows


def test_a_staggered_crouch_keeps_both_knees_about_as_high():
    """A staggered crouch's back knee stays about as high as the front one (a back knee near the
    floor reads as half-kneeling): the median difference under 10 cm."""
    poser = _poser()
    rng = np.random.default_rng(3)
    gaps = []
    while len(gaps) < 20:
        angles, choices = sample_prior_angles(rng, "crouching")
        if choices["stance"] == "staggered":
            joints = poser.joints(Motion(upright_root(0.0)[None], to_axis_angle(angles)[None],
                                         np.zeros((1, 3)), 30.0, source="test"))
            gaps.append(abs(joints[13, 2] - joints[14, 2]))
    assert np.median(gaps) < 0.10  # 6 cm (it was 18)


def test_a_wall_leaners_raised_hand_goes_behind_the_back():
    poser = _poser()
    rng = np.random.default_rng(2)
    motion = prior_pose(rng, activity="standing")
    while {motion.meta["left_arm"], motion.meta["right_arm"]}.isdisjoint(RAISED_GESTURES):
        motion = prior_pose(rng, activity="standing")
    leaning = motions.lean_back(motion, 8.0)
    assert {leaning.meta["left_arm"], leaning.meta["right_arm"]}.isdisjoint(RAISED_GESTURES)
    joints = poser.joints(leaning)
    assert np.all(joints[[9, 10], 2] < joints[[5, 6], 2].min())  # both hands below the shoulders
    assert leaning.meta["lean_back_deg"] == 8.0


@pytest.mark.parametrize("source", ["prior", "library"])
def test_a_wall_leaners_hand_at_the_face_comes_down(source, monkeypatch):
    """A hand at the chin or the ear of a pose drawn upright (the prior's, the standing
    family's) would end on the top of the head once the leaner's head comes forward to level
    the gaze: leaning, both hands are below the shoulders, one at the face in a pocket."""
    from datagen.people import poses

    monkeypatch.setattr(prior, "STANDING_ARMS", {"face": 1.0, "phone": 1.0})
    monkeypatch.setattr(prior, "ARM_PAIRS", {"own": 1.0})
    monkeypatch.setattr(prior, "ACCENTS", {"none": 1.0})
    monkeypatch.setattr(poses, "CALM_ARMS", {"face": 1.0, "phone": 1.0})
    poser = _poser()
    rng = np.random.default_rng(4)
    for _ in range(4):
        motion = (prior_pose(rng, activity="standing") if source == "prior"
                  else poses.library_pose("standing", rng))
        leaning = motions.lean_back(motion, 8.0)
        assert leaning.meta["left_arm"] == leaning.meta["right_arm"] == "pocket"
        joints = poser.joints(leaning)
        assert np.all(joints[[9, 10], 2] < joints[[5, 6], 2].min() - 0.15)


def test_a_floor_sitter_sits_on_its_buttocks_with_the_feet_on_the_floor():
    """A floor sitter's legs are settled until each sole is as low as the buttocks, which are
    the lowest point; the same pose stood up (the buttocks off the floor) is no floor sit."""
    poser = _poser()
    faces = poser.body.faces
    rng = np.random.default_rng(8)
    sat = 0
    for _ in range(4):
        motion, ok = lean_to_balance(prior_pose(rng, activity="floor_sitting"), poser, faces)
        if not ok:
            continue
        sat += 1
        joints, verts = poser(motion)
        floor = verts[:, 2].min()
        hips = joints[[11, 12]].mean(axis=0)
        under = np.linalg.norm(verts - hips, axis=1) < 0.2
        assert verts[under & (verts[:, 2] < hips[2]), 2].min() - floor < 0.021
        for ankle in (15, 16):  # each sole on the floor too
            sole = verts[np.linalg.norm(verts - joints[ankle], axis=1) < 0.16, 2].min()
            assert sole - floor < 0.04
    assert sat >= 2
    standing = library_pose("standing", rng)
    assert not seated_on_floor(*poser(standing), faces)


def test_sitters_look_well_aside():
    """Sitters look about them (at a neighbour, across the room): over a tenth of them turn the
    head more than 45 degrees (neck and head together); before, the turn was drawn within 40
    degrees of ahead unless the torso turned too (6-8 % over 45)."""
    from datagen.people.poses import sample_angles

    rng = np.random.default_rng(0)
    turned = [abs(a["neck"][1] + a["head"][1]) > 45.0
              for a in (sample_angles("sitting", rng) for _ in range(300))]
    assert np.mean(turned) > 0.1, np.mean(turned)  # 13-15 % over seeds 0-3


def test_standing_people_balance_on_soft_knees_not_in_a_half_squat():
    # Levelling the feet bent the weight-bearing leg: here the more bent knee had a median of 26
    # degrees and 45 % of the draws bent it past 45 (now 14 and none).
    poser = _poser()
    rng = np.random.default_rng(5)
    knees = []
    while len(knees) < 40:
        motion = motions.prior_motion(rng, poser, "standing")
        if motion is not None:
            knees.append(more_bent_knee_deg(poser.joints(motion)))
    knees = np.array(knees)
    assert np.median(knees) < 20.0
    assert np.mean(knees > 45.0) <= 0.1
