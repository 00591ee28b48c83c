"""Bags on bodies of every size: a small child's backpack sits on its back under the shoulders
(the template's heights mapped onto the child's torso), not where an adult's would be."""

import dataclasses

from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import bags as bg
from datagen.people import garments as gm
from datagen.people.person import build_local_person, look_of, sample_look
from datagen.people.poses import angles_motion, empty_angles
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds
from datagen.spec import Material


def test_a_three_year_old_s_backpack_sits_on_its_back_with_straps_over_the_shoulders():
    body = body_model()
    recipe = PersonsRecipe(age_mix={"child": 1.0})
    seeds = next(s for s in (Seeds(3).child("person", k) for k in range(60))
                 if sample_look(s, body, recipe).phenotype.years < 4.5)
    phenotype = sample_look(seeds, body, recipe).phenotype
    look = look_of(seeds, phenotype, gm.Outfit("tshirt", "trousers", False, True), "short")
    grey = Material((0.2, 0.2, 0.22), (0.15, 0.15, 0.16), 0.003, 0.7)
    # A child's backpack as sample_bag draws it: 0.8 of an adult's 30 x 39 x 14 cm.
    look = dataclasses.replace(look, bag=bg.BagParams("backpack", (0.24, 0.31, 0.11), 0, grey,
                                                      grey))
    # The close-ups' rest pose: arms out.
    person = build_local_person(body, look, angles_motion("standing", empty_angles(), 0.0, 1,
                                                          30.0))
    parts = {m.name: m for m in person.meshes}
    skin = parts[person.meshes[0].name].vertices.astype(float)
    pack = parts["backpack"].vertices.astype(float)
    strap = parts["backpack_strap"].vertices.astype(float)
    joints = dict(zip(body.joint_names, person.joints))
    shoulders = 0.5 * (joints["left_shoulder"] + joints["right_shoulder"])
    hips = 0.5 * (joints["left_hip"] + joints["right_hip"])
    assert hips[2] < pack[:, 2].max() < shoulders[2], (pack[:, 2].max(), shoulders, hips)
    assert pack[:, 2].min() > hips[2] - 0.12
    assert pack[:, 2].max() - pack[:, 2].min() < 0.8 * (shoulders[2] - hips[2]) + 0.1
    # On the back: its front 2.5 cm or less from the skin behind the child.
    gap = cKDTree(skin).query(pack)[0]
    assert gap.min() < 0.025, gap.min()
    assert pack[:, 1].mean() > shoulders[1]  # behind (the person faces -y)
    # The straps lie on the shoulders: on each side, strap above the shoulder joints' height
    # between the neck and the shoulder joint, in front of and behind it (over the top).
    neck = shoulders
    for sx, side in ((1.0, "left"), (-1.0, "right")):
        top = joints[f"{side}_shoulder"]
        on = strap[(strap[:, 0] - neck[0]) * sx > 0]
        over = on[(on[:, 2] > top[2]) & ((on[:, 0] - neck[0]) * sx < (top[0] - neck[0]) * sx)]
        assert len(over), side
        assert over[:, 1].min() < top[1] < over[:, 1].max(), side
