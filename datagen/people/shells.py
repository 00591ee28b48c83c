"""Meshes grown from the posed body surface: fitted offset shells and hanging drapes.

A shell (:func:`shell`) is the body faces of a region (:mod:`datagen.people.regions`) copied and
pushed out along the posed vertex normals by a thickness, so it follows any pose and carries
Anny's UVs for its fabric pattern. Where that offset would leave a body vertex of the region
outside the shell (creases: armpits, inner elbows, crotch, toes), :func:`fit_shell` refits it
locally, so no covered body vertex is outside its shell. A drape (:func:`drape`) is a skirt:
rings from the waist to the hem, each the outline of the hips/legs at that height (angular max
radius) plus thickness, flaring outward below the hips. Garments and hair use both; nothing
here draws random numbers.
"""

from __future__ import annotations

import functools
import threading
from collections import OrderedDict

import numpy as np

from datagen.people.kernels import (
    FAN_WITNESS,
    NO_WITNESS,
    NearestGrid,
    cross_listed,
    cross_pairs,
    face_frames,
    fan_witnesses,
    frozen,
)
from datagen.people.regions import BodyRegions
from datagen.people.surface_distance import SurfaceDistance, in_crease
from datagen.spec import Material, MeshPart

# What depends only on a mesh's faces (neighbour means, corners, edges), kept for the last few
# meshes: a person's garments ask for the same faces several times per dressing (the fit, the
# push out of the body, the ease, the cover checks) and again at every dressing with the same
# cuts. Keyed by the exact faces, so a cached answer is the one a fresh build gives.
_BY_FACES: OrderedDict[tuple, object] = OrderedDict()
_BY_FACES_SIZE = 48
_BY_FACES_LOCK = threading.Lock()


def _by_faces(build):
    """``build(faces, n_vert)`` remembered for its exact arguments (see ``_BY_FACES``); what it
    returns is shared, so its arrays are made read-only."""

    @functools.wraps(build)
    def cached(faces: np.ndarray, n_vert: int):
        faces = np.asarray(faces)
        key = (build.__name__, int(n_vert), faces.dtype.str, faces.shape, faces.tobytes())
        with _BY_FACES_LOCK:
            hit = _BY_FACES.get(key)
            if hit is not None:
                _BY_FACES.move_to_end(key)
                return hit
        hit = build(faces, n_vert)
        for a in hit if isinstance(hit, tuple) else vars(hit).values() if isinstance(
                hit, _Corners) else ():
            a.flags.writeable = False
        with _BY_FACES_LOCK:
            _BY_FACES[key] = hit
            while len(_BY_FACES) > _BY_FACES_SIZE:
                _BY_FACES.popitem(last=False)
        return hit

    return cached


@_by_faces
def _neighbour_mean(faces: np.ndarray, n_vert: int):
    """(V, V) sparse row-stochastic matrix: the mean over each vertex and its mesh neighbours."""
    from scipy.sparse import coo_matrix

    a, b = faces.ravel(), faces[:, [1, 2, 0]].ravel()  # every directed face edge
    rows = np.concatenate([a, b, np.arange(n_vert)])
    cols = np.concatenate([b, a, np.arange(n_vert)])
    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vert, n_vert)).tocsr()
    return adj.multiply(1.0 / np.asarray(adj.sum(axis=1))).tocsr()


def smooth_normals(normals: np.ndarray, faces: np.ndarray, iterations: int) -> np.ndarray:
    """Average each vertex normal with its mesh neighbours ``iterations`` times: offsets along
    smoothed normals do not fold in creases (toe gaps, armpits) the way raw normals do."""
    adj = _neighbour_mean(faces, len(normals))
    n = normals
    for _ in range(iterations):
        n = adj @ n
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return n


# How far out (m) along a covered body vertex's normal the garment must cross that line: from
# the skin itself (no body point outside the shell at all, 5 mm stricter than the tests'
# tolerance) to a bit less than the tests' 5 cm reach.
COVER_DEPTH = (0.0, 0.04)
# Barycentric margin of a line/face crossing that float32 rounding of the mesh cannot undo.
_HIT_MARGIN = 1e-3
# Spacing (m) of the points strung along a body normal line to find far shell faces it
# crosses, and how many faces (centred nearest) each point tries where the faces round the
# nearest shell vertices show none.
_STRING = 0.005
_STRING_FACES = 6
# How far the shell vertex of a crumpled fan is nudged back from the fan face its body normal
# line should cross, as a fraction of the way to the middle of that face's far edge: enough to
# put the line a rounding-proof margin inside the face, little enough not to show.
_NUDGE = 0.1
# How far (m) outside the body's triangles a shell vertex sunk into a crease is put back.
SHELL_CLEARANCE = 0.001
# The most (m) any garment vertex may lie inside its wearer's body (issue 16's rule), whatever
# the pose: what :func:`out_of_body` restores where a step of the dressing may have broken it.
DEPTH_LIMIT = 0.002


class _Corners:
    """A mesh's face corners grouped by vertex: for the corners of vertex ``v``
    (``start[v]:start[v + 1]``), the face ``face`` and its edge ``j`` -> ``k`` opposite the
    corner, in winding order, so the edges of one vertex's corners are its fan's boundary."""

    def __init__(self, faces: np.ndarray, n_vert: int):
        order = np.argsort(faces.ravel(), kind="stable")
        self.face = order // 3
        corner = order % 3
        self.j = faces[self.face, (corner + 1) % 3]
        self.k = faces[self.face, (corner + 2) % 3]
        self.start = np.concatenate([[0], np.cumsum(np.bincount(faces.ravel(),
                                                                minlength=n_vert))])

    def of(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position in ``rows``, corner index) of every corner of the vertices ``rows``."""
        start, count = self.start[rows], self.start[rows + 1] - self.start[rows]
        owner = np.repeat(np.arange(len(rows)), count)
        first = np.cumsum(count) - count
        return owner, np.arange(count.sum()) - first[owner] + start[owner]


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, 3) row-wise cross products of (N, 3) arrays: ``np.cross``'s arithmetic (the same
    bits) without its axis shuffling, which costs more than the products on these sizes."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _fan_angles(vertices: np.ndarray, normals: np.ndarray, shell_vertices: np.ndarray,
                corners: _Corners, c: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The signed angle the shell edge of each corner ``idx`` (of vertex ``c``) spans round
    that vertex's body normal line."""
    nc = normals[c]
    a = shell_vertices[corners.j[idx]] - vertices[c]
    b = shell_vertices[corners.k[idx]] - vertices[c]
    an, bn = np.einsum("ij,ij->i", a, nc), np.einsum("ij,ij->i", b, nc)
    return np.arctan2(np.einsum("ij,ij->i", nc, _cross(a, b)),
                      np.einsum("ij,ij->i", a, b) - an * bn)


def uncovered(vertices: np.ndarray, normals: np.ndarray, shell_vertices: np.ndarray,
              faces: np.ndarray, centres: np.ndarray, probe: float,
              depth: tuple[float, float] = COVER_DEPTH) -> np.ndarray:
    """(len(centres),) bool: which body vertices ``centres`` the shell leaves uncovered, i.e.
    whose normal line does not cross the shell at a depth in ``depth`` (m out from the vertex).
    ``vertices``/``normals`` (N, 3): the body under ``shell_vertices`` (N, 3), same indices,
    ``faces`` the shell's; ``probe``: about where (m out) the shell should be.

    A line counts as crossing if it passes well inside a shell face (of the vertex's own fan,
    round the shell vertex nearest the probe point, or centred near the line) at a depth in the
    range, or if the boundary of the vertex's own shell fan winds once round it (so it, and any
    line within rounding error of it, crosses the fan) and every fan face it touches is at a
    depth in the range."""
    corners = corners_of(faces, len(vertices))
    return _witness(vertices, normals, shell_vertices, faces, corners, centres, probe,
                    depth) == _NONE


_FAN, _NONE = FAN_WITNESS, NO_WITNESS  # witnesses besides a face: the own fan's winding, none
_STALE = -3  # a witness whose shell vertices moved: to be looked for again


class Witnesses:
    """:func:`uncovered` for one shell (``faces`` (F, 3) over ``n_vert`` vertices) moved
    step by step, the lines and depth range the same at every call: each line's witness
    (:func:`_witness`) is kept, and a line is cast again only where no vertex of its witness
    face (or of its own fan) moved since (a face that did not move is crossed as before)."""

    def __init__(self, faces: np.ndarray, n_vert: int):
        self.faces = np.asarray(faces)
        self.corners = corners_of(self.faces, n_vert)
        self.witness = np.full(n_vert, _STALE, dtype=np.int64)  # per body line (vertex)
        self.shell: np.ndarray | None = None
        self._fan_row, self._fan_idx = self.corners.of(np.arange(n_vert))

    def uncovered(self, vertices: np.ndarray, normals: np.ndarray,
                  shell_vertices: np.ndarray, centres: np.ndarray, probe: float,
                  depth: tuple[float, float] = COVER_DEPTH) -> np.ndarray:
        """(len(centres),) bool: :func:`uncovered` of ``centres`` on ``shell_vertices``."""
        if self.shell is not None:
            moved = (shell_vertices != self.shell).any(axis=1)
            if moved.any():
                w = self.witness
                fan_moved = moved | (np.bincount(self._fan_row, moved[self.corners.j[
                    self._fan_idx]], minlength=len(w)) > 0)
                stale = np.where(w >= 0, moved[self.faces[np.maximum(w, 0)]].any(axis=1),
                                 (w == _FAN) & fan_moved)
                w[stale] = _STALE
        cast = centres[self.witness[centres] <= _NONE]
        self.witness[cast] = _witness(vertices, normals, shell_vertices, self.faces,
                                      self.corners, cast, probe, depth)
        self.shell = np.array(shell_vertices, copy=True)
        return self.witness[centres] == _NONE


def _witness(vertices: np.ndarray, normals: np.ndarray, shell_vertices: np.ndarray,
             faces: np.ndarray, corners: _Corners, centres: np.ndarray, probe: float,
             depth: tuple[float, float]) -> np.ndarray:
    """What shows each line of :func:`uncovered` crossing the shell: the index of a face it
    passes well inside, ``_FAN`` (the own fan's winding) or ``_NONE``. A witness stays valid
    while its shell vertices do not move."""
    lo, hi = float(depth[0]), float(depth[1])
    n_c = len(centres)
    if not n_c:
        return np.full(0, _NONE, dtype=np.int64)
    vertices, normals = frozen(vertices), frozen(normals)
    centres = frozen(centres, np.int64)
    # Each face's corner, edges, middle and reach, in one pass: a line that passes further
    # from a face's middle than its reach cannot cross the face, nor one whose corners all
    # lie outside the depth range along it.
    a, e1, e2, middle, reach = (frozen(v) for v in face_frames(frozen(shell_vertices),
                                                               frozen(faces, np.int64)))
    # The own fan: a crossing well inside one of its faces, else the winding test.
    out = fan_witnesses(vertices, normals, frozen(shell_vertices), a, e1, e2,
                        frozen(corners.start, np.int64), frozen(corners.face, np.int64),
                        frozen(corners.j, np.int64), frozen(corners.k, np.int64), centres, lo,
                        hi, _HIT_MARGIN)

    def cross_faces(todo: np.ndarray, rows: np.ndarray, pf: np.ndarray) -> None:
        """Record witnesses of the lines ``todo[rows]`` among the faces ``pf`` (one each)."""
        cross_pairs(vertices, normals, a, e1, e2, middle, reach, frozen(centres[todo], np.int64),
                    frozen(todo, np.int64), frozen(rows, np.int64), frozen(pf, np.int64), lo,
                    hi, _HIT_MARGIN, out)

    def cross_groups(todo: np.ndarray, listed: np.ndarray, start: np.ndarray,
                     group_face: np.ndarray) -> None:
        """Record witnesses of the lines ``todo`` among the faces of the groups ``listed``
        (len(todo), M) names (:func:`~datagen.people.kernels.cross_listed`)."""
        cross_listed(vertices, normals, a, e1, e2, middle, reach, frozen(centres[todo], np.int64),
                     frozen(todo, np.int64), frozen(listed, np.int64), start, group_face, lo, hi,
                     _HIT_MARGIN, out)

    # Where the shell slid sideways: faces round the shell vertex nearest the probe point.
    todo = np.flatnonzero(out == _NONE)
    if not len(todo):
        return out
    # Nearest-vertex grids (built afresh for every shell position, so their build counts): a
    # tenth of a KD-tree's build and quicker to query on points near a surface.
    tree = NearestGrid(shell_vertices)
    cen = centres[todo]
    _, nearest = tree.query(vertices[cen] + probe * normals[cen])
    row, idx = corners.of(np.asarray(nearest).ravel())
    cross_faces(todo, row, corners.face[idx])

    # Where the shell bridges a crease (a smooth shoe over the toe gaps), the line may first
    # meet it further away: faces round the shell vertices nearest to points strung along the
    # line through the depth range (missing a face there only costs a needless refit); still
    # nothing, the faces centred nearest to those points (slower, finds more). The points go
    # in chunks, nearest the probe first, and a line leaves once it has a witness: which lines
    # end with none is the same as testing every point (a witness is never taken back).
    todo = np.flatnonzero(out == _NONE)
    if not len(todo):
        return out
    corner_start = frozen(corners.start, np.int64)
    corner_face = frozen(corners.face, np.int64)
    steps = np.arange(lo + 0.5 * _STRING, hi, _STRING)
    steps = steps[np.argsort(np.abs(steps - probe), kind="stable")]
    for chunk in (steps[:4], steps[4:12], steps[12:]):
        todo = todo[out[todo] == _NONE]
        if not len(todo) or not len(chunk):
            continue
        cen = centres[todo]
        points = vertices[cen][:, None] + chunk[None, :, None] * normals[cen][:, None]
        _, nearest = tree.query(points.reshape(-1, 3))
        cross_groups(todo, nearest.reshape(len(todo), -1), corner_start, corner_face)
    todo = todo[out[todo] == _NONE]
    if not len(todo):
        return out
    tri = shell_vertices[faces]
    # The face centres (tri.mean(axis=1)'s sum and division, without its reduction).
    centre_tree = NearestGrid((tri[:, 0] + tri[:, 1] + tri[:, 2]) / 3)
    n_faces = len(faces)
    one_each = frozen(np.arange(n_faces + 1), np.int64)  # every face a group of its own
    for chunk in (steps[:6], steps[6:]):
        todo = todo[out[todo] == _NONE]
        if not len(todo) or not len(chunk):
            continue
        cen = centres[todo]
        points = vertices[cen][:, None] + chunk[None, :, None] * normals[cen][:, None]
        _, near = centre_tree.query(points.reshape(-1, 3), k=min(_STRING_FACES, n_faces))
        cross_groups(todo, near.reshape(len(todo), -1), one_each, one_each[:-1])
    return out


@_by_faces
def corners_of(faces: np.ndarray, n_vert: int) -> _Corners:
    """The :class:`_Corners` of a mesh (shared: read-only)."""
    return _Corners(faces, n_vert)


def fit_shell(vertices: np.ndarray, normals: np.ndarray, smoothed: np.ndarray, faces: np.ndarray,
              thickness: float, centres: np.ndarray, max_rounds: int = 12,
              ) -> tuple[np.ndarray, np.ndarray]:
    """Shell vertex positions (N, 3): ``vertices`` offset by ``thickness`` along the
    ``smoothed`` normals, refitted where that leaves body vertices ``centres`` uncovered
    (:func:`uncovered`). Also returns the centres still uncovered after ``max_rounds``.

    In creases smoothed normals slide the shell sideways off the body's normal lines; there the
    offset turns back to each vertex's own normal (``normals``), eased over two rings of
    neighbours so the shell stays smooth. That puts the shell vertex on its body normal line,
    which then crosses the shell unless the fan round it is crumpled (facing offsets folding into
    each other, or a body mesh already folded by the pose). A crumpled vertex is nudged away
    from its fan face spanning the widest angle round the line, which then takes the line
    inside; where that does not do, or the fan is turned inside out all round (an offset deeper
    than the crease is wide, as between the toes), the offset thins there by halves. Each round
    re-checks only the lines whose witness (:func:`_witness`) moved."""
    n_loc = len(vertices)
    mean = _neighbour_mean(faces, n_loc)
    corners = corners_of(faces, n_loc)
    own = np.zeros(n_loc)  # 1: offset along the vertex's own normal
    thin = np.zeros(n_loc)  # offset halved this many times
    nudge = np.zeros((n_loc, 3))
    nudged = np.zeros(n_loc, dtype=bool)  # since it last thinned

    def place() -> np.ndarray:
        lam, halve = own, thin
        for _ in range(2):
            lam, halve = np.maximum(lam, mean @ lam), np.maximum(halve, mean @ halve)
        direction = (1.0 - lam)[:, None] * smoothed + lam[:, None] * normals
        direction /= np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-12)
        return vertices + (thickness * 0.5 ** halve)[:, None] * direction + nudge

    def ring(indices: np.ndarray) -> np.ndarray:
        flag = np.zeros(n_loc)
        flag[indices] = 1.0
        return (mean @ flag) > 0

    shell_vertices = place()
    witness = np.full(len(centres), _NONE, dtype=np.int64)
    todo = np.arange(len(centres))
    for _ in range(max_rounds):
        witness[todo] = _witness(vertices, normals, shell_vertices, faces, corners,
                                 centres[todo], thickness, COVER_DEPTH)
        bad = centres[witness == _NONE]
        if not len(bad):
            break
        fresh, stuck = bad[own[bad] == 0], bad[own[bad] > 0]
        own[ring(fresh)] = 1.0
        if len(stuck):
            row, idx = corners.of(stuck)
            ang = _fan_angles(vertices, normals, shell_vertices, corners, stuck[row], idx)
            order = np.lexsort((-ang, row))
            widest = order[np.r_[True, row[order][1:] != row[order][:-1]]]
            can = (ang[widest] > 0) & ~nudged[stuck[row[widest]]]
            ci, ei = stuck[row[widest[can]]], idx[widest[can]]
            towards = 0.5 * (shell_vertices[corners.j[ei]] + shell_vertices[corners.k[ei]]) \
                - vertices[ci]
            towards -= np.einsum("ij,ij->i", towards, normals[ci])[:, None] * normals[ci]
            nudge[ci] = -_NUDGE * towards
            nudged[ci] = True
            thinned = ring(stuck[row[widest[~can]]])
            thin[thinned] += 1.0
            nudged[thinned] = False
        moved_to = place()
        moved = (moved_to != shell_vertices).any(axis=1)
        shell_vertices = moved_to
        # A face witness moved with any of its corners, a fan witness with any fan vertex.
        row, idx = corners.of(centres)
        fan_moved = moved[centres] | (np.bincount(row, moved[corners.j[idx]],
                                                  minlength=len(centres)) > 0)
        face = np.maximum(witness, 0)
        stale = np.where(witness >= 0, moved[faces[face]].any(axis=1), fan_moved)
        todo = np.flatnonzero(stale | (witness == _NONE))
    else:
        witness[todo] = _witness(vertices, normals, shell_vertices, faces, corners,
                                 centres[todo], thickness, COVER_DEPTH)
        bad = centres[witness == _NONE]
    return shell_vertices, bad


@_by_faces
def edge_list(faces: np.ndarray, n_vert: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh's undirected edges (E, 2), lower index first, sorted, and how many faces share
    each (E,). (One integer key per edge: a 1-D unique, far cheaper than ``unique(axis=0)``.)"""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    key = np.minimum(e[:, 0], e[:, 1]) * n_vert + np.maximum(e[:, 0], e[:, 1])
    uniq, count = np.unique(key, return_counts=True)
    return np.stack([uniq // n_vert, uniq % n_vert], axis=1), count


@_by_faces
def boundary_neighbours(faces: np.ndarray, n_vert: int) -> tuple[np.ndarray, np.ndarray]:
    """The open edges of a mesh: vertex indices (B,) on the boundary with exactly two boundary
    neighbours, and those neighbours (B, 2)."""
    uniq, count = edge_list(faces, n_vert)
    open_edges = uniq[count == 1]
    ends = open_edges.ravel()
    other = open_edges[:, ::-1].ravel()
    order = np.argsort(ends, kind="stable")
    ends, other = ends[order], other[order]
    n_open = np.bincount(ends, minlength=n_vert)
    two = np.flatnonzero(n_open == 2)
    start = np.searchsorted(ends, two)
    return two, np.stack([other[start], other[start + 1]], axis=1)


def smooth_boundary(vertices: np.ndarray, normals: np.ndarray, faces: np.ndarray,
                    iterations: int = 8) -> np.ndarray:
    """(N, 3) ``vertices`` with the mesh's cut edges smoothed along themselves: a cut that
    follows mesh edges zig-zags by a triangle row (a staircase at close range); each boundary
    vertex moves towards the mean of its two boundary neighbours, in its tangent plane only
    (``normals`` (N, 3)), so the edge becomes a smooth curve on the surface."""
    out = np.array(vertices, dtype=float)
    idx, nb = boundary_neighbours(faces, len(out))
    if not len(idx):
        return out
    n = normals[idx]
    for _ in range(iterations):
        step = 0.5 * (0.5 * (out[nb[:, 0]] + out[nb[:, 1]]) - out[idx])
        step -= np.einsum("ij,ij->i", step, n)[:, None] * n
        out[idx] += step
    return out


def shell(name: str, vertices: np.ndarray, normals: np.ndarray, regions: BodyRegions,
          face_uv: np.ndarray, mask: np.ndarray, thickness: float, material: Material,
          smoothing: int = 0, clean_edges: bool = False,
          body: SurfaceDistance | None = None) -> MeshPart:
    """The region's body faces, offset outward by ``thickness`` along the posed normals
    (smoothed ``smoothing`` times over the region), refitted by :func:`fit_shell` so that no
    body vertex of the region (off its cut edge) is outside the shell. ``clean_edges``: the cut
    edge is smoothed into a curve first (:func:`smooth_boundary`). ``body``: the posed body's
    :class:`~datagen.people.surface_distance.SurfaceDistance`; given, shell vertices that the
    offset sank into the body at a crease (one side's offset reaching into the other side) are
    pushed out to ``SHELL_CLEARANCE`` over it, where that keeps every covered vertex covered."""
    faces = regions.faces_within(mask)
    keep = np.zeros(len(vertices), dtype=bool)
    keep[regions.faces[faces].ravel()] = True
    used = np.flatnonzero(keep)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    local_faces = remap[regions.faces[faces]]
    offset = normals[used]
    if smoothing:
        offset = smooth_normals(offset, local_faces, smoothing)
    # Vertices on the cut edge are left out: their normal line may leave through the opening.
    inside = keep.copy()
    cut = np.ones(len(regions.faces), dtype=bool)
    cut[faces] = False
    inside[regions.faces[cut].ravel()] = False
    base = vertices[used]
    if clean_edges:
        # Only the cut edge moves (it is never a covered vertex); the refit sees the new edge.
        base = smooth_boundary(base, normals[used], local_faces)
    centres = remap[np.flatnonzero(inside)]
    verts, _ = fit_shell(base, normals[used], offset, local_faces, thickness, centres)
    if body is not None:
        verts = _out_of_body(verts, base, normals[used], local_faces, centres, thickness, body)
    return MeshPart(role="garment", vertices=verts.astype(np.float32),
                    faces=local_faces.astype(np.int32),
                    uv=face_uv[faces], material=material, name=name)


def _out_of_body(verts: np.ndarray, base: np.ndarray, normals: np.ndarray, faces: np.ndarray,
                 centres: np.ndarray, thickness: float, body: SurfaceDistance) -> np.ndarray:
    """(N, 3) shell ``verts`` with those inside the body pushed out (see :func:`shell`); a push
    that leaves a covered body vertex ``centres`` of ``base`` uncovered is undone by halves
    round it, and at last wholly there (the crease then keeps its small overlap hidden inside
    the body rather than show skin), but never short of ``DEPTH_LIMIT`` inside the body
    (:func:`out_of_body`)."""
    sd, _, _ = body.signed(verts)
    sunk = sd < SHELL_CLEARANCE
    if not sunk.any():
        return verts
    pushed = body.push_out(verts.copy(), SHELL_CLEARANCE, below=sunk)
    corners = corners_of(faces, len(verts))

    def grow(flag: np.ndarray) -> np.ndarray:
        _, idx = corners.of(np.flatnonzero(flag))
        out = flag.copy()
        out[corners.j[idx]] = out[corners.k[idx]] = True
        return out

    # Only lines near the moved vertices can change.
    near = grow(grow(grow(sunk)))
    centres = centres[near[centres]]
    witnesses = Witnesses(faces, len(verts))
    before = witnesses.uncovered(base, normals, verts, centres, thickness)
    share = np.ones(len(verts))
    creased = np.zeros(len(verts), dtype=bool)
    tested = np.zeros(len(verts), dtype=bool)
    for k in range(6):
        out = verts + share[:, None] * (pushed - verts)
        # Lines uncovered before the push, or in a crease, never count: not cast again.
        cast = centres[~before & ~creased[centres]]
        lost = cast[witnesses.uncovered(base, normals, out, cast, thickness)]
        # Skin in a crease is hidden by the skin it faces, not by the shell (see in_crease);
        # tested only where the shell would leave it (the test is dearer than the cover check).
        fresh = lost[~tested[lost]]
        tested[fresh] = True
        creased[fresh[in_crease(body, base[fresh], normals[fresh])]] = True
        bad = np.zeros(len(verts), dtype=bool)
        bad[lost[~creased[lost]]] = True
        if not bad.any():
            break
        # Halved twice, then given up round what still shows (only there).
        share[grow(bad)] *= 0.5 if k < 4 else 0.0
    else:
        out = verts.copy()
        share[:] = 0.0
    # A push held back for the cover leaves its vertex short of the clearance, maybe deeper than
    # the 2 mm rule allows (a shoulder crease): that rule wins, the vertex goes out regardless.
    short = sunk & (share < 1.0)
    if short.any():
        out = out_of_body(out, body, faces=faces, among=short)[0]
    return out


def deep_inside(body: SurfaceDistance, points: np.ndarray, limit: float = DEPTH_LIMIT
                ) -> np.ndarray:
    """(N,) bool: ``points`` (N, 3) more than ``limit`` metres inside ``body``. Only points
    that could be are measured exactly: those nearer a face centroid than ``limit`` plus the
    longest edge (as :meth:`SurfaceDistance.push_out` picks them), and those behind the face
    of their nearest centroid (deep in a thick part)."""
    points = np.asarray(points, dtype=float)
    far, near = body.tree.query(points)
    behind = np.einsum("ij,ij->i", points - body.centroids[near],
                       body.face_normals[near]) < 0
    todo = np.flatnonzero((far < limit + body.longest_edge) | behind)
    out = np.zeros(len(points), dtype=bool)
    if len(todo):
        out[todo] = body.signed(points[todo])[0] < -limit
    return out


def out_of_body(vertices: np.ndarray, body: SurfaceDistance, limit: float = DEPTH_LIMIT,
                clearance: float = SHELL_CLEARANCE, faces: np.ndarray | None = None,
                among: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Issue 16's 2 mm rule, run where a step of the dressing leaves vertices it did not measure
    or pushes it gave back: ``vertices`` (N, 3) with those more than ``limit`` metres inside
    ``body`` (the posed body's distance) put ``clearance`` outside it, along the
    body's surface normal at their closest point (:meth:`SurfaceDistance.push_out`), and how
    many were that deep. ``faces`` (F, 3): given, the two rings of vertices round each pushed
    one follow part of its push (mesh neighbour means), so the cloth bulges out there rather
    than spike, and its faces keep their side. What the drape, ease and crease pushes leave
    that deep: a shell vertex the closest face's side misread in a self-intersecting crease (a
    sitter's hip), one a cover repair gave back (a shoulder, a child's toes). ``among`` (N,)
    bool: only these can be that deep (the others are known not to be)."""
    if among is None:
        deep = deep_inside(body, vertices, limit)
    else:
        deep = np.zeros(len(vertices), dtype=bool)
        deep[among] = deep_inside(body, np.asarray(vertices)[among], limit)
    if not deep.any():
        return vertices, 0
    start = np.array(vertices, dtype=float)
    moved = body.push_out(start.copy(), clearance, below=deep)
    if faces is not None:
        mean = _neighbour_mean(np.asarray(faces, dtype=np.int64), len(start))
        push = moved - start
        for _ in range(2):
            push = np.where(deep[:, None], push, mean @ push)
        moved = start + push
        # A neighbour's share of a push is outward there too, but where the body turns
        # sharply (between the toes) it can still end up inside.
        follows = np.flatnonzero(np.any(push != 0, axis=1) & ~deep)
        again = np.zeros(len(start), dtype=bool)
        again[follows] = deep_inside(body, moved[follows], limit)
        if again.any():
            body.push_out(moved, clearance, below=again)
    return moved.astype(np.asarray(vertices).dtype), int(deep.sum())


def radial_profile(points: np.ndarray, centre: np.ndarray, zs: np.ndarray, bins: int,
                   band: float) -> np.ndarray:
    """(rings, bins) the outline of ``points`` (N, 3) around the vertical axis through
    ``centre`` (2,): per height ``zs`` (rings,) and angle bin, the largest radius of the points
    within ``band`` metres of that height; empty bins take their neighbours' (circularly), and
    each bin the largest of itself and its two neighbours, so the polygon's chords stay outside
    the body."""
    ang = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    rad = np.linalg.norm(points[:, :2] - centre, axis=1)
    bin_of = np.floor((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    radius = np.zeros((len(zs), bins))
    for k, zk in enumerate(zs):
        near = np.abs(points[:, 2] - zk) <= band
        prof = np.zeros(bins)
        np.maximum.at(prof, bin_of[near], rad[near])
        if (prof > 0).any():
            good = np.flatnonzero(prof > 0)
            prof = np.interp(np.arange(bins), good, prof[good], period=bins)
        radius[k] = np.maximum(prof, np.maximum(np.roll(prof, 1), np.roll(prof, -1)))
    return radius


def hang_below_widest(radius: np.ndarray) -> np.ndarray:
    """Cloth hangs: every ring of ``radius`` (rings, bins) below the widest is made at least as
    wide as the ring above it, in place. Returns (rings,) how far down each ring is from the
    widest to the hem, 0 at and above the widest, 1 at the hem."""
    rings = len(radius)
    widest = int(np.argmax(radius.mean(axis=1)))
    for k in range(widest + 1, rings):
        radius[k] = np.maximum(radius[k], radius[k - 1])
    return np.clip((np.arange(rings) - widest) / max(rings - 1 - widest, 1), 0.0, 1.0)


def ring_theta(bins: int) -> np.ndarray:
    """(bins,) the angle of each bin's centre, from -pi."""
    return (np.arange(bins) + 0.5) / bins * 2 * np.pi - np.pi


def ring_vertices(centre: np.ndarray, radius: np.ndarray, zs: np.ndarray) -> np.ndarray:
    """(rings, bins, 3) the points of a tube of ``radius`` (rings, bins) round the vertical axis
    through ``centre`` (2,), ring k at height ``zs[k]``."""
    theta = ring_theta(radius.shape[1])
    verts = np.zeros((*radius.shape, 3))
    verts[..., 0] = centre[0] + radius * np.cos(theta)
    verts[..., 1] = centre[1] + radius * np.sin(theta)
    verts[..., 2] = zs[:, None]
    return verts


def ring_quads(rings: int, bins: int) -> tuple[np.ndarray, ...]:
    """(a, b, c, d), each (rings - 1, bins): the vertex ids of every quad of a ring tube (a, b
    on a ring, c, d below them), the last bin wrapping to the first."""
    vid = np.arange(rings * bins).reshape(rings, bins)
    return vid[:-1], np.roll(vid[:-1], -1, axis=1), vid[1:], np.roll(vid[1:], -1, axis=1)


def drape(name: str, vertices: np.ndarray, regions: BodyRegions, hem_s: float, thickness: float,
          flare: float, material: Material, rings: int = 14, bins: int = 40) -> MeshPart:
    """A skirt hanging from the waist to the hem (fraction ``hem_s`` of the leg) around the
    posed hips and legs, ``flare`` metres wider at the hem than the body outline."""
    r, lm = regions, regions.landmarks
    torso_low = (r.segment == "torso") & (r.pos[:, 2] <= lm["waist_z"])
    legs = ~np.isnan(r.leg_s) & (r.leg_s <= hem_s + 0.12)
    region = vertices[torso_low | legs]
    waist_band = vertices[(r.segment == "torso") & (np.abs(r.pos[:, 2] - lm["waist_z"]) < 0.015)]
    top = float(waist_band[:, 2].mean())
    hem_band = vertices[~np.isnan(r.leg_s) & (np.abs(r.leg_s - hem_s) < 0.03)]
    bottom = float(hem_band[:, 2].mean())
    centre = waist_band[:, :2].mean(axis=0)
    zs = np.linspace(top, bottom, rings)
    radius = radial_profile(region, centre, zs, bins, abs(top - bottom) / (rings - 1))
    depth = hang_below_widest(radius)
    radius += thickness + flare * depth[:, None] ** 1.5
    verts = ring_vertices(centre, radius, zs)
    a, b, c, d = ring_quads(rings, bins)
    # Outward winding: going round counter-clockwise seen from above, downwards.
    faces = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3),
                            np.stack([b, c, d], -1).reshape(-1, 3)])
    u = np.arange(bins + 1) / bins
    uv_grid = np.stack(np.meshgrid(u, np.linspace(0, 1, rings)), -1)  # (rings, bins+1, 2)
    ui, ki = np.meshgrid(np.arange(bins), np.arange(rings - 1))
    ca, cb, cc, cd = (uv_grid[ki, ui], uv_grid[ki, ui + 1], uv_grid[ki + 1, ui],
                      uv_grid[ki + 1, ui + 1])
    uv = np.concatenate([np.stack([ca, cc, cb], -2).reshape(-1, 3, 2),
                         np.stack([cb, cc, cd], -2).reshape(-1, 3, 2)])
    # Scale UVs to metres of circumference so the pattern period is physical.
    uv = uv * np.array([2 * np.pi * radius.mean(), abs(top - bottom)])
    return MeshPart(role="garment", vertices=verts.reshape(-1, 3).astype(np.float32),
                    faces=faces.astype(np.int32), uv=uv.astype(np.float32), material=material,
                    name=name)

