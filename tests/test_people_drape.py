"""Hanging garments stay on the person in folded poses (datagen/people/drape.py): the crease
walk that takes cloth out of a fold once carried hem points of a crouching coat 0.5-3.7 m off
the body, and a sitting coat 0.5 m along the floor."""

import pytest
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import garments as gm
from datagen.people.catalogue import pose_family
from datagen.people.person import build_local_person, look_of, sample_look
from datagen.people.poses import library_pose
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds

# Hem, tail and sleeve points hang this far (m) from the nearest skin at most in these poses
# (a crouching coat's hem on the floor in front of the shins: ~0.25 m).
FARTHEST_M = 0.35


def _dressed(family: str, outfit: gm.Outfit, seeds: Seeds):
    body = body_model()
    phenotype = sample_look(seeds, body, PersonsRecipe()).phenotype
    look = look_of(seeds, phenotype, outfit, "short")
    return build_local_person(body, look, library_pose(family, seeds.rng("pose")),
                              loose_ok=pose_family(family).upright)


@pytest.mark.parametrize(("family", "seeds"), [
    ("crouching", Seeds(3).child("closeup", 4)),  # a coat's tail 1.09 m out, its dress 0.61 m
    ("sitting", Seeds(101).child("closeup", 1)),  # the coat's tail 0.52 m out along the floor
])
def test_a_folded_pose_keeps_its_dress_and_coat_on_the_body(family, seeds):
    person = _dressed(family, gm.Outfit(None, None, True, True, "coat"), seeds)
    body = person.meshes[0]
    assert body.role == "body"
    skin = body.vertices.astype(float)
    tree = cKDTree(skin)
    floor = float(skin[:, 2].min())
    for part in person.meshes[1:]:
        if part.role != "garment" or part.name == "shoes":
            continue
        v = part.vertices.astype(float)
        far = float(tree.query(v)[0].max())
        assert far < FARTHEST_M, f"{family}/{part.name}: a vertex {far:.2f} m off the body"
        assert v[:, 2].min() > floor - 0.001, f"{family}/{part.name}: below the floor"
