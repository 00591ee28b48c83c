"""datagen.people.rotations gives the numbers of scipy's public Rotation calls, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from datagen.people import rotations as rot


@pytest.fixture(autouse=True, params=["compiled", "public"])
def path(request, monkeypatch):
    """Each test on the compiled conversions and on the public fallback."""
    if request.param == "public":
        monkeypatch.setattr(rot, "_compiled", None)
    return request.param


def _rotvecs(n: int, seed: int) -> np.ndarray:
    """(n, 3) rotation vectors: small, large (near pi) and zero angles."""
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.concatenate([rng.uniform(0, 0.1, n // 3), rng.uniform(0, np.pi, n - n // 3)])
    out = axes * angles[:, None]
    out[0] = 0.0
    return out


def test_matrices_are_rotations():
    vecs = _rotvecs(60, 0)
    assert np.array_equal(rot.rotvec_matrix(vecs), Rotation.from_rotvec(vecs).as_matrix())
    for v in vecs[:10]:
        assert np.array_equal(rot.rotvec_matrix(v), Rotation.from_rotvec(v).as_matrix())
    stacked = vecs.reshape(3, 20, 3)[1]  # a strided view, as posing passes one
    assert np.array_equal(rot.rotvec_matrix(stacked), Rotation.from_rotvec(stacked).as_matrix())


def test_euler_round_trips_are_rotations():
    for v in _rotvecs(60, 1):
        for seq, degrees in (("xyz", True), ("xyz", False), ("ZYX", True)):
            want = Rotation.from_rotvec(v).as_euler(seq, degrees=degrees)
            got = rot.rotvec_euler(v, seq, degrees=degrees)
            assert np.array_equal(got, want)
            got[0] += 7.5
            assert np.array_equal(rot.euler_rotvec(seq, got, degrees=degrees),
                                  Rotation.from_euler(seq, got, degrees=degrees).as_rotvec())


def test_composed_rotvec_is_the_rotation_product():
    vecs = _rotvecs(30, 2)
    for a, b, c in vecs.reshape(10, 3, 3):
        want = (Rotation.from_rotvec(a) * Rotation.from_rotvec(b)
                * Rotation.from_rotvec(c)).as_rotvec()
        assert np.array_equal(rot.composed_rotvec(a, b, c), want)
        assert np.array_equal(rot.composed_rotvec(a, b),
                              (Rotation.from_rotvec(a) * Rotation.from_rotvec(b)).as_rotvec())


def test_a_private_module_that_fails_falls_back_to_the_public_calls(monkeypatch):
    """A scipy whose private conversions take other arguments is not used."""

    class Changed:
        def __getattr__(self, name):
            def call(*args, **kwargs):
                raise TypeError(f"{name}() got an unexpected keyword argument")
            return call

    monkeypatch.setattr(rot, "_compiled", Changed())
    assert not rot._compiled_agrees()
