"""Loose garments that hang: a rest-pose pattern carried onto the posed body, then settled under
gravity against the body (and the seat or floor) by position-based dynamics.

Three steps, none of which draws random numbers:

1. A rest pattern (:class:`Pattern`) is built on the person's rest body: rings from the waist to
   the hem (skirts, a dress's skirt, a coat's tails; see :func:`ring_pattern`) or a body region
   offset outward by an ease (a coat's body and sleeves, a hoodie, wide trousers; see
   :func:`region_pattern`).
2. :class:`BodyFrames` carries each pattern point from the rest body to the posed one through the
   rotation of the frames (normal + tangent) of its nearest rest body vertices, blended by
   distance: the garment follows the pose the way the skin under it does (a sitter's skirt goes
   forward with the thighs).
3. :func:`settle` lets it fall: a few dozen quasi-static iterations of a gravity step, edge-length
   constraints (stretch resisted, compression allowed so the cloth buckles where the body bends),
   long-range tethers to the pinned band (waist, shoulders) so nothing falls off, collision
   against the posed body (signed distance to the nearest body vertex along its normal, from a
   nearest-vertex grid, kept at least ``gap`` outside) and against the meshes already worn under it, and the
   support plane (the seat for sitters, the floor otherwise).

Cost: see docs/people.md (Speed) and ``python bench/people.py look``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree

from datagen.people.kernels import NearestGrid, cloth_step, push_off_vertices
from datagen.people.regions import BodyRegions, BodySurface, vertex_normals
from datagen.people.shells import (
    Witnesses,
    _neighbour_mean,
    edge_list,
    hang_below_widest,
    radial_profile,
    ring_quads,
    ring_theta,
    ring_vertices,
    smooth_boundary,
    smooth_normals,
    uncovered,
)
from datagen.people.surface_distance import SurfaceDistance, in_crease

GRAVITY_STEP = 0.004  # metres each free vertex falls per iteration before the constraints
ITERATIONS = 36
STRETCH = 1.03  # an edge may stretch 3 % before it is pulled back
COMPRESS_STIFFNESS = 0.15  # fraction of a compression undone per iteration: the cloth buckles
NEAREST = 8  # body vertices a point's signed distance is taken over
# The final exact projection keeps every point this far (m) outside the body's triangles: the
# garment's gap, but at least MIN (float32 meshes, the tests' 2 mm) and at most MAX (only what the
# settle left too close is moved, the drape's own gap is its business).
MIN_CLEARANCE, MAX_CLEARANCE = 0.0015, 0.004
COVER_REACH = 0.15  # metres out along a body normal a region piece must cross it


@dataclasses.dataclass(frozen=True)
class Pattern:
    """A garment in the rest pose of its wearer.

    ``vertices`` (N, 3) rest-pose positions, ``faces`` (F, 3), ``uv`` (F, 3, 2) (metres of
    cloth for rings, Anny's UVs for region pieces), ``pinned`` (N,) bool: the band held to the
    body (waistband, shoulders); ``follows`` (V,) bool: the body vertices the points may follow
    (see :class:`BodyFrames`); ``body_index`` (N,) int: the body vertex each point was grown
    from (-1 for rings)."""

    vertices: np.ndarray
    faces: np.ndarray
    uv: np.ndarray
    pinned: np.ndarray
    follows: np.ndarray  # (V,) bool: body vertices the points may follow
    body_index: np.ndarray


def _frames(vertices: np.ndarray, normals: np.ndarray, neighbour: np.ndarray) -> np.ndarray:
    """(V, 3, 3) orthonormal frames, columns tangent, bitangent, normal."""
    t = vertices[neighbour] - vertices
    t -= np.einsum("ij,ij->i", t, normals)[:, None] * normals
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    return np.stack([t, np.cross(normals, t), normals], axis=2)


class BodyFrames:
    """Rest and posed frames of one person's body vertices, for carrying rest-pose points onto
    the pose (:meth:`carry`), and a nearest-vertex grid of the posed body for collisions."""

    def __init__(self, surface: BodySurface, neighbours: int = 8):
        faces = surface.regions.faces
        neighbour = np.zeros(len(surface.vertices), dtype=np.int64)
        neighbour[faces[:, 0]] = faces[:, 1]
        neighbour[faces[:, 1]] = faces[:, 2]
        neighbour[faces[:, 2]] = faces[:, 0]
        self.surface = surface
        self.rest = np.asarray(surface.rest_vertices, dtype=float)
        self.rest_normals = vertex_normals(self.rest, faces)
        self.posed = np.asarray(surface.vertices, dtype=float)
        self.posed_normals = np.asarray(surface.normals, dtype=float)
        rest_f = _frames(self.rest, self.rest_normals, neighbour)
        posed_f = _frames(self.posed, self.posed_normals, neighbour)
        self.rotation = posed_f @ np.transpose(rest_f, (0, 2, 1))  # (V, 3, 3) rest -> posed
        self.neighbours = neighbours
        self.tree = NearestGrid(self.posed)
        self._rest_trees: dict[bytes, tuple[np.ndarray, cKDTree]] = {}
        self._distance: SurfaceDistance | None = None

    @property
    def distance(self) -> SurfaceDistance:
        """The exact signed distance to the posed body's triangles (built once, on first use,
        and shared by every garment of the person)."""
        if self._distance is None:
            self._distance = SurfaceDistance(self.posed, self.surface.regions.faces)
        return self._distance

    def carry(self, points: np.ndarray, follows: np.ndarray) -> np.ndarray:
        """(N, 3) posed positions of rest-pose ``points`` (N, 3), each following its nearest
        rest body vertices among ``follows`` (V,) bool, blended by inverse squared distance."""
        key = np.packbits(follows).tobytes()
        if key not in self._rest_trees:
            idx = np.flatnonzero(follows)
            self._rest_trees[key] = (idx, cKDTree(self.rest[idx]))
        idx, tree = self._rest_trees[key]
        dist, near = tree.query(points, k=self.neighbours)
        near = idx[near]  # (N, k)
        w = 1.0 / np.maximum(dist, 1e-3) ** 2
        w /= w.sum(axis=1, keepdims=True)
        local = points[:, None, :] - self.rest[near]  # (N, k, 3)
        moved = self.posed[near] + np.einsum("nkij,nkj->nki", self.rotation[near], local)
        return np.einsum("nk,nki->ni", w, moved)

    def nearest(self, points: np.ndarray) -> np.ndarray:
        """(N, K) the K nearest posed body vertices of each point."""
        return self.tree.query(points, k=NEAREST)[1]

    def signed_distance(self, points: np.ndarray, near: np.ndarray | None = None,
                        ) -> tuple[np.ndarray, np.ndarray]:
        """(N,) signed distance of ``points`` (N, 3) to the posed body (outside > 0), and the
        normal (N, 3) to push along: the least of the distances along the normals of the
        ``NEAREST`` nearest body vertices (``near``, (N, K), looked up if not given). The least
        of a few errs outside at convex edges, which only adds a little gap, and sees a point
        sunk into one side of a crease that a single nearest vertex on the other side misses."""
        if near is None:
            near = self.nearest(points)
        return _least_offset(points, self.posed[near], self.posed_normals[near])


def _least_offset(points: np.ndarray, at: np.ndarray, normals: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(N,) the least signed offset of ``points`` (N, 3) along the normals (N, K, 3) of the
    vertices ``at`` (N, K, 3), and that normal (N, 3): :meth:`BodyFrames.signed_distance`."""
    sd = np.einsum("nkj,nkj->nk", points[:, None] - at, normals)
    pick = np.argmin(sd, axis=1)
    rows = np.arange(len(points))
    return sd[rows, pick], normals[rows, pick]


@dataclasses.dataclass(frozen=True)
class Support:
    """What a hanging garment rests on, in the body's frame: the floor at ``floor_z``, and for a
    sitter the seat at ``seat_z`` under every point behind ``seat_front_y`` (the body faces
    -Y, so the seat is where y is larger)."""

    floor_z: float
    seat_z: float | None = None
    seat_front_y: float = 0.0

    def heights(self, points: np.ndarray) -> np.ndarray:
        """(N,) the lowest z each of ``points`` (N, 3) may have."""
        out = np.full(len(points), self.floor_z)
        if self.seat_z is not None:
            out[points[:, 1] >= self.seat_front_y] = self.seat_z
        return out


@dataclasses.dataclass
class Obstacle:
    """A mesh already worn under the garment: its vertices (M, 3) and outward normals (M, 3)."""

    vertices: np.ndarray
    normals: np.ndarray
    gap: float  # metres the garment keeps outside it

    def __post_init__(self) -> None:
        self.tree = NearestGrid(self.vertices)


def settle(start: np.ndarray, pattern: Pattern, frames: BodyFrames, gap: float | np.ndarray,
           support: Support, obstacles: tuple[Obstacle, ...] = (),
           iterations: int = ITERATIONS) -> np.ndarray:
    """(N, 3) positions of the garment hanging on the posed body, from ``start`` (N, 3), the
    pattern carried onto the pose. ``gap``: metres it stays outside the body (one, or (N,) per
    point); ``support``: the seat or floor nothing goes below."""
    x = np.array(start, dtype=float)
    rest = pattern.vertices
    edges = edge_list(pattern.faces, len(x))[0]
    i, j = edges[:, 0], edges[:, 1]
    length = np.linalg.norm(rest[j] - rest[i], axis=1)
    n = len(x)
    degree = np.maximum(np.bincount(edges.ravel(), minlength=n), 1).astype(float)
    # Each edge's correction pushes its two ends apart (or together), over-relaxed by 1.6 and
    # shared among a vertex's edges.
    share = 1.6 / degree
    pinned = pattern.pinned
    # Gravity as one subtraction per iteration: x - 0.0 is x, so the pins stay where they are.
    fall = np.where(pinned, 0.0, GRAVITY_STEP)
    pins = np.flatnonzero(pinned)
    # Long-range tethers: no point gets further from its nearest pinned point than in the rest
    # pattern (a little slack), so a hem cannot fall off however the pose stretches it.
    anchor, reach = np.zeros(n, dtype=np.int64), np.zeros(n)
    if len(pins):
        d_pin, which = cKDTree(rest[pins]).query(rest)
        anchor, reach = pins[which], d_pin * 1.05 + 0.005
    target = x[pinned].copy()
    collide = _Collider(frames, gap, obstacles)
    stretched, compressed = length * STRETCH, length
    edges = np.ascontiguousarray(edges, dtype=np.int64)
    for _ in range(iterations):
        cloth_step(x, fall, edges, stretched, compressed, share, COMPRESS_STIFFNESS, 2, pins,
                   target, anchor, reach)
        collide(x)
        np.maximum(x[:, 2], support.heights(x), out=x[:, 2])
    return x


class _Collider:
    """Keeps points outside the body and the layers under them. The nearest body (and layer)
    vertex of each point is looked up every ``requery`` calls and reused in between: the cloth
    moves a few millimetres per iteration, the nearest vertex rarely changes."""

    def __init__(self, frames: BodyFrames, gap: float | np.ndarray,
                 obstacles: tuple[Obstacle, ...],
                 requery: int = 6):
        self.frames, self.obstacles, self.requery = frames, obstacles, requery
        self.gap = gap  # m, one or (N,) per point
        self.calls = 0
        self.near: list[np.ndarray] = []  # (N, K) body, then (N, 1) per obstacle

    def __call__(self, x: np.ndarray) -> None:
        if self.calls % self.requery == 0:
            self.near = [self.frames.nearest(x)] + [ob.tree.query(x)[1].reshape(-1, 1)
                                                    for ob in self.obstacles]
        self.calls += 1
        gap = np.empty(len(x))  # writable, as the kernel's one compiled signature has it
        gap[:] = self.gap
        push_off_vertices(x, self.near[0], self.frames.posed, self.frames.posed_normals, gap,
                          -np.inf)
        for ob, near in zip(self.obstacles, self.near[1:]):
            # Only what is just inside the layer below: points far behind it are on the other
            # side of the body, not under that layer.
            push_off_vertices(x, near, ob.vertices, ob.normals, np.full(len(x), ob.gap), -0.03)


def _collide(x: np.ndarray, frames: BodyFrames, gap: float | np.ndarray,
             obstacles: tuple[Obstacle, ...]) -> None:
    """Pushes ``x`` (N, 3) outside the body and ``obstacles`` in place (fresh look-ups)."""
    _Collider(frames, gap, obstacles)(x)


def _out_of_creases(x: np.ndarray, frames: BodyFrames, gap: float | np.ndarray,
                    passes: int = 12) -> None:
    """In a crease (a sitter's lap, an armpit) a push out of one side sinks a point into the
    other: points still inside walk out along the mean normal of their nearest body vertices,
    which points out of the crease, until they are outside all of them. A step after which a
    point is deeper than before is undone and ends its walk: in a deep fold (a crouch's thighs
    against the belly) the mean normal can lead further in, and such walks ran on for metres
    (hem points 0.5-3.7 m off a crouching coat); the exact push-out that follows takes what is
    left inside out."""
    gap = np.broadcast_to(np.asarray(gap, dtype=float), (len(x),))
    todo = np.arange(len(x))
    before = np.full(len(x), -np.inf)  # each point's offset before its last step
    step = np.zeros_like(x)
    for _ in range(passes):
        near = frames.nearest(x[todo])
        sd, _ = frames.signed_distance(x[todo], near)
        deeper = sd < before[todo] - 1e-4
        x[todo[deeper]] -= step[todo[deeper]]
        inside = (sd < 0.5 * gap[todo]) & ~deeper
        if not inside.any():
            return
        todo, near, sd = todo[inside], near[inside], sd[inside]
        n = frames.posed_normals[near].mean(axis=1)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-9)
        before[todo] = sd
        step[todo] = (gap[todo] - sd)[:, None] * n
        x[todo] += step[todo]


def smooth_offsets(x: np.ndarray, start: np.ndarray, faces: np.ndarray, iterations: int,
                   ) -> np.ndarray:
    """Average the settled displacement from ``start`` over mesh neighbours: PBD's per-vertex
    jitter goes, the folds (tens of vertices wide) stay."""
    mean = _neighbour_mean(faces, len(x))
    disp = x - start
    for _ in range(iterations):
        disp = mean @ disp
    return start + disp


def ring_pattern(rest: np.ndarray, regions: BodyRegions, top_z: float, hem_s: float,
                 ease: float, flare: float, folds: int, fold_depth: float, fold_phase: float,
                 open_half_angle: float = 0.0, rings: int = 20, bins: int = 64) -> Pattern:
    """A tube hanging from height ``top_z`` to the hem (``hem_s`` along the leg) round the rest
    hips and legs: each ring the angular-max outline of the body at its height plus ``ease``,
    never narrower below the hips, ``flare`` metres wider at the hem, with ``folds`` flutes of
    ``fold_depth`` metres growing towards the hem. ``open_half_angle`` (radians) leaves the front
    (-Y) open, for an open coat."""
    r, lm = regions, regions.landmarks
    torso_low = (r.segment == "torso") & (r.pos[:, 2] <= lm["waist_z"] + 0.1)
    legs = ~np.isnan(r.leg_s) & (r.leg_s <= min(hem_s + 0.15, 1.0))
    region = rest[torso_low | legs]
    waist_band = rest[(r.segment == "torso") & (np.abs(r.pos[:, 2] - lm["waist_z"]) < 0.015)]
    top = float(top_z)
    hem_band = rest[~np.isnan(r.leg_s) & (np.abs(r.leg_s - hem_s) < 0.03)]
    bottom = float(hem_band[:, 2].mean())
    centre = waist_band[:, :2].mean(axis=0)
    zs = np.linspace(top, bottom, rings)
    radius = radial_profile(region, centre, zs, bins, max(abs(top - bottom) / (rings - 1), 0.02))
    # Smooth round: the outline of two legs is lumpy, cloth spans it.
    for _ in range(3):
        radius = np.maximum(radius, 0.25 * np.roll(radius, 1, 1) + 0.5 * radius
                            + 0.25 * np.roll(radius, -1, 1))
    depth = hang_below_widest(radius)
    theta = ring_theta(bins)
    flute = 0.5 + 0.5 * np.cos(folds * theta + fold_phase)
    radius += ease + flare * depth[:, None] ** 1.3 + fold_depth * depth[:, None] * flute[None]
    verts = ring_vertices(centre, radius, zs)
    a, b, c, d = ring_quads(rings, bins)
    quad_open = np.zeros(bins, dtype=bool)
    if open_half_angle > 0:
        mid = 0.5 * (theta + np.roll(theta, -1))
        mid[-1] = np.pi
        quad_open = np.abs(np.angle(np.exp(1j * (mid + np.pi / 2)))) < open_half_angle
    keep = np.broadcast_to(~quad_open, a.shape)
    faces = np.concatenate([np.stack([a, c, b], -1)[keep], np.stack([b, c, d], -1)[keep]])
    # UV in metres: round the circumference and down the length.
    circ = 2 * np.pi * radius.mean()
    uv_v = np.stack([(np.arange(bins) / bins)[None].repeat(rings, 0) * circ,
                     np.linspace(0, abs(top - bottom), rings)[:, None].repeat(bins, 1)], -1)
    uv_v = uv_v.reshape(-1, 2)
    uv = uv_v[faces]
    # The seam at theta = pi wraps: its last column gets the full circumference.
    wrap = (faces % bins == 0) & (faces.max(axis=1, keepdims=True) % bins == bins - 1)
    uv[..., 0] = np.where(wrap, circ, uv[..., 0])
    pinned = np.zeros(rings * bins, dtype=bool)
    pinned[:bins] = True  # the top ring
    used = np.zeros(rings * bins, dtype=bool)
    used[faces.ravel()] = True
    follows = (torso_low | (~np.isnan(r.leg_s) & ~r.is_("foot")))
    return _compact(Pattern(verts.reshape(-1, 3), faces, uv.astype(np.float32), pinned, follows,
                            np.full(rings * bins, -1)), used)


def _compact(p: Pattern, used: np.ndarray) -> Pattern:
    remap = np.full(len(used), -1, dtype=np.int64)
    remap[used] = np.arange(used.sum())
    return Pattern(p.vertices[used], remap[p.faces], p.uv, p.pinned[used], p.follows,
                   p.body_index[used])


def region_pattern(frames: BodyFrames, mask: np.ndarray, ease: np.ndarray,
                   pinned: np.ndarray, follows: np.ndarray, smoothing: int = 6) -> Pattern:
    """The body faces of ``mask`` (V,) bool in the rest pose of ``frames``' body, pushed out
    along smoothed rest normals by ``ease`` (V,) metres; the cut edge smoothed into a curve.
    ``pinned`` (V,) bool marks the held band."""
    surface = frames.surface
    regions = surface.regions
    faces = regions.faces_within(mask)
    keep = np.zeros(len(mask), dtype=bool)
    keep[regions.faces[faces].ravel()] = True
    used = np.flatnonzero(keep)
    remap = np.full(len(mask), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    local = remap[regions.faces[faces]]
    normals = smooth_normals(frames.rest_normals[used], local, smoothing)
    base = smooth_boundary(frames.rest[used], normals, local)
    verts = base + ease[used, None] * normals
    uv = surface.face_uv[faces]
    return Pattern(verts, local, uv, pinned[used], follows, used)


def clearance_gap(pattern: Pattern, frames: BodyFrames, gap: float) -> np.ndarray:
    """(N,) the gap each point keeps: ``gap``, or less where the posed body leaves less room
    along the normal of the body vertex the point was grown from (an inner sleeve between the
    arm and the torso, trousers between the thighs): 0.4 of the distance at which the normal
    line comes nearer another part of the body than its own vertex."""
    out = np.full(len(pattern.vertices), float(gap))
    grown = np.flatnonzero(pattern.body_index >= 0)
    if not len(grown):
        return out
    b = pattern.body_index[grown]
    p, n = frames.posed[b], frames.posed_normals[b]
    room = np.full(len(b), np.inf)
    for t in (0.01, 0.02, 0.035, 0.05):
        # Only whether a vertex is nearer than 0.6 t matters: the search stops just beyond
        # that (a nearer vertex's distance is found exactly, the rest come back inf).
        dist, _ = frames.tree.query(p + t * n, distance_upper_bound=0.6 * t * (1 + 1e-9))
        closer = (dist < 0.6 * t) & np.isinf(room)
        room[closer] = t
    out[grown] = np.minimum(gap, 0.4 * room)
    return out


def mean_gap(points: np.ndarray, frames: BodyFrames) -> float:
    """Mean distance (m) from the garment's points (N, 3) to the nearest posed body vertex."""
    dist, _ = frames.tree.query(points)
    return float(dist.mean())


def drape_pattern(pattern: Pattern, frames: BodyFrames, gap: float, support: Support,
                  obstacles: tuple[Obstacle, ...] = ()) -> np.ndarray:
    """(N, 3) the pattern carried onto the pose and settled (see the module doc), at least
    ``gap`` metres outside the body where the body leaves room (:func:`clearance_gap`)."""
    gap = clearance_gap(pattern, frames, gap)
    start = frames.carry(pattern.vertices, pattern.follows)
    # Start outside the body: the carried pattern can cut a crease (a sitter's hip).
    _collide(start, frames, gap, ())
    x = settle(start, pattern, frames, gap, support, obstacles)
    x = smooth_offsets(x, start, pattern.faces, 3)
    _collide(x, frames, gap, obstacles)
    np.maximum(x[:, 2], support.heights(x), out=x[:, 2])
    _out_of_creases(x, frames, gap)
    np.maximum(x[:, 2], support.heights(x), out=x[:, 2])
    # Last, against the body's triangles themselves: the vertex-normal distances above can be
    # fooled in a thin crease (the back of a bent knee, an armpit, a sitter's hip).
    clearance = np.clip(gap, MIN_CLEARANCE, MAX_CLEARANCE)
    frames.distance.push_out(x, clearance)
    if (pattern.body_index >= 0).all():
        _cover(x, pattern, frames, gap, clearance)
    return x


def _interior_vertices(faces: np.ndarray, n_vert: int) -> np.ndarray:
    """(K,) the vertices of a mesh off its open edges."""
    edges, count = edge_list(faces, n_vert)
    edge_vertex = np.zeros(n_vert, dtype=bool)
    edge_vertex[edges[count == 1].ravel()] = True
    return np.flatnonzero(~edge_vertex)


def showing_through(body_v: np.ndarray, body_n: np.ndarray, x: np.ndarray, faces: np.ndarray,
                    centres: np.ndarray, offset: float, depth: tuple[float, float],
                    crease: np.ndarray, distance: SurfaceDistance,
                    witnesses: Witnesses | None = None) -> np.ndarray:
    """The ``centres`` (K,) whose body vertex (``body_v``, ``body_n`` (N, 3), one per garment
    vertex) shows through the garment ``x`` (N, 3) with ``faces``: its normal line, from
    ``offset`` out, crosses no face at a depth in ``depth`` (m out;
    :func:`~datagen.people.shells.uncovered`), less those hidden in a crease of the body
    (:func:`in_crease`). ``crease`` (N,) int8, updated in place: 0 not tested yet, 1 in a
    crease, 2 not. Only what fails is tested for a crease (the test is dearer than the cover
    check), each vertex once; lines known to be in a crease are not cast again.
    ``witnesses``: given (one per garment mesh, lines and ``depth``), the lines whose
    witness did not move since its last call are not cast again."""
    centres = centres[crease[centres] != 1]
    if witnesses is None:
        bad = centres[uncovered(body_v, body_n, x, faces, centres, offset, depth)]
    else:
        bad = centres[witnesses.uncovered(body_v, body_n, x, centres, offset, depth)]
    fresh = bad[crease[bad] == 0]
    crease[fresh] = np.where(in_crease(distance, body_v[fresh], body_n[fresh]), 1, 2)
    return bad[crease[bad] != 1]


def _cover(x: np.ndarray, pattern: Pattern, frames: BodyFrames, gap: np.ndarray,
           clearance: np.ndarray, rounds: int = 6) -> None:
    """Where the settle left a body vertex of a region piece's region uncovered (its outward
    normal line crosses no garment face within COVER_REACH: the cloth slid off a crease, an
    armpit or a bent knee, and the body shows through), the garment vertices grown from it and
    two rings round them move, in place, towards the fitted position over it (its posed vertex
    plus the gap along its normal; the gap halves where that is not enough), until every line
    crosses. Vertices in a crease (:func:`in_crease`) are hidden by the body and left out."""
    b = pattern.body_index
    body_v, body_n = frames.posed[b], frames.posed_normals[b]
    centres = _interior_vertices(pattern.faces, len(x))
    mean = _neighbour_mean(pattern.faces, len(x))
    offset = np.array(gap, dtype=float)
    weight = np.zeros(len(x))
    crease = np.zeros(len(x), dtype=np.int8)
    witnesses = Witnesses(pattern.faces, len(x))
    for _ in range(rounds):
        bad = showing_through(body_v, body_n, x, pattern.faces, centres, float(np.median(gap)),
                              (-0.004, COVER_REACH), crease, frames.distance, witnesses)
        if not len(bad):
            return
        flag = np.zeros(len(x))
        flag[bad] = 1.0
        for _ in range(2):
            flag = np.maximum(flag, mean @ flag)
        moved = flag > 0
        # Already fitted and still uncovered (a crease narrower than the gap): thinner there.
        offset[moved & (weight >= 1.0)] *= 0.5
        # ... but never under the clearance, which the push would then restore off the line.
        np.maximum(offset, clearance + 0.001, out=offset)
        weight = np.maximum(weight, np.minimum(weight + 0.5, 1.0) * moved)
        fitted = body_v[moved] + offset[moved, None] * body_n[moved]
        x[moved] = (1 - weight[moved, None]) * x[moved] + weight[moved, None] * fitted
        frames.distance.push_out(x, clearance, below=moved)
