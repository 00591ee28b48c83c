"""A side hug: a partner stands beside someone already standing, half a step behind, both
facing about the same way, and puts the near arm round the other's shoulders -- the upper arm
behind the other's near shoulder, the forearm across the upper back at cloth distance, the palm
resting on the far shoulder, or where the arm falls short of it, flat on the far shoulder blade.
The partner stands with its legs straight under its hips (:func:`_close_stance`: a drawn
stance's wide or stepping leg puts a foot by the other's), beside the other's nearer foot.

The arm is fitted once by bounded least squares over the shoulder (x, y, z) and the elbow flexion
(within :data:`~datagen.people.poses.JOINT_LIMITS`), like
:func:`~datagen.people.interactions.reach` (the arm's rigid-chain Jacobian: one pose per step),
with two more terms: the elbow pulled towards a point behind the other's upper back, and every
sample of the arm's axis kept :data:`UPPER_ARM_CLEAR_M` / :data:`FOREARM_CLEAR_M` outside the
other's surface (clothes and hair included). The palm, turned flat, then comes in 1 cm at a
time (``reach`` alone, the elbow staying) until it touches. The bare
body is checked first (a bare body that goes deeper than 1 cm into the other cannot do better
dressed); only a bare hug that holds is dressed, and the dressed pair is checked mesh-level both
ways: a touch under 1 cm, nothing of either deeper than 1 cm inside the other.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from datagen.humans import BodyModel
from datagen.people import interactions as ia
from datagen.people import motions
from datagen.people import skeleton as sk
from datagen.people.collide import Obstacle, PlacedPerson, as_placed, collision
from datagen.people.person import Look, dress_body, pose_body
from datagen.people.poses import side_mirror
from datagen.people.retarget import Motion, smpl_world_rotations
from datagen.people.standing import partner_pose
from datagen.seeds import Seeds
from datagen.spec import PersonSpec, RoomSpec

SHOULDER = {"left": 5, "right": 6}  # COCO

HUG_GAP_M = np.arange(0.30, 0.62, 0.03)  # pelvis to pelvis across: the first that clears
GAPS_FITTED = 2  # ... and the next one: the arm is fitted at most at these many
BEHIND_M = (0.12, 0.22)  # the partner stands this far behind the other
TURN_IN_RAD = 0.25  # ... turned up to this far towards the other
HUG_POSES = 3  # partner poses a hug tries at most (of the pair's budget): misses repeat
HUG_DRESSINGS = 2  # ... and bare hugs that hold dressed at most (a dressing is ~1-2 CPU-s)
UPPER_ARM_CLEAR_M = 0.065  # the upper arm's axis at least this outside the other's surface
FOREARM_CLEAR_M = 0.055  # ... the forearm's (the bare arm's radius plus a sleeve)
ELBOW_BEHIND_M = (0.07, 0.1)  # the elbow aimed this far behind the other's back, then farther
ELBOW_DROP_M = 0.1  # ... and this far below the other's shoulder line
GARMENT_M = 0.025  # the bare partner's body away from its hugging arm clears the other by this
SHOE_M = 0.04  # ... and its bare feet (below FEET_Z_M) by this: both pairs of shoes go between
FEET_Z_M = 0.15  # (m above the floor)
SHOULDER_OUT_M = 0.05  # the palm rests this far out from the shoulder joint, clear of the neck
PALM_ABOVE_M = 0.025  # the palm centre above the shoulder top it rests on
PALM_OFF_BACK_M = 0.025  # ... or off the far shoulder blade it rests on, where the arm falls short
BLADE_ACROSS_M = 0.12  # that shoulder blade: this far across from the spine, to the far side
BLADE_DROP_M = 0.1  # ... and this far below the shoulder line
ARM_SAMPLES = 6  # points per arm segment in the clearance term
# The keypoints are regressed from the skin, so the arm's length from shoulder to palm centre
# varies with the pose (measured: up to 3.3 cm between the fit's start and its end, the
# shoulder keypoint moving up to 9 mm); a target is out of reach only past this slack.
OUT_OF_REACH_SLACK_M = 0.06
# Who may be hugged from the side, and by whom: a partner whose shoulders are at most this
# much lower than the other's (a shorter partner's arm cannot go round higher shoulders), and
# at most this much higher (a tall partner's arm would come down onto a short one's shoulders).
SHOULDER_BELOW_MAX_M = 0.2
SHOULDER_ABOVE_MAX_M = 0.35
UPRIGHT = 0.78  # a person hugged stands upright: shoulders at least this share of the stature
LEAN_MAX_M = 0.15  # ... over the pelvis within this across


@dataclasses.dataclass
class _Frame:
    """A partner's local pose frame placed in the world: local joints plus ``offset`` (3,),
    rotated by ``rot`` (3, 3), moved by ``shift`` (3,)."""

    poser: motions.BodyPoser
    offset: np.ndarray
    rot: np.ndarray
    shift: np.ndarray

    def world(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) local pose ``points`` (N, 3) in the world."""
        return (points + self.offset) @ self.rot.T + self.shift


FAR_M = 0.2  # a signed distance is measured up to this (farther reads as this, outside)


class _SignedSurface:
    """Signed distance to a person: positive outside, the distance to the nearest vertex of any
    mesh (clothes and hair included); negative inside the body, whose closed skin gives the
    side (the nearest body vertex and its normal: hair cards and cloth layers face any way)."""

    def __init__(self, person: PersonSpec) -> None:
        self.s = ia.Surface(person)
        self.skin = ia.Surface.of_mesh(person.meshes[0].vertices, person.meshes[0].faces)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(N,) signed distance of each point (N, 3)."""
        points = np.asarray(points, float)
        out = np.minimum(self.s.tree.query(points, distance_upper_bound=FAR_M)[0], FAR_M)
        inside, depth = self._inside(points)
        out[inside] = -depth
        return out

    def closer_than(self, points: np.ndarray, limit: np.ndarray) -> bool:
        """Whether any of ``points`` (N, 3) has a signed distance below its ``limit`` (N,)
        (each at most :data:`FAR_M`), as :meth:`__call__` measures it: the surface searched
        only out to the largest limit, which costs a fraction of the full search."""
        points = np.asarray(points, float)
        reach = float(np.max(limit, initial=0.0))
        dist = self.s.tree.query(points, distance_upper_bound=np.nextafter(reach, np.inf))[0]
        if (dist < limit).any():
            return True
        return bool(self._inside(points)[0].any())  # inside reads negative: below any limit

    def _inside(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which ``points`` (N, 3) lie inside the skin within :data:`FAR_M` of it (indices (K,))
        and their distance to its nearest vertex (K,)."""
        dist, idx = self.skin.tree.query(points, distance_upper_bound=FAR_M)
        near = np.isfinite(dist)
        i = idx[near]
        side = np.einsum("ij,ij->i", points[near] - self.skin.points[i], self.skin.normals[i])
        return np.flatnonzero(near)[side < 0.0], dist[near][side < 0.0]


def _yaw_rot(yaw: float) -> np.ndarray:
    theta = yaw + np.pi / 2
    return np.array([[np.cos(theta), -np.sin(theta), 0.0], [np.sin(theta), np.cos(theta), 0.0],
                     [0.0, 0.0, 1.0]])


def _arm_axes(collar: np.ndarray, shoulder_deg: np.ndarray, elbow_z_deg: float) -> np.ndarray:
    """(4, 3) the axes (the posed joints' frame) that the shoulder's x, y, z and the elbow's
    flexion turn the arm about, as :func:`~datagen.people.interactions._arm_jacobian` takes
    them: the collar's (3, 3) SMPL world rotation, the shoulder's Euler angles (3,) (deg)."""
    a, b, c = np.radians(shoulder_deg)
    rx, ry, rz = (Rotation.from_euler(k, v).as_matrix() for k, v in (("x", a), ("y", b), ("z", c)))
    ex, ey, ez = np.eye(3)
    elbow_axis = collar @ rz @ ry @ rx @ Rotation.from_euler(
        "z", np.radians(elbow_z_deg)).as_matrix() @ ey
    return np.stack([collar @ (rz @ ry @ ex), collar @ (rz @ ey), collar @ ez, elbow_axis])


def _point_jacobian(axes: np.ndarray, points: np.ndarray, shoulder: np.ndarray,
                    elbow: np.ndarray, beyond_elbow: np.ndarray) -> np.ndarray:
    """(N, 3, 4) d(point)/d(shoulder x, y, z, elbow flexion), per degree, of ``points``
    (N, 3) carried rigidly by the arm (those ``beyond_elbow`` (N,) by the forearm too): each
    angle turns them about its axis (``axes`` (4, 3)) through its joint."""
    cols = [np.cross(axes[k], points - shoulder) for k in range(3)]
    cols.append(np.cross(axes[3], points - elbow) * beyond_elbow[:, None])
    return np.radians(np.stack(cols, axis=2))


def fit_arm(motion: Motion, side: str, frame: _Frame, palm: np.ndarray, elbow: np.ndarray,
            outside: _SignedSurface, elbow_weight: float = 0.4,
            max_evals: int = 40) -> tuple[Motion, float, float]:
    """``motion`` (one frame) with its ``side`` arm bent so the palm centre reaches world
    ``palm`` (3,), the elbow goes towards world ``elbow`` (3,) (weighted ``elbow_weight``), and
    the arm's axis keeps :data:`UPPER_ARM_CLEAR_M` / :data:`FOREARM_CLEAR_M` outside the
    surface ``outside``. Returns the motion, the palm's miss (m) and the deepest the axis comes
    within its clearance (m, 0 when clear). The Jacobian is the arm's rigid chain's (one pose
    per step), the clearance's through the nearest surface point's direction."""
    shoulder = sk.BODY_JOINTS.index(f"{side}_shoulder") - 1
    elbow_j = sk.BODY_JOINTS.index(f"{side}_elbow") - 1
    s_lo, s_hi = ia.joint_limits(f"{side}_shoulder")
    e_lo, e_hi = ia.joint_limits(f"{side}_elbow")
    start_s = Rotation.from_rotvec(motion.body[0, shoulder]).as_euler("xyz", degrees=True)
    start_e = Rotation.from_rotvec(motion.body[0, elbow_j]).as_euler("xyz", degrees=True)
    lo, hi = np.r_[s_lo, e_lo[1]], np.r_[s_hi, e_hi[1]]
    x0 = np.clip(np.r_[start_s, start_e[1]], lo + 1e-6, hi - 1e-6)
    collar = smpl_world_rotations(motion)[0, sk.ALL_PARENTS[shoulder + 1]]
    t = np.linspace(0.0, 1.0, ARM_SAMPLES)[:, None]
    clear = np.r_[np.full(ARM_SAMPLES - 2, UPPER_ARM_CLEAR_M), np.full(ARM_SAMPLES, FOREARM_CLEAR_M)]
    beyond = np.r_[np.zeros(ARM_SAMPLES - 2), np.ones(ARM_SAMPLES)]
    surface = outside.s

    def with_angles(x: np.ndarray) -> Motion:
        body = motion.body.copy()
        body[0, [shoulder, elbow_j]] = Rotation.from_euler(
            "xyz", [x[:3], [start_e[0], x[3], start_e[2]]], degrees=True).as_rotvec()
        return dataclasses.replace(motion, body=body, meta={**motion.meta, "reach": side})

    posed: dict[bytes, tuple] = {}

    def terms(x: np.ndarray) -> tuple:
        key = x.tobytes()
        if key not in posed:
            posed.clear()
            j = frame.world(frame.poser.joints(with_angles(x)))
            s, e, w = j[SHOULDER[side]], j[ia.ELBOW[side]], j[ia.WRIST[side]]
            axis = np.r_[(s + t * (e - s))[2:], e + t * (w - e)]  # the upper arm from a third on
            short = np.maximum(clear - outside(axis), 0.0)
            posed[key] = (j, axis, short)
        return posed[key]

    def residual(x: np.ndarray) -> np.ndarray:
        j, _, short = terms(x)
        return np.r_[ia.palm_centre(j, side) - palm, elbow_weight * (j[ia.ELBOW[side]] - elbow),
                     3.0 * short, 1e-4 * (x - x0)]

    def jacobian(x: np.ndarray) -> np.ndarray:
        j, axis, short = terms(x)
        axes = _arm_axes(collar, x[:3], start_e[2]) @ frame.rot.T  # into the world
        s, e = j[SHOULDER[side]], j[ia.ELBOW[side]]
        points = np.r_[ia.palm_centre(j, side)[None], e[None], axis]
        jac = _point_jacobian(axes, points, s, e, np.r_[1.0, 0.0, beyond])
        rows = [jac[0], elbow_weight * jac[1]]
        near = np.zeros((len(axis), 4))
        hit = short > 0.0
        if hit.any():
            _, idx = surface.tree.query(axis[hit])
            away = axis[hit] - surface.points[idx]
            away /= np.maximum(np.linalg.norm(away, axis=1, keepdims=True), 1e-9)
            near[hit] = -3.0 * np.einsum("ni,nij->nj", away, jac[2:][hit])
        return np.concatenate([*rows, near, 1e-4 * np.eye(4)])

    fit = least_squares(residual, x0, jac=jacobian, bounds=(lo, hi), max_nfev=max_evals,
                        x_scale=30.0, ftol=1e-4, xtol=1e-4)
    j, _, short = terms(fit.x)
    return (with_angles(fit.x), float(np.linalg.norm(ia.palm_centre(j, side) - palm)),
            float(short.max(initial=0.0)))


def behind_back(person: PersonSpec, toward: np.ndarray, drop: float) -> np.ndarray:
    """(3,) the back surface point of ``person`` between its shoulder blades, ``drop`` below the
    shoulder line and moved 6 cm along ``toward`` (2,) unit (the hugging partner's side): the
    backmost surface point (every mesh) within 4 cm of that vertical line's height and across."""
    joints = np.asarray(person.joints3d, float)
    facing = np.array([np.cos(person.yaw), np.sin(person.yaw), 0.0])
    mid = joints[5:7].mean(axis=0) + 0.06 * np.r_[toward, 0.0]
    mid[2] -= drop
    pts = ia.surface_points(person)
    rel = pts - mid
    across = np.r_[-facing[1], facing[0], 0.0]
    near = pts[(np.abs(rel[:, 2]) < 0.04) & (np.abs(rel @ across) < 0.04)]
    if not len(near):
        return mid - 0.12 * facing
    return near[np.argmin(near @ facing)]


def side_hug(rng: np.random.Generator, poses: Seeds, body: BodyModel, look: Look,
             room: RoomSpec, obstacles: list[Obstacle], anchor: PlacedPerson,
             others: list[PlacedPerson], pid: int, cfg, clearance: float,
             budget) -> PlacedPerson | None:
    """The partner (``look``) beside ``anchor`` (who stands, facing about the same way) with
    its near arm round ``anchor``'s shoulders, the palm on the far shoulder top or blade (see the module
    doc); its record carries the contact (its hand on ``anchor``'s shoulder or back, kind
    ``side_hug``), ``anchor``'s is added. Poses are tried while ``budget`` (a
    :class:`~datagen.people.pairs._Budget`) lasts; None when none holds."""
    b = anchor.spec
    if not can_hug(b):
        return None
    joints_b = np.asarray(b.joints3d, float)
    shoulders_b = float(joints_b[5:7, 2].mean())
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw)])
    left_of_b = np.array([-facing_b[1], facing_b[0]])
    outside = _SignedSurface(b)
    grid = room.free_floor
    sides = [1.0, -1.0] if rng.random() < 0.5 else [-1.0, 1.0]
    # The side of b's nearer foot first: the partner's feet stand beside it.
    spread = {sign: abs((joints_b[15 if sign > 0 else 16, :2] - np.asarray(b.position)) @ left_of_b)
              for sign in sides}
    sides.sort(key=spread.get)
    attempt = dressings = 0
    while attempt < HUG_POSES and budget.take():
        side_sign = sides[attempt % 2]
        far = "right" if side_sign > 0 else "left"  # the partner on b's left holds b's right
        side_a = "right" if side_sign > 0 else "left"  # ... with its right arm
        top = far_shoulder_top(b, far)
        pose_rng = poses.rng("pair", attempt)
        attempt += 1
        if top is None:
            continue
        poser = motions.BodyPoser(body, look.phenotype.values)
        bare = _close_body(body, look, cfg, pose_rng, side_a, rng)
        behind = float(rng.uniform(*BEHIND_M))
        turn = -side_sign * float(rng.uniform(0.0, TURN_IN_RAD))
        yaw = float(b.yaw + turn)
        offset = bare.local.joints[11] - poser(bare.motion)[0][11]
        rise = float(bare.local.joints[5:7, 2].mean()) - shoulders_b
        if not -SHOULDER_BELOW_MAX_M <= rise <= SHOULDER_ABOVE_MAX_M:
            return None  # the statures do not suit: another pose would not change that
        found = None
        fits = 0
        lift = sole_lift(look)  # the bare body stands where the dressed one's soles put it
        for gap in HUG_GAP_M:
            if fits == GAPS_FITTED:
                break
            xy = np.asarray(b.position) + side_sign * gap * left_of_b - behind * facing_b
            frame = _Frame(poser, offset, _yaw_rot(yaw), np.array([xy[0], xy[1], lift]))
            cand = as_placed(bare.local.placed(pid, (float(xy[0]), float(xy[1])), yaw, z=lift))
            if not grid.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
                break
            # A wall, furniture or someone else there: farther out is no better.
            if collision(cand.points[::4], room, obstacles, others, clearance) is not None:
                break
            # Apart from the arm that will hug, the bare body clears the other by a garment,
            # and neither is inside the other (as the contact test measures it).
            arm = _near_segments(cand.points, cand.spec.joints3d, side_a, 0.1)
            if not _apart(cand, arm, b, outside):
                continue
            fits += 1
            found = _hug_arm(bare.motion, side_a, frame, top, b, side_sign * left_of_b,
                             outside)
            if found is not None:
                found = (*found, xy)
                break
        if found is None:
            continue
        motion, part, xy = found
        if bare.local.hand_pose != "motion":  # the look's fingers (recorded by name)
            motion = dataclasses.replace(motion, hands=None)
        person, dressed = _placed_hug(body, look, motion, pid, xy, yaw, b, side_a, room,
                                      obstacles, others, clearance)
        dressings += dressed
        if person is None:
            if dressings >= HUG_DRESSINGS:
                return None
            continue
        person.spec.activity = "standing"
        person.spec.contacts = [{"with": b.id, "part": f"{side_a}_hand", "kind": "side_hug"}]
        b.contacts = [*b.contacts, {"with": pid, "part": part, "kind": "side_hug"}]
        return person
    return None


def can_hug(person: PersonSpec) -> bool:
    """Whether ``person`` can be hugged from the side: standing or walking, on no seat,
    touching nothing yet, upright (shoulders at least :data:`UPRIGHT` of the stature high,
    within :data:`LEAN_MAX_M` across of the pelvis)."""
    if person.activity not in ("standing", "walking") or person.seat or person.contacts:
        return False
    joints = np.asarray(person.joints3d, float)
    lean = np.linalg.norm(joints[5:7, :2].mean(axis=0) - joints[11:13, :2].mean(axis=0))
    return bool(joints[5:7, 2].mean() >= UPRIGHT * float(person.body["stature_m"])
                and lean <= LEAN_MAX_M)


def sole_lift(look: Look) -> float:
    """How much higher a standing person stands dressed than bare (m): its shoes' thicker
    sole (toe or heel), 0 without soles."""
    return max((max(g.sole) for g in look.garments if g.sole is not None), default=0.0)


def far_shoulder_top(person: PersonSpec, side: str) -> np.ndarray | None:
    """(3,) where a palm rests on ``person``'s ``side`` shoulder from behind: the highest
    surface point (every mesh) within 4 cm across of the shoulder joint moved
    :data:`SHOULDER_OUT_M` outwards, at most 12 cm above the joint; None when none is there or
    the head leans on that shoulder (:func:`~datagen.people.interactions.shoulder_top` finds none)."""

    if ia.shoulder_top(person, side) is None:
        return None
    joints = np.asarray(person.joints3d, float)
    sh = joints[SHOULDER[side]]
    out = sh - joints[SHOULDER["right" if side == "left" else "left"]]
    out[2] = 0.0
    column = sh + SHOULDER_OUT_M * out / max(np.linalg.norm(out), 1e-6)
    points = ia.surface_points(person)
    near = points[(np.linalg.norm(points[:, :2] - column[:2], axis=1) < 0.04)
                  & (points[:, 2] < sh[2] + 0.12)]
    return near[np.argmax(near[:, 2])] if len(near) else None


def _close_body(body: BodyModel, look: Look, cfg, pose_rng: np.random.Generator, side: str,
                rng: np.random.Generator):
    """The bare body in a partner's standing pose from ``pose_rng`` (about upright,
    :func:`~datagen.people.standing.partner_pose`), its ``side`` arm let hang and its legs
    straight under the hips (:func:`_close_stance`)."""
    motion = ia.hang_arm(partner_pose(pose_rng, body, look, cfg), side, rng)
    return pose_body(body, look, _close_stance(motion, rng), loose_ok=True)


LEG_JOINTS = ("left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
              "left_foot", "right_foot")
STANCE_JITTER_DEG = 3.0


def _close_stance(motion: Motion, rng: np.random.Generator) -> Motion:
    """``motion`` with both legs straight under the hips, feet hip-width apart (each leg joint
    within :data:`STANCE_JITTER_DEG` of rest): someone in a side hug stands close, and a
    drawn stance's wide or stepping leg puts a foot by the other's."""
    body = np.array(motion.body, dtype=float, copy=True)
    for joint in LEG_JOINTS:
        body[0, sk.BODY_JOINTS.index(joint) - 1] = Rotation.from_euler(
            "xyz", rng.uniform(-STANCE_JITTER_DEG, STANCE_JITTER_DEG, 3), degrees=True).as_rotvec()
    return dataclasses.replace(motion, body=body)


def _apart(cand: PlacedPerson, arm: np.ndarray, b: PersonSpec, outside: _SignedSurface) -> bool:
    """Whether the bare partner ``cand`` but its ``arm`` points (a mask) keeps
    :data:`GARMENT_M` from ``b`` (its feet :data:`SHOE_M`) and nothing of either is deeper than half of
    :data:`~datagen.people.interactions.MAX_DEPTH_M` inside the other."""
    rest = cand.points[~arm][::3]
    if outside.closer_than(rest, np.where(rest[:, 2] < FEET_Z_M, SHOE_M, GARMENT_M)):
        return False
    if outside.s.depth(rest).max(initial=0.0) > ia.MAX_DEPTH_M / 2:
        return False
    mine = ia.Surface.of_mesh(cand.spec.meshes[0].vertices, cand.spec.meshes[0].faces)
    return mine.depth(outside.s.points).max(initial=0.0) <= ia.MAX_DEPTH_M / 2


def _near_segments(points: np.ndarray, joints: np.ndarray, side: str, radius: float) -> np.ndarray:
    """(N,) which ``points`` (N, 3) lie within ``radius`` of the ``side`` arm's bones (shoulder
    to elbow to palm centre) or beyond the wrist."""
    s, e = joints[SHOULDER[side]], joints[ia.ELBOW[side]]
    out = ia.hand_mask(points, joints, side)
    for a, c in ((s, e), (e, ia.palm_centre(joints, side))):
        d = c - a
        u = np.clip((points - a) @ d / max(d @ d, 1e-9), 0.0, 1.0)
        out |= np.linalg.norm(points - (a + u[:, None] * d), axis=1) < radius
    return out


def _hug_arm(motion: Motion, side: str, frame: _Frame, top: np.ndarray, b: PersonSpec,
             toward_a: np.ndarray, outside: _SignedSurface) -> tuple[Motion, str] | None:
    """The ``side`` arm of ``motion`` round ``b``'s shoulders, its palm down on ``b``'s far
    shoulder ``top`` (3,) or else flat on the far shoulder blade, the bare hand touching
    (< 1 cm) and the bare body nowhere deeper than 1 cm in ``b``: the motion and where the
    hand rests ("shoulder" or "back"); None when the fit cannot get there. The arm is fitted once with the
    palm 5 cm above its place (:func:`fit_arm`), the palm turned flat, then only the palm
    is brought down 1 cm at a time (:func:`~datagen.people.interactions.reach`, the elbow
    staying where the fit put it) while the arm keeps its clearance."""
    up = np.array([0.0, 0.0, 1.0])
    # Start from the arm raised sideways and swung back, elbow bent: the fit from a hanging
    # arm would swing it up through the other's near shoulder.
    start = _raised(motion, side)
    surface = outside.s
    facing_b = np.array([np.cos(b.yaw), np.sin(b.yaw), 0.0])
    back = behind_back(b, toward_a, ELBOW_DROP_M)
    pose = motions.PoseWithJoints(frame.poser, frame.poser.joints)
    t = np.linspace(0.0, 1.0, ARM_SAMPLES)[:, None]
    clear = np.r_[np.full(ARM_SAMPLES - 2, UPPER_ARM_CLEAR_M), np.full(ARM_SAMPLES, FOREARM_CLEAR_M)]
    # The palm on the far shoulder's top, from above; where the arm falls short of it, flat
    # on the far shoulder blade, from behind.
    blade = behind_back(b, -toward_a * BLADE_ACROSS_M / 0.06, BLADE_DROP_M)
    # The arm's reach from the shoulder (upper arm plus forearm to the palm centre): a palm
    # target farther than it by more than the fit's allowed miss and OUT_OF_REACH_SLACK_M
    # is missed whatever the fit does, so it is not fitted.
    j0 = frame.world(frame.poser.joints(start))
    shoulder, elbow0 = j0[SHOULDER[side]], j0[ia.ELBOW[side]]
    arm_reach = float(np.linalg.norm(elbow0 - shoulder)
                      + np.linalg.norm(ia.palm_centre(j0, side) - elbow0))
    for part, target, approach, palm_off in (("shoulder", top, up, PALM_ABOVE_M),
                                             ("back", blade, -facing_b, PALM_OFF_BACK_M)):
        for behind in ELBOW_BEHIND_M:
            elbow = back - behind * facing_b
            palm = target + (palm_off + 0.05) * approach
            if np.linalg.norm(palm - shoulder) > arm_reach + 0.04 + OUT_OF_REACH_SLACK_M:
                continue
            current, miss, short = fit_arm(start, side, frame, palm, elbow, outside)
            if miss > 0.02:  # the elbow's pull holds the palm off: let the palm lead
                current, miss, short = fit_arm(current, side, frame, palm, elbow, outside,
                                               elbow_weight=0.1)
            if miss > 0.04 or short > 0.02:
                continue
            current, _ = ia.turn_palm(current, side, frame.rot.T @ -approach, frame.poser)
            for out in np.arange(0.04, -0.021, -0.01):
                target_local = frame.rot.T @ (target + (palm_off + out) * approach - frame.shift)
                current, miss = ia.reach(current, side, target_local, pose, frame.offset,
                                         max_evals=20, tolerance=ia.REACH_TOLERANCE)
                joints, verts = frame.poser(current)
                wj, wv = frame.world(joints), frame.world(verts)
                s, e, w = wj[SHOULDER[side]], wj[ia.ELBOW[side]], wj[ia.WRIST[side]]
                axis = np.r_[(s + t * (e - s))[2:], e + t * (w - e)]
                if miss > 0.04 or (clear - outside(axis)).max() > 0.02:
                    break
                if surface.depth(wv).max(initial=0.0) > ia.MAX_DEPTH_M:
                    break
                if surface.distance(ia.hand_of(wv, wj, side)).min() <= ia.CONTACT_M:
                    return current, part
    return None


def _raised(motion: Motion, side: str) -> Motion:
    """``motion`` with its ``side`` arm raised to the side, a little above level, swung back,
    the elbow half bent: where the fit of :func:`_hug_arm` starts."""
    mirror = side_mirror(side)
    body = np.array(motion.body, dtype=float, copy=True)
    for joint, xyz in ((f"{side}_shoulder", np.array([0.0, 30.0, -10.0])),
                       (f"{side}_elbow", np.array([0.0, -80.0, 0.0]))):
        body[0, sk.BODY_JOINTS.index(joint) - 1] = Rotation.from_euler(
            "xyz", xyz * mirror, degrees=True).as_rotvec()
    return dataclasses.replace(motion, body=body)


DRESSED_OUT_M = (0.0, 0.005, 0.01, 0.015)  # a dressed partner too deep steps this far out


def _placed_hug(body: BodyModel, look: Look, motion: Motion, pid: int, xy: np.ndarray,
                yaw: float, b: PersonSpec, side: str, room: RoomSpec,
                obstacles: list[Obstacle], others: list[PlacedPerson],
                clearance: float) -> tuple[PlacedPerson | None, bool]:
    """The partner in ``motion`` at ``xy``, ``yaw``: bare first, then dressed (where its
    clothes go deeper than 1 cm, up to :data:`DRESSED_OUT_M` farther from ``b``), kept where
    its ``side`` hand touches ``b`` (< 1 cm), nothing of either is deeper than 1 cm in the
    other, its low vertices stand on free floor and it is clear of the room, its furniture and
    ``others`` (None otherwise), and whether it was dressed."""
    bare = pose_body(body, look, motion, loose_ok=True)
    away = np.asarray(xy, float) - np.asarray(b.position, float)
    away /= max(float(np.linalg.norm(away)), 1e-9)
    b_surface = ia.Surface(b)
    for local in (bare.local, None):
        dressed = local is None
        z = 0.0 if dressed else sole_lift(look)
        steps = DRESSED_OUT_M if dressed else (0.0,)
        local = dress_body(body, bare) if dressed else local
        for out in steps:
            at = np.asarray(xy, float) + out * away
            cand = as_placed(local.placed(pid, (float(at[0]), float(at[1])), yaw, z=z))
            gap, deepest = ia.contact(cand.spec, b, side, b_surface)
            if gap <= ia.CONTACT_M and deepest <= ia.MAX_DEPTH_M:
                break
            if gap > ia.CONTACT_M:
                return None, dressed  # farther out the hand is farther off
        else:
            return None, dressed
        if not room.free_floor.free_at(cand.points[cand.points[:, 2] < 0.12][::5, :2]).all():
            return None, dressed
        if collision(cand.points, room, obstacles, others, clearance) is not None:
            return None, dressed
    return cand, True
