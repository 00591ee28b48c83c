"""Parametric clutter (issue 18): small objects for tables, shelves, counters, beds, floors and
walls, in the furniture generators' two steps (sample -> parameters -> build), bpy-free.

:data:`CLUTTER` maps each category name (written to the scene JSON) to its
:class:`~datagen.rooms.clutter.base.ClutterKind`: where it may stand, the room types it suits
and its sampler ``sample(rng, style) -> ClutterParams``. Parameters know their ``size`` without
building, a ``key()`` shared by identical parameters (one prototype, linked duplicates) and
``build() -> Piece``. Families live in their own modules (tableware, books, ...).
"""

from __future__ import annotations

from datagen.rooms.clutter import (
    books,
    decor,
    electronics,
    kitchen,
    misc,
    plants,
    tableware,
    textiles,
)
from datagen.rooms.clutter.base import SUPPORTS, ClutterKind, ClutterParams, kind

_KITCHEN_DINING = "kitchen dining studio living"
_HOME = "living bedroom office studio hall dining"
_TOPS = "table desk shelf nightstand storage_top"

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
    # electronics
    kind("laptop", "desk table sofa bed", "living bedroom office studio dining", electronics.sample_laptop),
    kind("monitor", "desk", "office bedroom studio", electronics.sample_monitor),
    kind("speakers", "shelf storage_top desk", "living office bedroom studio", electronics.sample_speakers),
    kind("phone", "table desk nightstand counter sofa bed storage_top", None, electronics.sample_phone),
    kind("remote", "table sofa storage_top nightstand", "living bedroom studio", electronics.sample_remote),
    kind("desk_lamp", "desk nightstand", "office bedroom studio living", electronics.sample_desk_lamp),
    # kitchen
    kind("kettle", "counter", "kitchen studio", kitchen.sample_kettle),
    kind("toaster", "counter", "kitchen studio", kitchen.sample_toaster),
    kind("jars", "counter shelf", "kitchen studio dining", kitchen.sample_jars),
    kind("fruit_bowl", "table counter storage_top", "kitchen dining studio living", kitchen.sample_fruit_bowl),
    kind("cutting_board", "counter", "kitchen studio", kitchen.sample_cutting_board),
    kind("oil_bottles", "counter shelf", "kitchen studio", kitchen.sample_oil_bottles),
    # bedroom and bathroom textiles
    kind("pillow", "bed sofa chair", "living bedroom studio hall", textiles.sample_pillow),
    kind("folded_blanket", "bed sofa storage_top shelf", "living bedroom studio", textiles.sample_folded_blanket),
    kind("throw", "sofa bed", "living bedroom studio", textiles.sample_throw),
    kind("towels_folded", "shelf storage_top bed", "bedroom gym", textiles.sample_towels_folded),
    kind("towel_hanging", "wall", "kitchen bedroom gym", textiles.sample_towel_hanging),
    kind("clothes_draped", "chair", "bedroom office living studio", textiles.sample_clothes_draped),
    kind("toiletries", "storage_top shelf nightstand", "bedroom gym", textiles.sample_toiletries),
    # decor
    kind("vase", _TOPS + " counter", None, decor.sample_vase),
    kind("candles", "table shelf storage_top nightstand", "living bedroom dining studio hall", decor.sample_candles),
    kind("picture_frame", "shelf storage_top nightstand desk", _HOME, decor.sample_picture_frame),
    kind("table_clock", "shelf storage_top nightstand desk", _HOME, decor.sample_table_clock),
    kind("wall_clock", "wall", None, decor.sample_wall_clock),
    kind("sculpture", "shelf storage_top table", "living hall office studio dining", decor.sample_sculpture),
    kind("figurine", "shelf storage_top nightstand desk", _HOME, decor.sample_figurine),
    kind("tray", "table storage_top counter bed", "living dining kitchen bedroom studio", decor.sample_tray),
    # plants
    kind("succulent", _TOPS + " counter", None, plants.sample_succulent),
    kind("potted_plant", "table shelf storage_top counter desk", None, plants.sample_potted_plant),
    kind("snake_plant", "floor storage_top", None, plants.sample_snake_plant),
    kind("floor_plant", "floor", None, plants.sample_floor_plant),
    # boxes and bins
    kind("storage_box", "shelf storage_top floor", _HOME + " gym", misc.sample_storage_box),
    kind("basket", "shelf storage_top floor", "living bedroom kitchen studio hall", misc.sample_basket),
    kind("waste_bin", "floor", None, misc.sample_waste_bin),
    # toys
    kind("toy_blocks", "floor table shelf", "living bedroom studio", misc.sample_toy_blocks),
    kind("ball", "floor", "living bedroom studio gym hall", misc.sample_ball),
    kind("teddy_bear", "bed shelf sofa floor chair", "bedroom living studio", misc.sample_teddy_bear),
    # shoes and bags
    kind("shoes", "floor", "hall living bedroom studio", misc.sample_shoes),
    kind("backpack", "floor chair", "hall bedroom office living studio gym", misc.sample_backpack),
    kind("handbag", "floor table chair storage_top sofa", "hall bedroom living studio dining", misc.sample_handbag),
)

CLUTTER: dict[str, ClutterKind] = {k.name: k for k in _KINDS}


def kinds_for(support: str, room_type: str) -> list[ClutterKind]:
    """The kinds that may stand on ``support`` in a room of ``room_type``, in registry order."""
    if support not in SUPPORTS:
        raise ValueError(f"kinds_for: support {support!r} is not one of {sorted(SUPPORTS)}")
    return [k for k in _KINDS if support in k.supports and (k.rooms is None or room_type in k.rooms)]


__all__ = ["CLUTTER", "SUPPORTS", "ClutterKind", "ClutterParams", "kinds_for"]
