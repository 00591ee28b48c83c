"""The seed rule (docs/architecture.md): every stage draws from its own stream, so one extra draw in
one stage leaves every other stage's output bit-identical."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

import datagen.scene
from datagen.recipe import recipe_from_dict
from datagen.scene import build_scene
from datagen.seeds import Seeds

RECIPE = recipe_from_dict({"name": "streams", "seed": 5, "scenes": 4,
                           "persons": {"count": [2, 3]}, "cameras": {"views": 3}})
INDEX = 1
# The camera test's scene: its first draw holds with and without the extra camera draw (a
# camera stage that fails redraws the whole scene, ``attempt``, room included; scene 1's first
# draw fails at the cameras, and the extra draw makes it hold).
CAMERA_INDEX = 2


def test_streams_are_reproducible_and_independent_of_request_order():
    a = Seeds(123)
    first = a.rng("layout").random(4)
    a.rng("cameras").random(100)  # another stage drawing in between changes nothing
    np.testing.assert_array_equal(Seeds(123).rng("layout").random(4), first)
    np.testing.assert_array_equal(a.child("room").rng("layout").random(2),
                                  a.rng("room", "layout").random(2))
    assert not np.array_equal(a.rng("lighting").random(4), first)
    assert not np.array_equal(Seeds(124).rng("layout").random(4), first)
    # "1" and 1 are different path elements; so are ("a", "b") and ("ab",).
    assert a.rng("person", 1).random() != a.rng("person", "1").random()
    assert a.rng("a", "b").random() != a.rng("ab").random()
    assert 0 <= a.integer("render") < 2 ** 31
    assert a.integer("render") == Seeds(123).integer("render") != a.integer("render2")


def test_a_stream_is_numpys_seed_sequence_of_the_seed_and_path_words():
    """The derivation of SEED_SCHEME: the scene seed's low and high 32-bit words, then four
    BLAKE2b words per path element, as numpy's entropy list, so every recorded dataset's
    streams stay what they were however the words are handed over."""
    def words(tag: str) -> list[int]:
        digest = hashlib.blake2b(tag.encode(), digest_size=16).digest()
        return [int.from_bytes(digest[k:k + 4], "little") for k in range(0, 16, 4)]

    seed = (7 << 40) + 12345
    entropy = [seed & 0xFFFFFFFF, seed >> 32, *words("s:room"), *words("s:piece"),
               *words("i:3")]
    want = np.random.default_rng(np.random.SeedSequence(entropy)).random(5)
    node = Seeds(seed).child("room")
    for _ in range(2):  # the node's words assembled once and reused
        np.testing.assert_array_equal(node.rng("piece", 3).random(5), want)
    np.testing.assert_array_equal(Seeds(seed).rng("room", "piece", 3).random(5), want)
    state = np.random.SeedSequence(entropy).generate_state(2, np.uint32)
    assert node.integer("piece", 3) == ((int(state[0]) << 32) | int(state[1])) & (2 ** 31 - 1)


def test_bad_path_element_is_refused():
    with pytest.raises(TypeError, match="str or int"):
        Seeds(1).rng(1.5)
    with pytest.raises(TypeError, match="str or int"):
        Seeds(1).child(True)


def _fingerprint(part) -> str:
    """A hash of everything a stage produced: its JSON and every mesh array."""
    h = hashlib.sha256(repr(part.to_json()).encode())
    for mesh in getattr(part, "meshes", []):
        for name in ("vertices", "faces"):
            h.update(np.ascontiguousarray(getattr(mesh, name)).tobytes())
    return h.hexdigest()


def _stages(spec) -> dict[str, str]:
    return {"room": _fingerprint(spec.room),
            "persons": [_fingerprint(p) for p in spec.persons],
            "cameras": [repr(c.to_json()) for c in spec.cameras],
            "render": spec.render_seed}


@pytest.fixture(scope="module")
def reference():
    return _stages(build_scene(RECIPE, INDEX))


def test_extra_draw_in_the_cameras_changes_only_the_cameras(monkeypatch):
    reference = _stages(build_scene(RECIPE, CAMERA_INDEX))
    original = datagen.scene.place_cameras

    def drawing_first(cfg, room, persons, rng):
        rng.random()
        return original(cfg, room, persons, rng)

    monkeypatch.setattr(datagen.scene, "place_cameras", drawing_first)
    changed = _stages(build_scene(RECIPE, CAMERA_INDEX))
    assert changed["cameras"] != reference["cameras"], "the extra draw reached the cameras"
    for stage in ("room", "persons", "render"):
        assert changed[stage] == reference[stage], stage


def _drawing(original, where: str):
    """``original`` with one extra draw from its generator argument, before or after its work."""
    def wrapped(rng, *args, **kwargs):
        if where == "before":
            rng.random()
        out = original(rng, *args, **kwargs)
        if where == "after":
            rng.random()
        return out
    return wrapped


# (module, sampler) of stages across the scene, each called with its generator first and by
# module attribute, so the test can wrap it.
STAGES = [
    ("datagen.rooms.build", "sample_plan"),          # the floor plan
    ("datagen.rooms.build", "_shell_materials"),     # walls, floors, ceilings
    ("datagen.rooms.furniture", "sample_bed"),       # one furniture piece
    ("datagen.rooms.furniture", "sample_curtain"),
    ("datagen.rooms.furniture", "sample_kitchen_counter"),  # in the second room
    ("datagen.people.person", "sample_skin"),        # one person stage
    ("datagen.people.garments", "sample_garment"),
    ("datagen.people.hair", "sample_hair"),
]


@pytest.mark.parametrize(("module", "name"), STAGES)
def test_extra_draw_after_a_stage_changes_nothing(monkeypatch, reference, module, name):
    """With one stream shared by all stages, each of these would move every later draw."""
    import importlib

    target = importlib.import_module(module)
    calls = []

    def counted(original):
        def wrapped(rng, *args, **kwargs):
            calls.append(name)
            return original(rng, *args, **kwargs)
        return wrapped

    monkeypatch.setattr(target, name, counted(_drawing(getattr(target, name), "after")))
    assert _stages(build_scene(RECIPE, INDEX)) == reference
    assert calls, f"{module}.{name} is not on the scene's path: pick a stage that runs"


def test_extra_draw_before_the_hair_changes_only_hair(monkeypatch, reference):
    from datagen.people import hair

    monkeypatch.setattr(hair, "sample_hair", _drawing(hair.sample_hair, "before"))
    spec = build_scene(RECIPE, INDEX)
    changed = _stages(spec)
    assert changed["room"] == reference["room"] and changed["render"] == reference["render"]
    assert changed["persons"] != reference["persons"], "the extra draw reached the hair"
    # Where a person stands can follow from their hair (collisions): that is data flow. What
    # each person is drawn to be, apart from the hair, cannot.
    base = build_scene(RECIPE, INDEX)
    for p, q in zip(spec.persons, base.persons):
        for key in ("phenotype", "clothing"):
            assert p.to_json()[key] == q.to_json()[key], key
