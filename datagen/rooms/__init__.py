"""Procedural furnished rooms (Infinigen-Indoors style, boolean-free and bpy-free).

``build_room(room_recipe, rng) -> RoomSpec``: a floor plan (``layout``), its shell meshes
(``shell``), furniture generators (``furniture``) placed by constraints (``placement``) following
per-room-type programs (``programs``), material palettes (``palettes``) and lights
(``lighting``). See docs/rooms.md.
"""

from datagen.rooms.build import build_room

__all__ = ["build_room"]
