"""The compiled posing and balance kernels against the numpy forms they replace, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from datagen.people import pose_kernels as pk
from datagen.people.prior import centre_of_mass


def _centre_of_mass_numpy(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """The volume centroid as prior.centre_of_mass computed it in numpy."""
    a, b, c = (vertices[faces[:, k]].astype(float) for k in range(3))
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    total = vol.sum()
    if abs(total) < 1e-9:
        return vertices.mean(axis=0)
    return ((a + b + c) / 4.0 * vol[:, None]).sum(axis=0) / total


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 127, 128, 129, 1000, 8191, 8192, 8193, 30011])
def test_array_sum_is_numpys_sum(n):
    rng = np.random.default_rng(n)
    # Mixed signs and magnitudes: a different order of the adds would round differently.
    x = rng.normal(size=n) * 10.0 ** rng.integers(-6, 6, size=n)
    assert pk.array_sum(x, np.getbufsize()) == x.sum()


def test_centre_of_mass_is_the_numpy_form_bit_for_bit():
    rng = np.random.default_rng(0)
    # More faces than a sum buffer holds (Anny has 27k), corners shared at random.
    vertices = rng.normal(size=(9000, 3)) * [0.3, 0.2, 0.8] + [0.1, -0.05, 0.9]
    faces = rng.integers(0, len(vertices), size=(27000, 3)).astype(np.int32)
    for verts in (vertices, vertices.astype(np.float32), vertices[::-1]):
        want = _centre_of_mass_numpy(verts, faces)
        assert np.array_equal(centre_of_mass(verts, faces), want)


def test_centre_of_mass_of_a_closed_box_is_its_centre():
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.int32)
    box = corners * [0.4, 0.3, 1.7] + [2.0, -1.0, 0.0]
    assert np.allclose(centre_of_mass(box, faces), [2.2, -0.85, 0.85], atol=1e-12)
    assert np.array_equal(centre_of_mass(box, faces), _centre_of_mass_numpy(box, faces))
