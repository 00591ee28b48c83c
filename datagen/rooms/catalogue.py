"""The rooms engine's catalogue of room types, importable without the engine itself (no numpy,
shapely or scipy), so recipe validation can name them.

``datagen/rooms/programs.py`` furnishes exactly these types (it checks so on import).
"""

from __future__ import annotations

ROOM_TYPES = ("living", "bedroom", "kitchen", "dining", "office", "gym", "studio", "hall")
LARGE_TYPES = ("gym", "studio", "hall")  # open rooms that are never part of an apartment
APARTMENT_TYPES = ("living", "bedroom", "kitchen", "dining", "office")  # an apartment's rooms

__all__ = ["APARTMENT_TYPES", "LARGE_TYPES", "ROOM_TYPES"]
