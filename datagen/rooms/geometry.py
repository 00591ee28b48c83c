"""Boolean-free triangle-mesh composition: boxes, chamfered boxes, frustums and ellipsoids
accumulated into one mesh with a material slot per face.

All parts are closed, outward-wound triangle meshes. Arrays: vertices (V, 3) float64, faces
(F, 3) int64, face material slots (F,) int64.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.spatial import ConvexHull

_BOX_FACES = np.array([
    [0, 2, 1], [0, 3, 2],  # bottom (z-)
    [4, 5, 6], [4, 6, 7],  # top (z+)
    [0, 1, 5], [0, 5, 4],  # y-
    [2, 3, 7], [2, 7, 6],  # y+
    [1, 2, 6], [1, 6, 5],  # x+
    [3, 0, 4], [3, 4, 7],  # x-
])


def _outward(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Flip hull faces whose normal points towards the (convex) shape's centre."""
    centre = vertices.mean(axis=0)
    tri = vertices[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inward = (normal * (tri.mean(axis=1) - centre)).sum(axis=1) < 0
    faces = faces.copy()
    faces[inward] = faces[inward][:, ::-1]
    return faces


def _chamfer_points(half: np.ndarray, c: float) -> np.ndarray:
    s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    hx, hy, hz = half
    pts = [s * [hx - c, hy - c, hz], s * [hx, hy - c, hz - c], s * [hx - c, hy, hz - c]]
    return np.concatenate(pts)


@functools.cache
def _chamfer_faces() -> np.ndarray:
    """Face topology of a chamfered box; the same for any size larger than the chamfer."""
    pts = _chamfer_points(np.array([1.0, 1.2, 1.4]), 0.3)
    return _outward(pts, ConvexHull(pts).simplices.astype(np.int64))


@functools.cache
def _unit_sphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """A closed latitude-longitude unit sphere; ``subdivisions`` 0, 1, 2 = coarse to fine."""
    seg, rings = (6, 4) if subdivisions <= 0 else ((10, 6) if subdivisions == 1 else (16, 10))
    theta = np.linspace(0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, seg, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    v = np.concatenate([[[0, 0, 1.0]], ring, [[0, 0, -1.0]]])
    faces = []
    j = np.arange(seg)
    jn = (j + 1) % seg
    faces.append(np.stack([np.zeros(seg, int), 1 + j, 1 + jn], 1))
    for r in range(rings - 2):
        a, b = 1 + r * seg, 1 + (r + 1) * seg
        faces.append(np.stack([a + j, b + j, b + jn], 1))
        faces.append(np.stack([a + j, b + jn, a + jn], 1))
    last = 1 + (rings - 2) * seg
    bottom = len(v) - 1
    faces.append(np.stack([np.full(seg, bottom), last + jn, last + j], 1))
    return v, _outward(v, np.concatenate(faces).astype(np.int64))


@functools.cache
def _frustum_template(segments: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cos, sin of the ring angles and the faces of a capped ring-to-ring frustum."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    n = segments
    i = np.arange(n)
    j = (i + 1) % n
    side = np.concatenate([np.stack([i, j, j + n], 1), np.stack([i, j + n, i + n], 1)])
    bottom = np.stack([np.full(n, 2 * n), j, i], 1)
    top = np.stack([np.full(n, 2 * n + 1), i + n, j + n], 1)
    return np.cos(a), np.sin(a), np.concatenate([side, bottom, top]).astype(np.int64)


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_x(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def box_vertices(lo, hi) -> np.ndarray:
    """(8, 3) corners of the axis-aligned box from ``lo`` (3,) to ``hi`` (3,)."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                     [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], float)


# The corners of a box about its centre, in units of its half size.
_BOX_SIGNS = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                       [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)


def oriented_box_vertices(centre, size, rotation: np.ndarray) -> np.ndarray:
    """(8, 3) corners of a box of ``size`` (3,) about ``centre`` (3,) rotated by (3, 3)."""
    return _BOX_SIGNS * (np.asarray(size, float) / 2) @ rotation.T + centre


def oriented_boxes_vertices(centres: np.ndarray, sizes: np.ndarray, rotation: np.ndarray
                            ) -> np.ndarray:
    """(8 B, 3) corners of B boxes of ``sizes`` (B, 3) about ``centres`` (B, 3), all rotated by
    (3, 3): :func:`oriented_box_vertices` of each in turn, bit for bit (one product of all the
    corners with the rotation gives each row what the box's own product gives it), for the
    cost of one."""
    corners = (_BOX_SIGNS[None] * (np.asarray(sizes, float) / 2)[:, None]).reshape(-1, 3)
    return ((corners @ rotation.T).reshape(-1, 8, 3) + np.asarray(centres, float)[:, None]
            ).reshape(-1, 3)


def frustum_vertices(base, r0: float, r1: float, height: float, segments: int = 16,
                     ry0: float | None = None, ry1: float | None = None) -> np.ndarray:
    """(2 * segments + 2, 3): the two rings and the two cap centres of a frustum."""
    cos, sin, _ = _frustum_template(segments)
    ry0 = r0 if ry0 is None else ry0
    ry1 = r1 if ry1 is None else ry1
    n = segments
    v = np.empty((2 * n + 2, 3))
    v[:n, 0], v[:n, 1], v[:n, 2] = r0 * cos, ry0 * sin, 0.0
    v[n:2 * n, 0], v[n:2 * n, 1], v[n:2 * n, 2] = r1 * cos, ry1 * sin, height
    v[2 * n] = (0.0, 0.0, 0.0)
    v[2 * n + 1] = (0.0, 0.0, height)
    return v + np.asarray(base, float)


def rod_vertices(a, b, radius: float, segments: int = 8) -> np.ndarray:
    """Vertices (2 * segments + 2, 3) of a cylinder from point ``a`` (3,) to ``b`` (3,)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axis = b - a
    length = float(np.linalg.norm(axis))
    z = axis / length
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    v = frustum_vertices((0, 0, 0), radius, radius, length, segments)
    return v @ np.stack([x, y, z], 1).T + a


def ellipsoid_vertices(centre, radii, rotation: np.ndarray | None = None,
                       subdivisions: int = 1) -> np.ndarray:
    """(V, 3) vertices of the tessellated ellipsoid of ``radii`` (3,) about ``centre`` (3,)."""
    v = _unit_sphere(subdivisions)[0] * np.asarray(radii, float)
    if rotation is not None:
        v = v @ rotation.T
    return v + np.asarray(centre, float)


class Extent:
    """The axis-aligned bounds of parts, without building a mesh: a generator's parameters
    state their piece's box with the primitives its mesh is made of. Same methods and
    signatures as :class:`MeshBuilder` (the material slot is ignored), and the same vertex
    functions, so the bounds are exact."""

    def __init__(self) -> None:
        self.lo = np.full(3, np.inf)
        self.hi = np.full(3, -np.inf)

    def points(self, v) -> Extent:
        """Include points (N, 3) or one point (3,)."""
        v = np.atleast_2d(np.asarray(v, float))
        self.lo = np.minimum(self.lo, v.min(axis=0))
        self.hi = np.maximum(self.hi, v.max(axis=0))
        return self

    def box(self, lo, hi, slot: int = 0) -> Extent:
        return self.points(np.array([lo, hi], float))

    def cushion(self, lo, hi, chamfer: float, slot: int = 0) -> Extent:
        return self.box(lo, hi)  # a chamfer stays inside the box

    def oriented_box(self, centre, size, rotation: np.ndarray, slot: int = 0) -> Extent:
        return self.points(oriented_box_vertices(centre, size, rotation))

    def oriented_boxes(self, centres, sizes, rotation: np.ndarray, slots) -> Extent:
        return self.points(oriented_boxes_vertices(centres, sizes, rotation))

    def frustum(self, base, r0: float, r1: float, height: float, slot: int = 0,
                segments: int = 16) -> Extent:
        return self.points(frustum_vertices(base, r0, r1, height, segments))

    def cylinder(self, base, radius: float, height: float, slot: int = 0,
                 segments: int = 16) -> Extent:
        return self.frustum(base, radius, radius, height, slot, segments)

    def rod(self, a, b, radius: float, slot: int = 0, segments: int = 8) -> Extent:
        return self.points(rod_vertices(a, b, radius, segments))

    def ellipsoid(self, centre, radii, slot: int = 0, rotation: np.ndarray | None = None,
                  subdivisions: int = 1) -> Extent:
        return self.points(ellipsoid_vertices(centre, radii, rotation, subdivisions))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo (3,), hi (3,))."""
        return self.lo.copy(), self.hi.copy()


class MeshBuilder:
    """Collects closed parts; :meth:`arrays` returns the merged (vertices, faces, slots)."""

    def __init__(self) -> None:
        self._verts: list[np.ndarray] = []
        self._faces: list[np.ndarray] = []
        self._slots: list[np.ndarray] = []
        self._count = 0

    def add(self, vertices: np.ndarray, faces: np.ndarray, slot: int | np.ndarray) -> None:
        """Append a part; ``slot`` is its material slot, or (F,) slots per face."""
        self._verts.append(np.asarray(vertices, float))
        self._faces.append(np.asarray(faces, np.int64) + self._count)
        if isinstance(slot, (int, np.integer)):
            self._slots.append(np.full(len(faces), slot, np.int64))
        else:
            self._slots.append(np.asarray(slot, np.int64).reshape(len(faces)))
        self._count += len(vertices)

    def extend(self, other: MeshBuilder, slot_map: dict[int, int] | None = None) -> None:
        v, f, s = other.arrays()
        if slot_map:
            s = np.array([slot_map.get(int(k), int(k)) for k in s], np.int64)
        self._verts.append(v)
        self._faces.append(f + self._count)
        self._slots.append(s)
        self._count += len(v)

    def box(self, lo, hi, slot: int = 0) -> None:
        """Axis-aligned box from corner ``lo`` (3,) to ``hi`` (3,)."""
        self.add(box_vertices(lo, hi), _BOX_FACES, slot)

    def oriented_box(self, centre, size, rotation: np.ndarray, slot: int = 0) -> None:
        """Box of ``size`` (3,) about ``centre`` (3,), rotated by ``rotation`` (3, 3)."""
        self.add(oriented_box_vertices(centre, size, rotation), _BOX_FACES, slot)

    def oriented_boxes(self, centres, sizes, rotation: np.ndarray, slots) -> None:
        """Boxes of ``sizes`` (B, 3) about ``centres`` (B, 3), all rotated by ``rotation``
        (3, 3), with material ``slots`` (B,): the mesh of :meth:`oriented_box` on each in turn,
        as one part."""
        count = len(centres)
        faces = (_BOX_FACES[None] + 8 * np.arange(count)[:, None, None]).reshape(-1, 3)
        self.add(oriented_boxes_vertices(centres, sizes, rotation), faces,
                 np.repeat(np.asarray(slots, np.int64), len(_BOX_FACES)))

    def cushion(self, lo, hi, chamfer: float, slot: int = 0) -> None:
        """Box with chamfered edges (a bevelled cushion or mattress)."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        half = (hi - lo) / 2
        c = float(min(chamfer, 0.45 * half.min()))
        self.add(_chamfer_points(half, c) + (lo + hi) / 2, _chamfer_faces(), slot)

    def frustum(self, base, r0: float, r1: float, height: float, slot: int = 0,
                segments: int = 16, ry0: float | None = None, ry1: float | None = None) -> None:
        """Capped cone section along +z from ``base`` (3,): radius r0 at the bottom, r1 on top
        (ry* for elliptic sections)."""
        self.add(frustum_vertices(base, r0, r1, height, segments, ry0, ry1),
                 _frustum_template(segments)[2], slot)

    def cylinder(self, base, radius: float, height: float, slot: int = 0,
                 segments: int = 16) -> None:
        self.frustum(base, radius, radius, height, slot, segments)

    def rod(self, a, b, radius: float, slot: int = 0, segments: int = 8) -> None:
        """Cylinder from point ``a`` to point ``b`` (any direction)."""
        self.add(rod_vertices(a, b, radius, segments), _frustum_template(segments)[2], slot)

    def ellipsoid(self, centre, radii, slot: int = 0, rotation: np.ndarray | None = None,
                  subdivisions: int = 1) -> None:
        self.add(ellipsoid_vertices(centre, radii, rotation, subdivisions),
                 _unit_sphere(subdivisions)[1], slot)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self._verts:
            return np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
        return (np.concatenate(self._verts), np.concatenate(self._faces),
                np.concatenate(self._slots))

    def translate(self, offset) -> None:
        off = np.asarray(offset, float)
        self._verts = [v + off for v in self._verts]

    @property
    def face_count(self) -> int:
        return sum(len(f) for f in self._faces)
