"""Pairs that touch: a handshake (both right hands, palm to palm) and a child holding an adult's
hand. A contact is a touch (< 1 cm) with nothing deeper than 1 cm inside the other, measured on
every mesh (clothes, hair and accessories included), both ways."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people import pairs
from datagen.people.person import sample_look
from datagen.people.placement import place_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)
RIGHT_SHOULDER = 6  # COCO


def _recipe(kind: str):
    return recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 1.0,
        "pair_kinds": {kind: 1.0}, "motion": {"library": 1.0, "prior": 0.0},
        "pose_families": {"standing": 1.0}}})


@functools.cache
def _placed(kind: str, seed: int, count: int = 2):
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    return place_persons(_recipe(kind), room, Seeds(seed).child("persons"), body_model(),
                         count=count)


def _everything(person) -> np.ndarray:
    return np.concatenate([m.vertices for m in person.meshes]).astype(float)


def _assert_touch(mover, held, side: str) -> None:
    """``mover``'s ``side`` hand within 1 cm of ``held`` (any vertex of any mesh), nothing of
    either deeper than 1 cm inside the other, and away from the hands the two > 2 cm apart."""
    hand = ia.hand_vertices(mover, side)
    assert cKDTree(_everything(held)).query(hand)[0].min() <= ia.CONTACT_M
    gap, deepest = ia.contact(mover, held, side)
    assert gap <= ia.CONTACT_M and deepest <= ia.MAX_DEPTH_M
    body = np.asarray(mover.meshes[0].vertices, float)
    far = body[np.linalg.norm(body - mover.joints3d[ia.WRIST[side]], axis=1) > 0.45]
    assert cKDTree(_everything(held)).query(far)[0].min() > 0.02


# Seed 0 shakes hands at the first try (measured): one pair keeps the test short.
def test_a_handshake_joins_both_right_hands_palm_to_palm():
    a, b = _placed("handshake", 0)
    assert a.contacts == [{"with": b.id, "part": "right_hand", "kind": "handshake"}]
    assert b.contacts == [{"with": a.id, "part": "right_hand", "kind": "handshake"}]
    _assert_touch(b, a, "right")
    _assert_touch(a, b, "right")
    d = np.asarray(b.position) - np.asarray(a.position)
    assert 0.7 <= np.linalg.norm(d) <= 0.95
    facing = [np.array([np.cos(p.yaw), np.sin(p.yaw)]) for p in (a, b)]
    assert facing[0] @ facing[1] < -0.7  # face to face
    # Palm to palm: the two hands lie in nearly one plane, in front of both, above the hips.
    normals = [ia.palm_normal(ia.hand_vertices(p, "right")) for p in (a, b)]
    assert abs(normals[0] @ normals[1]) > 0.7
    palms = [ia.palm_centre(p.joints3d, "right") for p in (a, b)]
    assert np.linalg.norm(palms[0] - palms[1]) < 0.08
    assert all(palms[0][2] > p.joints3d[11:13, 2].max() for p in (a, b))
    assert a.hand_pose == b.hand_pose == ia.GRIP_POSE


def test_the_shaken_person_keeps_its_look_and_all_but_the_right_arm():
    """The person already placed is rebuilt with its arm bent: same look (drawn again from its
    own streams), same legs, head and left arm, to a fraction of a millimetre."""
    alone = _placed("handshake", 0, count=1)[0]
    shaken = _placed("handshake", 0)[0]
    assert shaken.phenotype == alone.phenotype and shaken.clothing == alone.clothing
    assert shaken.hair_look == alone.hair_look
    # The reach turns the right shoulder too: its keypoint, regressed from the skin round the
    # joint, moves with it (~1 mm); every other joint stays.
    right_arm = (RIGHT_SHOULDER, ia.ELBOW["right"], ia.WRIST["right"])
    keep = [j for j in range(23) if j not in right_arm]
    assert np.abs(shaken.joints3d[keep] - alone.joints3d[keep]).max() < 5e-4
    moved = np.linalg.norm(shaken.joints3d[ia.WRIST["right"]] - alone.joints3d[ia.WRIST["right"]])
    assert moved > 0.1


def test_a_child_holds_an_adults_hand():
    # The reach fails on some seeds (an arm in the way, the touch deeper than 1 cm), not on all:
    # seeds 0-4 miss in today's tree, 5 holds.
    pairs = (_placed("holding_child_hand", seed) for seed in range(5, 9))
    adult, child = next(p for p in pairs if len(p) == 2 and p[1].contacts)
    assert adult.body["group"] != "child" and child.body["group"] == "child"
    assert child.contacts and child.contacts[0]["with"] == adult.id
    assert child.contacts[0]["kind"] == adult.contacts[0]["kind"] == "holding_child_hand"
    side = child.contacts[0]["part"].split("_")[0]
    assert adult.contacts[0]["part"].endswith("_hand")
    _assert_touch(child, adult, side)


def test_a_child_partners_look_is_drawn_with_the_kind_before_any_pose():
    """Which look a partner gets depends on the kind drawn, never on whether the pair then
    comes about: a child holding an adult's hand is a child from its own "child" stream."""
    body = body_model()
    seeds = Seeds(3).child("persons").child("person", 2)
    cfg = _recipe("holding_child_hand").persons
    adult = sample_look(seeds, body, dataclasses.replace(cfg, age_mix={"adult": 1.0}))
    child = pairs.partner_look("holding_child_hand", adult, seeds.child("pose"), body, cfg)
    again = pairs.partner_look("holding_child_hand", adult, seeds.child("pose"), body, cfg)
    assert adult.phenotype.group != "child" and child.phenotype.group == "child"
    assert again.phenotype.values == child.phenotype.values
    assert pairs.partner_look("handshake", adult, seeds.child("pose"), body, cfg) is adult
    assert pairs.partner_look("holding_child_hand", child, seeds.child("pose"), body, cfg) is child
