"""One catalogue each: room types (datagen/rooms/catalogue.py, which the programs furnish exactly)
and material kinds (datagen.spec.MATERIAL_KINDS, which the Blender backend builds exactly)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from datagen.rooms import catalogue, layout, programs
from datagen.spec import MATERIAL_KINDS, Material

ROOT = Path(__file__).resolve().parents[1]


def _shader_families() -> list[str]:
    """The keys of ``_BUILDERS`` in the Blender material module, read without importing bpy."""
    tree = ast.parse((ROOT / "datagen/blender/materials.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "_BUILDERS" for t in node.targets):
            return [ast.literal_eval(k) for k in node.value.keys]
    raise AssertionError("datagen/blender/materials.py has no _BUILDERS dict")


def test_blender_builds_exactly_the_material_kinds():
    families = _shader_families()
    assert len(families) == len(set(families))
    assert set(families) == set(MATERIAL_KINDS)


def test_material_rejects_an_unknown_kind():
    for kind in MATERIAL_KINDS:
        assert Material((0.5,) * 3, (0.4,) * 3, 0.1, 0.5, kind=kind).kind == kind
    with pytest.raises(ValueError, match="'velvet'.*plaster"):
        Material((0.5,) * 3, (0.4,) * 3, 0.1, 0.5, kind="velvet")


def test_programs_furnish_exactly_the_catalogued_room_types():
    assert set(programs.PROGRAMS) == set(catalogue.ROOM_TYPES)
    assert len(set(catalogue.ROOM_TYPES)) == len(catalogue.ROOM_TYPES)
    assert set(catalogue.LARGE_TYPES) | set(catalogue.APARTMENT_TYPES) == set(catalogue.ROOM_TYPES)
    assert not set(catalogue.LARGE_TYPES) & set(catalogue.APARTMENT_TYPES)
    assert layout.LARGE_TYPES is catalogue.LARGE_TYPES


def test_the_recipe_validates_against_the_catalogue():
    from datagen import recipe

    assert tuple(recipe.ROOM_TYPES) == catalogue.ROOM_TYPES
    assert set(recipe.RoomRecipe().types) <= set(catalogue.ROOM_TYPES)
    assert set(recipe.RoomRecipe().area_m2) == set(catalogue.ROOM_TYPES)


def test_the_catalogue_imports_without_the_engine():
    code = ("import sys, datagen.rooms.catalogue; "
            "print(sorted(m for m in ('numpy', 'shapely', 'scipy', 'datagen.rooms.build') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
