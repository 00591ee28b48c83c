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


def _rotations(rng: np.random.Generator, *shape: int) -> np.ndarray:
    """(*shape, 3, 3) random rotation matrices."""
    q, r = np.linalg.qr(rng.normal(size=(*shape, 3, 3)))
    return q * np.sign(np.diagonal(r, axis1=-2, axis2=-1))[..., None, :]


def _tree(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) a random tree's parents, each before its children; the root's is -1."""
    return np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n)])


def _fuses() -> bool:
    """Whether numpy's matmul of small matrices rounds as the kernels' fused multiply-adds (its
    BLAS uses them on this CPU): the kernels then give its numbers bit for bit."""
    rng = np.random.default_rng(9)
    a, b = rng.normal(size=(2, 200, 3, 3))
    return np.array_equal(pk.mapped_rotations(a[None], np.arange(200), b)[0], a @ b)


def _same(got: np.ndarray, want: np.ndarray) -> None:
    if _fuses():
        assert np.array_equal(got, want)
    else:
        assert np.allclose(got, want, rtol=0, atol=1e-14)


def _chain_numpy(local: np.ndarray, parents: np.ndarray) -> np.ndarray:
    world = np.empty_like(local)
    world[:, 0] = local[:, 0]
    for j in range(1, local.shape[1]):
        world[:, j] = world[:, parents[j]] @ local[:, j]
    return world


def _skinning_numpy(rotations, rest_rot, heads, parents, root):
    """BodyModel.bone_transforms as numpy computed it (one product per bone, in order)."""
    turn = (rotations @ rest_rot) @ np.swapaxes(rest_rot, -1, -2)
    shift = np.empty(turn.shape[:-1])
    shift[:, 0] = root - turn[:, 0] @ heads[0]
    contiguous = np.ascontiguousarray(heads)
    on_parent = np.einsum("tbij,bj->tbi", turn[:, parents], contiguous)
    own = np.einsum("tbij,bj->tbi", turn, contiguous)
    for b in range(1, len(parents)):
        shift[:, b] = on_parent[:, b] + shift[:, parents[b]] - own[:, b]
    return np.concatenate([turn, shift[..., None]], axis=-1)


def test_chain_and_mapped_rotations_are_numpys_products():
    rng = np.random.default_rng(3)
    local, parents = _rotations(rng, 5, 52), _tree(rng, 52)
    world = pk.chain_rotations(local, parents)
    _same(world, _chain_numpy(local, parents))
    joint, right = rng.integers(0, 52, 104), _rotations(rng, 104)
    _same(pk.mapped_rotations(world, joint, right), world[:, joint] @ right)
    # And what they compute: rotations, the root's own.
    assert np.allclose(world @ np.swapaxes(world, -1, -2), np.eye(3), atol=1e-12)
    assert np.array_equal(world[:, 0], local[:, 0])


def test_skinning_transforms_are_numpys_bone_transforms():
    rng = np.random.default_rng(4)
    n_bones = 104
    rotations, rest_rot = _rotations(rng, 5, n_bones), _rotations(rng, n_bones)
    rest_rot = np.concatenate([rest_rot, np.zeros((n_bones, 3, 1))], axis=2)[:, :, :3]  # strided
    heads, parents = rng.normal(size=(n_bones, 3)), _tree(rng, n_bones)
    root = heads[0] + rng.normal(size=(5, 3)) * 0.1
    turn = pk.bone_turns(rotations, rest_rot)
    got = pk.skinning_transforms(turn, heads, parents, root - turn[:, 0] @ heads[0])
    _same(got, _skinning_numpy(rotations, rest_rot, heads, parents, root))
    # Each bone's head goes where its parent's transform carries it; the root's to ``root``.
    moved = np.einsum("tbij,bj->tbi", got[..., :3], heads) + got[..., 3]
    parent = got[:, parents]
    carried = np.einsum("tbij,bj->tbi", parent[..., :3], heads) + parent[..., 3]
    assert np.allclose(moved[:, 1:], carried[:, 1:], atol=1e-12)
    assert np.allclose(moved[:, 0], root, atol=1e-12)


def test_skin_vertices_is_the_sparse_product_and_einsum():
    from scipy.sparse import csr_matrix

    rng = np.random.default_rng(5)
    n_vert, n_bones, per = 500, 40, 6
    bones = np.stack([rng.choice(n_bones, per, replace=False) for _ in range(n_vert)])
    w = rng.random((n_vert, per))
    w /= w.sum(axis=1, keepdims=True)
    weights = csr_matrix((w.ravel(), (np.repeat(np.arange(n_vert), per), bones.ravel())),
                         shape=(n_vert, n_bones))
    rest = rng.normal(size=(n_vert, 3))
    rows = np.array([0, 7, 3, 499, 250], dtype=np.int64)
    for n_frames in (1, 3):
        transforms = rng.normal(size=(n_frames, n_bones, 3, 4))
        # BodyModel.pose's numpy form: one sparse product for all frames, then einsum.
        blend = weights @ transforms.transpose(1, 0, 2, 3).reshape(n_bones, -1)
        blend = blend.reshape(-1, n_frames, 3, 4).transpose(1, 0, 2, 3)
        want = np.einsum("tvij,vj->tvi", blend[..., :3], rest) + blend[..., 3]
        got = pk.skin_vertices(weights.indptr, weights.indices, weights.data,
                               np.arange(n_vert, dtype=np.int64), transforms, rest)
        assert np.array_equal(got, want)
        part = pk.skin_vertices(weights.indptr, weights.indices, weights.data, rows,
                                transforms, rest)
        assert np.array_equal(part, want[:, rows])
