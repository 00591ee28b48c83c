"""Parametric clutter (issue 18): small objects for tables, shelves, counters, beds, floors and
walls, in the furniture generators' two steps (sample -> parameters -> build), bpy-free.

:data:`CLUTTER` maps each category name (written to the scene JSON) to its
:class:`~datagen.rooms.clutter.base.ClutterKind`: where it may stand, the room types it suits
and its sampler ``sample(rng, style) -> ClutterParams``. Parameters know their ``size`` without
building, a ``key()`` shared by identical parameters (one prototype, linked duplicates) and
``build() -> Piece``. Families live in their own modules (tableware, books, ...).
"""

from __future__ import annotations

from datagen.rooms.clutter import books, tableware
from datagen.rooms.clutter.base import SUPPORTS, ClutterKind, ClutterParams, kind

_KITCHEN_DINING = "kitchen dining studio living"

_KINDS = (
    # tableware
    kind("plates", "table counter shelf storage_top", _KITCHEN_DINING, tableware.sample_plates),
    kind("bowl", "table counter shelf storage_top", _KITCHEN_DINING, tableware.sample_bowl),
    kind("mug", "table desk counter shelf nightstand storage_top", None, tableware.sample_mug),
    kind("teacup", "table counter shelf storage_top", _KITCHEN_DINING, tableware.sample_teacup),
    kind("wine_glass", "table counter shelf storage_top", _KITCHEN_DINING, tableware.sample_wine_glass),
    kind("water_glass", "table desk counter nightstand shelf", None, tableware.sample_water_glass),
    kind("bottle", "table counter shelf storage_top", _KITCHEN_DINING, tableware.sample_bottle),
    kind("cutlery", "table counter", "kitchen dining studio", tableware.sample_cutlery),
    kind("pot", "counter shelf", "kitchen studio", tableware.sample_pot),
    kind("pan", "counter", "kitchen studio", tableware.sample_pan),
    # books
    kind("book_row", "shelf storage_top desk", "living bedroom office studio hall dining", books.sample_book_row),
    kind("book_stack", "table desk nightstand shelf storage_top floor", None, books.sample_book_stack),
    kind("magazines", "table nightstand shelf storage_top sofa", "living bedroom office studio hall",
         books.sample_magazines),
)

CLUTTER: dict[str, ClutterKind] = {k.name: k for k in _KINDS}


def kinds_for(support: str, room_type: str) -> list[ClutterKind]:
    """The kinds that may stand on ``support`` in a room of ``room_type``, in registry order."""
    if support not in SUPPORTS:
        raise ValueError(f"kinds_for: support {support!r} is not one of {sorted(SUPPORTS)}")
    return [k for k in _KINDS if support in k.supports and (k.rooms is None or room_type in k.rooms)]


__all__ = ["CLUTTER", "SUPPORTS", "ClutterKind", "ClutterParams", "kinds_for"]
