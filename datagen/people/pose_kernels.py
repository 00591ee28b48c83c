"""Compiled loops of posing and balance: the volume centroid of a posed body mesh, and the
kinematic chain (SMPL joints' world rotations, Anny bones' rotations and skinning transforms).

:func:`datagen.people.prior.centre_of_mass` runs a few dozen times per scene on Anny's 27k faces;
its numpy form gathers each corner into a (F, 3) copy and makes half a dozen more temporaries.
Posing a body (thousands of times per scene, mostly for its joints) composed 52 joints and 104
bones by a dozen small numpy products level by level down the trees; their cost was numpy's
per-call overhead. Here each is one pass that gives the numpy form's numbers bit for bit: each
product and sum in numpy's order (einsum's three-term dot product as ``(x0 y0 + x2 y2) + x1 y1``,
matmul's, which BLAS adds by fused multiply-adds, as ``fma(x2, y2, fma(x1, y1, x0 y0))``,
``ndarray.sum``'s pairwise sum per buffer of :func:`numpy.getbufsize` elements, a column sum row
after row), which ``tests/test_pose_kernels.py`` checks against the numpy forms. (On a CPU
whose BLAS does not fuse, numpy's own products round differently; the kernels are then equal
to them to float rounding, as the test checks there.)

Compiled with ``numba.njit(cache=True)`` as :mod:`datagen.people.kernels` is (the cache next to
this file, else numba's user cache).
"""

from __future__ import annotations

import numba
import numba.extending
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


@numba.extending.intrinsic
def _fma(typingctx, x, y, z):
    """``x * y + z`` rounded once (LLVM's fma): numpy's matmul of small float64 matrices goes
    to BLAS, whose kernels add each product by a fused multiply-add."""
    sig = numba.types.float64(numba.types.float64, numba.types.float64, numba.types.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return sig, codegen


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _matmul3(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out = a @ b`` of (3, 3) matrices as numpy's matmul rounds it: each entry
    ``fma(a2, b2, fma(a1, b1, a0 * b0))``."""
    for i in range(3):
        for j in range(3):
            out[i, j] = _fma(a[i, 2], b[2, j], _fma(a[i, 1], b[1, j], a[i, 0] * b[0, j]))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def chain_rotations(local: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """(T, J, 3, 3) world rotations of joints whose local rotations are ``local`` (T, J, 3, 3),
    composed down the tree ``parents`` (J,) (each before its children; joint 0 the root):
    ``world[j] = world[parents[j]] @ local[j]``."""
    world = np.empty(local.shape)
    for t in range(local.shape[0]):
        world[t, 0] = local[t, 0]
        for j in range(1, local.shape[1]):
            _matmul3(world[t, parents[j]], local[t, j], world[t, j])
    return world


@numba.njit(cache=True, nogil=True, error_model="numpy")
def mapped_rotations(world: np.ndarray, joint: np.ndarray, right: np.ndarray) -> np.ndarray:
    """(T, B, 3, 3) ``world[:, joint[b]] @ right[b]`` per bone b: ``world`` (T, J, 3, 3),
    ``joint`` (B,) int, ``right`` (B, 3, 3)."""
    out = np.empty((world.shape[0], joint.shape[0], 3, 3))
    for t in range(world.shape[0]):
        for b in range(joint.shape[0]):
            _matmul3(world[t, joint[b]], right[b], out[t, b])
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _rotate_head(m: np.ndarray, h: np.ndarray, i: int) -> float:
    """Row ``i`` of ``m @ h`` ((3, 3) by (3,)) as einsum's three-term sum rounds it:
    ``(m0 h0 + m2 h2) + m1 h1``."""
    return (m[i, 0] * h[0] + m[i, 2] * h[2]) + m[i, 1] * h[1]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bone_turns(rotations: np.ndarray, rest_rot: np.ndarray) -> np.ndarray:
    """(T, B, 3, 3) per bone the turn ``G = (delta @ R) @ R^T`` of its world rotation delta
    ``rotations`` (T, B, 3, 3) about its rest orientation ``rest_rot`` (B, 3, 3)."""
    n_frames, n_bones = rotations.shape[0], rotations.shape[1]
    turn = np.empty((n_frames, n_bones, 3, 3))
    turned = np.empty((3, 3))
    rest_t = np.empty((3, 3))
    for b in range(n_bones):
        for i in range(3):
            for j in range(3):
                rest_t[i, j] = rest_rot[b, j, i]
        for t in range(n_frames):
            _matmul3(rotations[t, b], rest_rot[b], turned)
            _matmul3(turned, rest_t, turn[t, b])
    return turn


@numba.njit(cache=True, nogil=True, error_model="numpy")
def skinning_transforms(turn: np.ndarray, heads: np.ndarray, parents: np.ndarray,
                        root_shift: np.ndarray) -> np.ndarray:
    """(T, B, 3, 4) the skinning transforms of :meth:`datagen.humans.BodyModel.bone_transforms`:
    each bone's turn ``turn`` (T, B, 3, 3) (:func:`bone_turns`) and the translation
    ``t = T_parent h - G h`` that keeps its head ``heads`` (B, 3) on its parent (``parents``
    (B,), each before its children); the root's translation is ``root_shift`` (T, 3) (numpy's
    stacked matrix-vector product rounds by the stack's size, so the caller gives it)."""
    n_frames, n_bones = turn.shape[0], turn.shape[1]
    out = np.empty((n_frames, n_bones, 3, 4))
    for t in range(n_frames):
        for i in range(3):
            out[t, 0, i, 3] = root_shift[t, i]
        for b in range(1, n_bones):
            p = parents[b]
            for i in range(3):
                on_parent = _rotate_head(turn[t, p], heads[b], i)
                own = _rotate_head(turn[t, b], heads[b], i)
                out[t, b, i, 3] = on_parent + out[t, p, i, 3] - own
        for b in range(n_bones):
            for i in range(3):
                for j in range(3):
                    out[t, b, i, j] = turn[t, b, i, j]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def skin_vertices(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray,
                  rows: np.ndarray, transforms: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """(T, K, 3) linear blend skinning of the vertices ``rows`` (K,): each one's transform
    blended from the bone transforms ``transforms`` (T, B, 3, 4) by its row of the CSR
    skinning weights (``indptr``, ``indices``, ``weights``: (V, B)), in the row's stored order
    as scipy's sparse product adds it, then applied to its rest position ``rest[row]`` (V, 3)
    in einsum's order."""
    n_frames = transforms.shape[0]
    out = np.empty((n_frames, rows.shape[0], 3))
    blend = np.empty((3, 4))
    for k in range(rows.shape[0]):
        v = rows[k]
        x, y, z = rest[v, 0], rest[v, 1], rest[v, 2]
        for t in range(n_frames):
            blend[:] = 0.0
            for jj in range(indptr[v], indptr[v + 1]):
                w, b = weights[jj], indices[jj]
                for i in range(3):
                    for j in range(4):
                        blend[i, j] = blend[i, j] + w * transforms[t, b, i, j]
            for i in range(3):
                out[t, k, i] = ((blend[i, 0] * x + blend[i, 2] * z) + blend[i, 1] * y) + blend[i, 3]
    return out
