"""Compiled loops of posing and balance: the volume centroid of a posed body mesh.

:func:`datagen.people.prior.centre_of_mass` runs a few dozen times per scene on Anny's 27k faces;
its numpy form gathers each corner into a (F, 3) copy and makes half a dozen more temporaries.
Here it is one pass over the faces that gives the same numbers bit for bit: each product and sum
in numpy's order (the einsum's dot product as ``(x0 y0 + x2 y2) + x1 y1``, ``ndarray.sum``'s
pairwise sum per buffer of :func:`numpy.getbufsize` elements, a column sum row after row), which
``tests/test_pose_kernels.py`` checks against the numpy reference.

Compiled with ``numba.njit(cache=True)`` as :mod:`datagen.people.kernels` is (the cache next to
this file, else numba's user cache).
"""

from __future__ import annotations

import numba
import numpy as np

_PAIRWISE_BLOCK = 128  # numpy's PW_BLOCKSIZE: below it a sum runs in 8 interleaved partials


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _pairwise_sum(x: np.ndarray, lo: int, n: int) -> float:
    """``x[lo:lo + n].sum()`` as numpy's pairwise summation adds it (``pairwise_sum`` of its
    loops): sequential below 8 terms, 8 partials up to 128, halves (a multiple of 8) above."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += x[lo + i]
        return res
    if n <= _PAIRWISE_BLOCK:
        r0, r1, r2, r3 = x[lo], x[lo + 1], x[lo + 2], x[lo + 3]
        r4, r5, r6, r7 = x[lo + 4], x[lo + 5], x[lo + 6], x[lo + 7]
        i = 8
        end = n - n % 8
        while i < end:
            r0 += x[lo + i]
            r1 += x[lo + i + 1]
            r2 += x[lo + i + 2]
            r3 += x[lo + i + 3]
            r4 += x[lo + i + 4]
            r5 += x[lo + i + 5]
            r6 += x[lo + i + 6]
            r7 += x[lo + i + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += x[lo + i]
            i += 1
        return res
    half = n // 2
    half -= half % 8
    return _pairwise_sum(x, lo, half) + _pairwise_sum(x, lo + half, n - half)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def array_sum(x: np.ndarray, bufsize: int) -> float:
    """``x.sum()`` of a contiguous float64 array (N,), the same number: numpy's reduction hands
    its loop ``bufsize`` elements at a time, sums each by :func:`_pairwise_sum` and adds the
    blocks in order."""
    total = 0.0
    i, n = 0, x.shape[0]
    while i < n:
        k = min(bufsize, n - i)
        total = total + _pairwise_sum(x, i, k)
        i += k
    return total


@numba.njit(cache=True, nogil=True, error_model="numpy")
def volume_moments(vertices: np.ndarray, faces: np.ndarray,
                   bufsize: int) -> tuple[float, np.ndarray]:
    """The enclosed volume of a closed triangle mesh and its first moment (3,) (the volume
    times its centroid), from signed tetrahedra against the origin; ``vertices`` (V, 3) float64,
    ``faces`` (F, 3) int. Each tetrahedron's volume is ``a . (b x c) / 6`` and its centroid
    ``(a + b + c) / 4``, each in the order of the numpy form (see the module doc);
    ``bufsize`` is :func:`numpy.getbufsize` (the volume's sum is blocked by it)."""
    n = faces.shape[0]
    vol = np.empty(n)
    moment = np.zeros(3)
    for f in range(n):
        ia, ib, ic = faces[f, 0], faces[f, 1], faces[f, 2]
        ax, ay, az = vertices[ia, 0], vertices[ia, 1], vertices[ia, 2]
        bx, by, bz = vertices[ib, 0], vertices[ib, 1], vertices[ib, 2]
        cx, cy, cz = vertices[ic, 0], vertices[ic, 1], vertices[ic, 2]
        # np.cross(b, c), then einsum's three-term dot product with a.
        c0 = by * cz - bz * cy
        c1 = bz * cx - bx * cz
        c2 = bx * cy - by * cx
        v = ((ax * c0 + az * c2) + ay * c1) / 6.0
        vol[f] = v
        moment[0] += (ax + bx + cx) / 4.0 * v
        moment[1] += (ay + by + cy) / 4.0 * v
        moment[2] += (az + bz + cz) / 4.0 * v
    return array_sum(vol, bufsize), moment
