"""The side hug (datagen/people/hugs.py): the partner's legs straight under its hips, and one
hug that holds -- the near arm behind the other's back, the palm on the far shoulder or blade,
a touch under 1 cm with nothing of either deeper than 1 cm inside the other (every mesh)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import hugs, motions
from datagen.people import interactions as ia
from datagen.people.person import sample_look
from datagen.people.placement import place_persons
from datagen.people.poses import library_pose
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)


def test_a_close_stance_puts_both_feet_under_the_hips_and_leaves_the_arms():
    body = body_model()
    look = sample_look(Seeds(3).child("person"), body, recipe_from_dict({}).persons)
    poser = motions.BodyPoser(body, look.phenotype.values)
    rng = np.random.default_rng(0)
    wide = [library_pose("standing", rng) for _ in range(8)]
    ankles = [poser.joints(m)[15:17] for m in wide]
    widest = wide[int(np.argmax([np.linalg.norm(np.subtract(*a)) for a in ankles]))]
    closed = hugs._close_stance(widest, np.random.default_rng(1))
    joints = poser.joints(closed)
    hips = np.linalg.norm(joints[11, :2] - joints[12, :2])
    assert np.linalg.norm(joints[15, :2] - joints[16, :2]) < hips + 0.08
    assert np.linalg.norm(joints[15, :2] - joints[16, :2]) < np.linalg.norm(
        np.subtract(*poser.joints(widest)[15:17])[:2])
    arms = slice(15, 21)  # the shoulders, elbows and wrists (body joints 16-21 less the pelvis)
    assert np.array_equal(closed.body[0, arms], widest.body[0, arms])


# Seed 7 of bench/hugs.py --motion library holds (measured; 4 of its 12 first seeds do), the palm on
# the far shoulder blade.
def test_a_side_hug_holds_with_the_arm_behind_the_others_back():
    recipe = recipe_from_dict({"persons": {
        "sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0, "pair_prob": 1.0,
        "pair_kinds": {"side_hug": 1.0}, "motion": {"library": 1.0, "prior": 0.0},
        "pose_families": {"standing": 1.0}}})
    room = box_room((6.0, 5.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    a, b = place_persons(recipe, room, Seeds(7).child("persons"), body_model(), count=2)
    side = b.contacts[0]["part"].split("_")[0]
    assert b.contacts == [{"with": a.id, "part": f"{side}_hand", "kind": "side_hug"}]
    assert a.contacts[0]["with"] == b.id and a.contacts[0]["part"] in ("shoulder", "back")
    gap, deepest = ia.contact(b, a, side)
    assert gap <= ia.CONTACT_M and deepest <= ia.MAX_DEPTH_M
    every = np.concatenate([m.vertices for m in a.meshes]).astype(float)
    assert cKDTree(every).query(ia.hand_vertices(b, side))[0].min() <= ia.CONTACT_M
    facing = np.array([np.cos(a.yaw), np.sin(a.yaw), 0.0])
    assert np.array([np.cos(b.yaw), np.sin(b.yaw), 0.0]) @ facing > 0.9  # side by side
    # The palm on the far half of the other's shoulders, the elbow behind its back there.
    near = min((5, 6), key=lambda j: np.linalg.norm((a.joints3d[j] - b.joints3d[11])[:2]))
    far = 11 - near
    palm = ia.palm_centre(b.joints3d, side)
    across = a.joints3d[far] - a.joints3d[near]
    assert (palm - a.joints3d[near]) @ across > 0.5 * across @ across
    elbow = b.joints3d[ia.ELBOW[side]]
    level = every[np.abs(every[:, 2] - elbow[2]) < 0.05]
    assert elbow @ facing < (level @ facing).min() + 0.02


def test_a_hugger_stands_about_upright():
    # Before, the hugger took the standing prior draw as it came, the spine bent forward up
    # to 35 degrees: its shoulders came down and forward, and the arm missed the other's back.
    from scipy.spatial.transform import Rotation

    from datagen.people.standing import PARTNER_MAX_BEND_DEG
    from datagen.recipe import Recipe

    body = body_model()
    cfg = Recipe().persons
    spine = [motions.sk.BODY_JOINTS.index(j) - 1 for j in ("spine1", "spine2", "spine3")]
    bends = []
    for seed in range(10):
        look = sample_look(Seeds(seed).child("look"), body, cfg)
        bare = hugs._close_body(body, look, cfg, np.random.default_rng(seed), "right",
                                np.random.default_rng(100 + seed))
        euler = Rotation.from_rotvec(bare.motion.body[0, spine]).as_euler("xyz", degrees=True)
        bends.append(float(euler[:, 0].sum()))
    assert max(bends) <= PARTNER_MAX_BEND_DEG + 0.5, bends
