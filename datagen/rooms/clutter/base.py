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
        e = ShapesExtent()
        self.parts(e)
        return e.bounds()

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
