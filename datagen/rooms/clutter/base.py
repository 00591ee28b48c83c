"""What every clutter category shares: the parameters base class (box, key, build), the kind
record the registry holds, the support names and the discretised draws.

A category's parameters draw their parts once, in :meth:`ClutterParams.parts`, into a sink:
:class:`~datagen.rooms.shapes.Shapes` for the mesh or :class:`~datagen.rooms.shapes.ShapesExtent`
for its box, so ``size`` is the built mesh's box exactly and costs no faces.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from datagen.rooms.catalogue import ROOM_TYPES
from datagen.rooms.furniture import Drawing, Piece, PieceParams, Style, build
from datagen.rooms.shapes import Shapes, ShapesExtent
from datagen.spec import Material

# Where clutter may stand: tops of furniture, the floor, a wall, or draped on seating.
SUPPORTS = frozenset({"table", "desk", "counter", "shelf", "nightstand", "storage_top", "bed",
                      "sofa", "chair", "floor", "wall"})


def _canonical(value: Any) -> Any:
    """A JSON-able, order-stable form of parameters, floats rounded to 0.1 mm / 1e-6."""
    # The commonest leaves first: every prototype's key walks all its numbers.
    if isinstance(value, (float, np.floating)):
        return round(float(value), 6)
    if isinstance(value, (tuple, list, np.ndarray)):
        return [_canonical(v) for v in value]
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {name: _canonical(getattr(value, name)) for name in _field_names(type(value))}
    return value


@functools.cache
def _field_names(cls: type) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))


# Boxes of the clutter shapes drawn so far in this process (a pure function of the shape:
# bounded only to keep memory flat over a long run).
EXTENT_CACHE = 1 << 14
_EXTENTS: dict[Any, tuple[np.ndarray, np.ndarray]] = {}


def _shape_key(value: Any) -> Any:
    """A hashable key of everything in parameters but their materials, equal only for equal
    values of equal types (1 and 1.0, 0.0 and -0.0 differ): the geometry they draw."""
    t = type(value)
    if t is float or t is np.float64:
        return (t, value) if value else (t, 0.0, math.copysign(1.0, value))
    if isinstance(value, (tuple, list)):
        return tuple(_shape_key(v) for v in value)
    if isinstance(value, Material):
        return None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (t, *(_shape_key(getattr(value, name)) for name in _field_names(t)))
    if isinstance(value, np.ndarray):
        return (value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, dict):
        return (dict, tuple((k, _shape_key(v)) for k, v in sorted(value.items())))
    return (t, value)


@dataclasses.dataclass(frozen=True)
class ClutterParams(PieceParams):
    """Every random choice of one clutter item (or of a group placed as one: a row of books, a
    stack of plates). Subclasses give :meth:`parts` and :meth:`materials`; both are pure
    functions of the fields."""

    def parts(self, s: Shapes | ShapesExtent) -> None:
        """Draw the item's parts into ``s`` (slots index :meth:`materials`)."""
        raise NotImplementedError

    def materials(self) -> list[Material]:
        raise NotImplementedError

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """The parts' box, drawn once per shape: most kinds draw from a few discrete sizes, so
        items sampled again and again (most never placed) share the shape of an earlier one
        with other colours, and materials never move a part."""
        key = _shape_key(self)
        box = _EXTENTS.get(key)
        if box is None:
            e = ShapesExtent()
            self.parts(e)
            box = e.bounds()
            if len(_EXTENTS) >= EXTENT_CACHE:
                _EXTENTS.clear()
            _EXTENTS[key] = box
        return box[0].copy(), box[1].copy()

    def draw(self) -> Drawing:
        b = Shapes()
        self.parts(b)
        return Drawing(b, self.materials())

    @functools.cached_property
    def offset(self) -> np.ndarray:
        """(3,) shift to the local frame: centred in x and y, the lowest point on z = 0 (so the
        item rests on its support)."""
        lo, hi = self.box
        return np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])

    def key(self) -> str:
        """A stable hash of the parameters: equal keys build equal meshes and materials (one
        prototype, linked duplicates)."""
        text = json.dumps(_canonical(self), sort_keys=True, separators=(",", ":"))
        digest = hashlib.blake2b(text.encode(), digest_size=8).hexdigest()
        return f"{self.category}:{digest}"

    def build(self) -> Piece:
        """The item in its local frame (centred in x, y, standing on z = 0, front at +y)."""
        return build(self)


Sampler = Callable[[np.random.Generator, Style], ClutterParams]


@dataclasses.dataclass(frozen=True)
class ClutterKind:
    """One clutter category: its scene-JSON ``name``, the ``supports`` it may stand on
    (:data:`SUPPORTS`), the room types it suits (None = any) and its sampler."""

    name: str
    supports: frozenset[str]
    rooms: frozenset[str] | None
    sample: Sampler

    def __post_init__(self) -> None:
        bad = set(self.supports) - SUPPORTS
        if bad or not self.supports:
            raise ValueError(f"clutter kind {self.name!r}: supports {sorted(bad) or 'empty'} not in "
                             f"{sorted(SUPPORTS)}")
        if self.rooms is not None and (set(self.rooms) - set(ROOM_TYPES) or not self.rooms):
            raise ValueError(f"clutter kind {self.name!r}: rooms {sorted(set(self.rooms) - set(ROOM_TYPES))} "
                             f"not in {ROOM_TYPES}")


def kind(name: str, supports: str, rooms: str | None, sample: Sampler) -> ClutterKind:
    """A :class:`ClutterKind` from space-separated support and room names."""
    return ClutterKind(name, frozenset(supports.split()), None if rooms is None else frozenset(rooms.split()),
                       sample)


def step(rng: np.random.Generator, lo: float, hi: float, n: int = 4) -> float:
    """One of ``n`` evenly spaced values from lo to hi: sizes where finer variety would only cost
    prototypes."""
    return float(lo + (hi - lo) * int(rng.integers(n)) / max(n - 1, 1))


def choose(rng: np.random.Generator, options):
    """One element of the sequence ``options``."""
    return options[int(rng.integers(len(options)))]


def chance(rng: np.random.Generator, p: float) -> bool:
    return bool(rng.random() < p)


__all__ = ["SUPPORTS", "ClutterKind", "ClutterParams", "Sampler", "chance", "choose", "kind", "step"]
