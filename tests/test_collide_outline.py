"""The wall test of people placement: its grid shortcut says what the exact outline test says."""

import numpy as np

from datagen.people.collide import _inside_outline
from datagen.spec import polygon_contains


class _Room:
    outline = np.array([[0, 0], [4, 0], [4, 2], [2.5, 2], [2.5, 5], [0, 5]], dtype=float)

    def contains(self, xy, margin=0.0):
        return polygon_contains(self.outline, xy, margin)


def test_inside_outline_agrees_with_the_exact_test_on_an_l_shaped_room():
    room, rng = _Room(), np.random.default_rng(0)
    answers = set()
    for _ in range(200):
        pts = rng.uniform([-0.5, -0.5], [4.5, 5.5]) + rng.normal(scale=0.3, size=(500, 2))
        exact = bool(room.contains(pts, 0.005).all())
        assert _inside_outline(room, pts, 0.005) == exact
        answers.add(exact)
    assert answers == {True, False}
    # A point 1 mm inside a wall, within the margin, is out even amid interior points.
    pts = np.r_[rng.uniform([0.5, 0.5], [2.0, 4.5], size=(500, 2)), [[3.0, 1.999]]]
    assert not _inside_outline(room, pts, 0.005)


def test_a_body_box_on_interior_cells_passes_and_one_across_a_corner_is_tested_exactly():
    room, rng = _Room(), np.random.default_rng(1)
    middle = rng.uniform([0.8, 0.8], [1.6, 3.8], size=(300, 2))  # cells wholly inside
    assert _inside_outline(room, middle, 0.005)
    # The box spans the L's notch (outside), its points do not: the exact test decides.
    beside = np.r_[rng.uniform([2.6, 1.0], [3.9, 1.9], size=(200, 2)),
                   rng.uniform([1.0, 2.1], [2.4, 3.0], size=(200, 2))]
    assert _inside_outline(room, beside, 0.005)
    assert not _inside_outline(room, np.r_[beside, [[3.0, 2.5]]], 0.005)
