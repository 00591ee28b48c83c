from pathlib import Path

import pytest

from datagen.recipe import Recipe, RecipeError, load_recipe, recipe_from_dict

ROOT = Path(__file__).resolve().parents[1]


def test_demo_recipe_loads_and_resolves_defaults():
    recipe = load_recipe(ROOT / "manifests" / "demo.yaml")
    assert recipe.name == "demo"
    assert recipe.num_shards == -(-recipe.scenes // recipe.scenes_per_shard)
    resolved = recipe.to_dict()
    assert resolved["render"] == {"preset": "default", "samples": recipe.render.samples,
                                  "denoise": True, "device": "auto", "rgb_format": "png8"}
    assert recipe_from_dict(resolved) == recipe  # the resolved recipe is itself a valid recipe


def test_sha256_depends_on_content_only():
    a = recipe_from_dict({"name": "x", "seed": 3})
    b = recipe_from_dict({"seed": 3, "name": "x"})
    c = recipe_from_dict({"name": "x", "seed": 4})
    assert a.sha256() == b.sha256() != c.sha256()


@pytest.mark.parametrize("data, message", [
    ({"scenez": 3}, "recipe.scenez: unknown key"),
    ({"cameras": {"fov": 3}}, "recipe.cameras.fov: unknown key"),
    ({"scenes": "many"}, "recipe.scenes: expected an integer"),
    ({"scenes": 2.5}, "recipe.scenes: expected an integer"),
    ({"render": {"denoise": "yes"}}, "recipe.render.denoise: expected true or false"),
    ({"room": {"height": [3.0, 2.5]}}, "recipe.room.height: need"),
    ({"room": {"clutter": [1.0]}}, "recipe.room.clutter: expected a list of 2"),
    ({"room": {"types": {"garage": 1.0}}}, "recipe.room.types.garage: unknown name"),
    ({"room": {"types": {"living": -1.0}}}, "recipe.room.types.living: weight must be >= 0"),
    ({"room": {"area_m2": {"living": [30.0, 10.0]}}}, "recipe.room.area_m2.living: need"),
    ({"room": {"apartment_prob": 1.5}}, "recipe.room.apartment_prob: must be in"),
    ({"cameras": {"views": 0}}, "recipe.cameras.views: must be in"),
    ({"persons": {"count": [3, 1]}}, "recipe.persons.count"),
    ({"name": "bad name!"}, "recipe.name"),
    ({"room": 5}, "recipe.room: expected a mapping"),
    ({"render": {"preset": "ultra"}}, "recipe.render.preset: unknown preset 'ultra'"),
    ({"render": {"device": "tpu"}}, "recipe.render.device: must be one of auto, cpu, gpu"),
    ({"render": {"rgb_format": "jpg"}}, "recipe.render.rgb_format: must be one of"),
])
def test_bad_values_name_the_key(data, message):
    with pytest.raises(RecipeError, match=message.replace(".", r"\.").replace("[", r"\[")):
        recipe_from_dict(data)


def test_bad_yaml_file_names_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenes: [1, 2\n")
    with pytest.raises(RecipeError, match="bad.yaml: not valid YAML"):
        load_recipe(bad)
    with pytest.raises(RecipeError, match="cannot read recipe"):
        load_recipe(tmp_path / "missing.yaml")


def test_yaml_cannot_construct_python_objects(tmp_path):
    evil = tmp_path / "evil.yaml"
    evil.write_text("name: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(RecipeError, match="not valid YAML"):
        load_recipe(evil)


def test_defaults_are_valid():
    Recipe().check()


@pytest.mark.parametrize("content, message", [
    (b"", "empty.yaml: empty recipe"),
    (b"# nothing but a comment\n\n", "empty.yaml: empty recipe"),
    ("name: caf\xe9\n".encode("latin-1"), r"empty.yaml: not UTF-8 text \(byte 0xe9 at offset 9\)"),
    (b"name: a\nscenes: 2\nscenes: 3\n", r"empty.yaml: duplicate key recipe\.scenes \(line 3; first on line 2\)"),
    (b"cameras:\n  views: 2\n  width: 64\n  views: 3\n",
     r"duplicate key recipe\.cameras\.views \(line 4; first on line 2\)"),
])
def test_unusable_recipe_files_are_one_error_each(tmp_path, content, message):
    path = tmp_path / "empty.yaml"
    path.write_bytes(content)
    with pytest.raises(RecipeError, match=message) as caught:
        load_recipe(path)
    assert "\n" not in str(caught.value)


def test_an_explicit_empty_mapping_and_a_bom_still_load(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_bytes(b"{}\n")
    assert load_recipe(path) == Recipe()
    path.write_bytes("\ufeffname: bom\n".encode())
    assert load_recipe(path).name == "bom"
    # A key a merge (<<) brings in may be overridden: that is no duplicate (the recipe then
    # fails only on its unknown key "base").
    path.write_bytes(b"base: &b {views: 2}\ncameras:\n  <<: *b\n  views: 3\n")
    with pytest.raises(RecipeError, match=r"recipe\.base: unknown key"):
        load_recipe(path)
