"""Pairs that touch: a handshake (both right hands, palm to palm), a child holding an adult's
hand (the side hug: tests/test_hugs.py). A contact is a touch (< 1 cm) with nothing deeper than
1 cm inside the other, measured on every mesh (clothes, hair and accessories included), both ways."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people import pairs, standing
from datagen.people import skeleton as sk
from datagen.people.person import pose_body, sample_look
from datagen.people.placement import place_persons
from datagen.people.poses import library_pose
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)
RIGHT_SHOULDER = 6  # COCO


def _recipe(kind: str, family: str = "standing"):
    return recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 1.0,
        "pair_kinds": {kind: 1.0}, "motion": {"library": 1.0, "prior": 0.0},
        "pose_families": {family: 1.0}}})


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
    # seeds 0, 1 and 3-6 miss in today's tree, 2, 7 and 8 hold.
    pairs = (_placed("holding_child_hand", seed) for seed in (2, 7, 8))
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


def test_a_waving_arm_let_hang_hangs_by_the_hip_and_nothing_else_moves():
    """The arm a partner reaches with (and a held person's arm that does not hang) starts
    from :func:`interactions.hang_arm`: the raised hand comes down by the hip, the other arm, the
    legs and the head stay."""
    body = body_model()
    look = sample_look(Seeds(1).child("persons").child("person", 1), body, _recipe("holding_hands").persons)
    waving = library_pose("waving", np.random.default_rng(0))
    raised = pose_body(body, look, waving).local.placed(1, (0.0, 0.0), 0.0)
    side = max(("left", "right"), key=lambda s: raised.joints3d[ia.WRIST[s], 2])
    assert not pairs.hand_hangs(raised, side)
    hung = pose_body(body, look, ia.hang_arm(waving, side, np.random.default_rng(1))
                     ).local.placed(1, (0.0, 0.0), 0.0)
    assert pairs.hand_hangs(hung, side)
    arm = {5, 7, 9} if side == "left" else {6, 8, 10}  # COCO shoulder, elbow, wrist
    keep = [j for j in range(23) if j not in arm]
    assert np.abs(hung.joints3d[keep] - raised.joints3d[keep]).max() < 0.01


def _seeking(kinds: dict[str, float], touch_pair_prob: float):
    return recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 0.0,
        "touch_pair_prob": touch_pair_prob, "pair_kinds": kinds,
        "motion": {"library": 1.0, "prior": 0.0}, "pose_families": {"standing": 1.0}}})


def test_a_scene_that_seeks_a_touch_makes_one_and_one_that_does_not_makes_none():
    """With no partner drawn by ``pair_prob``, a scene drawn to seek a touching pair
    (``touch_pair_prob``) has its second person join the first with a touch kind, mesh-level
    both ways; a scene that does not seek one has none."""
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    kinds = {"hand_on_shoulder": 1.0, "holding_hands": 1.0, "conversation": 1.0}
    # Seed 5 holds hands at the first try in today's tree (measured; 0 too, 1-4 miss).
    a, b = place_persons(_seeking(kinds, 1.0), room, Seeds(5).child("persons"), body_model(),
                         count=2)
    assert b.contacts and b.contacts[0]["with"] == a.id
    assert b.contacts[0]["kind"] in pairs.TOUCH_KINDS
    assert a.contacts[0]["kind"] == b.contacts[0]["kind"]
    _assert_touch(b, a, b.contacts[0]["part"].split("_")[0])
    alone = place_persons(_seeking(kinds, 0.0), room, Seeds(5).child("persons"), body_model(),
                          count=2)
    assert not any(p.contacts for p in alone)


def test_a_touch_kind_is_drawn_among_the_weighted_touch_kinds_only():
    cfg = _seeking({"holding_hands": 1.0, "conversation": 5.0, "handshake": 0.0}, 1.0).persons
    rng = np.random.default_rng(0)
    assert {pairs.touch_kind(rng, cfg) for _ in range(20)} == {"holding_hands"}
    assert pairs.touch_kind(rng, _seeking({"conversation": 1.0}, 1.0).persons) is None


def test_partners_are_drawn_standing(monkeypatch):
    """Every partner pose is asked of the motion sources as a standing one (a partner is recorded
    as standing: no bending or crouching prior draw beside a conversation or in a handshake)."""
    asked: list[str | None] = []
    drawn = standing.prior_or_standing

    def recording(rng, body, look, cfg, activity=None):
        asked.append(activity)
        return drawn(rng, body, look, cfg, activity)

    monkeypatch.setattr(standing, "prior_or_standing", recording)
    for kind in ("conversation", "handshake"):
        room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
        placed = place_persons(_recipe(kind), room, Seeds(0).child("persons"), body_model(),
                               count=2)
        assert placed[1].activity == "standing"
    assert asked and set(asked) == {"standing"}


def test_a_partner_stands_about_upright_and_balanced():
    # Before, a partner took the standing prior draw as it came: the spine bent forward up to
    # 35 degrees (a lean-in accent), and both people of a handshake bowed over the hands; the
    # feet a step apart (a foot by the other's: the partner stepped out of reach).
    from scipy.spatial.transform import Rotation

    from datagen.people import motions
    from datagen.people.prior import balanced
    from datagen.recipe import Recipe

    body = body_model()
    cfg = Recipe().persons
    spine = [sk.BODY_JOINTS.index(j) - 1 for j in ("spine1", "spine2", "spine3")]
    bends, wide = [], 0
    for seed in range(20):
        look = sample_look(Seeds(seed).child("look"), body, cfg)
        motion = standing.partner_pose(np.random.default_rng(seed), body, look, cfg)
        bend = Rotation.from_rotvec(motion.body[0, spine]).as_euler("xyz", degrees=True)[:, 0]
        bends.append(float(bend.sum()))
        poser = motions.BodyPoser(body, look.phenotype.values)
        joints, verts = poser(motion)
        # A step ahead or aside (the ankles over 42 cm apart): about half the standing draws.
        wide += bool(np.linalg.norm(joints[15, :2] - joints[16, :2]) > 0.42)
        if motion.source == "prior":
            assert balanced(joints, verts, body.faces)
            assert motions.gaze_elevation(motion) < standing.PARTNER_GAZE_DEG[1] + 0.6
    assert max(bends) <= standing.PARTNER_MAX_BEND_DEG + 0.5, bends
    assert wide <= 4, wide


def test_a_partner_beside_a_walker_walks_too_the_same_way():
    # Before, the partner stood (a standing draw) beside the walker's stride.
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    walker, partner = place_persons(_recipe("side_by_side", "walking"), room,
                                    Seeds(2).child("persons"), body_model(), count=2)
    assert walker.activity == "walking" and partner.activity == "walking"
    assert partner.pose["family"] == "walking"
    gap = np.linalg.norm(np.subtract(walker.position, partner.position))
    assert 0.6 < gap < 0.95
    assert abs(np.angle(np.exp(1j * (walker.yaw - partner.yaw)))) < 0.5


def test_no_partner_pose_is_drawn_for_a_spot_off_the_free_floor(monkeypatch):
    """Beside a person whose sides are all furniture, the three spots tried are given up before
    a partner pose is drawn for them (before, each drew and balanced one, ~0.1 s, only for its
    feet to come off the free floor)."""
    from datagen.people.collide import as_placed

    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    recipe = _recipe("holding_hands")
    (anchor_spec,) = place_persons(recipe, room, Seeds(0).child("persons"), body_model(),
                                   count=1)
    grid = room.free_floor
    ny, nx = grid.free.shape
    centres = np.asarray(grid.origin) + (np.stack(np.meshgrid(np.arange(nx), np.arange(ny)),
                                                  axis=-1) + 0.5) * grid.cell
    # Free floor only under the person itself: a partner 55-70 cm beside it stands on none.
    grid.free = grid.free & (np.linalg.norm(centres - np.asarray(anchor_spec.position), axis=-1)
                             < 0.3)
    drawn = []

    def counted(rng, body, look, cfg, walking=False):
        drawn.append(walking)
        return standing.partner_pose(rng, body, look, cfg, walking)

    monkeypatch.setattr(pairs, "partner_pose", counted)
    anchor = as_placed(anchor_spec)
    person_seeds = Seeds(1).child("persons").child("person", 2)
    look = sample_look(person_seeds, body_model(), recipe.persons)
    budget = pairs._Budget()
    found = pairs._beside(np.random.default_rng(3), person_seeds.child("pose"), body_model(),
                          look, "holding_hands", room, [], [anchor], anchor, [], 2,
                          recipe.persons, 0.05, budget, {})
    assert found is None
    assert budget.left == pairs.POSES_PER_PARTNER - pairs.PAIR_TRIES  # every spot was tried
    assert drawn == []


def test_an_anchors_arm_that_does_not_hang_is_not_dressed(monkeypatch):
    """:func:`pairs._hung` reads whether the re-posed arm hangs on the bare body's joints: an
    arm still raised is turned away before the anchor is dressed again (before, it was dressed,
    ~0.3 s, and then turned away)."""
    from datagen.people import person as person_module
    from datagen.people.collide import as_placed
    from datagen.people.person import build_local_person

    body = body_model()
    recipe = _recipe("holding_hands")
    look = sample_look(Seeds(1).child("persons").child("person", 1), body, recipe.persons)
    waving = library_pose("waving", np.random.default_rng(0))
    anchor = as_placed(build_local_person(body, look, waving).placed(1, (0.0, 0.0), 0.0))
    anchor.look = look
    side = max(("left", "right"), key=lambda s: anchor.spec.joints3d[ia.WRIST[s], 2])
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    dressed = []

    def counted(body, bare):
        dressed.append(bare)
        return dress_body(body, bare)

    dress_body = person_module.dress_body
    monkeypatch.setattr(person_module, "dress_body", counted)
    monkeypatch.setattr(pairs, "dress_body", counted)
    # The arm is left as it is (raised): it does not hang.
    monkeypatch.setattr(pairs, "hang_arm", lambda motion, side, rng: motion)
    assert pairs._hung(body, Seeds(1).child("persons").child("person", 2).child("pose"), 2,
                       anchor, side, np.random.default_rng(0), room, [], [], recipe.persons,
                       0.05) is None
    assert dressed == []
    # Let hang (the draw of the test above that hangs), it is dressed once and hangs.
    monkeypatch.undo()
    monkeypatch.setattr(person_module, "dress_body", counted)
    monkeypatch.setattr(pairs, "dress_body", counted)
    hung = pairs._hung(body, Seeds(1).child("persons").child("person", 2).child("pose"), 2,
                       anchor, side, np.random.default_rng(1), room, [], [], recipe.persons,
                       0.05)
    assert hung is not None and pairs.hand_hangs(hung[0].spec, side)
    assert len(dressed) == 1
