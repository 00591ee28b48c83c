"""Procedural furnished rooms (Infinigen-Indoors style, boolean-free and bpy-free).

``build_room(room_recipe, seeds) -> RoomSpec``: a floor plan (``layout``), its shell meshes
(``shell``), furniture generators (``furniture``) placed by constraints (``placement``) following
per-room-type programs (``programs``), material palettes (``palettes``) and lights
(``lighting``); the room types are catalogued in ``catalogue``. See docs/rooms.md.
"""

from __future__ import annotations

from typing import Any

__all__ = ["build_room"]


def __getattr__(name: str) -> Any:
    # Resolved on first use, so that importing the light ``datagen.rooms.catalogue`` does not
    # load the engine (numpy, shapely, scipy).
    if name == "build_room":
        from datagen.rooms.build import build_room

        return build_room
    raise AttributeError(f"module 'datagen.rooms' has no attribute {name!r}")
