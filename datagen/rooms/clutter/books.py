"""Books: an upright row for a shelf (varied heights, thicknesses and colours, spine labels,
sometimes the last one leaning on the row), a lying stack, and a pile of magazines.

A book is two covers, a spine at +y (the side a shelf shows) and a cream page block set in
from the top, bottom and fore-edge, so the pages read between the covers."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.furniture import Style
from datagen.rooms.geometry import rotation_z
from datagen.rooms.shapes import rotation_y
from datagen.spec import Material

BOARD = 0.0025  # cover board thickness


def book_parts(s, centre, size, rotation: np.ndarray, cover_slot: int, pages_slot: int,
               label_slot: int | None) -> None:
    """One closed book of ``size`` (thickness x, depth y, height z) about ``centre`` (3,),
    rotated by (3, 3); spine at local +y."""
    t, d, h = size
    inset = 0.003
    boxes = [((sx * t / 2 - (BOARD if sx > 0 else 0), -d / 2, -h / 2),
              (sx * t / 2 + (BOARD if sx < 0 else 0), d / 2, h / 2), cover_slot) for sx in (-1, 1)]
    boxes.append(((-t / 2 + BOARD, d / 2 - BOARD, -h / 2), (t / 2 - BOARD, d / 2, h / 2), cover_slot))
    boxes.append(((-t / 2 + BOARD, -d / 2 + inset, -h / 2 + inset),
                  (t / 2 - BOARD, d / 2 - BOARD, h / 2 - inset), pages_slot))
    if label_slot is not None and t > 0.012:
        boxes.append(((-t / 2 + 0.002, d / 2, h * 0.1), (t / 2 - 0.002, d / 2 + 0.0008, h * 0.22),
                      label_slot))
    lo = np.array([b[0] for b in boxes], float)
    hi = np.array([b[1] for b in boxes], float)
    c = np.asarray(centre, float)
    # Each centre by its own product with the rotation: a matrix-vector product rounds unlike
    # one of the matrix with all of them, and a book's parts are where its box was.
    centres = np.array([c + rotation @ mid for mid in (lo + hi) / 2])
    s.oriented_boxes(centres, hi - lo, rotation, [b[2] for b in boxes])


@dataclasses.dataclass(frozen=True)
class BookRowParams(ClutterParams):
    """Upright books side by side along x, ``books`` rows (thickness, depth, height, cover
    slot); ``lean`` tilts one more book (thickness, depth, height, angle) against the row."""

    category: ClassVar[str] = "book_row"
    books: tuple[tuple[float, float, float, int], ...]
    lean: tuple[float, float, float, float] | None
    covers: tuple[Material, ...]
    pages: Material
    label: Material

    def parts(self, s) -> None:
        x = 0.0
        label = len(self.covers) + 1
        for t, d, h, slot in self.books:
            book_parts(s, (x + t / 2, 0.0, h / 2), (t, d, h), np.eye(3), slot, len(self.covers),
                       label if slot % 2 == 0 else None)
            x += t
        if self.lean is not None:
            t, d, h, angle = self.lean
            rot = rotation_y(-angle)  # top towards -x, onto the row
            corners = np.array([[sx * t / 2, 0.0, sz * h / 2] for sx in (-1, 1) for sz in (-1, 1)]) @ rot.T
            centre = np.array([x - corners[:, 0].min(), 0.0, -corners[:, 2].min()])
            book_parts(s, centre, (t, d, h), rot, 0, len(self.covers), label)

    def materials(self):
        return [*self.covers, self.pages, self.label]


def _book_sizes(rng: np.random.Generator, n: int, n_covers: int, tall: float):
    out = []
    for _ in range(n):
        out.append((choose(rng, (0.014, 0.018, 0.022, 0.028, 0.035, 0.045)),
                    choose(rng, (0.13, 0.15, 0.17, 0.2)), tall * choose(rng, (0.72, 0.8, 0.88, 0.94, 1.0)),
                    int(rng.integers(n_covers))))
    return out


def sample_book_row(rng: np.random.Generator, style: Style) -> BookRowParams:
    n_covers = int(choose(rng, (3, 4, 5)))
    tall = choose(rng, (0.21, 0.24, 0.28, 0.31))
    books = _book_sizes(rng, int(rng.integers(4, 16)), n_covers, tall)
    lean = None
    if chance(rng, 0.35):
        last_h = books[-1][2]
        lean = (0.025, 0.17, min(last_h, tall * 0.9), choose(rng, (0.25, 0.35)))
    return BookRowParams(books=tuple(books), lean=lean, covers=tuple(mat.cover(rng) for _ in range(n_covers)),
                         pages=mat.paper((0.78, 0.75, 0.65)), label=mat.paper((0.75, 0.70, 0.55)))


@dataclasses.dataclass(frozen=True)
class BookStackParams(ClutterParams):
    """Books lying in a pile, ``books`` rows (width x, depth y, thickness z, twist, cover slot)."""

    category: ClassVar[str] = "book_stack"
    books: tuple[tuple[float, float, float, float, int], ...]
    covers: tuple[Material, ...]
    pages: Material

    def parts(self, s) -> None:
        z = 0.0
        lying = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # thickness along z
        for w, d, t, twist, slot in self.books:
            rot = rotation_z(twist) @ lying
            book_parts(s, (0.0, 0.0, z + t / 2), (t, d, w), rot, slot, len(self.covers), None)
            z += t

    def materials(self):
        return [*self.covers, self.pages]


def sample_book_stack(rng: np.random.Generator, style: Style) -> BookStackParams:
    n_covers = int(choose(rng, (2, 3, 4)))
    books = []
    for _ in range(int(rng.integers(2, 7))):
        w = choose(rng, (0.16, 0.2, 0.24, 0.28))
        books.append((w, w * choose(rng, (0.68, 0.75)), choose(rng, (0.015, 0.022, 0.03, 0.04)),
                      choose(rng, (-0.15, -0.06, 0.0, 0.05, 0.12)), int(rng.integers(n_covers))))
    books.sort(key=lambda b: -b[0] * b[1])
    return BookStackParams(books=tuple(books), covers=tuple(mat.cover(rng) for _ in range(n_covers)),
                           pages=mat.paper((0.78, 0.75, 0.65)))


@dataclasses.dataclass(frozen=True)
class MagazinesParams(ClutterParams):
    """A loose pile of ``count`` magazines (A4, printed covers), each a little turned."""

    category: ClassVar[str] = "magazines"
    count: int
    twists: tuple[float, ...]
    covers: tuple[Material, ...]

    SIZE: ClassVar[tuple[float, float, float]] = (0.21, 0.28, 0.006)

    def parts(self, s) -> None:
        w, d, t = self.SIZE
        for k in range(self.count):
            s.oriented_box((0.0, 0.0, k * t + t / 2), (w, d, t), rotation_z(self.twists[k]), k % len(self.covers))

    def materials(self):
        return list(self.covers)


def sample_magazines(rng: np.random.Generator, style: Style) -> MagazinesParams:
    count = int(rng.integers(1, 6))
    return MagazinesParams(count=count, twists=tuple(choose(rng, (-0.2, -0.08, 0.0, 0.1, 0.25)) for _ in range(count)),
                           covers=tuple(mat.printed(rng) for _ in range(min(count, 3))))
