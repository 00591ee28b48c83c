"""People's random streams and two-step generators: an extra draw in one stage changes no other
stage; building garments and hair from their parameters is deterministic and draws nothing."""

import dataclasses

import numpy as np
import pytest

from datagen.humans import body_model
from datagen.people import face as fc
from datagen.people import garments as gm
from datagen.people import hair as hr
from datagen.people import hands as hd
from datagen.people import person as person_module
from datagen.people.catalogue import GARMENTS, HAIR_STYLES
from datagen.people.person import build_local_person, look_of, sample_look
from datagen.people.placement import place_persons
from datagen.people.poses import library_pose
from datagen.people.regions import BodySurface, body_regions, vertex_normals
from datagen.people.retarget import anny_world_rotations
from datagen.recipe import MotionRecipe, PersonsRecipe, Recipe
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.6)


@pytest.fixture(scope="module")
def body():
    return body_model()


def _with_extra_draw(sampler, calls=None):
    """``sampler`` drawing one more number from its generator first (on the call numbers in
    ``calls``, counting from 1; on every call when None)."""
    count = [0]

    def wrapped(rng, *args, **kwargs):
        count[0] += 1
        if calls is None or count[0] in calls:
            rng.random()
        return sampler(rng, *args, **kwargs)
    return wrapped


def _parts(look):
    return {"phenotype": look.phenotype, "skin": look.skin, "outfit": look.outfit,
            "garments": look.garments, "hair": look.hair, "expression": look.expression,
            "hands": look.hands, "watch": look.watch, "eyes": look.eyes}


# (stage, module, sampler name): the samplers sample_look calls, each on its own stream.
SAMPLERS = [("skin", person_module, "sample_skin"), ("garments", gm, "sample_garment"),
            ("hair", hr, "sample_hair"), ("expression", fc, "sample_expression"),
            ("hands", hd, "sample_hand_pose"), ("eyes", fc, "sample_eyes")]


# Parts that follow a stage's output as data, not through its stream: the iris colours on
# offer depend on the skin tone.
FOLLOWS = {"skin": ("eyes",)}


@pytest.mark.parametrize("stage,module,name", SAMPLERS, ids=[s[0] for s in SAMPLERS])
def test_an_extra_draw_in_one_look_stage_changes_no_other(body, monkeypatch, stage, module,
                                                          name):
    people = [Seeds(21).child("person", pid) for pid in range(1, 9)]
    before = [_parts(sample_look(s, body, PersonsRecipe())) for s in people]
    monkeypatch.setattr(module, name, _with_extra_draw(getattr(module, name)))
    after = [_parts(sample_look(s, body, PersonsRecipe())) for s in people]
    changed = 0
    for old, new in zip(before, after):
        for part in old:
            if part != stage and part not in FOLLOWS.get(stage, ()):
                assert new[part] == old[part], f"an extra {stage} draw changed the {part}"
        changed += new[stage] != old[stage]
    # The patch took: the stage itself changed (bald hair draws nothing, so not always).
    assert changed >= len(people) - 2


def test_each_garment_has_its_own_stream(body, monkeypatch):
    # An extra draw when choosing the outfit may change which garments are worn, but a garment
    # worn either way keeps its fabric, cut and thickness.
    people = [Seeds(22).child("person", pid) for pid in range(1, 13)]
    before = [sample_look(s, body, PersonsRecipe()) for s in people]
    monkeypatch.setattr(gm, "sample_outfit", _with_extra_draw(gm.sample_outfit))
    after = [sample_look(s, body, PersonsRecipe()) for s in people]
    kept = 0
    for old, new in zip(before, after):
        assert (new.phenotype, new.skin, new.hair) == (old.phenotype, old.skin, old.hair)
        old_params = {g.kind: g for g in old.garments}
        for g in new.garments:
            if g.kind in old_params:
                assert g == old_params[g.kind]
                kept += 1
    assert kept > 0 and any(o.outfit != n.outfit for o, n in zip(before, after))


def _room():
    return box_room((6.0, 5.0, 2.7), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))


def _people(seed, recipe=None):
    return place_persons(recipe or Recipe(), _room(), Seeds(seed), body_model(), count=3)


def _look_fields(p):
    return (p.phenotype, p.body, p.clothing, p.hair)


def _pose_fields(p):
    return (p.pose["family"], p.pose["smpl_axis_angle"])


def _meshes(p, role=None):
    return [m.vertices for m in p.meshes if role is None or m.role == role]


def _same_arrays(a, b):
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_an_extra_hair_draw_for_person_2_changes_only_person_2s_hair(monkeypatch):
    seed = 5
    before = _people(seed)
    assert before[1].hair != "bald"
    monkeypatch.setattr(hr, "sample_hair", _with_extra_draw(hr.sample_hair, calls={2}))
    after = _people(seed)
    assert len(after) == len(before) == 3
    first_before, first_after = before[0], after[0]
    assert _same_arrays(_meshes(first_before), _meshes(first_after)), "person 1 changed"
    assert first_before.position == first_after.position
    # Persons 2 and 3 keep their looks (person 2 but its hair's cut and colour) and poses;
    # where they stand may follow the changed hair mesh (the collision checks), nothing else.
    for old, new in zip(before[1:], after[1:]):
        assert _look_fields(new) == _look_fields(old)
        assert _pose_fields(new) == _pose_fields(old)
    assert not _same_arrays(_meshes(before[1], "hair"), _meshes(after[1], "hair"))


def test_an_extra_pose_draw_changes_poses_but_no_look(monkeypatch):
    seed = 6

    def library_pose_drawing_more(family, rng, **kwargs):
        rng.random()
        return library_pose(family, rng, **kwargs)

    # Library poses only (no parametric prior), so every pose goes through library_pose. No
    # pairs: a partner who holds an adult's hand is redrawn as a child (its own "child" stream),
    # so whether that kind happens, which poses decide, changes that partner's look by design.
    recipe = Recipe()
    recipe = dataclasses.replace(recipe, persons=dataclasses.replace(
        recipe.persons, motion=MotionRecipe(prior=0.0), pair_prob=0.0, touch_pair_prob=0.0))
    before = _people(seed, recipe)
    monkeypatch.setattr(person_module, "library_pose", library_pose_drawing_more)
    after = _people(seed, recipe)
    assert len(after) == len(before) == 3
    for old, new in zip(before, after):
        assert _look_fields(new) == _look_fields(old)
        assert new.pose["smpl_axis_angle"] != old.pose["smpl_axis_angle"]


def _surface(body, family, seed, phenotype):
    rest = body.rest(phenotype)
    rot = anny_world_rotations(library_pose(family, np.random.default_rng(seed)),
                               body.bone_labels, body.bone_parents, rest.bone_poses)
    posed = body.pose(rest, rot)
    v = posed.vertices[0]
    head = body.bone_labels.index("head")
    head_transform = posed.bone_poses[0, head] @ np.linalg.inv(rest.bone_poses[head])
    return BodySurface(v, vertex_normals(v, body.faces), body_regions(body), body.face_uv,
                       rest.vertices, head_transform)


def test_building_garments_and_hair_is_deterministic_and_draws_nothing(body):
    phenotype = {k: 0.5 for k in body.phenotype_labels}
    standing = _surface(body, "standing", 1, phenotype)
    sitting = _surface(body, "sitting", 2, phenotype)
    rng = np.random.default_rng(7)
    garments = [gm.sample_garment(rng, name) for name in GARMENTS]
    hairs = [hr.sample_hair(rng, style, "adult") for style in HAIR_STYLES]
    global_state = np.random.get_state()[1].copy()
    for params in garments:
        for loose_ok in (True, False):
            once = gm.build_garment(params, standing, loose_ok)
            again = gm.build_garment(params, standing, loose_ok)
            assert once, params.kind
            for a, b in zip(once, again, strict=True):
                assert a.name == b.name and a.material is params.material
                np.testing.assert_array_equal(a.vertices, b.vertices)
                np.testing.assert_array_equal(a.faces, b.faces)
        # The same parameters cut the shells on the same body vertices in any pose.
        fitted, other = gm.build_garment(params, standing, False), gm.build_garment(
            params, sitting, False)
        for a, b in zip(fitted, other, strict=True):
            np.testing.assert_array_equal(a.faces, b.faces)
            assert not np.array_equal(a.vertices, b.vertices)
        skirt = gm.build_garment(params, standing, True)[-1]
        if params.drape is not None:  # hangs on an upright pose, fitted otherwise
            fitted = gm.build_garment(params, standing, False)[-1]
            assert skirt.name == fitted.name == params.drape.name
            assert len(skirt.vertices) != len(fitted.vertices)
    for params in hairs:
        once, again = hr.build_hair(params, standing), hr.build_hair(params, standing)
        assert len(once) == len(again) == {"bald": 0, "ponytail": 2, "bun": 2,
                                                "braids": 2}.get(params.style, 1)
        for a, b in zip(once, again):
            assert a.role == "hair"
            np.testing.assert_array_equal(a.vertices, b.vertices)
    assert np.array_equal(np.random.get_state()[1], global_state), "the global RNG was used"


def test_a_person_is_a_pure_function_of_its_look_and_motion(body):
    seeds = Seeds(8).child("person", 1)
    look = look_of(seeds, sample_look(seeds, body, PersonsRecipe()).phenotype,
                   gm.Outfit("jacket", "skirt", False, True), "ponytail")
    motion = library_pose("walking", seeds.rng("pose"))
    a = build_local_person(body, look, motion)
    b = build_local_person(body, dataclasses.replace(look), motion)
    names = [m.name for m in a.meshes]
    assert names == [m.name for m in b.meshes]
    assert names[0] == "body" and {"jacket", "skirt"} <= set(names)
    assert _same_arrays([m.vertices for m in a.meshes], [m.vertices for m in b.meshes])
    np.testing.assert_array_equal(a.joints, b.joints)
