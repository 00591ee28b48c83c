"""The few conversions of scipy's :class:`~scipy.spatial.transform.Rotation` that posing runs
hundreds of times per person (a joint's flexion, a motion's rotation matrices, a composed root),
the same numbers without the object.

Each public ``Rotation`` call of scipy >= 1.16 spends ~0.1-0.2 ms checking and promoting its
array (its array-API layer) before the compiled conversion, which itself takes microseconds;
a balance fit flexes joints ~20 times per pose tried. Here the compiled conversions of
``scipy.spatial.transform._rotation_cy`` are called as ``Rotation`` calls them (float64 input,
one vector as a stack of one, a product's quaternion normalised), so every result is the one
the public calls give (``tests/test_rotations.py`` compares them). Where that private module is
missing, or its calls fail or disagree with the public ones on a check at import (another scipy,
whose private signatures may differ), the public calls are made.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

try:
    from scipy.spatial.transform import _rotation_cy as _compiled
except ImportError:  # another scipy's layout: the public calls below
    _compiled = None


def _quat_of_rotvec(rotvec: np.ndarray) -> tuple[np.ndarray, bool]:
    """(N, 4) quaternions of rotation vectors (3,) or (N, 3), and whether one was given."""
    rotvec = np.asarray(rotvec, dtype=np.float64)
    return np.atleast_2d(np.asarray(_compiled.from_rotvec(rotvec))), rotvec.ndim == 1


def rotvec_matrix(rotvec: np.ndarray) -> np.ndarray:
    """``Rotation.from_rotvec(rotvec).as_matrix()``: (3, 3) of (3,), (N, 3, 3) of (N, 3)."""
    if _compiled is None:
        return Rotation.from_rotvec(rotvec).as_matrix()
    quat, single = _quat_of_rotvec(rotvec)
    matrix = np.asarray(_compiled.as_matrix(quat))
    return matrix[0] if single else matrix


def rotvec_euler(rotvec: np.ndarray, seq: str, degrees: bool = False) -> np.ndarray:
    """``Rotation.from_rotvec(rotvec).as_euler(seq, degrees=degrees)`` of one vector (3,)."""
    if _compiled is None:
        return Rotation.from_rotvec(rotvec).as_euler(seq, degrees=degrees)
    quat, single = _quat_of_rotvec(rotvec)
    euler = np.asarray(_compiled.as_euler(quat, seq, degrees=degrees, suppress_warnings=False))
    return euler[0] if single else euler


def euler_rotvec(seq: str, angles: np.ndarray, degrees: bool = False) -> np.ndarray:
    """``Rotation.from_euler(seq, angles, degrees=degrees).as_rotvec()`` of one set (3,)."""
    if _compiled is None:
        return Rotation.from_euler(seq, angles, degrees=degrees).as_rotvec()
    angles = np.asarray(angles, dtype=np.float64)
    quat = np.asarray(_compiled.from_euler(seq, angles, degrees=degrees))
    single = quat.ndim == 1
    rotvec = np.asarray(_compiled.as_rotvec(np.atleast_2d(quat)))
    return rotvec[0] if single else rotvec


def composed_rotvec(*rotvecs: np.ndarray) -> np.ndarray:
    """``(Rotation.from_rotvec(r0) * Rotation.from_rotvec(r1) * ...).as_rotvec()`` of single
    rotation vectors (3,) (applied right to left, as the product is)."""
    if _compiled is None:
        out = Rotation.from_rotvec(rotvecs[0])
        for r in rotvecs[1:]:
            out = out * Rotation.from_rotvec(r)
        return out.as_rotvec()
    quat, _ = _quat_of_rotvec(rotvecs[0])
    for r in rotvecs[1:]:
        other, _ = _quat_of_rotvec(r)
        # Rotation.__mul__: the product of two single rotations, normalised as a new Rotation.
        product = np.asarray(_compiled.compose_quat(quat, other))[0]
        quat = np.atleast_2d(np.asarray(_compiled.from_quat(product[None], normalize=True,
                                                            copy=False, scalar_first=False)))
    return np.asarray(_compiled.as_rotvec(quat))[0]


def _compiled_agrees() -> bool:
    """Whether the compiled path runs and gives the public calls' numbers on a few rotations
    (a scipy release may change its private module's signatures or conventions)."""
    vecs = np.array([[0.3, -0.2, 0.1], [0.0, 0.0, 0.0], [2.9, 0.4, -0.6]])
    try:
        return (np.array_equal(rotvec_matrix(vecs), Rotation.from_rotvec(vecs).as_matrix())
                and np.array_equal(rotvec_euler(vecs[0], "xyz", degrees=True),
                                   Rotation.from_rotvec(vecs[0]).as_euler("xyz", degrees=True))
                and np.array_equal(euler_rotvec("xyz", vecs[2], degrees=True),
                                   Rotation.from_euler("xyz", vecs[2], degrees=True).as_rotvec())
                and np.array_equal(composed_rotvec(vecs[0], vecs[2]),
                                   (Rotation.from_rotvec(vecs[0])
                                    * Rotation.from_rotvec(vecs[2])).as_rotvec()))
    except Exception:  # noqa: BLE001 - any failure of a private API means: use the public one
        return False


if _compiled is not None and not _compiled_agrees():
    _compiled = None
