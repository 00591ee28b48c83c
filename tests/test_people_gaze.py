"""Where people look and how they stand when they lean on a wall, stand at furniture or shake
hands: the gaze measured on the posed body's own keypoints (the line from the ears' midpoint to
the eyes' midpoint, against the same line of a body in the rest pose), the stance by the ankles."""

from __future__ import annotations

import functools

import numpy as np

from datagen.humans import body_model
from datagen.people import motions
from datagen.people.poses import library_pose
from datagen.people.prior import prior_pose
from datagen.people.retarget import Motion, upright_root

PHENOTYPE = {"gender": 0.5, "age": 0.5, "muscle": 0.5, "weight": 0.5, "height": 0.5,
             "proportions": 0.5}


@functools.cache
def _poser() -> motions.BodyPoser:
    return motions.BodyPoser(body_model(), PHENOTYPE)


def _face_line_deg(joints: np.ndarray) -> float:
    """Degrees (up > 0) of the line from the ears' midpoint to the eyes' midpoint (COCO 1-4)."""
    line = joints[1:3].mean(axis=0) - joints[3:5].mean(axis=0)
    return float(np.degrees(np.arctan2(line[2], np.linalg.norm(line[:2]))))


@functools.cache
def _rest_face_deg() -> float:
    rest = Motion(upright_root(0.0)[None], np.zeros((1, 21, 3)), np.zeros((1, 3)), 30.0,
                  source="rest")
    return _face_line_deg(_poser().joints(rest))


def gaze_up_deg(motion: Motion) -> float:
    """How far (degrees, up > 0) the posed face looks above the rest pose's level gaze."""
    return _face_line_deg(_poser().joints(motion)) - _rest_face_deg()


def test_a_wall_leaner_looks_about_level_not_at_the_ceiling():
    # Standing poses of both sources leaned back as far as a wall leaner leans: before, a head
    # turned up (the prior's tilt reaches 22 degrees up, the library's look-around 25) went
    # back with the body, up to 40-60 degrees up.
    rng = np.random.default_rng(3)
    ups = []
    for i in range(60):
        drawn = prior_pose(rng, activity="standing") if i % 2 else library_pose("standing", rng)
        ups.append(gaze_up_deg(motions.lean_back(drawn, 10.0)))
    # The face line and the head's forward axis differ by a few degrees with the neck's bend.
    assert max(ups) < motions.LEANER_GAZE_DEG[1] + 6.0, sorted(ups)[-5:]
    assert min(ups) > motions.LEANER_GAZE_DEG[0] - 6.0, sorted(ups)[:5]


def test_level_gaze_keeps_a_gaze_already_in_range_and_moves_only_neck_and_head():
    rng = np.random.default_rng(5)
    for _ in range(20):
        drawn = prior_pose(rng, activity="standing")
        up = motions.gaze_elevation(drawn)
        out = motions.level_gaze(drawn, up - 1.0, up + 1.0)
        assert out is drawn
        out = motions.level_gaze(drawn, -5.0, 5.0)
        assert -5.6 < motions.gaze_elevation(out) < 5.6
        moved = np.flatnonzero(np.abs(out.body[0] - drawn.body[0]).max(axis=1) > 1e-12)
        assert set(moved) <= {motions.sk.BODY_JOINTS.index(j) - 1 for j in ("neck", "head")}


def test_people_at_a_counter_stand_with_their_feet_together_looking_at_its_top(monkeypatch):
    # Before, a standing prior draw was taken as it came: about half of them a step ahead or
    # aside (the feet 0.45-0.65 m apart, a lunge at the counter), some looking up 15-25 degrees.
    from datagen.people import furniture_contact
    from datagen.people.placement import place_persons
    from datagen.recipe import recipe_from_dict
    from datagen.seeds import Seeds
    from tests.test_people_activities import _kitchen

    monkeypatch.setattr(furniture_contact, "LEAN_SHARE", 0.0)  # at the counter, not a wall
    recipe = recipe_from_dict({"persons": {"sitting_prob": 0.0, "lying_prob": 0.0,
                                           "near_furniture_prob": 1.0, "pair_prob": 0.0}})
    at_counter = []
    for seed in (4, 5):  # the small kitchen's counter takes one or two of four people
        persons = place_persons(recipe, _kitchen(), Seeds(seed).child("persons"), body_model(),
                                count=4)
        at_counter += [p for p in persons if p.contacts and p.contacts[0]["with"] == "counter"]
    assert len(at_counter) >= 2
    rest = _rest_face_deg()
    for p in at_counter:
        assert p.activity not in furniture_contact.NOT_AT_FURNITURE
        joints = np.asarray(p.joints3d, float)
        feet_apart = np.linalg.norm(joints[15, :2] - joints[16, :2])
        assert feet_apart <= 0.42 + 1e-6  # motions.CLOSE_STANCE_M
        assert _face_line_deg(joints) - rest < 5.0 + 6.0  # AT_TOP_GAZE_DEG up, and the slack


def test_at_furniture_never_keeps_a_walker_when_no_draw_stands_close(monkeypatch):
    """When none of the draws stands with the feet close, the one kept is a stander with the
    feet closest, not the last draw (before: a walker mid-stride at a counter)."""
    from types import SimpleNamespace

    from datagen.people import furniture_contact

    def bare(activity, apart):
        joints = np.zeros((23, 3))
        joints[16, 0] = apart
        return SimpleNamespace(motion=SimpleNamespace(meta={"activity": activity}),
                               local=SimpleNamespace(joints=joints))

    draws = iter([bare("standing", 0.6), bare("walking", 0.3), bare("standing", 0.5)]
                 + [bare("walking", 0.2)] * (furniture_contact.AT_FURNITURE_DRAWS - 3))
    monkeypatch.setattr(furniture_contact, "standing_body", lambda *args: next(draws))
    monkeypatch.setattr(furniture_contact, "feet_apart", lambda j: float(j[16, 0]))
    kept = furniture_contact.at_furniture_body(None, None, None, None, looks_at_top=False)
    assert kept.motion.meta["activity"] == "standing" and kept.local.joints[16, 0] == 0.5
