"""The compiled dressing kernels against brute-force numpy answers on small meshes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix

from datagen.people import kernels as k
from datagen.people.regions import vertex_normals
from datagen.people.shells import _NONE, corners_of, uncovered
from datagen.people.surface_distance import SurfaceDistance, closest_on_triangles


def _sphere(n: int = 12, radius: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere (V, 3) with faces (F, 3) wound outward."""
    theta = np.linspace(0, np.pi, n + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    v = radius * np.vstack([[0, 0, 1], ring, [0, 0, -1]])
    m = 2 * n
    faces = [[0, 1 + (j + 1) % m, 1 + j] for j in range(m)]
    for i in range(n - 2):
        for j in range(m):
            a, b = 1 + i * m + j, 1 + i * m + (j + 1) % m
            faces += [[a, b, b + m], [a, b + m, a + m]]
    last = len(v) - 1
    faces += [[last, 1 + (n - 2) * m + j, 1 + (n - 2) * m + (j + 1) % m] for j in range(m)]
    return v, np.array(faces)[:, [0, 2, 1]]  # built wound inward


def test_closest_on_candidates_is_the_brute_force_closest_point():
    v, f = _sphere()
    rng = np.random.default_rng(0)
    points = rng.normal(size=(300, 3)) * 0.06  # inside and outside, some far out
    points[:50] = v[rng.integers(0, len(v), 50)]  # on vertices: ties between faces
    body = SurfaceDistance(v, f)
    cand = np.tile(np.arange(len(f)), (len(points), 1))  # every face a candidate
    sd, q, out = k.closest_on_candidates(points, cand, body._a, body._ab, body._ac, body._ab2,
                                         body._ac2, body._abac, body.face_normals)
    tri = v[f]
    every = closest_on_triangles(points[:, None], tri[None, :, 0], tri[None, :, 1],
                                 tri[None, :, 2])  # (N, F, 3)
    dist = np.linalg.norm(points[:, None] - every, axis=2)
    assert np.allclose(np.abs(sd), dist.min(axis=1), atol=1e-12)
    assert np.allclose(q, every[np.arange(len(points)), dist.argmin(axis=1)], atol=1e-12)
    radius = np.linalg.norm(points, axis=1)
    # A convex polyhedron inside the sphere of its vertices: inside it is inside the sphere,
    # outside the sphere is outside it.
    assert (radius[sd < 0] < 0.1).all()
    assert (sd[radius > 0.1 + 1e-9] > 0).all() and (sd < 0).any()
    assert np.allclose(np.linalg.norm(out, axis=1), 1.0)
    moved = q + 0.01 * out  # 1 cm out along the direction out of the surface is outside
    assert (body.signed(moved)[0] > 0.0099).all()


@pytest.mark.parametrize("k_near,upper", [(1, np.inf), (8, np.inf), (3, 0.05), (1, 0.02)])
def test_nearest_grid_answers_as_brute_force(k_near, upper):
    rng = np.random.default_rng(1)
    v, _ = _sphere(16)
    grid_points = np.vstack([v, v[:5] * 1.5])  # a surface and a few outliers
    queries = np.vstack([grid_points[::3] + rng.normal(0, 0.01, (len(grid_points[::3]), 3)),
                         rng.normal(0, 1.0, (40, 3))])  # near it and far from the grid
    dist, idx = k.NearestGrid(grid_points).query(queries, k=k_near, distance_upper_bound=upper)
    dist, idx = dist.reshape(len(queries), -1), idx.reshape(len(queries), -1)
    d_all = np.linalg.norm(queries[:, None] - grid_points[None], axis=2)
    order = np.argsort(d_all, axis=1, kind="stable")[:, :k_near]
    want = np.take_along_axis(d_all, order, axis=1)
    found = want < upper
    assert np.array_equal(np.isfinite(dist), found)
    assert np.allclose(dist[found], want[found], rtol=0, atol=1e-15)
    assert np.array_equal(idx[found], order[found])
    assert (idx[~found] == len(grid_points)).all()


@pytest.mark.parametrize("k_near,upper", [(1, 0.06), (8, np.inf)])
def test_nearest_grid_answers_a_batch_as_each_query_alone(k_near, upper):
    """A batch of SORTED_QUERIES or more is searched in cell order: every query gets, bit for
    bit, what it gets asked in batches too small for that (the queries of a strand step are
    scattered over the head, a garment's in mesh order)."""
    rng = np.random.default_rng(3)
    v, _ = _sphere(16)
    queries = np.vstack([v[rng.permutation(len(v))] * rng.uniform(0.9, 1.3, (len(v), 1)),
                         rng.normal(0, 0.5, (30, 3)), [[np.inf, 0.0, 0.0]]])
    grid = k.NearestGrid(v)
    assert len(queries) >= 4 * k.SORTED_QUERIES
    assert len(queries) * k.SORTED_CELLS_PER_QUERY >= len(grid.start)  # the sorted path
    dist, idx = grid.query(queries, k=k_near, distance_upper_bound=upper)
    small = k.SORTED_QUERIES - 1
    parts = [grid.query(queries[s:s + small], k=k_near, distance_upper_bound=upper)
             for s in range(0, len(queries), small)]
    assert np.array_equal(dist, np.concatenate([d for d, _ in parts]))
    assert np.array_equal(idx, np.concatenate([i for _, i in parts]))


def test_nearest_grid_bins_points_as_a_stable_sort_by_cell():
    """The compiled binning: every point in the cell its coordinates fall in (outliers clipped
    into the border cells), the cells' points in input order, as numpy's stable argsort of the
    flat cell ids gives them: the order in which equally near points are found."""
    rng = np.random.default_rng(4)
    v, _ = _sphere(16)
    points = np.vstack([v, v, rng.normal(0, 0.1, (200, 3))])  # duplicates: cells shared
    grid = k.NearestGrid(points, per_cell=1.5)
    cell = np.clip(np.floor((points - points.min(axis=0)) / grid.cell).astype(np.int64), 0,
                   grid.dims - 1)
    flat = cell[:, 0] + grid.dims[0] * (cell[:, 1] + grid.dims[1] * cell[:, 2])
    order = np.argsort(flat, kind="stable")
    assert np.array_equal(grid.lo, points.min(axis=0))
    assert np.array_equal(grid.order, order)
    assert np.array_equal(grid.sorted_points, points[order])
    assert np.array_equal(grid.start, np.concatenate([[0], np.cumsum(np.bincount(
        flat, minlength=int(np.prod(grid.dims))))]))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_point_bounds_are_the_column_minima_and_maxima(dtype):
    points = np.random.default_rng(5).normal(size=(500, 3)).astype(dtype)
    for view in (points, points[::7], points[:, :2], points[3:4]):  # strided, 2 columns, one
        lo, hi = k.point_bounds(view)
        assert lo.dtype == view.dtype and hi.dtype == view.dtype
        assert np.array_equal(lo, view.min(axis=0)) and np.array_equal(hi, view.max(axis=0))
    with pytest.raises(ValueError, match="no points"):
        k.point_bounds(points[:0])


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_points_in_box_is_the_whole_array_comparison(dtype):
    """In order, bounds included, float32 coordinates compared in float64: a bound between
    two float32 values keeps the point on its side of it (rounding the bound to float32 first
    would take it in)."""
    points = np.random.default_rng(6).uniform(-1, 1, (3000, 3)).astype(dtype)
    lo, hi = np.full(3, -0.5), np.full(3, 0.5)
    points[5] = lo  # on the bound below
    points[7] = (0.3, 0.0, 0.0)
    hi[0] = np.nextafter(float(points[7, 0]), -np.inf)  # just below its x
    for view in (points, points[::7]):
        inside = (view >= lo).all(axis=1) & (view <= hi).all(axis=1)
        got = k.points_in_box(view, lo, hi)
        assert got.dtype == np.int64 and np.array_equal(got, np.flatnonzero(inside))
    assert 5 in k.points_in_box(points, lo, hi) and 7 not in k.points_in_box(points, lo, hi)


def test_nearest_grid_single_point_and_flat_sets():
    flat = np.c_[np.random.default_rng(2).random((50, 2)), np.zeros(50)]  # no extent in z
    grid = k.NearestGrid(flat)
    d, i = grid.query(np.array([0.5, 0.5, 0.3]))
    brute = np.linalg.norm(flat - [0.5, 0.5, 0.3], axis=1)
    assert np.ndim(d) == 0 and i == brute.argmin() and d == pytest.approx(brute.min())


def _cell_size_integers(span, cells):
    """The bisection of NearestGrid's cell edge with exact integer cell counts (as it was
    written in Python)."""
    sx, sy, sz = (float(v) for v in span)
    lo, hi = 1e-9, max(sx, sy, sz) * 2 + 1e-9
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        if (math.floor(sx / mid) + 1) * (math.floor(sy / mid) + 1) * (math.floor(sz / mid) + 1) \
                > cells:
            lo = mid
        else:
            hi = mid
    return hi


def test_cell_size_is_the_integer_bisection():
    """Flat, thin and cubic boxes, a few cells to millions: the same edge to the last bit."""
    rng = np.random.default_rng(8)
    spans = np.exp(rng.uniform(-20.0, 3.0, (400, 3)))
    spans[:50, 2] = 1e-9  # flat sets: no extent in z
    for span, cells in zip(spans, np.exp(rng.uniform(0.0, 15.0, len(spans)))):
        assert k._cell_size(span, float(cells)) == _cell_size_integers(span, float(cells))


def _vertex_normals_numpy(vertices, faces):
    """Area-weighted vertex normals as numpy's whole-array expression gives them."""
    tri = vertices[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    vn = np.stack([np.bincount(faces.ravel(), weights=np.repeat(fn[:, c], 3),
                               minlength=len(vertices)) for c in range(3)], axis=1)
    return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_area_weighted_normals_are_numpys(dtype):
    """Bit for bit, float32 vertices' cross products in float32, an unused vertex (no face) a
    zero normal, a degenerate face adding nothing; and they point out of a sphere."""
    v, faces = _sphere()
    v = (v + np.random.default_rng(9).normal(0.0, 0.003, v.shape)).astype(dtype)
    v = np.vstack([v, np.ones((1, 3), dtype)])  # unused
    faces = np.vstack([faces, [[0, 0, 1]]])  # degenerate
    got = k.area_weighted_normals(v, faces.astype(np.int64))
    want = _vertex_normals_numpy(v, faces)
    assert got.dtype == np.float64 and np.array_equal(got, want)
    assert np.all(got[-1] == 0.0)
    assert np.all(np.einsum("ij,ij->i", got[:-1], v[:-1]) > 0)
    assert np.array_equal(vertex_normals(v, faces.astype(np.int32)), want)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_farthest_xy2_is_numpys_reduction(dtype):
    """A placed person's footprint radius: the same squared distance to the bit, NaN kept."""
    v = np.random.default_rng(10).normal(0.0, 0.4, (5000, 3)).astype(dtype)
    for x, y in ((0.0, 0.0), (1.3, -0.2), (1e-3, 2.5)):
        d = v[:, :2] - np.array([x, y])
        assert k.farthest_xy2(v, x, y) == (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]).max()
    v[17, 1] = np.nan
    assert np.isnan(k.farthest_xy2(v, 0.0, 0.0))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_turned_about_z_gives_numpys_float32_vertices(dtype):
    """A placed person's vertices: the float32 of numpy's ``v @ rot.T + shift`` for yaws all
    round and shifts across a room (on 300k coordinates none differs), z moved only."""
    rng = np.random.default_rng(11)
    v = rng.normal(0.0, 0.5, (20000, 3)).astype(dtype)
    for theta in rng.uniform(-np.pi, np.pi, 5):
        c, s = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        shift = np.array([rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(0, 0.6)])
        got = k.turned_about_z(v, c, s, shift)
        assert got.dtype == np.float32
        assert np.array_equal(got, (np.asarray(v, float) @ rot.T + shift).astype(np.float32))
        assert np.array_equal(got[:, 2], (v[:, 2].astype(float) + shift[2]).astype(np.float32))


def _cloth_step_numpy(x, fall, edges, stretched, compressed, share, stiffness, passes, pins,
                      target, anchor, reach):
    """The settle iteration as drape.settle ran it in numpy (a sparse product per pass)."""
    n, i, j = len(x), edges[:, 0], edges[:, 1]
    e_id = np.arange(len(edges))
    spread = coo_matrix((np.concatenate([share[i], -share[j]]),
                         (np.concatenate([i, j]), np.concatenate([e_id, e_id]))),
                        shape=(n, len(edges))).tocsr()
    x[:, 2] -= fall
    for _ in range(passes):
        d = x[j] - x[i]
        cur = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        excess = np.where(cur > stretched, cur - stretched,
                          np.minimum(cur - compressed, 0.0) * stiffness)
        x += spread @ ((0.5 * excess / cur)[:, None] * d)
    x[pins] = target
    d = x - x[anchor]
    cur = np.linalg.norm(d, axis=1)
    over = cur > reach
    x[over] = x[anchor[over]] + d[over] * (reach[over] / cur[over])[:, None]


def test_cloth_step_matches_the_sparse_numpy_iteration():
    rng = np.random.default_rng(3)
    grid = np.stack(np.meshgrid(np.arange(6), np.arange(5), indexing="ij"), -1).reshape(-1, 2)
    x0 = np.c_[grid * 0.02, np.zeros(len(grid))] + rng.normal(0, 0.003, (len(grid), 3))
    ids = np.arange(len(grid)).reshape(6, 5)
    edges = np.concatenate([np.c_[ids[:-1].ravel(), ids[1:].ravel()],
                            np.c_[ids[:, :-1].ravel(), ids[:, 1:].ravel()]]).astype(np.int64)
    length = np.full(len(edges), 0.02)
    degree = np.bincount(edges.ravel(), minlength=len(grid)).astype(float)
    share = 1.6 / degree
    pins = ids[:, 0].astype(np.int64)
    fall = np.full(len(grid), 0.004)
    fall[pins] = 0.0
    anchor = pins[np.abs(grid[:, 0][:, None] - grid[pins, 0][None]).argmin(axis=1)]
    reach = np.linalg.norm(x0 - x0[anchor], axis=1) * 1.05 + 0.001
    target = x0[pins].copy()
    args = (fall, edges, length * 1.03, length, share, 0.15, 2, pins, target, anchor, reach)
    x_kernel, x_numpy = x0.copy(), x0.copy()
    for _ in range(5):
        k.cloth_step(x_kernel, *args)
        _cloth_step_numpy(x_numpy, *args)
    assert np.abs(x_kernel - x_numpy).max() < 1e-12
    assert np.abs(x_kernel - x0).max() > 1e-3  # it did move


def test_push_off_vertices_takes_the_least_offset():
    rng = np.random.default_rng(4)
    verts = rng.normal(size=(30, 3))
    normals = rng.normal(size=(30, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    x = rng.normal(size=(40, 3))
    near = rng.integers(0, 30, (40, 4)).astype(np.int64)
    gap = np.full(40, 0.01)
    sd = np.einsum("nkj,nkj->nk", x[:, None] - verts[near], normals[near])
    pick = sd.argmin(axis=1)
    least, n = sd[np.arange(40), pick], normals[near[np.arange(40), pick]]
    for behind in (-np.inf, -0.5):
        want = x.copy()
        push = gap - least
        move = (push > 0) & (least > behind)
        want[move] += push[move, None] * n[move]
        got = x.copy()
        k.push_off_vertices(got, near, verts, normals, gap, behind)
        assert np.allclose(got, want, atol=1e-15)
        assert move.any() and (~move).any()


def test_fan_witnesses_on_a_square_fan():
    """A flat square of four faces round vertex 0 at z = 0 and its shell lifted 1 cm: the
    normal line of the centre crosses the shell inside a face only when the shell is off
    centre, and is wound round by the fan either way; a tilted-away shell is not crossed."""
    body = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float) * 0.02
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]])
    normals = np.tile([0.0, 0.0, 1.0], (5, 1))
    shell = body + [0, 0, 0.01]
    centres = np.array([0])
    assert not uncovered(body, normals, shell, faces, centres, 0.01)[0]
    corners = corners_of(faces, len(body))
    edges = (shell[faces[:, 0]], shell[faces[:, 1]] - shell[faces[:, 0]],
             shell[faces[:, 2]] - shell[faces[:, 0]])
    fz = [k.frozen(a) for a in edges]
    ints = [k.frozen(a, np.int64) for a in (corners.start, corners.face, corners.j, corners.k)]
    on_vertex = k.fan_witnesses(k.frozen(body), k.frozen(normals), k.frozen(shell), *fz, *ints,
                                k.frozen(centres, np.int64), 0.0, 0.04, 1e-3)
    assert on_vertex[0] == k.FAN_WITNESS  # through the shared corner: the winding shows it
    slid = shell + [0.005, 0.003, 0.0]
    edges = (slid[faces[:, 0]], slid[faces[:, 1]] - slid[faces[:, 0]],
             slid[faces[:, 2]] - slid[faces[:, 0]])
    got = k.fan_witnesses(k.frozen(body), k.frozen(normals), k.frozen(slid),
                          *[k.frozen(a) for a in edges], *ints, k.frozen(centres, np.int64), 0.0,
                          0.04, 1e-3)
    assert got[0] == 2  # well inside the face between -x and -y of the slid shell
    shallow = k.fan_witnesses(k.frozen(body), k.frozen(normals), k.frozen(slid),
                              *[k.frozen(a) for a in edges], *ints, k.frozen(centres, np.int64),
                              0.0, 0.005, 1e-3)
    assert shallow[0] == _NONE  # crossed at 1 cm: outside a 5 mm depth range


def test_face_frames_are_numpys_corners_edges_middles_and_reach():
    v, f = _sphere()
    v = v + np.random.default_rng(3).normal(scale=0.01, size=v.shape)  # uneven triangles
    a, e1, e2, middle, reach = k.face_frames(k.frozen(v), k.frozen(f, np.int64))
    want_a = v[f[:, 0]]
    want_e1, want_e2 = v[f[:, 1]] - want_a, v[f[:, 2]] - want_a
    np.testing.assert_array_equal(a, want_a)
    np.testing.assert_array_equal(e1, want_e1)
    np.testing.assert_array_equal(e2, want_e2)
    np.testing.assert_array_equal(middle, want_a + (want_e1 + want_e2) / 3.0)
    # The reach: the middle's distance to its farthest corner (just over it).
    far = np.linalg.norm(v[f] - v[f].mean(axis=1, keepdims=True), axis=2).max(axis=1)
    assert np.all(reach >= far) and np.all(reach <= far * (1 + 2e-6) + 2e-9)


def test_cross_listed_is_cross_pairs_over_the_distinct_sorted_groups():
    """The string stages' kernel against the vectorised pairs it replaced: per line the
    distinct groups in ascending order, each expanded to its faces in order, the last crossing
    face recorded (several faces of a crumpled shell cross; which one is kept must agree)."""
    rng = np.random.default_rng(7)
    v, f = _sphere(10)
    n = v / np.linalg.norm(v, axis=1, keepdims=True)  # out of the sphere
    shell = v * 1.1 + rng.normal(0, 0.004, v.shape)
    fr = [k.frozen(x) for x in k.face_frames(k.frozen(shell), k.frozen(f, np.int64))]
    corners = corners_of(f, len(v))
    lines = np.arange(len(v))
    listed = rng.integers(0, len(v), (len(v), 9))  # repeats within a line
    listed[:, 1] = lines  # the own vertex: its fan is crossed
    got = np.full(len(v), -2, dtype=np.int64)
    k.cross_listed(k.frozen(v), k.frozen(n), *fr, k.frozen(lines, np.int64),
                   k.frozen(lines, np.int64), k.frozen(listed, np.int64),
                   k.frozen(corners.start, np.int64), k.frozen(corners.face, np.int64), 0.0,
                   0.05, 1e-3, got)
    pair = np.unique(np.repeat(lines, listed.shape[1]) * len(v) + listed.ravel())
    row, idx = corners.of(pair % len(v))
    want = np.full(len(v), -2, dtype=np.int64)
    k.cross_pairs(k.frozen(v), k.frozen(n), *fr, k.frozen(lines, np.int64),
                  k.frozen(lines, np.int64), k.frozen(pair[row] // len(v), np.int64),
                  k.frozen(corners.face[idx], np.int64), 0.0, 0.05, 1e-3, want)
    assert (want >= 0).mean() > 0.5  # most lines cross
    assert np.array_equal(got, want)
    # Faces as groups of their own.
    one_each = k.frozen(np.arange(len(f) + 1), np.int64)
    listed = k.frozen(rng.integers(0, len(f), (len(v), 12)), np.int64)
    got[:] = -2
    k.cross_listed(k.frozen(v), k.frozen(n), *fr, k.frozen(lines, np.int64),
                   k.frozen(lines, np.int64), listed, one_each, one_each[:-1], 0.0, 0.05, 1e-3,
                   got)
    pair = np.unique(np.repeat(lines, 12) * len(f) + listed.ravel())
    want[:] = -2
    k.cross_pairs(k.frozen(v), k.frozen(n), *fr, k.frozen(lines, np.int64),
                  k.frozen(lines, np.int64), k.frozen(pair // len(f), np.int64),
                  k.frozen(pair % len(f), np.int64), 0.0, 0.05, 1e-3, want)
    assert np.array_equal(got, want)
