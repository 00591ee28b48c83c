"""Things in people's hands: which holds hold what, a phone resting on the palm, a box fitting
between the palms, neither sunk into the holder more than 1 cm, and their scene-JSON records."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial import ConvexHull, cKDTree

from datagen.humans import body_model
from datagen.people import garments as gm
from datagen.people import prior as pp
from datagen.people import props as pr
from datagen.people.person import build_local_person, held_props, look_of, sample_look
from datagen.people.regions import body_regions
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds

STILL = np.zeros((21, 3))


def test_holds_follow_the_prior_s_choices():
    def kinds(meta):
        return [(h.kind, h.hand) for h in pr.held({"family": "prior", **meta}, STILL, "left")]

    assert kinds({"arms": "box", "left_arm": "carry", "right_arm": "carry"}) == [("box", "both")]
    assert kinds({"arms": "book"}) == [("book", "both")]
    assert kinds({"arms": "photo"}) == [("phone", "both")]
    assert kinds({"arms": "texting", "left_arm": "cup", "right_arm": "cup"}) == [("phone", "left")]
    assert kinds({"arms": "own", "left_arm": "down", "right_arm": "cup"}) == [("cup", "right")]
    assert kinds({"arms": "own", "left_arm": "phone", "right_arm": "cup"}) == [
        ("phone", "left"), ("cup", "right")]
    assert kinds({"arms": "own", "left_arm": "cup", "right_arm": "cup"}) == [("cup", "left")]
    assert kinds({"arms": "crossed", "left_arm": "folded", "right_arm": "folded"}) == []
    # A walker's busy arm is the one whose elbow bends (the other swings).
    bent = STILL.copy()
    bent[18] = [0.0, -2.4, 0.0]  # right_elbow (body joint 19)
    assert pr.held({"family": "prior", "activity": "walking", "accent": "phone"}, bent) == [
        pr.Hold("phone", "right", "ear")]
    assert pr.held({"family": "standing"}, STILL) == []  # library poses hold nothing
    # A hand bent to touch someone puts nothing in it.
    assert kinds({"arms": "own", "left_arm": "phone", "right_arm": "cup", "reach": "left"}) == [
        ("cup", "right")]
    assert kinds({"arms": "box", "reach": "right"}) == []


def test_the_props_stream_draws_every_kind_the_same_whatever_the_pose():
    a = pr.sample_props(np.random.default_rng(3))
    b = pr.sample_props(np.random.default_rng(3))
    assert set(a) == set(pr.PROP_KINDS) and a == b
    assert 0.14 < a["phone"].size[1] < 0.17 and a["phone"].size[2] < 0.01  # ~7 x 15 x 0.8 cm


def _holding(hold: str, want: str):
    """The first prior pose from seed 0 on whose ``hold`` (the prior's "arms") builds its thing,
    on one adult; (person, its motion)."""
    body = body_model()
    seeds = Seeds(11).child("person", 1)
    look = sample_look(seeds, body, PersonsRecipe(age_mix={"adult": 1.0}))
    tried = 0
    for k in range(3000):
        motion = pp.prior_pose(np.random.default_rng(k), activity="standing")
        if motion.meta.get("arms") != hold:
            continue
        person = build_local_person(body, look, motion)
        if any(r["kind"] == want for r in person.props):
            return person, look
        tried += 1
        assert tried < 4, f"no {want} built in {tried} {hold} poses"
    pytest.fail(f"no {hold} pose in 3000 draws")


def _depth_inside(hull_points: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) how deep each of ``points`` is inside the convex hull of ``hull_points`` (< 0
    outside)."""
    eq = ConvexHull(hull_points).equations
    return -(points @ eq[:, :3].T + eq[:, 3]).max(axis=1)


def _holder_points(person) -> np.ndarray:
    return np.concatenate([m.vertices[:m.surface_vertex_count()] for m in person.meshes
                           if m.role != "prop"]).astype(float)


def test_a_phone_looked_at_rests_on_the_palm_of_its_hand():
    person, _ = _holding("texting", "phone")
    record = next(r for r in person.props if r["kind"] == "phone")
    phone = np.concatenate([m.vertices for m in person.meshes if m.name.startswith("phone")])
    assert {m.role for m in person.meshes if m.name.startswith("phone")} == {"prop"}
    depth = _depth_inside(phone.astype(float), _holder_points(person))
    assert depth.max() <= pr.HOLDER_DEPTH_M + 1e-4, depth.max()
    regions = body_regions(body_model())
    side = "L" if record["hand"] == "left" else "R"
    hand = person.meshes[0].vertices[regions.is_(f"hand.{side}")].astype(float)
    gap = cKDTree(hand).query(phone.astype(float))[0].min()
    assert gap < pr.MAX_GAP_M + 0.005, gap
    extent = np.sort(np.ptp(phone, axis=0))
    assert extent[-1] > 0.1  # a 15 cm slab, not a speck


def test_a_box_fits_between_the_palms_and_both_hands_touch_it():
    person, _ = _holding("box", "box")
    box = np.concatenate([m.vertices for m in person.meshes if m.name == "box"]).astype(float)
    depth = _depth_inside(box, _holder_points(person))
    assert depth.max() <= pr.HOLDER_DEPTH_M + 1e-4, depth.max()
    regions = body_regions(body_model())
    body = person.meshes[0].vertices.astype(float)
    for side in ("L", "R"):
        hand = body[regions.is_(f"hand.{side}")]
        assert _depth_inside(box, hand).max() > -0.01, side  # touching: within 1 cm of it
    record = next(r for r in person.props if r["kind"] == "box")
    assert record["hand"] == "both"


def test_held_things_reach_the_scene_json_but_not_the_accessories():
    person, look = _holding("book", "book")
    spec = person.placed(3, (1.0, 2.0), 0.4)
    out = spec.to_json()
    assert [p["kind"] for p in out["props"]] == ["book"]
    record = out["props"][0]
    assert record["hand"] == "both" and "open" in record and len(record["centre"]) == 3
    book = np.concatenate([m.vertices for m in spec.meshes if m.role == "prop"])
    assert np.allclose(record["centre"], 0.5 * (book.min(axis=0) + book.max(axis=0)), atol=1e-3)
    assert "book" not in spec.accessories
    simple = look_of(Seeds(11).child("person", 1), look.phenotype,
                     gm.Outfit("tshirt", "trousers", False, True), "short", simple=True)
    assert simple.props is None
    assert held_props(simple, person.motion) == []
    assert held_props(dataclasses.replace(look, props=None), person.motion) == []


def test_a_phone_at_the_ear_is_beside_the_head_never_before_the_face():
    # The "phone" gesture bends the elbow up to the head; about one in ten of the prior's draws
    # puts that hand before the face, where a phone on the palm read as a flat thing held up
    # before the eyes. Measured on the posed keypoints: nearer that side's ear than the nose.
    body = body_model()
    look = sample_look(Seeds(11).child("person", 1), body, PersonsRecipe(age_mix={"adult": 1.0}))
    at_ear, tried = 0, 0
    for k in range(4000):
        motion = pp.prior_pose(np.random.default_rng(k), activity="standing")
        sides = [s for s in ("left", "right") if motion.meta.get(f"{s}_arm") == "phone"]
        if motion.meta.get("arms") != "own" or not sides:
            continue
        tried += 1
        person = build_local_person(body, look, motion)
        phone = [m.vertices for m in person.meshes if m.name.startswith("phone")]
        if phone:
            centre = np.concatenate(phone).astype(float).mean(axis=0)
            ear = person.joints[3 if sides[0] == "left" else 4]
            assert np.linalg.norm(centre - ear) < np.linalg.norm(centre - person.joints[0]), k
            at_ear += 1
        if tried == 14:
            break
    assert at_ear >= 5, (at_ear, tried)
