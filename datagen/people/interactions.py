"""People touching people: an arm reaching a point (inverse kinematics on the SMPL angles) and
the mesh-level contact test.

:func:`reach` bends one arm (shoulder x, y, z and elbow flexion, within
:data:`~datagen.people.poses.JOINT_LIMITS`) so the hand's palm centre (the wrist keypoint moved a
third of the forearm onwards) reaches a target, by bounded least squares over the posed bare
body (:class:`~datagen.people.motions.BodyPoser`, ~10-40 ms a pose).

A *contact* between two placed people is a touch: some hand vertex of one within
:data:`CONTACT_M` (1 cm) of the other's surface, and no vertex of either deeper than
:data:`MAX_DEPTH_M` (1 cm) inside the other. Depth is measured like furniture depth in
:mod:`datagen.people.placement`: against the nearest surface vertex along its normal, exact
under locally flat skin and cloth (Anny's triangles are 1-2 cm).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from datagen.people import skeleton as sk
from datagen.people.poses import JOINT_LIMITS
from datagen.people.regions import vertex_normals
from datagen.people.retarget import Motion
from datagen.spec import PersonSpec

CONTACT_M = 0.01
MAX_DEPTH_M = 0.01
WRIST = {"left": 9, "right": 10}  # COCO
ELBOW = {"left": 7, "right": 8}
PALM_FRACTION = 0.33  # palm centre beyond the wrist, in forearm lengths


def palm_centre(joints: np.ndarray, side: str) -> np.ndarray:
    """(3,) the palm's centre: the wrist moved on along the forearm."""
    wrist, elbow = joints[WRIST[side]], joints[ELBOW[side]]
    return wrist + PALM_FRACTION * (wrist - elbow)


def _limits(joint: str) -> tuple[np.ndarray, np.ndarray]:
    key = joint.split("_", 1)[1]
    lim = JOINT_LIMITS[key]
    lo, hi = np.array([a for a, _ in lim]), np.array([b for _, b in lim])
    if joint.startswith("right_"):  # limits are for the left side: mirror y and z
        lo, hi = np.where([True, False, False], lo, -hi), np.where([True, False, False], hi, -lo)
    return lo, hi


def reach(motion: Motion, side: str, target: np.ndarray, pose, offset: np.ndarray,
          max_evals: int = 60) -> tuple[Motion, float]:
    """``motion`` (one frame) with its ``side`` arm bent so the palm centre reaches ``target``
    (3,), given in the frame where ``pose(motion)`` joints plus ``offset`` (3,) lie. Returns the
    new motion and the remaining distance (m)."""
    shoulder = sk.BODY_JOINTS.index(f"{side}_shoulder") - 1
    elbow = sk.BODY_JOINTS.index(f"{side}_elbow") - 1
    s_lo, s_hi = _limits(f"{side}_shoulder")
    e_lo, e_hi = _limits(f"{side}_elbow")
    start_s = Rotation.from_rotvec(motion.body[0, shoulder]).as_euler("xyz", degrees=True)
    start_e = Rotation.from_rotvec(motion.body[0, elbow]).as_euler("xyz", degrees=True)
    lo = np.r_[s_lo, e_lo[1]]
    hi = np.r_[s_hi, e_hi[1]]
    x0 = np.clip(np.r_[start_s, start_e[1]], lo + 1e-6, hi - 1e-6)

    def with_angles(x: np.ndarray) -> Motion:
        body = motion.body.copy()
        body[0, shoulder] = Rotation.from_euler("xyz", x[:3], degrees=True).as_rotvec()
        body[0, elbow] = Rotation.from_euler(
            "xyz", [start_e[0], x[3], start_e[2]], degrees=True).as_rotvec()
        return Motion(motion.root_orient, body, motion.trans, motion.fps, motion.hands,
                      motion.source, {**motion.meta, "reach": side})

    def residual(x: np.ndarray) -> np.ndarray:
        joints, _ = pose(with_angles(x))
        # A faint pull towards the start keeps the solution near the pose it came from.
        return np.r_[palm_centre(joints + offset, side) - target, 1e-4 * (x - x0)]

    fit = least_squares(residual, x0, bounds=(lo, hi), diff_step=1e-3, max_nfev=max_evals,
                        x_scale=30.0)
    out = with_angles(fit.x)
    joints, _ = pose(out)
    return out, float(np.linalg.norm(palm_centre(joints + offset, side) - target))


class Surface:
    """A placed person's outer surface (every mesh) as points with vertex normals."""

    def __init__(self, person: PersonSpec) -> None:
        pts, normals = [], []
        for m in person.meshes:
            if m.faces is None or len(m.faces) == 0:
                continue
            v = np.asarray(m.vertices, dtype=float)
            n = int(m.faces.max()) + 1
            pts.append(v[:n])
            normals.append(vertex_normals(v[:n], np.asarray(m.faces)))
        self.points = np.concatenate(pts)
        self.normals = np.concatenate(normals)
        self.tree = cKDTree(self.points)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) distance of each point to the nearest surface vertex."""
        return self.tree.query(points, distance_upper_bound=0.5)[0]

    def depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) how deep each point lies inside (<= 0: outside), along the nearest vertex's
        normal; points more than 5 cm from every vertex are outside."""
        dist, idx = self.tree.query(points, distance_upper_bound=0.05)
        found = np.isfinite(dist)
        out = np.zeros(len(points))
        i = idx[found]
        out[found] = -np.einsum("ij,ij->i", points[found] - self.points[i], self.normals[i])
        return out


def hand_vertices(person: PersonSpec, side: str) -> np.ndarray:
    """(N, 3) body vertices of one hand: beyond the wrist along the forearm, within 15 cm."""
    body = np.asarray(person.meshes[0].vertices, dtype=float)
    wrist, elbow = person.joints3d[WRIST[side]], person.joints3d[ELBOW[side]]
    axis = (wrist - elbow) / max(np.linalg.norm(wrist - elbow), 1e-6)
    rel = body - wrist
    keep = (rel @ axis > -0.01) & (np.linalg.norm(rel, axis=1) < 0.15)
    return body[keep]


def contact(a: PersonSpec, b: PersonSpec, side: str) -> tuple[float, float]:
    """(gap, deepest): the smallest distance from ``a``'s ``side`` hand to ``b``'s surface and
    the deepest any vertex of either lies inside the other (metres)."""
    sa, sb = Surface(a), Surface(b)
    gap = float(sb.distance(hand_vertices(a, side)).min())
    deepest = max(float(sb.depth(sa.points).max(initial=0.0)),
                  float(sa.depth(sb.points).max(initial=0.0)))
    return gap, deepest
