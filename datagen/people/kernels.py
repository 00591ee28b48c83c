"""Compiled loops of the dressing: closest points on a body mesh's candidate faces, the drape's
constraint and collision passes, nearest-vertex look-ups by a uniform grid, area-weighted
vertex normals and the hair's push off the body.

The numpy versions of these made one small array per step of a loop over a few hundred points
(a settle runs 36 iterations of four passes each), so their cost was Python's and numpy's
per-call overhead, not arithmetic. Here each is one pass over its points, the binning of a
:class:`NearestGrid` included (its build is a counting sort, so a grid built for one query
costs less than the query); nothing here keeps state between calls.

Compiled with ``numba.njit(cache=True)``: the machine code is cached next to this file, or,
where that directory is read-only, in numba's user cache (``NUMBA_CACHE_DIR`` if set). The
first call in a fresh process with an empty cache compiles (``python bench/kernels.py``
measures it); every later process loads the cache.
"""

from __future__ import annotations

import numba
import numpy as np

_TIE = 1e-7  # metres: faces this much farther than the closest one count as tied with it


@numba.njit(cache=True, nogil=True, error_model="numpy")
def closest_on_candidates(points: np.ndarray, cand: np.ndarray, a: np.ndarray, ab: np.ndarray,
                          ac: np.ndarray, ab2: np.ndarray, ac2: np.ndarray, abac: np.ndarray,
                          face_normals: np.ndarray,
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance of ``points`` (N, 3) to the triangles ``cand`` (N, K) int, each given by
    a corner ``a``, its edges ``ab``, ``ac`` (F, 3), their dot products ``ab2``, ``ac2``,
    ``abac`` (F,) and its unit normal ``face_normals`` (F, 3).

    Returns the signed distance (N,) (outside > 0), the closest point (N, 3) and the unit
    direction out of the surface there (N, 3). The closest point on each triangle is found by
    the Voronoi regions of its vertices, edges and face (Ericson, Real-Time Collision Detection
    5.1.5); the sign is the side of the sum of the normals of the candidates within ``_TIE``
    of the closest (a pseudo-normal where the closest point is an edge or a corner)."""
    n, k = cand.shape
    sd = np.empty(n)
    q = np.empty((n, 3))
    out_dir = np.empty((n, 3))
    dist = np.empty(k)
    gaps = np.empty((k, 3))
    for p in range(n):
        px, py, pz = points[p, 0], points[p, 1], points[p, 2]
        best = 0
        for c in range(k):
            f = cand[p, c]
            apx, apy, apz = px - a[f, 0], py - a[f, 1], pz - a[f, 2]
            abx, aby, abz = ab[f, 0], ab[f, 1], ab[f, 2]
            acx, acy, acz = ac[f, 0], ac[f, 1], ac[f, 2]
            d1 = abx * apx + aby * apy + abz * apz
            d2 = acx * apx + acy * apy + acz * apz
            d3, d4 = d1 - ab2[f], d2 - abac[f]
            d5, d6 = d1 - abac[f], d2 - ac2[f]
            if d1 <= 0.0 and d2 <= 0.0:
                v, w = 0.0, 0.0
            elif d3 >= 0.0 and d4 <= d3:
                v, w = 1.0, 0.0
            elif d6 >= 0.0 and d5 <= d6:
                v, w = 0.0, 1.0
            else:
                va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
                if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
                    den = d1 - d3
                    v, w = (d1 / den if den != 0.0 else 0.0), 0.0
                elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
                    den = d2 - d6
                    v, w = 0.0, (d2 / den if den != 0.0 else 0.0)
                elif va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
                    den = (d4 - d3) + (d5 - d6)
                    w = (d4 - d3) / den if den != 0.0 else 0.0
                    v = 1.0 - w
                else:
                    den = va + vb + vc
                    if den != 0.0:
                        v, w = vb / den, vc / den
                    else:
                        v, w = 0.0, 0.0
            gx = apx - v * abx - w * acx
            gy = apy - v * aby - w * acy
            gz = apz - v * abz - w * acz
            gaps[c, 0], gaps[c, 1], gaps[c, 2] = gx, gy, gz
            dist[c] = np.sqrt(gx * gx + gy * gy + gz * gz)
            if dist[c] < dist[best]:
                best = c
        d = dist[best]
        gx, gy, gz = gaps[best, 0], gaps[best, 1], gaps[best, 2]
        nx = ny = nz = 0.0
        for c in range(k):
            if dist[c] <= d + _TIE:
                f = cand[p, c]
                nx += face_normals[f, 0]
                ny += face_normals[f, 1]
                nz += face_normals[f, 2]
        sign = -1.0 if gx * nx + gy * ny + gz * nz < 0.0 else 1.0
        sd[p] = sign * d
        q[p, 0], q[p, 1], q[p, 2] = px - gx, py - gy, pz - gz
        if d > 1e-9:
            s = sign / max(d, 1e-12)
            out_dir[p, 0], out_dir[p, 1], out_dir[p, 2] = gx * s, gy * s, gz * s
        else:
            s = 1.0 / max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-12)
            out_dir[p, 0], out_dir[p, 1], out_dir[p, 2] = nx * s, ny * s, nz * s
    return sd, q, out_dir


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cloth_step(x: np.ndarray, fall: np.ndarray, edges: np.ndarray, stretched: np.ndarray,
               compressed: np.ndarray, share: np.ndarray, compress_stiffness: float,
               passes: int, pins: np.ndarray, target: np.ndarray, anchor: np.ndarray,
               reach: np.ndarray) -> None:
    """One settle iteration of a cloth ``x`` (N, 3), in place, before its collisions: each
    point falls by ``fall`` (N,) m, then ``passes`` edge-length passes over ``edges`` (E, 2)
    (an edge longer than ``stretched`` (E,) is pulled back to it, one shorter than
    ``compressed`` (E,) pushed ``compress_stiffness`` of the way back; each end moves by half
    the correction times its ``share`` (N,), the over-relaxation over its degree, all edges of
    a pass from the same positions), then the ``pins`` (P,) go back to ``target`` (P, 3) and
    every point further than ``reach`` (N,) from its ``anchor`` (N,) pinned point is pulled
    back onto that sphere (no tether when P is 0)."""
    n = x.shape[0]
    for p in range(n):
        x[p, 2] -= fall[p]
    move = np.empty((n, 3))
    for _ in range(passes):
        move[:] = 0.0
        for e in range(edges.shape[0]):
            i, j = edges[e, 0], edges[e, 1]
            dx, dy, dz = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2]
            cur = max(np.sqrt(dx * dx + dy * dy + dz * dz), 1e-9)
            if cur > stretched[e]:
                excess = cur - stretched[e]
            else:
                excess = min(cur - compressed[e], 0.0) * compress_stiffness
            s = 0.5 * excess / cur
            si, sj = s * share[i], s * share[j]
            move[i, 0] += si * dx
            move[i, 1] += si * dy
            move[i, 2] += si * dz
            move[j, 0] -= sj * dx
            move[j, 1] -= sj * dy
            move[j, 2] -= sj * dz
        for p in range(n):
            x[p, 0] += move[p, 0]
            x[p, 1] += move[p, 1]
            x[p, 2] += move[p, 2]
    if pins.shape[0] == 0:
        return
    for k in range(pins.shape[0]):
        x[pins[k], 0], x[pins[k], 1], x[pins[k], 2] = target[k, 0], target[k, 1], target[k, 2]
    for p in range(n):
        a = anchor[p]
        dx, dy, dz = x[p, 0] - x[a, 0], x[p, 1] - x[a, 1], x[p, 2] - x[a, 2]
        cur = np.sqrt(dx * dx + dy * dy + dz * dz)
        if cur > reach[p]:
            s = reach[p] / cur
            x[p, 0], x[p, 1], x[p, 2] = x[a, 0] + dx * s, x[a, 1] + dy * s, x[a, 2] + dz * s


@numba.njit(cache=True, nogil=True, error_model="numpy")
def push_off_vertices(x: np.ndarray, near: np.ndarray, vertices: np.ndarray,
                      normals: np.ndarray, gap: np.ndarray, behind: float) -> None:
    """Pushes each point of ``x`` (N, 3), in place, out along the normal of one of its
    ``near`` (N, K) vertices (of ``vertices``, ``normals`` (V, 3)) until its offset along it is
    ``gap`` (N,): the vertex with the least offset, the one the point is deepest behind. A point
    more than ``behind`` m behind it (-inf: none) is left where it is (it is on the far side
    of the body, not under that layer)."""
    n, k = near.shape
    for p in range(n):
        best, best_sd = 0, np.inf
        for c in range(k):
            v = near[p, c]
            sd = ((x[p, 0] - vertices[v, 0]) * normals[v, 0]
                  + (x[p, 1] - vertices[v, 1]) * normals[v, 1]
                  + (x[p, 2] - vertices[v, 2]) * normals[v, 2])
            if sd < best_sd:
                best, best_sd = v, sd
        push = gap[p] - best_sd
        if push > 0.0 and best_sd > behind:
            x[p, 0] += push * normals[best, 0]
            x[p, 1] += push * normals[best, 1]
            x[p, 2] += push * normals[best, 2]


SORTED_QUERIES = 64  # from this many query points on, a grid answers them in cell order,
SORTED_CELLS_PER_QUERY = 16  # where it has at most this many cells per query (binning the
# queries passes over every cell: a furniture part's grid of 10**5 cells asked for a few hundred
# body points would spend more on it than the cache saves)


class NearestGrid:
    """The nearest of a fixed point set ``points`` (N, 3) to query points, by a uniform grid of
    cubic cells searched ring by ring outward: the same answers as ``scipy.spatial.cKDTree``
    (but for the order of exactly equidistant points) at a fraction of the cost on points on
    or near a surface, where a query needs only the few cells round it."""

    def __init__(self, points: np.ndarray, per_cell: float = 2.0):
        """``per_cell``: the grid has about N / ``per_cell`` cells over the points' bounds."""
        points = np.ascontiguousarray(points, dtype=float).reshape(-1, 3)
        self.n = len(points)
        lo, hi = point_bounds(points) if self.n else (np.zeros(3), np.zeros(3))
        span = np.maximum(hi - lo, 1e-9)
        self.cell = _cell_size(span, max(self.n / per_cell, 1.0))
        self.lo = lo
        self.dims = np.minimum(np.floor(span / self.cell).astype(np.int64) + 1, 1 << 20)
        self.start, self.order, self.sorted_points = _bin_points(points, lo, self.cell,
                                                                 self.dims)

    def query(self, points: np.ndarray, k: int = 1,
              distance_upper_bound: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        """As ``cKDTree.query`` for Euclidean distance: the distances and indices of the ``k``
        nearest points of each of ``points`` (Q, 3) (or (3,)), nearest first, (Q, k), or (Q,)
        for ``k`` 1; only those nearer than ``distance_upper_bound`` (the rest: inf and N)."""
        q = np.ascontiguousarray(points, dtype=float)
        single = q.ndim == 1
        q = q.reshape(-1, 3)
        if len(q) < SORTED_QUERIES or len(q) * SORTED_CELLS_PER_QUERY < len(self.start):
            dist, idx = grid_nearest(q, int(k), float(distance_upper_bound), self.lo, self.cell,
                                     self.dims, self.start, self.order, self.sorted_points)
        else:
            # The queries in cell order (the grid's own binning): neighbouring queries search
            # the same cells while they are in cache, ~25 % less per query on a strand or
            # garment's points; each answer is the query's alone, so the same answers.
            _, by_cell, in_order = _bin_points(q, self.lo, self.cell, self.dims)
            found, found_idx = grid_nearest(in_order, int(k), float(distance_upper_bound),
                                            self.lo, self.cell, self.dims, self.start,
                                            self.order, self.sorted_points)
            dist, idx = np.empty_like(found), np.empty_like(found_idx)
            dist[by_cell], idx[by_cell] = found, found_idx
        if k == 1:
            dist, idx = dist[:, 0], idx[:, 0]
        if single:
            return dist[0], idx[0]
        return dist, idx


def _cell_size(span: np.ndarray, cells: float) -> float:
    """The edge (m) of cubic cells of which about ``cells`` cover a box of ``span`` (3,) (at
    least one cell along each axis, so flat and thin point sets get cells of their own
    size)."""
    return _cell_edge(float(span[0]), float(span[1]), float(span[2]), float(cells))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _cell_edge(sx: float, sy: float, sz: float, cells: float) -> float:
    """:func:`_cell_size` for a box of ``sx`` x ``sy`` x ``sz``: a bisection (to 1e-7 of the
    span), as the count of cells falls while the edge grows. The count is a product of whole
    numbers in floats, exact below 2**53, and any count above that is past ``cells`` either
    way: the same decisions as exact integers (a grid is built for every shell position, and
    the bisection's 24 steps in Python cost as much as binning a few thousand points)."""
    lo, hi = 1e-9, max(sx, sy, sz) * 2 + 1e-9
    for _ in range(24):
        mid = 0.5 * (lo + hi)
        if (np.floor(sx / mid) + 1.0) * (np.floor(sy / mid) + 1.0) \
                * (np.floor(sz / mid) + 1.0) > cells:
            lo = mid
        else:
            hi = mid
    return hi


@numba.njit(cache=True, nogil=True, error_model="numpy")
def point_bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The least and greatest coordinates (D,) each of ``points`` (N, D), N > 0, of their
    dtype: ``points.min(axis=0)`` and ``points.max(axis=0)`` (the same numbers, NaN aside) in
    one pass, where numpy's column reductions over a few columns cost ten times more."""
    if points.shape[0] == 0:
        raise ValueError("point_bounds: no points")
    lo = points[0].copy()
    hi = points[0].copy()
    for p in range(1, points.shape[0]):
        for a in range(points.shape[1]):
            v = points[p, a]
            if v < lo[a]:
                lo[a] = v
            if v > hi[a]:
                hi[a] = v
    return lo, hi


@numba.njit(cache=True, nogil=True, error_model="numpy")
def points_in_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Indices (M,), in order, of the ``points`` (N, 3) (float32 or float64) inside the box
    ``lo``..``hi`` (3,) float64, bounds included, each coordinate compared in float64 (as
    numpy compares a float32 array with a float64 one)."""
    out = np.empty(points.shape[0], dtype=np.int64)
    m = 0
    for p in range(points.shape[0]):
        x, y, z = np.float64(points[p, 0]), np.float64(points[p, 1]), np.float64(points[p, 2])
        if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] and lo[2] <= z <= hi[2]:
            out[m] = p
            m += 1
    return out[:m].copy()


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _bin_points(points: np.ndarray, lo: np.ndarray, cell: float, dims: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid of :class:`NearestGrid` over ``points`` (N, 3): each point's cell (corner
    ``lo`` (3,), cubic cells of edge ``cell``, ``dims`` (3,) per axis, x fastest; points
    outside the grid in its border cells), then a counting sort by cell, which keeps the
    points of a cell in their input order. Returns ``start`` (C + 1,) (the points of cell c
    are ``start[c]:start[c + 1]``), ``order`` (N,) (their input indices) and the sorted points
    (N, 3)."""
    n = points.shape[0]
    start = np.zeros(dims[0] * dims[1] * dims[2] + 1, dtype=np.int64)
    cell_of = np.empty(n, dtype=np.int64)
    for p in range(n):
        flat = np.int64(0)
        for a in range(2, -1, -1):
            i = np.int64(np.floor((points[p, a] - lo[a]) / cell))
            i = min(max(i, np.int64(0)), dims[a] - 1)
            flat = flat * dims[a] + i
        cell_of[p] = flat
        start[flat + 1] += 1
    for c in range(1, start.shape[0]):
        start[c] += start[c - 1]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    sorted_points = np.empty((n, 3))
    for p in range(n):
        s = fill[cell_of[p]]
        fill[cell_of[p]] += 1
        order[s] = p
        sorted_points[s, 0], sorted_points[s, 1], sorted_points[s, 2] = (
            points[p, 0], points[p, 1], points[p, 2])
    return start, order, sorted_points


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _gap2(q: float, lo: float, i: int, cell: float) -> float:
    """The squared distance along one axis from coordinate ``q`` to grid cell ``i`` (0 in it)."""
    below = lo + i * cell - q
    if below > 0.0:
        return below * below
    above = q - (lo + (i + 1) * cell)
    return above * above if above > 0.0 else 0.0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def grid_nearest(queries: np.ndarray, k: int, upper: float, lo: np.ndarray, cell: float,
                 dims: np.ndarray, start: np.ndarray, order: np.ndarray,
                 sorted_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` nearest grid points of each of ``queries`` (Q, 3) nearer than ``upper``:
    distances and point indices, (Q, k) each, nearest first (inf and N where there are fewer).
    The grid: corner ``lo`` (3,), cubic cells of edge ``cell`` (m), ``dims`` (3,) cells per
    axis; the points of flat cell ``c`` (x fastest) are ``sorted_points[start[c]:start[c+1]]``
    (P, 3), originally ``order[start[c]:start[c+1]]``. Cells are searched in rings (cubes'
    shells) round the query's cell until no unsearched ring can hold a nearer point."""
    n_q = queries.shape[0]
    n = sorted_points.shape[0]
    dist = np.full((n_q, k), np.inf)
    idx = np.full((n_q, k), n, dtype=np.int64)
    best2 = np.empty(k)
    best = np.empty(k, dtype=np.int64)
    upper2 = upper * upper
    qc = np.empty(3, dtype=np.int64)
    for p in range(n_q):
        qx, qy, qz = queries[p, 0], queries[p, 1], queries[p, 2]
        margin = np.inf  # the least distance from the query to its own cell's faces
        r0 = 0
        r_max = 0
        for a in range(3):
            rel = (queries[p, a] - lo[a]) / cell
            c = np.int64(np.floor(rel))
            qc[a] = c
            margin = min(margin, min(rel - c, c + 1 - rel) * cell)
            r0 = max(r0, -c, c - (dims[a] - 1))
            r_max = max(r_max, c, dims[a] - 1 - c)
        found = 0
        for c in range(k):
            best2[c] = np.inf
            best[c] = n
        # The squared distance a point must beat: the bound, then the k-th best once k are
        # found (each below the bound), one number for every test below.
        worst = upper2
        for r in range(r0, r_max + 1):
            if r > 0:
                bound = (r - 1) * cell + margin
                if bound * bound > upper2:
                    break
                if found == k and bound * bound >= worst:
                    break
            x0, x1 = max(qc[0] - r, 0), min(qc[0] + r, dims[0] - 1)
            y0, y1 = max(qc[1] - r, 0), min(qc[1] + r, dims[1] - 1)
            z0, z1 = max(qc[2] - r, 0), min(qc[2] + r, dims[2] - 1)
            for iz in range(z0, z1 + 1):
                on_z = abs(iz - qc[2]) == r
                # A layer (then a row) of cells whose gap along z (then y and z) alone is no
                # nearer than the k-th best holds no cell the box test below would pass.
                gz = _gap2(qz, lo[2], iz, cell)
                if gz >= worst:
                    continue
                for iy in range(y0, y1 + 1):
                    on_yz = on_z or abs(iy - qc[1]) == r
                    gyz = gz + _gap2(qy, lo[1], iy, cell)
                    if gyz >= worst:
                        continue
                    row = dims[0] * (iy + dims[1] * iz)
                    ix = x0
                    while ix <= x1:
                        if not on_yz and abs(ix - qc[0]) != r:
                            # Inside the ring's shell: only its two x faces are on it.
                            ix = qc[0] + r
                            continue
                        flat = ix + row
                        if start[flat] == start[flat + 1]:
                            ix += 1
                            continue
                        # The cell's box no nearer than the k-th best: none of its points is.
                        box2 = gyz + _gap2(qx, lo[0], ix, cell)
                        if box2 >= worst:
                            ix += 1
                            continue
                        for s in range(start[flat], start[flat + 1]):
                            dx = sorted_points[s, 0] - qx
                            dy = sorted_points[s, 1] - qy
                            dz = sorted_points[s, 2] - qz
                            d2 = dx * dx + dy * dy + dz * dz
                            if d2 < worst:
                                c = k - 1
                                while c > 0 and best2[c - 1] > d2:
                                    best2[c] = best2[c - 1]
                                    best[c] = best[c - 1]
                                    c -= 1
                                best2[c] = d2
                                best[c] = s
                                if found < k:
                                    found += 1
                                if found == k:
                                    worst = best2[k - 1]
                        ix += 1
        for c in range(found):
            dist[p, c] = np.sqrt(best2[c])
            idx[p, c] = order[best[c]]
    return dist, idx


def frozen(a: np.ndarray, dtype=np.float64) -> np.ndarray:
    """``a`` as a C-contiguous read-only array of ``dtype`` (a view where it already is one): a
    kernel compiles once per distinct argument type, read-only flag included, so its inputs
    are passed one way."""
    out = np.ascontiguousarray(a, dtype=dtype).view()
    out.flags.writeable = False
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _line_face(ox: float, oy: float, oz: float, dx: float, dy: float, dz: float,
               a: np.ndarray, e1: np.ndarray, e2: np.ndarray, f: int,
               ) -> tuple[float, float, float, bool]:
    """Barycentric u, w, depth t of line ``o`` + t ``d`` through triangle ``f`` (corner
    ``a[f]``, edges ``e1[f]``, ``e2[f]``) and whether it crosses the triangle's plane at all
    (Moller-Trumbore; numpy's order of operations)."""
    px = dy * e2[f, 2] - dz * e2[f, 1]
    py = dz * e2[f, 0] - dx * e2[f, 2]
    pz = dx * e2[f, 1] - dy * e2[f, 0]
    det = e1[f, 0] * px + e1[f, 1] * py + e1[f, 2] * pz
    crosses = abs(det) > 1e-14
    inv = 1.0 / det if crosses else 0.0
    sx, sy, sz = ox - a[f, 0], oy - a[f, 1], oz - a[f, 2]
    qx = sy * e1[f, 2] - sz * e1[f, 1]
    qy = sz * e1[f, 0] - sx * e1[f, 2]
    qz = sx * e1[f, 1] - sy * e1[f, 0]
    u = (sx * px + sy * py + sz * pz) * inv
    w = (dx * qx + dy * qy + dz * qz) * inv
    t = (e2[f, 0] * qx + e2[f, 1] * qy + e2[f, 2] * qz) * inv
    return u, w, t, crosses


@numba.njit(cache=True, nogil=True, error_model="numpy")
def face_frames(vertices: np.ndarray, faces: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per face of a mesh ``vertices`` (N, 3) with ``faces`` (F, 3) int: its first corner
    ``a`` and the edges ``e1``, ``e2`` from it (F, 3 each), its middle (the corners' mean,
    (F, 3)) and its reach (F,): the distance from the middle to its farthest corner, a
    millionth and a nanometre more, so that a line passing further from the middle cannot
    cross the face. One pass over the faces, each number as numpy's vectorised
    ``a + (e1 + e2) / 3`` and ``einsum`` of the squared distances give it."""
    n_f = faces.shape[0]
    a = np.empty((n_f, 3))
    e1 = np.empty((n_f, 3))
    e2 = np.empty((n_f, 3))
    middle = np.empty((n_f, 3))
    reach = np.empty(n_f)
    for f in range(n_f):
        i, j, k = faces[f, 0], faces[f, 1], faces[f, 2]
        for c in range(3):
            a[f, c] = vertices[i, c]
            e1[f, c] = vertices[j, c] - a[f, c]
            e2[f, c] = vertices[k, c] - a[f, c]
            middle[f, c] = a[f, c] + (e1[f, c] + e2[f, c]) / 3.0
        # Squared distances summed as numpy's einsum sums three terms: (x x + z z) + y y.
        ax, ay, az = (a[f, 0] - middle[f, 0], a[f, 1] - middle[f, 1],
                      a[f, 2] - middle[f, 2])
        bx, by, bz = (e1[f, 0] + a[f, 0] - middle[f, 0], e1[f, 1] + a[f, 1] - middle[f, 1],
                      e1[f, 2] + a[f, 2] - middle[f, 2])
        cx, cy, cz = (e2[f, 0] + a[f, 0] - middle[f, 0], e2[f, 1] + a[f, 1] - middle[f, 1],
                      e2[f, 2] + a[f, 2] - middle[f, 2])
        far2 = max(max((ax * ax + az * az) + ay * ay, (bx * bx + bz * bz) + by * by),
                   (cx * cx + cz * cz) + cy * cy)
        reach[f] = np.sqrt(far2) * (1 + 1e-6) + 1e-9
    return a, e1, e2, middle, reach


FAN_WITNESS, NO_WITNESS = -1, -2  # a line's witness besides a face: its own fan's winding, none


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fan_witnesses(vertices: np.ndarray, normals: np.ndarray, shell: np.ndarray,
                  a: np.ndarray, e1: np.ndarray, e2: np.ndarray, corner_start: np.ndarray,
                  corner_face: np.ndarray, corner_j: np.ndarray, corner_k: np.ndarray,
                  centres: np.ndarray, lo: float, hi: float, margin: float) -> np.ndarray:
    """(C,) what shows the normal line of each body vertex ``centres`` (C,) (``vertices``,
    ``normals`` (N, 3)) crossing its own fan of the shell ``shell`` (N, 3), whose faces are
    given by a corner ``a`` and edges ``e1``, ``e2`` (F, 3): the last fan face it passes
    ``margin`` (barycentric) inside at a depth in [``lo``, ``hi``] m, else ``FAN_WITNESS`` where
    the fan's boundary (the edges ``corner_j`` -> ``corner_k`` of the vertex's corners
    ``corner_start[v]:corner_start[v + 1]``, faces ``corner_face``) winds once round the line,
    the line touches a fan face and every face it touches is at a depth in range, else
    ``NO_WITNESS``."""
    out = np.full(centres.shape[0], NO_WITNESS, dtype=np.int64)
    m = margin
    for r in range(centres.shape[0]):
        c = centres[r]
        ox, oy, oz = vertices[c, 0], vertices[c, 1], vertices[c, 2]
        dx, dy, dz = normals[c, 0], normals[c, 1], normals[c, 2]
        touched = False
        off = False
        winding = 0.0
        for s in range(corner_start[c], corner_start[c + 1]):
            f = corner_face[s]
            u, w, t, crosses = _line_face(ox, oy, oz, dx, dy, dz, a, e1, e2, f)
            deep = crosses and t >= lo and t <= hi
            if deep and u >= m and w >= m and u + w <= 1 - m:
                out[r] = f
            if crosses and u >= -m and w >= -m and u + w <= 1 + m:
                touched = True
                if not deep:
                    off = True
            j, k = corner_j[s], corner_k[s]
            ax, ay, az = shell[j, 0] - ox, shell[j, 1] - oy, shell[j, 2] - oz
            bx, by, bz = shell[k, 0] - ox, shell[k, 1] - oy, shell[k, 2] - oz
            an = ax * dx + ay * dy + az * dz
            bn = bx * dx + by * dy + bz * dz
            cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
            winding += np.arctan2(dx * cx + dy * cy + dz * cz,
                                  (ax * bx + ay * by + az * bz) - an * bn)
        if out[r] == NO_WITNESS and touched and not off \
                and abs(winding / (2 * np.pi) - 1.0) < 0.5:
            out[r] = FAN_WITNESS
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _crosses_well_inside(vertices: np.ndarray, normals: np.ndarray, a: np.ndarray,
                         e1: np.ndarray, e2: np.ndarray, middle: np.ndarray, reach: np.ndarray,
                         c: int, f: int, lo: float, hi: float, margin: float) -> bool:
    """Whether the normal line of body vertex ``c`` passes ``margin`` (barycentric) inside face
    ``f`` at a depth in [``lo``, ``hi``] m (see :func:`cross_pairs`)."""
    m = margin
    ox, oy, oz = vertices[c, 0], vertices[c, 1], vertices[c, 2]
    dx, dy, dz = normals[c, 0], normals[c, 1], normals[c, 2]
    rx, ry, rz = middle[f, 0] - ox, middle[f, 1] - oy, middle[f, 2] - oz
    dn = max(dx * dx + dy * dy + dz * dz, 1e-300)
    along = (rx * dx + ry * dy + rz * dz) / np.sqrt(dn)
    off2 = rx * rx + ry * ry + rz * rz - along * along
    r = reach[f]
    t_scale = 1.0 / np.sqrt(dn)
    if not (off2 <= r * r and along + r >= lo / t_scale - 1e-9
            and along - r <= hi / t_scale + 1e-9):
        return False
    u, w, t, crosses = _line_face(ox, oy, oz, dx, dy, dz, a, e1, e2, f)
    return crosses and t >= lo and t <= hi and u >= m and w >= m and u + w <= 1 - m


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cross_pairs(vertices: np.ndarray, normals: np.ndarray, a: np.ndarray, e1: np.ndarray,
                e2: np.ndarray, middle: np.ndarray, reach: np.ndarray, line_vertex: np.ndarray,
                line_out: np.ndarray, pair_line: np.ndarray, pair_face: np.ndarray, lo: float,
                hi: float, margin: float, out: np.ndarray) -> None:
    """Records, in place, ``out[line_out[l]] = f`` for each pair (``pair_line`` l,
    ``pair_face`` f) (P,) whose line, the normal line of body vertex ``line_vertex[l]``
    (``vertices``, ``normals`` (N, 3)), passes ``margin`` (barycentric) inside face f (corner
    ``a``, edges ``e1``, ``e2`` (F, 3)) at a depth in [``lo``, ``hi``] m; the last such pair of
    a line wins. A face whose ``middle`` (F, 3) is further from the line than its ``reach``
    (F,) (its farthest corner), or whose reach along the line misses the depth range, is not
    cast."""
    for s in range(pair_line.shape[0]):
        ln, f = pair_line[s], pair_face[s]
        if _crosses_well_inside(vertices, normals, a, e1, e2, middle, reach, line_vertex[ln], f,
                                lo, hi, margin):
            out[line_out[ln]] = f


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cross_listed(vertices: np.ndarray, normals: np.ndarray, a: np.ndarray, e1: np.ndarray,
                 e2: np.ndarray, middle: np.ndarray, reach: np.ndarray, line_vertex: np.ndarray,
                 line_out: np.ndarray, listed: np.ndarray, group_start: np.ndarray,
                 group_face: np.ndarray, lo: float, hi: float, margin: float,
                 out: np.ndarray) -> None:
    """:func:`cross_pairs` of every line l (body vertex ``line_vertex[l]``, recorded at
    ``out[line_out[l]]``) with the faces of the distinct groups ``listed[l]`` (L, M) names,
    in ascending group order, each group g's faces ``group_face[group_start[g]:group_start[g +
    1]]`` in order (a shell vertex's fan: the corners of :class:`~datagen.people.shells._Corners`;
    faces themselves: one each): the pairs ``np.unique`` of (line, group) and their expansion
    give, in the same order, so the same last crossing wins."""
    groups = np.empty(listed.shape[1], dtype=np.int64)
    for ln in range(listed.shape[0]):
        groups[:] = listed[ln]
        groups.sort()
        c = line_vertex[ln]
        for j in range(groups.shape[0]):
            g = groups[j]
            if j and g == groups[j - 1]:
                continue
            for s in range(group_start[g], group_start[g + 1]):
                f = group_face[s]
                if _crosses_well_inside(vertices, normals, a, e1, e2, middle, reach, c, f, lo,
                                        hi, margin):
                    out[line_out[ln]] = f


@numba.njit(cache=True, nogil=True, error_model="numpy")
def area_weighted_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float64 unit vertex normals of a mesh ``vertices`` (V, 3) (float32 or float64)
    with ``faces`` (F, 3): each vertex's sum of its faces' cross products (twice their area
    times their normal, in the vertices' dtype, summed in float64 face by face and corner by
    corner), divided by its length (at least 1e-12): the numbers of
    :func:`datagen.people.regions.vertex_normals`' numpy expression (``np.cross``, a
    ``bincount`` per axis and ``np.linalg.norm``) in one pass and no (F, 3, 3) copy."""
    n_v = vertices.shape[0]
    summed = np.zeros((n_v, 3))
    for f in range(faces.shape[0]):
        i, j, k = faces[f, 0], faces[f, 1], faces[f, 2]
        ux, uy, uz = vertices[j, 0] - vertices[i, 0], vertices[j, 1] - vertices[i, 1], \
            vertices[j, 2] - vertices[i, 2]
        wx, wy, wz = vertices[k, 0] - vertices[i, 0], vertices[k, 1] - vertices[i, 1], \
            vertices[k, 2] - vertices[i, 2]
        cx, cy, cz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        for v in (i, j, k):
            summed[v, 0] += np.float64(cx)
            summed[v, 1] += np.float64(cy)
            summed[v, 2] += np.float64(cz)
    out = np.empty((n_v, 3))
    for v in range(n_v):
        x, y, z = summed[v, 0], summed[v, 1], summed[v, 2]
        length = max(np.sqrt(x * x + y * y + z * z), 1e-12)
        out[v, 0], out[v, 1], out[v, 2] = x / length, y / length, z / length
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def push_off_nearest(p: np.ndarray, nearest: np.ndarray, clearance: np.ndarray,
                     vertices: np.ndarray, normals: np.ndarray, snap: bool, floor: float,
                     ) -> np.ndarray:
    """``p`` (N, 3) moved out along the normal of its ``nearest`` (N,) vertex (of
    ``vertices``, ``normals`` (V, 3); V or more: none, the point stays) until its offset along
    it is ``clearance`` (N,) where it is less (``snap``: to exactly that offset either way),
    then raised to at least ``floor``; a new (N, 3) array. One pass with numpy's order of
    operations (the offset's products summed x, y, z), so the numbers are those of the
    whole-array expression hair's :meth:`~datagen.people.hair.HeadFrame.off_body` had."""
    n_v = vertices.shape[0]
    out = np.empty((p.shape[0], 3))
    for i in range(p.shape[0]):
        x, y, z = p[i, 0], p[i, 1], p[i, 2]
        v = nearest[i]
        if v < n_v:
            nx, ny, nz = normals[v, 0], normals[v, 1], normals[v, 2]
            h = (x - vertices[v, 0]) * nx + (y - vertices[v, 1]) * ny + (z - vertices[v, 2]) * nz
            shift = clearance[i] - h
            if not snap and shift < 0.0:
                shift = 0.0
            x, y, z = x + shift * nx, y + shift * ny, z + shift * nz
        if z < floor:
            z = floor
        out[i, 0], out[i, 1], out[i, 2] = x, y, z
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def farthest_xy2(vertices: np.ndarray, x: float, y: float) -> float:
    """The largest squared distance in the ground plane from (``x``, ``y``) to any of
    ``vertices`` (N, 3), N > 0 (float32 or float64, each coordinate taken in float64): numpy's
    ``((v[:, :2] - (x, y)) ** 2).sum(axis=1).max()`` as ``d0 * d0 + d1 * d1``, NaN if any is,
    in one pass with no (N, 2) copies."""
    best = -np.inf
    for i in range(vertices.shape[0]):
        dx = np.float64(vertices[i, 0]) - x
        dy = np.float64(vertices[i, 1]) - y
        r2 = dx * dx + dy * dy
        if r2 != r2:
            return r2
        if r2 > best:
            best = r2
    return best


@numba.njit(cache=True, nogil=True, error_model="numpy")
def turned_about_z(vertices: np.ndarray, c: float, s: float, shift: np.ndarray) -> np.ndarray:
    """(N, 3) float32: ``vertices`` (N, 3) (any float dtype, taken in float64) turned about +Z
    by the angle of cosine ``c`` and sine ``s``, then moved by ``shift`` (3,), rounded once to
    float32 at the end: x c - y s, x s + y c and z, each plus its shift, in float64. A product
    ``v @ rot.T`` by BLAS may fuse a multiply and an add (one rounding less), which moves a
    float64 sum by a unit in its last place in about half the rows but leaves the float32
    vertex the same but for about one coordinate in 10**9 (a rounding tie's neighbourhood)."""
    out = np.empty((vertices.shape[0], 3), dtype=np.float32)
    for i in range(vertices.shape[0]):
        x, y, z = np.float64(vertices[i, 0]), np.float64(vertices[i, 1]), \
            np.float64(vertices[i, 2])
        out[i, 0] = np.float32((x * c - y * s) + shift[0])
        out[i, 1] = np.float32((x * s + y * c) + shift[1])
        out[i, 2] = np.float32(z + shift[2])
    return out
