"""People touching people: a hand on a shoulder, holding hands; conversation partners face
each other. A contact is a touch (< 1 cm) with nothing deeper than 1 cm inside the other."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people.placement import place_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)


def _touching_pair(kind: str, seeds=range(6)):
    """The first seeded pair whose partner touched; the attempt fails on some seeds (the IK
    misses, or the touch would go deeper than 1 cm), never on all."""
    for seed in seeds:
        a, b = _pair(kind, seed)
        if b.contacts:
            return a, b
    raise AssertionError(f"no {kind} contact in seeds {list(seeds)}")


def _pair(kind: str, seed: int):
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    recipe = recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 1.0,
        "pair_kinds": {kind: 1.0}, "motion": {"library": 1.0, "prior": 0.0},
        "pose_families": {"standing": 1.0}}})
    return place_persons(recipe, room, Seeds(seed).child("persons"), body_model(), count=2)


# Seeds from which a touch comes soon (measured); fewer tries keep the test short.
@pytest.mark.parametrize("kind, part, first", [
    ("hand_on_shoulder", "shoulder", 6),
    ("holding_hands", "_hand", 5)])
def test_a_touch_is_a_mesh_level_contact_without_interpenetration(kind, part, first):
    a, b = _touching_pair(kind, range(first, first + 4))
    assert b.contacts and b.contacts[0]["with"] == a.id and b.contacts[0]["kind"] == kind
    assert a.contacts[0]["with"] == b.id and a.contacts[0]["part"].endswith(part)
    side = b.contacts[0]["part"].split("_")[0]
    # The touch, measured on the raw vertices: some hand vertex of b within 1 cm of a vertex of
    # a, and (along the nearest surface's normal) nothing of either more than 1 cm inside.
    hand = ia.hand_vertices(b, side)
    everything_a = np.concatenate([m.vertices for m in a.meshes]).astype(float)
    assert cKDTree(everything_a).query(hand)[0].min() <= ia.CONTACT_M
    gap, deepest = ia.contact(b, a, side)
    assert gap <= ia.CONTACT_M and deepest <= ia.MAX_DEPTH_M
    if kind == "hand_on_shoulder":  # on the shoulder: not the neck or the head
        palm = ia.palm_centre(b.joints3d, side)
        near = min((5, 6), key=lambda j: np.linalg.norm(a.joints3d[j] - palm))
        # Below the ear on that side, however the head tilts (COCO: ears 3, 4; shoulders 5, 6).
        assert np.linalg.norm(palm - a.joints3d[near]) < 0.15
        assert palm[2] < a.joints3d[near - 2, 2]
    # Everything else keeps apart: beyond the touching hand and arm, the two stay > 2 cm apart.
    body_b = np.asarray(b.meshes[0].vertices, float)
    wrist = b.joints3d[ia.WRIST[side]]
    far = body_b[np.linalg.norm(body_b - wrist, axis=1) > 0.45]
    assert cKDTree(everything_a).query(far)[0].min() > 0.02


def test_conversation_partners_face_each_other():
    a, b = _pair("conversation", 2)
    d = np.asarray(a.position) - np.asarray(b.position)
    assert 0.75 <= np.linalg.norm(d) <= 1.35
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw)])
    assert facing_b @ (d / np.linalg.norm(d)) > 0.6  # b faces a ...
    assert np.array([np.cos(a.yaw), np.sin(a.yaw)]) @ facing_b < -0.5  # ... and a faces b
    assert not a.contacts and not b.contacts
