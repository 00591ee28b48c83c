"""The pose prior's choices and the library's composed families: every stance and gesture is
drawn and stays within the joint limits, sitters keep their thighs on the seat, gestures put the
hand where their name says (posed bare body)."""

from __future__ import annotations

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import motions
from datagen.people.poses import (
    ARM_GESTURES,
    arm_gesture,
    clip_angles,
    empty_angles,
    family_angles,
    to_axis_angle,
)
from datagen.people.prior import GESTURES, STANCES, sample_prior_angles
from datagen.people.retarget import Motion, upright_root


def _within_limits(angles: dict[str, np.ndarray]) -> bool:
    return all(np.allclose(clip_angles({j: v})[j], v) for j, v in angles.items())


def test_every_stance_and_gesture_is_drawn_within_joint_limits():
    rng = np.random.default_rng(0)
    stances, gestures = set(), set()
    for _ in range(400):
        angles, choices = sample_prior_angles(rng)
        assert _within_limits(angles)
        stances.add(choices["stance"])
        gestures |= {choices["left_arm"], choices["right_arm"]}
    assert stances == set(STANCES) and gestures == set(GESTURES)
    assert set(GESTURES) <= set(ARM_GESTURES)


def test_sitting_family_keeps_the_thighs_on_the_seat():
    rng = np.random.default_rng(1)
    knees = []
    for _ in range(200):
        a = family_angles("sitting", rng)
        for side in ("left", "right"):
            # Thighs about level, on the seat (a crossed leg's raised by the other thigh).
            assert -112.0 <= a[f"{side}_hip"][0] <= -70.0
            knees.append(a[f"{side}_knee"][0])
        assert _within_limits(a)
    # The legs rest in different ways: stretched forward and tucked under the seat.
    assert min(knees) < 40.0 and max(knees) > 110.0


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
    with pytest.raises(ValueError, match="unknown gesture 'juggling'"):
        arm_gesture(empty_angles(), "left", "juggling", np.random.default_rng(0))
