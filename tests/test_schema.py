"""The shared schema coercer (datagen.schema), on a small schema of its own: every field kind,
the error naming the key path, inline sections, layering and the plain-data round trip."""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import pytest

from datagen.schema import (
    INLINE,
    SchemaError,
    Subset,
    build,
    key_path,
    overlay,
    to_data,
)


class MyError(SchemaError):
    pass


@dataclasses.dataclass(frozen=True)
class Shape:
    width: int = 4
    depth: float = 1.0


@dataclasses.dataclass(frozen=True)
class Loader:
    sizes: tuple[tuple[int, int], ...] = ((2, 3),)
    extras: dict[str, Any] = dataclasses.field(default_factory=dict)

    def check(self, path: str) -> None:
        if not self.sizes:
            raise SchemaError(f"{key_path(path, 'sizes')}: give at least one")


@dataclasses.dataclass(frozen=True)
class Item:
    path: str
    weight: float = 1.0
    tags: tuple[str, ...] | None = None


@dataclasses.dataclass(frozen=True)
class Top:
    items: tuple[Item, ...] = ()
    limit: int | None = 10
    mode: bool | Literal["auto"] = "auto"
    shape: Shape = dataclasses.field(default_factory=Shape)
    shape_overrides: Subset[Shape] = dataclasses.field(default_factory=dict)
    loader: Loader = dataclasses.field(default_factory=Loader, metadata=INLINE)


def test_build_coerces_every_field_kind():
    top = build(Top, {"items": [{"path": "a", "weight": 2, "tags": ["x"]}, {"path": "b"}], "limit": None,
                      "mode": True, "shape": {"depth": 3}, "shape_overrides": {"width": 8},
                      "sizes": [[5, 6], [7, 8]], "extras": {"any": [1, "two"]}})
    assert top.items == (Item("a", 2.0, ("x",)), Item("b"))
    assert isinstance(top.items[0].weight, float) and top.limit is None and top.mode is True
    assert top.shape == Shape(4, 3.0) and top.shape_overrides == {"width": 8}
    assert top.loader == Loader(sizes=((5, 6), (7, 8)), extras={"any": [1, "two"]})  # keys inlined
    assert build(Top, {}) == Top() and build(Top, {"mode": "auto"}).mode == "auto"


@pytest.mark.parametrize("data, message", [
    ({"limt": 3}, "limt: unknown key (allowed: extras, items, limit, mode, shape, shape_overrides, sizes)"),
    ({"items": [{"weight": 1}]}, "items[0].path: required key missing"),
    ({"items": [{"path": "a", "tags": "x"}]}, "items[0].tags: expected a list"),
    ({"items": {"path": "a"}}, "items: expected a list"),
    ({"limit": 2.5}, "limit: expected an integer, got 2.5"),
    ({"mode": "yes"}, "mode: expected true or false or 'auto', got 'yes'"),
    ({"mode": 1}, "mode: expected true or false or 'auto', got 1"),
    ({"shape": {"width": True}}, "shape.width: expected an integer, got True"),
    ({"shape": {"depth": float("nan")}}, "shape.depth: must be finite"),
    ({"shape_overrides": {"height": 1}}, "shape_overrides.height: unknown key (allowed: depth, width)"),
    ({"shape_overrides": {"width": "w"}}, "shape_overrides.width: expected an integer"),
    ({"sizes": [[1, 2, 3]]}, "sizes[0]: expected a list of 2 numbers"),
    ({"sizes": []}, "sizes: give at least one"),  # the inline section's check, at the parent's path
    ({"shape": 3}, "shape: expected a mapping, got int"),
])
def test_one_error_names_the_key_path(data, message):
    with pytest.raises(MyError) as err:  # check()'s generic SchemaError comes out as the caller's class
        build(Top, data, "", MyError)
    assert str(err.value).startswith(message), str(err.value)
    with pytest.raises(MyError, match=r"^top\."):  # under a root path
        build(Top, data, "top", MyError)


def test_top_level_must_be_a_mapping():
    with pytest.raises(SchemaError, match=r"^\(top level\): expected a mapping, got list"):
        build(Top, [])


def test_overlay_merges_sections_and_replaces_values():
    base = {"shape": {"width": 1, "depth": 2.0}, "shape_overrides": {"width": 3}, "sizes": [[1, 1]], "limit": 4}
    new = {"shape": {"depth": 5.0}, "shape_overrides": {"depth": 1.0}, "sizes": [[2, 2]], "unknown": 1}
    assert overlay(Top, base, new) == {"shape": {"width": 1, "depth": 5.0}, "shape_overrides": {"depth": 1.0},
                                       "sizes": [[2, 2]], "limit": 4, "unknown": 1}
    assert base["shape"] == {"width": 1, "depth": 2.0}  # inputs untouched


def test_to_data_round_trips_in_the_layout_build_reads():
    top = build(Top, {"items": [{"path": "a", "tags": ["x", "y"]}], "sizes": [[5, 6]], "shape_overrides": {"width": 2}})
    data = to_data(top)
    assert data["sizes"] == [[5, 6]] and "loader" not in data and data["items"][0]["tags"] == ["x", "y"]
    assert build(Top, data) == top
