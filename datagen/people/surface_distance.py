"""Exact signed distance to a triangle mesh near it, and pushing points out of it.

The drape's collisions (:mod:`datagen.people.drape`) measure distance along the normals of the
nearest few body vertices: cheap, but in a crease (an armpit, the back of a bent knee, a sitter's
lap) a point can sink into one side while the vertices it looks at are on the other. This module
measures against the triangles themselves (closest point on the nearest faces, signed by the side
of those faces), so a final projection (:func:`push_out`) leaves no point inside, whatever the pose.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from datagen.people.kernels import NearestGrid, closest_on_candidates

CANDIDATES = 12  # faces (nearest by centroid) each point is measured against
CREASE_STEPS = (0.003, 0.006, 0.009, 0.012)  # metres out along a normal: see in_crease
WALK_STEP, MAX_WALK = 0.004, 20  # metres and steps of the walk out of a crease with no room


def surface_tree(points: np.ndarray) -> cKDTree:
    """A KD-tree of ``points`` (N, 3) on or near a surface (mesh vertices, face centroids,
    surface samples). Larger, unbalanced leaves (sliding-midpoint splits) build 2-3x and
    answer nearest-neighbour queries ~1.4x faster than cKDTree's defaults on such points, and
    a nearest-neighbour query's answer does not depend on the tree's shape, but for the order of
    equally near points: point sets with exact ties (regular ring patterns, mirrored rest
    bodies, shared face corners) keep cKDTree's default tree, whose order the scenes have."""
    return cKDTree(points, leafsize=32, balanced_tree=False)


def closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                         ) -> np.ndarray:
    """(..., 3) the closest point to ``p`` on each triangle ``a``, ``b``, ``c`` (all (..., 3)),
    by the Voronoi regions of its vertices, edges and face (Ericson, Real-Time Collision
    Detection 5.1.5), vectorised."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("...i,...i", ab, ap), np.einsum("...i,...i", ac, ap)
    bp = p - b
    d3, d4 = np.einsum("...i,...i", ab, bp), np.einsum("...i,...i", ac, bp)
    cp = p - c
    d5, d6 = np.einsum("...i,...i", ab, cp), np.einsum("...i,...i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_face = np.where(denom != 0, vb / denom, 0.0)
        w_face = np.where(denom != 0, vc / denom, 0.0)
        out = a + v_face[..., None] * ab + w_face[..., None] * ac
        # Edge regions (then vertex regions, which take precedence), in reverse priority.
        bc_w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        on_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
        out = np.where(on_bc[..., None], b + np.nan_to_num(bc_w)[..., None] * (c - b), out)
        ac_w = d2 / (d2 - d6)
        on_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        out = np.where(on_ac[..., None], a + np.nan_to_num(ac_w)[..., None] * ac, out)
        ab_v = d1 / (d1 - d3)
        on_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        out = np.where(on_ab[..., None], a + np.nan_to_num(ab_v)[..., None] * ab, out)
    out = np.where(((d6 >= 0) & (d5 <= d6))[..., None], c, out)
    out = np.where(((d3 >= 0) & (d4 <= d3))[..., None], b, out)
    out = np.where(((d1 <= 0) & (d2 <= 0))[..., None], a, out)
    return out


class SurfaceDistance:
    """Signed distance to one triangle mesh: ``vertices`` (V, 3), ``faces`` (F, 3) wound
    outward. Points more than a few triangles away get a distance that is only an upper bound
    (only the ``CANDIDATES`` faces with the nearest centroids are tried)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        self.tri = np.asarray(vertices, dtype=float)[np.asarray(faces)]  # (F, 3, 3)
        # Per face: a corner, its two edges and their dot products (the closest-point test).
        self._a = np.ascontiguousarray(self.tri[:, 0])
        self._ab, self._ac = self.tri[:, 1] - self._a, self.tri[:, 2] - self._a
        n = np.cross(self._ab, self._ac)
        self.face_normals = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-18)
        # (F, 3) face centroids (tri.mean(axis=1)'s sum and division, without its reduction).
        self.centroids = (self.tri[:, 0] + self.tri[:, 1] + self.tri[:, 2]) / 3
        self.tree = NearestGrid(self.centroids, per_cell=1.0)
        self._ab2 = np.einsum("ij,ij->i", self._ab, self._ab)
        self._ac2 = np.einsum("ij,ij->i", self._ac, self._ac)
        self._abac = np.einsum("ij,ij->i", self._ab, self._ac)
        bc = self.tri[:, 2] - self.tri[:, 1]
        self.longest_edge = float(np.sqrt(max(self._ab2.max(), self._ac2.max(),
                                               np.einsum("ij,ij->i", bc, bc).max())))

    def signed(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For ``points`` (N, 3): signed distance (N,) (outside > 0), the closest surface point
        (N, 3) and the unit direction (N, 3) out of the surface there. The sign is the side of
        the closest face, or of the pseudo-normal of the faces sharing the closest point."""
        points = np.ascontiguousarray(points, dtype=float)
        k = min(CANDIDATES, len(self.tri))
        _, cand = self.tree.query(points, k=k)
        cand = np.asarray(cand).reshape(len(points), k)
        return closest_on_candidates(points, cand, self._a, self._ab, self._ac, self._ab2,
                                     self._ac2, self._abac, self.face_normals)

    def push_out(self, points: np.ndarray, clearance: float | np.ndarray, passes: int = 6,
                 below: np.ndarray | None = None) -> np.ndarray:
        """``points`` (N, 3) moved, in place and returned, so each is at least ``clearance``
        (one, or (N,)) outside the surface: a point closer or inside goes to the closest surface
        point plus ``clearance`` along the direction out of it. A push out of one side of a crease
        may sink the point into the other: later passes push it out again, along the mean of the
        two directions once it has bounced. ``below``: (N,) bool, only these points (default all)."""
        clearance = np.broadcast_to(np.asarray(clearance, dtype=float), (len(points),))
        todo = np.arange(len(points)) if below is None else np.flatnonzero(below)
        # A point further from every face centroid than its clearance plus the longest edge
        # is outside that clearance: only the rest are measured.
        # A point that far *inside* (deep in the pelvis between adducted thighs) is not: the
        # nearest centroid's face turns its back on it, and it is measured too.
        far, near = self.tree.query(points[todo])
        behind = np.einsum("ij,ij->i", points[todo] - self.centroids[near],
                           self.face_normals[near]) < 0
        todo = todo[(far < clearance[todo] + self.longest_edge) | behind]
        last = np.zeros((len(points), 3))
        total = np.zeros((len(points), 3))
        for k in range(passes):
            if not len(todo):
                return points
            sd, q, out = self.signed(points[todo])
            # Rounding of float32 meshes: what is within a micrometre is done.
            short = sd < clearance[todo] - 1e-6
            todo, sd, q, out = todo[short], sd[short], q[short], out[short]
            if k:  # bounced between two sides: step along both directions
                both = last[todo] + out
                norm = np.linalg.norm(both, axis=1, keepdims=True)
                out = np.where(norm > 0.3, both / np.maximum(norm, 1e-12), out)
            points[todo] = q + clearance[todo, None] * out
            last[todo] = out
            total[todo] += out
        # Still inside after the passes: two sides pressed together (thighs, an arm on the
        # torso) leave no room between them; such a point walks out of the pair along the mean
        # normal of the faces round it, which points out of the crease, away from both.
        for _ in range(MAX_WALK):
            if not len(todo):
                break
            sd, _, _ = self.signed(points[todo])
            todo = todo[sd < 0]
            if not len(todo):
                break
            _, cand = self.tree.query(points[todo], k=min(CANDIDATES, len(self.tri)))
            step = self.face_normals[np.asarray(cand).reshape(len(todo), -1)].mean(axis=1)
            step += 0.25 * total[todo] / np.maximum(np.linalg.norm(total[todo], axis=1,
                                                                   keepdims=True), 1e-12)
            points[todo] += WALK_STEP * step / np.maximum(
                np.linalg.norm(step, axis=1, keepdims=True), 1e-12)
        return points


def in_crease(body: SurfaceDistance, vertices: np.ndarray, normals: np.ndarray,
              steps: tuple[float, ...] = CREASE_STEPS) -> np.ndarray:
    """(N,) bool: body ``vertices`` (N, 3) whose outward ``normals`` line comes nearer the body
    than half its length within the ``steps`` (m): skin facing other skin across a crease
    narrower than no garment fits into (an arm against the torso), or folded into the body by
    the pose. It is hidden by that skin, not by cloth."""
    out = np.zeros(len(vertices), dtype=bool)
    for t in steps:
        todo = np.flatnonzero(~out)  # a vertex found in a crease stays in it
        if not len(todo):
            break
        out[todo] = body.signed(vertices[todo] + t * normals[todo])[0] < 0.5 * t
    return out
