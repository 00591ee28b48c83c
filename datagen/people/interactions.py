"""People touching people: an arm reaching a point (inverse kinematics on the SMPL angles) and
the mesh-level contact test.

:func:`reach` bends one arm (shoulder x, y, z and elbow flexion, within
:data:`~datagen.people.poses.JOINT_LIMITS`) so the hand's palm centre (the wrist keypoint moved a
third of the forearm onwards) reaches a target, by bounded least squares over the posed bare
body (:class:`~datagen.people.motions.BodyPoser`, ~10-40 ms a pose). What pairs and hugs reach
from and to: :func:`hang_arm` (an arm let hang first) and :func:`shoulder_top` (where a hand
rests on a shoulder).

A *contact* between two placed people is a touch: some hand vertex of one within
:data:`CONTACT_M` (1 cm) of the other's surface, and no vertex of either deeper than
:data:`MAX_DEPTH_M` (1 cm) inside the other. Depth is measured like furniture depth in
:mod:`datagen.people.placement`: against the nearest surface vertex along its normal, exact
under locally flat skin and cloth (Anny's triangles are 1-2 cm).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from datagen.people import hands as hd
from datagen.people import skeleton as sk
from datagen.people.poses import JOINT_LIMITS, side_mirror
from datagen.people.regions import vertex_normals
from datagen.people.retarget import Motion, smpl_world_rotations
from datagen.spec import PersonSpec

CONTACT_M = 0.01
MAX_DEPTH_M = 0.01
WRIST = {"left": 9, "right": 10}  # COCO
ELBOW = {"left": 7, "right": 8}
PALM_FRACTION = 0.33  # palm centre beyond the wrist, in forearm lengths
_TO_JOINTS = np.eye(3)  # SMPL world axes -> the posed joints' frame


def palm_centre(joints: np.ndarray, side: str) -> np.ndarray:
    """(3,) the palm's centre: the wrist moved on along the forearm."""
    wrist, elbow = joints[WRIST[side]], joints[ELBOW[side]]
    return wrist + PALM_FRACTION * (wrist - elbow)


def joint_limits(joint: str) -> tuple[np.ndarray, np.ndarray]:
    """(3,) lower and upper Euler-angle limits (degrees) of ``joint`` ("left_elbow", ...),
    the left side's :data:`JOINT_LIMITS` mirrored for the right."""
    key = joint.split("_", 1)[1]
    lim = JOINT_LIMITS[key]
    lo, hi = np.array([a for a, _ in lim]), np.array([b for _, b in lim])
    if joint.startswith("right_"):  # limits are for the left side: mirror y and z
        lo, hi = np.where([True, False, False], lo, -hi), np.where([True, False, False], hi, -lo)
    return lo, hi


def reach(motion: Motion, side: str, target: np.ndarray, pose, offset: np.ndarray,
          max_evals: int = 60, tolerance: float = 1e-8) -> tuple[Motion, float]:
    """``motion`` (one frame) with its ``side`` arm bent so the palm centre reaches ``target``
    (3,), given in the frame where ``pose(motion)`` joints plus ``offset`` (3,) lie; the fit
    stops when a step changes the squared miss by less than the relative ``tolerance``. Returns
    the new motion and the remaining distance (m).

    The Jacobian is the arm's rigid-chain one (:func:`_arm_jacobian`): one pose per step
    instead of five for finite differences; the residual is the posed body's own palm."""
    shoulder = sk.BODY_JOINTS.index(f"{side}_shoulder") - 1
    elbow = sk.BODY_JOINTS.index(f"{side}_elbow") - 1
    s_lo, s_hi = joint_limits(f"{side}_shoulder")
    e_lo, e_hi = joint_limits(f"{side}_elbow")
    start_s = Rotation.from_rotvec(motion.body[0, shoulder]).as_euler("xyz", degrees=True)
    start_e = Rotation.from_rotvec(motion.body[0, elbow]).as_euler("xyz", degrees=True)
    lo = np.r_[s_lo, e_lo[1]]
    hi = np.r_[s_hi, e_hi[1]]
    x0 = np.clip(np.r_[start_s, start_e[1]], lo + 1e-6, hi - 1e-6)
    # The collar's world rotation: the shoulder's parent, the same for every x.
    collar = smpl_world_rotations(motion.frame(0) if motion.frames > 1 else motion)[
        0, sk.ALL_PARENTS[shoulder + 1]]

    def with_angles(x: np.ndarray) -> Motion:
        body = motion.body.copy()
        # Both joints in one conversion: scipy's per-call overhead is most of its cost.
        body[0, [shoulder, elbow]] = Rotation.from_euler(
            "xyz", [x[:3], [start_e[0], x[3], start_e[2]]], degrees=True).as_rotvec()
        return Motion(motion.root_orient, body, motion.trans, motion.fps, motion.hands,
                      motion.source, {**motion.meta, "reach": side})

    # A poser with a joints-only path (motions.BodyPoser.joints) skips skinning the mesh.
    joints_of = getattr(pose, "joints", None) or (lambda m: pose(m)[0])
    posed: dict[bytes, np.ndarray] = {}  # least_squares asks for the Jacobian at the x it posed

    def joints_at(x: np.ndarray) -> np.ndarray:
        key = x.tobytes()
        if key not in posed:
            posed.clear()
            posed[key] = joints_of(with_angles(x)) + offset
        return posed[key]

    def residual(x: np.ndarray) -> np.ndarray:
        # A faint pull towards the start keeps the solution near the pose it came from.
        return np.concatenate([palm_centre(joints_at(x), side) - target, 1e-4 * (x - x0)])

    def jacobian(x: np.ndarray) -> np.ndarray:
        arm = _arm_jacobian(joints_at(x), side, collar, x[:3], start_e[2])
        return np.concatenate([arm, _PULL_JACOBIAN])

    fit = least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), max_nfev=max_evals,
                        x_scale=30.0, ftol=tolerance, xtol=tolerance)
    return with_angles(fit.x), float(np.linalg.norm(palm_centre(joints_at(fit.x), side) - target))


_PULL_JACOBIAN = 1e-4 * np.eye(4)  # d(the pull towards the start)/dx in reach's residual


def _arm_jacobian(joints: np.ndarray, side: str, collar: np.ndarray, shoulder_deg: np.ndarray,
                  elbow_z_deg: float) -> np.ndarray:
    """(3, 4) d(palm centre)/d(shoulder x, y, z, elbow y), per degree, of the posed COCO
    ``joints`` (23, 3): each angle turns the arm beyond its joint rigidly about a world axis
    through that joint, (axis) x (palm - joint). The shoulder's extrinsic "xyz" Euler angles
    turn about the collar's (``collar`` (3, 3), its SMPL world rotation) x after y after z,
    the elbow's y about the upper arm's y after the elbow's own z (``elbow_z_deg``); SMPL's
    world axes are mapped into the joints' frame (:data:`~datagen.people.skeleton.SMPL_TO_ANNY`
    is how Anny's posing takes them)."""
    k = {"left": 0, "right": 1}[side]
    shoulder, elbow = joints[5 + k], joints[7 + k]
    palm = palm_centre(joints, side)
    a, b, c = np.radians(shoulder_deg)
    rx, ry, rz = _axis_rotation(0, a), _axis_rotation(1, b), _axis_rotation(2, c)
    ex, ey, ez = np.eye(3)
    axes_local = [rz @ ry @ ex, rz @ ey, ez]
    upper = collar @ rz @ ry @ rx  # scipy's extrinsic "xyz": x first, then y, then z
    elbow_axis = upper @ _axis_rotation(2, np.radians(elbow_z_deg)) @ ey
    cols = [_cross(_TO_JOINTS @ (collar @ ax), palm - shoulder) for ax in axes_local]
    cols.append(_cross(_TO_JOINTS @ elbow_axis, palm - elbow))
    return np.radians(np.stack(cols, axis=1))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3,) ``a`` x ``b`` of two (3,) vectors, as ``np.cross`` computes it (the same products
    and differences) without its ~0.1 ms of axis handling: the fits call this per step."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _axis_rotation(axis: int, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about the ``axis``-th coordinate axis."""
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out = np.eye(3)
    out[i, i], out[i, j], out[j, i], out[j, j] = c, -s, s, c
    return out


def hand_mask(vertices: np.ndarray, joints: np.ndarray, side: str) -> np.ndarray:
    """(V,) which of the body ``vertices`` (V, 3) belong to one hand (see :func:`hand_of`)."""
    wrist, elbow = joints[WRIST[side]], joints[ELBOW[side]]
    axis = (wrist - elbow) / max(np.linalg.norm(wrist - elbow), 1e-6)
    rel = vertices - wrist
    return (rel @ axis > -0.01) & (np.linalg.norm(rel, axis=1) < 0.15)


def palm_normal(hand: np.ndarray) -> np.ndarray:
    """(3,) unit normal of a hand's vertices (N, 3): the direction they spread least in (the
    sign is arbitrary)."""
    centred = hand - hand.mean(axis=0)
    return np.linalg.svd(centred, full_matrices=False)[2][2]


def turn_palm(motion: Motion, side: str, normal: np.ndarray, pose,
              max_evals: int = 16) -> tuple[Motion, float]:
    """``motion`` (one frame) with its ``side`` wrist turned (x, y, z within
    :data:`~datagen.people.poses.JOINT_LIMITS`) so the hand's plane is normal to ``normal`` (3,),
    in the frame of ``pose(motion)`` (rotation only matters); the palm centre stays, as it
    hangs on the wrist and elbow alone. Returns the new motion and the remaining angle (deg)."""
    wrist = sk.BODY_JOINTS.index(f"{side}_wrist") - 1
    lo, hi = joint_limits(f"{side}_wrist")
    start = Rotation.from_rotvec(motion.body[0, wrist]).as_euler("xyz", degrees=True)
    x0 = np.clip(start, lo + 1e-6, hi - 1e-6)
    joints, verts = pose(motion)
    mask = hand_mask(verts, joints, side)
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    hand_of_pose = _vertex_pose(pose, np.flatnonzero(mask))

    def with_angles(x: np.ndarray) -> Motion:
        body = motion.body.copy()
        body[0, wrist] = Rotation.from_euler("xyz", x, degrees=True).as_rotvec()
        return Motion(motion.root_orient, body, motion.trans, motion.fps, motion.hands,
                      motion.source, motion.meta)

    def residual(x: np.ndarray) -> np.ndarray:
        n = palm_normal(hand_of_pose(with_angles(x)))
        return np.concatenate([(n if n @ normal >= 0 else -n) - normal, 1e-3 * (x - x0)])

    fit = least_squares(residual, x0, bounds=(lo, hi), diff_step=1e-3, max_nfev=max_evals,
                        x_scale=30.0, ftol=1e-3, xtol=1e-3)
    out = with_angles(fit.x)
    n = palm_normal(hand_of_pose(out))
    return out, float(np.degrees(np.arccos(min(abs(n @ normal), 1.0))))


def _vertex_pose(pose, index: np.ndarray):
    """``motion -> (K, 3)`` the vertices ``index`` (K,) of ``pose(motion)[1]``: a pose with a
    vertices path (:meth:`~datagen.people.motions.BodyPoser.vertices`) skins those alone (the
    same numbers, a tenth of the cost for a hand), any other pose callable the whole body."""
    if hasattr(pose, "vertices"):
        return lambda motion: pose.vertices(motion, index)
    return lambda motion: pose(motion)[1][index]


def surface_points(person: PersonSpec) -> np.ndarray:
    """(N, 3) float64: the points of ``person``'s :class:`Surface` (every mesh's vertices that
    its faces use), without the normals and the KD tree a surface builds (most of its cost)."""
    pts = [np.asarray(m.vertices, dtype=float)[:int(m.faces.max()) + 1] for m in person.meshes
           if m.faces is not None and len(m.faces) > 0]
    return np.concatenate(pts) if pts else np.empty((0, 3))


class Surface:
    """A placed person's outer surface (every mesh) as points with vertex normals."""

    def __init__(self, person: PersonSpec | None = None) -> None:
        pts, normals = [], []
        for m in person.meshes if person is not None else ():
            if m.faces is None or len(m.faces) == 0:
                continue
            v = np.asarray(m.vertices, dtype=float)
            n = int(m.faces.max()) + 1
            pts.append(v[:n])
            normals.append(vertex_normals(v[:n], np.asarray(m.faces)))
        if pts:
            self._set(np.concatenate(pts), np.concatenate(normals))

    @classmethod
    def of_mesh(cls, vertices: np.ndarray, faces: np.ndarray) -> Surface:
        """The surface of one mesh: ``vertices`` (V, 3), ``faces`` (F, 3)."""
        out = cls()
        v = np.asarray(vertices, dtype=float)
        out._set(v, vertex_normals(v, np.asarray(faces)))
        return out

    def _set(self, points: np.ndarray, normals: np.ndarray) -> None:
        self.points = points
        self.normals = normals
        self.tree = cKDTree(points)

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
    return hand_of(np.asarray(person.meshes[0].vertices, dtype=float), person.joints3d, side)


def hand_of(vertices: np.ndarray, joints: np.ndarray, side: str) -> np.ndarray:
    """(N, 3) the rows of body ``vertices`` (V, 3) that belong to one hand, by the COCO-23
    ``joints`` (23, 3) in the same frame."""
    return vertices[hand_mask(vertices, joints, side)]


def contact(a: PersonSpec, b: PersonSpec, side: str,
            b_surface: Surface | None = None) -> tuple[float, float]:
    """(gap, deepest): the smallest distance from ``a``'s ``side`` hand to ``b``'s surface and
    the deepest any vertex of either lies inside the other (metres). ``b_surface``: ``b``'s
    :class:`Surface` when the caller has it (one partner tried at several spots by one ``b``)."""
    sa, sb = Surface(a), b_surface if b_surface is not None else Surface(b)
    gap = float(sb.distance(hand_vertices(a, side)).min())
    deepest = max(float(sb.depth(sa.points).max(initial=0.0)),
                  float(sa.depth(sb.points).max(initial=0.0)))
    return gap, deepest


REACH_TOLERANCE = 1e-3  # relative: the fits stop at ~1 mm from a reachable target


class Posing:
    """One person's arms being bent in the world frame: its :class:`~datagen.people.person.Look`
    (whose hand pose the fingers take), a one-frame ``motion`` whose normalised local joints
    are ``joints`` (23, 3) (:class:`~datagen.people.person.LocalPerson`), standing at ``xy``
    (2,) facing ``yaw`` as :meth:`~datagen.people.person.LocalPerson.placed` puts it.
    :meth:`world` poses the bare body (~10-40 ms); :meth:`reach` bends one arm to a world point,
    :meth:`turn_palm` turns one wrist."""

    def __init__(self, body, look, motion: Motion, joints: np.ndarray, xy, yaw: float) -> None:
        from datagen.people import motions

        self.look = look
        self.motion = motion
        self.poser = motions.BodyPoser(body, look.phenotype.values)
        theta = yaw + np.pi / 2
        self.rot = np.array([[np.cos(theta), -np.sin(theta), 0.0],
                             [np.sin(theta), np.cos(theta), 0.0], [0.0, 0.0, 1.0]])
        self.shift = np.array([float(xy[0]), float(xy[1]), 0.0])
        # The poser's frame is the local one before normalisation (pelvis above the origin,
        # lowest point at z = 0): a constant offset while the legs keep their pose.
        self.offset = np.asarray(joints)[11] - self._local_pose(motion)[0][11]
        self.faces = self.poser.body.faces

    @classmethod
    def of_local(cls, body, local, xy, yaw: float) -> Posing:
        """A :class:`~datagen.people.person.LocalPerson` about to be placed at ``xy``, ``yaw``."""
        motion = local.motion
        if local.hand_pose != "motion":  # the look's fingers, not the clip's: they stay the look's
            motion = dataclasses.replace(motion, hands=None)
        return cls(body, local.look, motion, local.joints, xy, yaw)

    @classmethod
    def of_placed(cls, body, look, motion: Motion, spec: PersonSpec) -> Posing:
        """A placed person (``spec``) whose look and motion are given."""
        theta = spec.yaw + np.pi / 2
        rot = np.array([[np.cos(theta), -np.sin(theta), 0.0],
                        [np.sin(theta), np.cos(theta), 0.0], [0.0, 0.0, 1.0]])
        local = (np.asarray(spec.joints3d, float) - np.r_[spec.position, 0.0]) @ rot
        return cls(body, look, motion, local, spec.position, spec.yaw)

    def _with_fingers(self, motion: Motion) -> Motion:
        if motion.hands is not None or self.look.hands is None:
            return motion
        return Motion(motion.root_orient, motion.body, motion.trans, motion.fps,
                      self.look.hands.axis_angle[None], motion.source, motion.meta)

    def _local_pose(self, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
        return self.poser(self._with_fingers(motion))

    def world(self) -> tuple[np.ndarray, np.ndarray]:
        """(joints (23, 3), bare-body vertices (V, 3)) of the current motion, world frame."""
        joints, verts = self._local_pose(self.motion)
        return ((joints + self.offset) @ self.rot.T + self.shift,
                (verts + self.offset) @ self.rot.T + self.shift)

    def reach(self, side: str, target: np.ndarray, max_evals: int = 30) -> float:
        """Bend the ``side`` arm so the palm centre reaches world ``target`` (3,); returns the
        remaining distance (m)."""
        from datagen.people import motions

        local_target = self.rot.T @ (np.asarray(target, float) - self.shift)
        pose = motions.PoseWithJoints(  # the fit reads joints only: no mesh skinned
            self._local_pose, lambda m: self.poser.joints(self._with_fingers(m)))
        self.motion, miss = reach(self.motion, side, local_target, pose,
                                  self.offset, max_evals=max_evals, tolerance=REACH_TOLERANCE)
        return miss

    def turn_palm(self, side: str, normal: np.ndarray) -> float:
        """Turn the ``side`` wrist so the hand's plane is normal to world ``normal`` (3,);
        returns the remaining angle (degrees)."""
        # The look's fingers given to the plain poser (whose hand alone is skinned per step),
        # not added by a wrapper around it, then taken off again as they came.
        turned, angle = turn_palm(self._with_fingers(self.motion), side, self.rot.T @ normal,
                                  self.poser)
        self.motion = dataclasses.replace(turned, hands=self.motion.hands)
        return angle


def approach(mover: Posing, side: str, target: np.ndarray, out: np.ndarray,
             other: Surface, start: float = 0.06, stop: float = -0.03) -> bool:
    """Bend ``mover``'s ``side`` arm towards world ``target`` (3,) from the direction ``out``
    (3,) unit: the palm centre aimed ``start`` metres out along it, then 1 cm closer at a time
    (at most ``stop`` past the target) while no bare-body vertex of ``mover`` goes deeper than
    :data:`MAX_DEPTH_M` into ``other``, until some hand vertex is within :data:`CONTACT_M` of
    ``other``: True then, False when the arm cannot get there."""
    for step in np.arange(start, stop - 1e-9, -0.01):
        if mover.reach(side, target + step * out) > 0.04:
            return False
        joints, verts = mover.world()
        if other.depth(verts).max(initial=0.0) > MAX_DEPTH_M:
            return False
        if other.distance(hand_of(verts, joints, side)).min() <= CONTACT_M:
            return True
    return False


GRIP_POSE = "holding"  # the fingers of a hand that shakes another


def gripping(look):
    """``look`` (a :class:`~datagen.people.person.Look`) with its right hand's fingers in
    :data:`GRIP_POSE` (the left keeps its pose); a look with Anny's rest fingers (the simple
    look) stays as it is."""
    hands = look.hands
    if hands is None:
        return look
    axis_angle = hands.axis_angle.copy()
    for joint, rotvec in hd.hand_pose_rotations(GRIP_POSE, None, "right").items():
        axis_angle[sk.HAND_JOINTS.index(joint)] = rotvec
    return dataclasses.replace(look, hands=hd.HandPose(GRIP_POSE, hands.left, GRIP_POSE,
                                                       axis_angle))


HANDSHAKE_RAISE_M = 0.03  # the clasped hands above the mean height of the two elbows


def shake_hands(a: Posing, b: Posing) -> bool:
    """Both right hands meet, palm to palm, thumbs up, midway between the two right shoulders a
    little above elbow height: ``b``'s palm goes to the meeting point, its wrist turns the palm
    to face across the line between the two elbows, then ``a``'s hand turns the other way and
    comes in along that normal (:func:`approach`) until the hands touch. Both motions are
    updated; False when an arm cannot get there without going deeper than 1 cm into the other.
    """
    ja, _ = a.world()
    jb, _ = b.world()
    meet = (ja[6] + jb[6]) / 2
    meet[2] = (ja[ELBOW["right"], 2] + jb[ELBOW["right"], 2]) / 2 + HANDSHAKE_RAISE_M
    if b.reach("right", meet) > 0.03:
        return False
    jb, _ = b.world()
    across = (ja[ELBOW["right"]] - jb[ELBOW["right"]])[:2]
    # A right palm faces its owner's left, so b's palm faces b's left of the elbow line.
    normal = np.array([-across[1], across[0], 0.0]) / max(np.linalg.norm(across), 1e-6)
    if b.turn_palm("right", normal) > 25.0:
        return False
    jb, vb = b.world()
    a.reach("right", palm_centre(jb, "right") + 0.06 * normal)
    if a.turn_palm("right", normal) > 25.0:
        return False
    return approach(a, "right", palm_centre(jb, "right") + 0.025 * normal, normal,
                    Surface.of_mesh(vb, b.faces), start=0.04, stop=-0.02)


# A hanging arm, left-side degrees (the right mirrors y and z): the shoulder's (x, y, z) and the
# elbow's flexion, as the library's arms-down pose draws them.
HANG_SHOULDER_DEG = ((-5.0, 5.0), (-8.0, 4.0), (-82.0, -74.0))
HANG_ELBOW_DEG = (-25.0, -8.0)


def hang_arm(motion: Motion, side: str, rng: np.random.Generator) -> Motion:
    """``motion`` (one frame) with its ``side`` arm hanging by the hip: shoulder and elbow from
    :data:`HANG_SHOULDER_DEG` and :data:`HANG_ELBOW_DEG` (drawn from ``rng``), the wrist
    straight."""
    mirror = side_mirror(side)
    shoulder = np.array([rng.uniform(*r) for r in HANG_SHOULDER_DEG]) * mirror
    elbow = np.array([0.0, rng.uniform(*HANG_ELBOW_DEG), 0.0]) * mirror
    body = np.array(motion.body, dtype=float, copy=True)
    for joint, xyz in ((f"{side}_shoulder", shoulder), (f"{side}_elbow", elbow),
                       (f"{side}_wrist", np.zeros(3))):
        body[0, sk.BODY_JOINTS.index(joint) - 1] = Rotation.from_euler(
            "xyz", xyz, degrees=True).as_rotvec()
    return dataclasses.replace(motion, body=body)


SHOULDER_COLUMN_M = 0.05  # the shoulder top: surface within this of the joint, across
SHOULDER_TOP_MAX_M = 0.12  # ... at most this above the joint
EAR_CLEARANCE_M = 0.06  # ... and this far below the lower ear, so a head tilted towards that
# shoulder (an ear dropped into the column) is not taken for it
HEAD_CLEARANCE_M = 0.1  # ... and this far from the ear on that side
EAR_ABOVE_SHOULDER_M = 0.1  # a head tilted so far that an ear comes closer above its shoulder
# joint than this leaves no room for a hand on that shoulder


def shoulder_top(person: PersonSpec, side: str) -> np.ndarray | None:
    """(3,) the highest surface point (any mesh) of ``person``'s ``side`` shoulder: within
    :data:`SHOULDER_COLUMN_M` of the shoulder joint across, below the joint plus
    :data:`SHOULDER_TOP_MAX_M` and the lower ear minus :data:`EAR_CLEARANCE_M`, and
    :data:`HEAD_CLEARANCE_M` from that side's ear; None when no point qualifies or the head
    leans on that shoulder (its ear less than :data:`EAR_ABOVE_SHOULDER_M` above the joint)."""
    joints = np.asarray(person.joints3d, float)
    sh = joints[5 if side == "left" else 6]
    ear = joints[3 if side == "left" else 4]
    if ear[2] < sh[2] + EAR_ABOVE_SHOULDER_M:
        return None  # the head leans on that shoulder
    points = surface_points(person)
    near = points[(np.linalg.norm(points[:, :2] - sh[:2], axis=1) < SHOULDER_COLUMN_M)
                  & (points[:, 2] < min(sh[2] + SHOULDER_TOP_MAX_M,
                                        joints[3:5, 2].min() - EAR_CLEARANCE_M))
                  & (np.linalg.norm(points - ear, axis=1) > HEAD_CLEARANCE_M)]
    return near[np.argmax(near[:, 2])] if len(near) else None
