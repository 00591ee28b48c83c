"""Curved primitives for small objects, on top of :mod:`datagen.rooms.geometry`: surfaces of
revolution (lathes), sweeps of a cross-section along a path (handles, leaves, draped cloth),
superellipsoids (pillows, fruit, soft toys) and prisms of a star-shaped outline.

Every primitive is a vertex function plus cached ring topology, closed and outward-wound like
geometry's parts. :class:`Shapes` (a :class:`~datagen.rooms.geometry.MeshBuilder`) adds them to
a mesh; :class:`ShapesExtent` (an :class:`~datagen.rooms.geometry.Extent`) takes only their
vertices, so a generator draws its parts once into either sink and gets the mesh or its exact
box. Arrays: vertices (V, 3) float64, faces (F, 3) int64; profiles (N, 2), paths (N, 3).
"""

from __future__ import annotations

import functools

import numpy as np

from datagen.rooms.geometry import Extent, MeshBuilder

# Radius below which a profile point lies on the axis (a pole of the lathe).
_AXIS_EPS = 1e-9


@functools.cache
def ring_faces(rings: int, segments: int, start_pole: bool, end_pole: bool,
               wrap: bool = False) -> np.ndarray:
    """Faces (F, 3) of ``rings`` rings of ``segments`` vertices (ring-major, the angle running
    counter-clockwise about the direction from ring to ring), then optional start and end pole
    vertices; ``wrap`` joins the last ring back to the first (a torus, no poles)."""
    i = np.arange(segments)
    j = (i + 1) % segments
    faces = []
    pairs = rings if wrap else rings - 1
    for r in range(pairs):
        a, b = r * segments, ((r + 1) % rings) * segments
        faces.append(np.stack([a + i, a + j, b + i], 1))
        faces.append(np.stack([a + j, b + j, b + i], 1))
    pole = rings * segments
    if start_pole:
        faces.append(np.stack([np.full(segments, pole), j, i], 1))
        pole += 1
    if end_pole:
        last = (rings - 1) * segments
        faces.append(np.stack([last + i, last + j, np.full(segments, pole)], 1))
    return np.concatenate(faces).astype(np.int64)


def _place(v: np.ndarray, offset, rotation: np.ndarray | None) -> np.ndarray:
    if rotation is not None:
        v = v @ np.asarray(rotation, float).T
    if any(offset):
        v += np.asarray(offset, float)
    return v


def _lathe_parts(profile) -> tuple[np.ndarray, bool, bool]:
    p = np.asarray(profile, float)
    return p, bool(p[0, 0] <= _AXIS_EPS), bool(p[-1, 0] <= _AXIS_EPS)


@functools.cache
def _ring_trig(segments: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    return np.cos(a), np.sin(a)


def lathe_vertices(profile, segments: int = 24, offset=(0.0, 0.0, 0.0),
                   rotation: np.ndarray | None = None, scale_xy=(1.0, 1.0),
                   wrap: bool = False) -> np.ndarray:
    """Vertices of ``profile`` (N, 2) of (radius, z) revolved about z: one ring per point off
    the axis, a pole per end point on it. The profile runs from the bottom outwards and up (the
    outline of a half section, anticlockwise), e.g. a cup's foot, outer wall, rim, inner wall,
    inner floor. ``scale_xy`` makes elliptic sections; ``wrap`` (a closed profile, no poles)
    makes a ring such as a torus."""
    p, start, end = _lathe_parts(profile)
    if wrap:
        start = end = False
    rings = p[int(start):len(p) - int(end)]
    cos, sin = _ring_trig(segments)
    sx, sy = scale_xy
    v = np.empty((len(rings) * segments + start + end, 3))
    n = len(rings) * segments
    v[:n, 0] = (rings[:, :1] * (cos * sx)).ravel()
    v[:n, 1] = (rings[:, :1] * (sin * sy)).ravel()
    v[:n, 2] = np.repeat(rings[:, 1], segments)
    k = n
    if start:
        v[k] = (0.0, 0.0, p[0, 1])
        k += 1
    if end:
        v[k] = (0.0, 0.0, p[-1, 1])
    return _place(v, offset, rotation)


def lathe_faces(profile, segments: int = 24, wrap: bool = False) -> np.ndarray:
    p, start, end = _lathe_parts(profile)
    if wrap:
        start = end = False
    return ring_faces(len(p) - int(start) - int(end), segments, start, end, wrap)


def _frames(path: np.ndarray, side) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tangent, side and third axis (each (N, 3)) along ``path``; ``side`` (3,) or (N, 3) is the
    preferred direction of a section's first coordinate (else a parallel-transported normal)."""
    t = np.gradient(path, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    if side is None:
        helper = np.array([0.0, 0.0, 1.0]) if abs(t[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        n = np.empty_like(t)
        cur = helper - helper @ t[0] * t[0]
        for k in range(len(t)):
            cur = cur - cur @ t[k] * t[k]
            cur /= np.linalg.norm(cur)
            n[k] = cur
    else:
        s = np.broadcast_to(np.asarray(side, float), t.shape)
        n = s - (s * t).sum(axis=1, keepdims=True) * t
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    return t, n, np.cross(t, n)


def sweep_vertices(path, section, scale=1.0, side=None, offset=(0.0, 0.0, 0.0),
                   rotation: np.ndarray | None = None) -> np.ndarray:
    """Vertices of the closed 2-D ``section`` (M, 2), anticlockwise, swept along ``path``
    (N, 3): a ring per station, scaled by ``scale`` (scalar, (N,) or (N, 2)), then the two end
    centres (the caps' poles). The section's first axis follows ``side`` (see :func:`_frames`)."""
    path = np.asarray(path, float)
    sec = np.asarray(section, float)
    _, n, b = _frames(path, side)
    sc = np.asarray(scale, float)
    sc = np.broadcast_to(sc[:, None] if sc.ndim == 1 else sc, (len(path), 2))
    u = sec[None, :, 0] * sc[:, :1]
    w = sec[None, :, 1] * sc[:, 1:]
    ring = path[:, None, :] + u[..., None] * n[:, None, :] + w[..., None] * b[:, None, :]
    v = np.concatenate([ring.reshape(-1, 3), path[:1], path[-1:]])
    return _place(v, offset, rotation)


def sweep_many_vertices(paths, section, scales, sides) -> np.ndarray:
    """Vertices of K sweeps at once (many leaves, stems): ``paths`` (K, N, 3), ``scales``
    (K, N, 2), ``sides`` (K, 3), each sweep laid out as :func:`sweep_vertices` does, one after
    the other."""
    paths = np.asarray(paths, float)
    sec = np.asarray(section, float)
    k, n = paths.shape[:2]
    t = np.gradient(paths, axis=1)
    t /= np.linalg.norm(t, axis=2, keepdims=True)
    side = np.broadcast_to(np.asarray(sides, float)[:, None, :], t.shape)
    nrm = side - (side * t).sum(axis=2, keepdims=True) * t
    nrm /= np.linalg.norm(nrm, axis=2, keepdims=True)
    b = np.cross(t, nrm)
    sc = np.broadcast_to(np.asarray(scales, float), (k, n, 2))
    u = sec[None, None, :, 0] * sc[..., :1]
    w = sec[None, None, :, 1] * sc[..., 1:]
    ring = paths[:, :, None, :] + u[..., None] * nrm[:, :, None, :] + w[..., None] * b[:, :, None, :]
    return np.concatenate([ring.reshape(k, -1, 3), paths[:, :1], paths[:, -1:]], axis=1).reshape(-1, 3)


@functools.cache
def sweep_many_faces(count: int, stations: int, section_points: int) -> np.ndarray:
    one = ring_faces(stations, section_points, True, True)
    per = stations * section_points + 2
    return (one[None] + per * np.arange(count)[:, None, None]).reshape(-1, 3)


def sweep_faces(stations: int, section_points: int) -> np.ndarray:
    # Ring order runs along the path; the caps close the ends.
    f = ring_faces(stations, section_points, True, True)
    return f


def circle(segments: int) -> np.ndarray:
    """(segments, 2) unit circle, anticlockwise."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    return np.stack([np.cos(a), np.sin(a)], 1)


def rectangle(half_u: float, half_v: float) -> np.ndarray:
    """(4, 2) anticlockwise rectangle section."""
    return np.array([[half_u, -half_v], [half_u, half_v], [-half_u, half_v], [-half_u, -half_v]])


def rounded_rectangle(half_u: float, half_v: float, radius: float, corner_points: int = 3) -> np.ndarray:
    """(4 * corner_points, 2) anticlockwise rectangle with rounded corners."""
    r = min(radius, 0.999 * min(half_u, half_v))
    pts = []
    for k, (cx, cy) in enumerate(((1, 1), (-1, 1), (-1, -1), (1, -1))):
        a0 = k * np.pi / 2
        for a in np.linspace(a0, a0 + np.pi / 2, corner_points):
            pts.append((cx * (half_u - r) + r * np.cos(a), cy * (half_v - r) + r * np.sin(a)))
    return np.array(pts)


def _signed_power(x: np.ndarray, e: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** e


@functools.cache
def _superellipsoid_unit(rings: int, segments: int, e_vertical: float,
                         e_horizontal: float) -> np.ndarray:
    eta = np.linspace(-np.pi / 2, np.pi / 2, rings + 2)[1:-1]
    omega = np.linspace(-np.pi, np.pi, segments, endpoint=False)
    ce, se = _signed_power(np.cos(eta), e_vertical), _signed_power(np.sin(eta), e_vertical)
    cw, sw = _signed_power(np.cos(omega), e_horizontal), _signed_power(np.sin(omega), e_horizontal)
    ring = np.stack([ce[:, None] * cw[None], ce[:, None] * sw[None],
                     np.broadcast_to(se[:, None], (rings, segments))], -1).reshape(-1, 3)
    return np.concatenate([ring, [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]])


def superellipsoid_vertices(centre, radii, e_vertical: float = 1.0, e_horizontal: float = 1.0,
                            rings: int = 8, segments: int = 16,
                            rotation: np.ndarray | None = None) -> np.ndarray:
    """Vertices of a superellipsoid of ``radii`` (3,): exponent 1 is an ellipsoid, towards 0 a
    box with rounded edges (a pillow is about (0.3, 0.4) with a thin z radius)."""
    v = _superellipsoid_unit(rings, segments, float(e_vertical), float(e_horizontal)) * np.asarray(radii, float)
    return _place(v, centre, rotation)


def prism_vertices(outline, z0: float, z1: float, offset=(0.0, 0.0, 0.0),
                   rotation: np.ndarray | None = None) -> np.ndarray:
    """Vertices of the star-shaped ``outline`` (M, 2), anticlockwise about its centroid,
    extruded from z0 to z1: bottom ring, top ring, bottom centre, top centre."""
    o = np.asarray(outline, float)
    c = o.mean(axis=0)
    m = len(o)
    v = np.empty((2 * m + 2, 3))
    v[:m, :2], v[:m, 2] = o, z0
    v[m:2 * m, :2], v[m:2 * m, 2] = o, z1
    v[2 * m] = (*c, z0)
    v[2 * m + 1] = (*c, z1)
    return _place(v, offset, rotation)


class Shapes(MeshBuilder):
    """A :class:`MeshBuilder` with the curved primitives of this module."""

    def lathe(self, profile, slot: int = 0, segments: int = 24, offset=(0.0, 0.0, 0.0),
              rotation: np.ndarray | None = None, scale_xy=(1.0, 1.0), wrap: bool = False) -> None:
        """``profile`` (N, 2) (radius, z) revolved about the (rotated, offset) z axis."""
        self.add(lathe_vertices(profile, segments, offset, rotation, scale_xy, wrap),
                 lathe_faces(profile, segments, wrap), slot)

    def sweep(self, path, section, slot: int = 0, scale=1.0, side=None, offset=(0.0, 0.0, 0.0),
              rotation: np.ndarray | None = None) -> None:
        """``section`` (M, 2) swept along ``path`` (N, 3), capped at both ends."""
        self.add(sweep_vertices(path, section, scale, side, offset, rotation),
                 sweep_faces(len(path), len(section)), slot)

    def sweep_many(self, paths, section, slot: int = 0, scales=1.0, sides=(0.0, 0.0, 1.0)) -> None:
        """K sweeps of one ``section`` (M, 2) in one part: ``paths`` (K, N, 3), ``scales``
        (K, N, 2), ``sides`` (K, 3) (see :func:`sweep_many_vertices`)."""
        paths = np.asarray(paths, float)
        if len(paths):
            self.add(sweep_many_vertices(paths, section, scales, np.broadcast_to(sides, (len(paths), 3))),
                     sweep_many_faces(len(paths), paths.shape[1], len(section)), slot)

    def tube(self, path, radius, slot: int = 0, segments: int = 8) -> None:
        """A round rod along ``path`` (N, 3) of ``radius`` (scalar or (N,))."""
        self.sweep(path, circle(segments), slot, radius)

    def superellipsoid(self, centre, radii, slot: int = 0, e_vertical: float = 1.0,
                       e_horizontal: float = 1.0, rings: int = 8, segments: int = 16,
                       rotation: np.ndarray | None = None) -> None:
        self.add(superellipsoid_vertices(centre, radii, e_vertical, e_horizontal, rings, segments, rotation),
                 ring_faces(rings, segments, True, True), slot)

    def prism(self, outline, z0: float, z1: float, slot: int = 0, offset=(0.0, 0.0, 0.0),
              rotation: np.ndarray | None = None) -> None:
        """The star-shaped ``outline`` (M, 2) extruded from z0 to z1 (before rotation)."""
        m = len(outline)
        # A two-ring lathe topology with the centres as poles: side quads plus fan caps.
        faces = ring_faces(2, m, True, True)
        self.add(prism_vertices(outline, z0, z1, offset, rotation), faces, slot)


class ShapesExtent(Extent):
    """The box of :class:`Shapes` parts (same signatures), from their vertices only; the
    vertices are reduced once, in :meth:`bounds`, rather than per part."""

    def __init__(self) -> None:
        super().__init__()
        self._pending: list[np.ndarray] = []

    def points(self, v) -> ShapesExtent:
        self._pending.append(np.asarray(v, float).reshape(-1, 3))
        return self

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if self._pending:
            v = np.concatenate(self._pending)
            self._pending = []
            self.lo = np.minimum(self.lo, v.min(axis=0))
            self.hi = np.maximum(self.hi, v.max(axis=0))
        return self.lo.copy(), self.hi.copy()

    def lathe(self, profile, slot: int = 0, segments: int = 24, offset=(0.0, 0.0, 0.0),
              rotation: np.ndarray | None = None, scale_xy=(1.0, 1.0), wrap: bool = False) -> None:
        self.points(lathe_vertices(profile, segments, offset, rotation, scale_xy, wrap))

    def sweep(self, path, section, slot: int = 0, scale=1.0, side=None, offset=(0.0, 0.0, 0.0),
              rotation: np.ndarray | None = None) -> None:
        self.points(sweep_vertices(path, section, scale, side, offset, rotation))

    def sweep_many(self, paths, section, slot: int = 0, scales=1.0, sides=(0.0, 0.0, 1.0)) -> None:
        paths = np.asarray(paths, float)
        if len(paths):
            self.points(sweep_many_vertices(paths, section, scales, np.broadcast_to(sides, (len(paths), 3))))

    def tube(self, path, radius, slot: int = 0, segments: int = 8) -> None:
        self.sweep(path, circle(segments), slot, radius)

    def superellipsoid(self, centre, radii, slot: int = 0, e_vertical: float = 1.0,
                       e_horizontal: float = 1.0, rings: int = 8, segments: int = 16,
                       rotation: np.ndarray | None = None) -> None:
        self.points(superellipsoid_vertices(centre, radii, e_vertical, e_horizontal, rings, segments, rotation))

    def prism(self, outline, z0: float, z1: float, slot: int = 0, offset=(0.0, 0.0, 0.0),
              rotation: np.ndarray | None = None) -> None:
        self.points(prism_vertices(outline, z0, z1, offset, rotation))


def rotation_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


__all__ = ["Shapes", "ShapesExtent", "circle", "lathe_vertices", "prism_vertices", "rectangle",
           "ring_faces", "rotation_y", "rounded_rectangle", "superellipsoid_vertices", "sweep_many_vertices",
           "sweep_vertices"]
