"""The collision core of people placement: furniture as obstacles, placed people, and the
mesh-level test of one candidate person against the room, its furniture and the people already
there.

A candidate is checked at mesh level (:func:`collision`) against the people already placed (no
vertex of one closer than ``PERSON_CLEARANCE`` to a vertex of another: with Anny's ~1-2 cm
triangles this rules out interpenetration), against every colliding furniture mesh (no vertex
more than ``FURNITURE_TOLERANCE`` inside it, via the closest surface sample of each of its
separate parts and its normal), the
walls (every vertex inside the outline, ``RoomSpec.contains``) and the ceiling. Cheap bounding-box
tests run first, so most candidates cost one KD-tree query or none. The obstacles are built once
per room (:func:`furniture_obstacles`), and a part is sampled only when a person first comes
near it: a room has hundreds of parts (~400k samples at 2 cm), people reach a few.

Dressing a person costs ~300x posing the bare body (~0.8 s against ~3 ms), and most candidates
are rejected, so the searches probe with the bare body and dress once (:class:`DressOnFit`): the
dressed person's vertices include the bare body's, so a spot where the bare body collides is no
spot for the dressed one either.
"""

from __future__ import annotations

import dataclasses
import functools
import weakref

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from datagen.humans import BodyModel
from datagen.people.kernels import NearestGrid, point_bounds, points_in_box
from datagen.people.person import BareBody, LocalPerson, Look, dress_body
from datagen.people.surface_distance import surface_tree
from datagen.spec import PersonSpec, RoomSpec, polygon_contains

PERSON_CLEARANCE = 0.02  # metres between two people's meshes
FURNITURE_TOLERANCE = 0.01  # how deep a vertex may sit in furniture (seat cushions)
WALL_MARGIN = 0.005  # how close a vertex may come to a wall (a leaning back touches it)
FURNITURE_SAMPLE_SPACING = 0.02  # metres between surface samples of furniture
SEARCH_RADIUS = 0.25


class _SurfaceSamples:
    """What a sampled surface exposes; ``_sampled`` is (samples, normals, nearest-sample grid).
    """

    _sampled: tuple[np.ndarray, np.ndarray, NearestGrid]

    @property
    def samples(self) -> np.ndarray:
        """(S, 3) surface samples, face centres and corners (an obstacle's: every part's
        together, for distances to the mesh)."""
        return self._sampled[0]

    @property
    def normals(self) -> np.ndarray:
        """(S, 3) outward unit normals of :attr:`samples` (zero on a face with no area)."""
        return self._sampled[1]

    @property
    def tree(self) -> NearestGrid:
        """The nearest of :attr:`samples` (``query`` as ``cKDTree.query``)."""
        return self._sampled[2]


@dataclasses.dataclass
class SampledPart(_SurfaceSamples):
    """One separate part of a furniture mesh (a closed box, a cylinder) as dense surface samples
    with their face normals: a point's depth inside is -(p - q) . n for its nearest sample q,
    exact under flat faces whatever the sample spacing, conservative at edges. The samples are
    drawn on first use (most parts of a room are never near a person), from the part's own
    stream (``seed``), so what a part holds does not depend on which part was asked first."""

    lo: np.ndarray  # (3,)
    hi: np.ndarray  # (3,)
    vertices: np.ndarray  # (V, 3) the part's own
    faces: np.ndarray  # (F, 3) into ``vertices``
    seed: int

    @functools.cached_property
    def _sampled(self) -> tuple[np.ndarray, np.ndarray, NearestGrid]:
        samples, normals = _surface_samples(self.vertices, self.faces, self.seed)
        return samples, normals, NearestGrid(samples)

    def inside_depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) how far each point is inside the part (<= 0: outside). Points farther than
        ``SEARCH_RADIUS`` from every sample count as outside: a part that goes deeper crosses
        the surface, and its points there are caught (the search is also ~100x faster with the
        bound)."""
        dist, idx = self.tree.query(points, distance_upper_bound=SEARCH_RADIUS)
        found = np.isfinite(dist)
        depth = np.zeros(len(points))
        i = idx[found]
        depth[found] = -np.einsum("ij,ij->i", points[found] - self.samples[i], self.normals[i])
        return depth


@dataclasses.dataclass
class Obstacle(_SurfaceSamples):
    """A colliding furniture mesh, ``lo``/``hi`` its bounds, measured part by part: furniture
    is drawn as closed pieces that may overlap (an armchair's arm standing on its seat
    cushion), and a point inside one piece whose nearest surface belongs to another (in the
    arm, just over the cushion's top) is inside by that piece's own surface."""

    name: str
    lo: np.ndarray
    hi: np.ndarray
    vertices: np.ndarray  # (V, 3) the whole mesh's
    faces: np.ndarray  # (F, 3)

    @functools.cached_property
    def parts(self) -> list[SampledPart]:
        """The mesh's separate parts with area (:func:`_parts`), found on first use: a room's
        hundred-odd meshes take ~4 ms each to split, and people come near a few."""
        out: list[SampledPart] = []
        for pv, pf, largest_face in _parts(self.vertices, self.faces):
            if largest_face > 1e-10:
                out.append(SampledPart(pv.min(axis=0), pv.max(axis=0), pv, pf, len(out)))
        return out

    @functools.cached_property
    def _sampled(self) -> tuple[np.ndarray, np.ndarray, NearestGrid]:
        if len(self.parts) == 1:
            return self.parts[0]._sampled
        samples = np.concatenate([p.samples for p in self.parts])
        return samples, np.concatenate([p.normals for p in self.parts]), NearestGrid(samples)

    @functools.cached_property
    def _part_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(P, 3) lower and upper bounds of :attr:`parts`."""
        return (np.array([p.lo for p in self.parts]).reshape(-1, 3),
                np.array([p.hi for p in self.parts]).reshape(-1, 3))

    def inside_depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) how far each point is inside the mesh (<= 0: outside): the deepest over the
        parts whose bounds hold it."""
        depth = np.zeros(len(points))
        if len(points) == 0:
            return depth
        # Only the parts whose box meets the points' box can hold one (a chair's legs and
        # rails are a dozen parts, a sitter's thighs meet its seat).
        p_lo, p_hi = self._part_bounds
        lo, hi = point_bounds(points)
        meets = ~((lo > p_hi).any(axis=1) | (hi < p_lo).any(axis=1))
        for k in np.flatnonzero(meets):
            part = self.parts[k]
            within = _in_box(points, part.lo, part.hi)
            if len(within):
                depth[within] = np.maximum(depth[within], part.inside_depth(points[within]))
        return depth


MAX_PARTS = 64  # a mesh of more separate parts than this is sampled whole


def _parts(vertices: np.ndarray, faces: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Each separate part of a mesh (parts share no vertex) as its own vertices (V, 3), faces
    (F, 3) into them (unreferenced vertices dropped) and its largest face area; the whole mesh
    as one part when it has more than :data:`MAX_PARTS`."""
    n = len(vertices)
    graph = coo_matrix((np.ones(2 * len(faces)), (faces[:, [0, 1]].ravel(),
                                                   faces[:, [1, 2]].ravel())), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    face_label = label[faces[:, 0]]
    if len(np.unique(face_label)) > MAX_PARTS:
        face_label = np.zeros(len(faces), dtype=np.int64)
    order = np.argsort(face_label, kind="stable")
    bounds = np.flatnonzero(np.diff(face_label[order])) + 1
    area = _face_geometry(vertices, faces)[0][order]
    out = []
    for part_faces, part_area in zip(np.split(faces[order], bounds), np.split(area, bounds)):
        used, local = np.unique(part_faces, return_inverse=True)
        out.append((vertices[used], local.reshape(-1, 3), float(part_area.max())))
    return out


def _vertex_normals(vertices: np.ndarray, faces: np.ndarray,
                    face_normals: np.ndarray) -> np.ndarray:
    """(V, 3) unit vertex normals: the face normals (F, 3) around each vertex weighted by the
    face's angle at it (as trimesh weighs them); zero where no face with area meets."""
    tri = vertices[faces]  # (F, 3, 3)
    angles = np.zeros((len(faces), 3))
    for k in range(3):
        a, b = tri[:, (k + 1) % 3] - tri[:, k], tri[:, (k + 2) % 3] - tri[:, k]
        norm = np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1)
        cos = np.divide(np.einsum("ij,ij->i", a, b), norm, out=np.ones(len(faces)),
                        where=norm > 0)
        angles[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))
    summed = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(summed, faces[:, k], face_normals * angles[:, k:k + 1])
    length = np.linalg.norm(summed, axis=1, keepdims=True)
    return np.divide(summed, length, out=np.zeros_like(summed), where=length > 0)


def _face_geometry(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F,) face areas and (F, 3) unit face normals (zero on a face with no area)."""
    tri = vertices[faces]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    double_area = np.linalg.norm(cross, axis=1)
    normals = np.divide(cross, double_area[:, None], out=np.zeros_like(cross),
                        where=double_area[:, None] > 1e-12)
    return double_area / 2, normals


def _surface_samples(vertices: np.ndarray, faces: np.ndarray,
                     seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(S, 3) points and (S, 3) normals of one part: one uniform surface sample per
    ``FURNITURE_SAMPLE_SPACING`` squared of its area (64 to 200,000), then its face centres and
    its vertices, so thin parts (legs, edges) are never missed between samples."""
    area, face_normals = _face_geometry(vertices, faces)
    tri = vertices[faces]
    count = int(np.clip(area.sum() / FURNITURE_SAMPLE_SPACING**2, 64, 200_000))
    rng = np.random.default_rng(seed)
    cumulative = np.cumsum(area)
    face = np.minimum(np.searchsorted(cumulative, rng.random(count) * cumulative[-1],
                                      side="right"), len(faces) - 1)
    # Uniform in each triangle: (a, b) in the unit square, folded into its lower half.
    ab = rng.random((count, 2))
    fold = ab.sum(axis=1) > 1.0
    ab[fold] = 1.0 - ab[fold]
    t = tri[face]
    points = t[:, 0] + ab[:, :1] * (t[:, 1] - t[:, 0]) + ab[:, 1:] * (t[:, 2] - t[:, 0])
    samples = np.concatenate([points, tri.mean(axis=1), vertices])
    normals = np.concatenate([face_normals[face], face_normals,
                              _vertex_normals(vertices, faces, face_normals)])
    return samples, normals


def furniture_obstacles(room: RoomSpec) -> list[Obstacle]:
    """The room's colliding furniture as obstacles (parts with no area left out), built once
    per room: a second call with the same room and meshes (placement, then animation) returns
    the same list, whose parts keep the samples drawn so far."""
    meshes = tuple((id(m), id(m.vertices), id(m.faces), m.collides) for m in room.meshes)
    cached = _OBSTACLES.get(id(room))
    if cached is not None and cached[0]() is room and cached[1] == meshes:
        return cached[2]
    out = []
    for m in room.meshes:
        if not m.collides or m.category in ("floor", "ceiling", "wall"):
            continue
        verts, faces = np.asarray(m.vertices, float), np.asarray(m.faces)
        # A mesh has a part with area where it has a face with area.
        if len(faces) and _face_geometry(verts, faces)[0].max() > 1e-10:
            lo, hi = m.bounds()
            out.append(Obstacle(m.name, lo, hi, verts, faces))
    for key, (ref, _, _) in list(_OBSTACLES.items()):
        if ref() is None:
            _OBSTACLES.pop(key, None)
    _OBSTACLES[id(room)] = (weakref.ref(room), meshes, out)
    return out


# id(room) -> (a weak reference to the room, which meshes it had, its obstacles): rooms are
# mutable dataclasses (not hashable), so an id is trusted only while its room is alive and
# holds the same meshes (a test may add furniture to a room between placements).
_OBSTACLES: dict[int, tuple[weakref.ref, tuple, list[Obstacle]]] = {}


@dataclasses.dataclass
class PlacedPerson:
    spec: PersonSpec
    points: np.ndarray  # all vertices (N, 3)
    lo: np.ndarray
    hi: np.ndarray
    tree: cKDTree | None = None
    look: Look | None = None  # what the person was built from (re-posing it needs it)

    def kdtree(self) -> cKDTree:
        if self.tree is None:
            self.tree = surface_tree(self.points)
        return self.tree


def collision(points: np.ndarray, room: RoomSpec, obstacles: list[Obstacle],
              others: list[PlacedPerson], clearance: float = PERSON_CLEARANCE,
              bounds: tuple[np.ndarray, np.ndarray] | None = None) -> str | None:
    """Why ``points`` (N, 3) world vertices of one person cannot be there, or None. A quick
    pass on every 7th vertex rejects most bad candidates before the full check. ``bounds``:
    the points' (lo (3,), hi (3,)) where the caller has them (a :class:`PlacedPerson`'s),
    saving the full pass their reduction."""
    why = _collision(points[::7], room, obstacles, others, clearance)
    if why is not None:
        return why
    return _collision(points, room, obstacles, others, clearance, bounds)


def _collision(points: np.ndarray, room: RoomSpec, obstacles: list[Obstacle],
               others: list[PlacedPerson], clearance: float,
               bounds: tuple[np.ndarray, np.ndarray] | None = None) -> str | None:
    lo, hi = bounds if bounds is not None else point_bounds(points)
    if hi[2] > room.height - 0.03:
        return "ceiling"
    if lo[2] < -1e-4:
        return "floor"
    if not _inside_outline(room, points[:, :2], WALL_MARGIN, (lo[:2], hi[:2])):
        return "wall"
    # The box tests of all obstacles (and people) at once: a room holds a hundred or more, and
    # a candidate's box meets a few.
    for k in _overlapping(lo, hi, obstacles, FURNITURE_TOLERANCE):
        ob = obstacles[k]
        near = _in_box(points, ob.lo - 0.02, ob.hi + 0.02)
        if len(near) and (ob.inside_depth(points[near]) > FURNITURE_TOLERANCE).any():
            return f"furniture:{ob.name}"
    for k in _overlapping(lo, hi, others, clearance):
        other = others[k]
        near = _in_box(points, other.lo - clearance, other.hi + clearance)
        if len(near):
            dist, _ = other.kdtree().query(points[near], distance_upper_bound=clearance)
            if np.isfinite(dist).any():
                return f"person:{other.spec.id}"
    return None



def _in_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Indices, in order, of the ``points`` (N, 3) inside the box ``lo``..``hi`` (3,), bounds
    included (:func:`~datagen.people.kernels.points_in_box`: one compiled pass over a person's
    tens of thousands of vertices, where a piece of furniture's box holds a few of them)."""
    return points_in_box(points, np.asarray(lo, dtype=float).reshape(3),
                         np.asarray(hi, dtype=float).reshape(3))


def _overlapping(lo: np.ndarray, hi: np.ndarray, boxes: list, margin: float) -> np.ndarray:
    """Indices, in order, of the ``boxes`` (things with ``lo``/``hi`` (3,) bounds) whose box
    grown by ``margin`` meets the box ``lo``..``hi`` (3,)."""
    if not boxes:
        return np.zeros(0, dtype=np.int64)
    b_lo = np.array([b.lo for b in boxes])
    b_hi = np.array([b.hi for b in boxes])
    apart = (lo > b_hi + margin).any(axis=1) | (hi < b_lo - margin).any(axis=1)
    return np.flatnonzero(~apart)


OUTLINE_CELL = 0.1  # metres: the grid of cells known to lie inside a room's outline


def _inside_outline(room: RoomSpec, xy: np.ndarray, margin: float,
                    bounds: tuple[np.ndarray, np.ndarray] | None = None) -> bool:
    """Whether all ``xy`` (N, 2) lie inside the room's outline and ``margin`` from its edges,
    as :meth:`~datagen.spec.RoomSpec.contains` says; only the points outside the grid cells
    wholly inside (:func:`_interior_cells`) take that exact test. ``bounds``: the points'
    (lo (2,), hi (2,)) where the caller has them."""
    origin, cells = _interior_cells(np.ascontiguousarray(room.outline, dtype=float).tobytes(),
                                    margin)
    # Most people stand clear of the walls: all the cells under their box are inside.
    lo, hi = bounds if bounds is not None else point_bounds(xy)
    (i0, j0), (i1, j1) = np.floor((np.array([lo, hi], dtype=float) - origin)
                                  / OUTLINE_CELL).astype(np.int64)
    if i0 >= 0 and j0 >= 0 and i1 < cells.shape[0] and j1 < cells.shape[1] \
            and cells[i0:i1 + 1, j0:j1 + 1].all():
        return True
    ij = np.floor((xy - origin) / OUTLINE_CELL).astype(np.int64)
    ok = (ij >= 0).all(axis=1) & (ij[:, 0] < cells.shape[0]) & (ij[:, 1] < cells.shape[1])
    known = np.zeros(len(xy), dtype=bool)
    known[ok] = cells[ij[ok, 0], ij[ok, 1]]
    return bool(room.contains(xy[~known], margin).all())


@functools.lru_cache(maxsize=16)
def _interior_cells(outline_bytes: bytes, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The grid origin (2,) and (I, J) bool per :data:`OUTLINE_CELL` cell over an outline's
    bounding box: True where the cell's centre is inside and further from every edge than the
    margin plus half the cell's diagonal, so every point of the cell passes the exact test."""
    outline = np.frombuffer(outline_bytes).reshape(-1, 2)
    origin = outline.min(axis=0)
    shape = np.ceil((outline.max(axis=0) - origin) / OUTLINE_CELL).astype(int) + 1
    gi, gj = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    centres = origin + (np.stack([gi.ravel(), gj.ravel()], axis=1) + 0.5) * OUTLINE_CELL
    inside = polygon_contains(outline, centres)
    a, b = outline, np.roll(outline, -1, axis=0)
    ab = b - a
    t = np.clip(((centres[:, None] - a) * ab).sum(-1) / np.maximum((ab**2).sum(-1), 1e-12), 0, 1)
    dist = np.linalg.norm(centres[:, None] - (a + t[..., None] * ab), axis=-1).min(axis=1)
    inside &= dist > margin + OUTLINE_CELL * np.sqrt(0.5) + 1e-6
    return origin, inside.reshape(shape)


def lowest_free(local: LocalPerson, pid: int, xy: np.ndarray, yaw: float, seat: dict | None,
                 z_range: tuple[float, float], room: RoomSpec, obstacles: list[Obstacle],
                 placed: list[PlacedPerson], clearance: float) -> PlacedPerson | None:
    """``local`` at ``xy``, ``yaw`` and the lowest height in ``z_range`` (to 4 mm) at which it
    collides with nothing: resting on what is below it. None when even the top is taken."""

    def at(z: float) -> PlacedPerson:
        return as_placed(local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=z, seat=seat))

    def free(cand: PlacedPerson) -> bool:
        return collision(cand.points, room, obstacles, placed, clearance,
                         (cand.lo, cand.hi)) is None

    lo, hi = z_range
    if not free(at(hi)):
        return None
    while hi - lo > 0.004:
        mid = (lo + hi) / 2
        if free(at(mid)):
            hi = mid
        else:
            lo = mid
    return at(hi)


def as_placed(spec: PersonSpec) -> PlacedPerson:
    pts = np.concatenate([m.vertices for m in spec.meshes], dtype=float)
    return PlacedPerson(spec, pts, *point_bounds(pts))



class ObstacleSurface:
    """A furniture obstacle seen as a surface to touch (the interface of
    :class:`~datagen.people.interactions.Surface`)."""

    def __init__(self, ob: Obstacle) -> None:
        self.ob = ob

    def depth(self, points: np.ndarray) -> np.ndarray:
        return self.ob.inside_depth(points)

    def distance(self, points: np.ndarray) -> np.ndarray:
        return self.ob.tree.query(points, distance_upper_bound=0.5)[0]



def dilate(mask: np.ndarray) -> np.ndarray:
    """A boolean grid grown by one cell in the four directions."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    return out



class DressOnFit:
    """One posed person tried at candidate spots: as the bare body (``bare.local``) until a spot
    fits it, then dressed once (:func:`~datagen.people.person.dress_body`) and, from that spot
    on, as the dressed person. ``dress_count`` says whether dressing happened (0 or 1)."""

    def __init__(self, body: BodyModel, bare: BareBody) -> None:
        self.body = body
        self.bare = bare
        self.dressed: LocalPerson | None = None

    @property
    def local(self) -> LocalPerson:
        """The person as tried now: dressed once a spot fitted the bare body, else bare."""
        return self.dressed if self.dressed is not None else self.bare.local

    @property
    def dress_count(self) -> int:
        return int(self.dressed is not None)

    def dress(self) -> LocalPerson:
        if self.dressed is None:
            self.dressed = dress_body(self.body, self.bare)
        return self.dressed

    def fit(self, try_at, *args):
        """``try_at(local, *args)``: the person ``local`` at one candidate spot as a
        :class:`PlacedPerson`, or what it returns where it does not fit (None, or why). The
        dressed person at that spot when it fits (dressing it first if the bare body fits
        there), else that answer."""
        cand = try_at(self.local, *args)
        if not isinstance(cand, PlacedPerson) or self.dressed is not None:
            return cand
        return try_at(self.dress(), *args)
