"""SMPL-family joint rotations -> world rotations of Anny's 104 bones (no SMPL model file).

A :class:`Motion` is the SMPL-H / SMPL-X pose layout: a root orientation in a Z-up world (the
AMASS convention), 21 local body joint rotations and optionally 30 hand joint rotations, all
axis-angle in the SMPL canonical frame. :func:`anny_world_rotations` composes them down the SMPL
tree (:mod:`datagen.people.skeleton`) and hands each Anny bone the world rotation of the SMPL joint
it maps to, corrected for the different rest poses:

    G_anny(bone) = R_world(smpl joint) @ SMPL_TO_ANNY^T @ C(bone)

where ``C`` rotates the bone's Anny rest direction (A-pose) onto its SMPL T-pose direction. Bones
without an SMPL counterpart follow their parent. Anny is then posed with the "world-orient"
parameterization (bone world orientation = G @ rest orientation, heads following parents).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.spatial.transform import Rotation

from datagen.people import skeleton as sk
from datagen.people.pose_kernels import chain_rotations, mapped_rotations
from datagen.people.rotations import rotvec_matrix

MAX_ANGLE_RAD = 100.0
"""The largest joint rotation accepted (radians): a fitted SMPL joint turns by a few pi at most;
a larger finite value is corrupt data, and left alone its angle overflows into non-finite
rotation matrices."""


def largest_angle(axis_angle: np.ndarray) -> float:
    """The largest rotation angle (radians) among axis-angle vectors (..., 3); inf when a value
    is not finite. Past :data:`MAX_ANGLE_RAD` the largest component is returned (a lower bound:
    enough to refuse, and its norm could overflow)."""
    flat = np.asarray(axis_angle, dtype=np.float64).reshape(-1, 3)
    if flat.size == 0:
        return 0.0
    worst = float(np.abs(flat).max())
    if not np.isfinite(worst):
        return float("inf")
    if worst > MAX_ANGLE_RAD:
        return worst
    return float(np.linalg.norm(flat, axis=1).max())


@dataclasses.dataclass
class Motion:
    """T frames of an SMPL-family pose. Shapes: root_orient (T, 3), body (T, 21, 3) joints 1..21,
    hands (T, 30, 3) or None, trans (T, 3) metres (world, Z up)."""

    root_orient: np.ndarray
    body: np.ndarray
    trans: np.ndarray
    fps: float
    hands: np.ndarray | None = None
    source: str = ""
    meta: dict = dataclasses.field(default_factory=dict)

    @property
    def frames(self) -> int:
        return len(self.root_orient)

    def frame(self, t: int) -> Motion:
        sl = slice(t, t + 1)
        return Motion(self.root_orient[sl], self.body[sl], self.trans[sl], self.fps,
                      None if self.hands is None else self.hands[sl], self.source,
                      {**self.meta, "frame": int(t)})

    def smpl_axis_angle(self) -> np.ndarray:
        """(T, 22 or 52, 3): root, body and (if present) hand rotations, SMPL-H order."""
        parts = [self.root_orient[:, None], self.body]
        if self.hands is not None:
            parts.append(self.hands)
        return np.concatenate(parts, axis=1)


def upright_root(yaw: float = 0.0) -> np.ndarray:
    """Axis-angle (3,) of an SMPL root standing upright in a Z-up world, facing Anny's forward
    (-Y) turned by ``yaw`` radians about +Z."""
    r = Rotation.from_rotvec([0.0, 0.0, yaw]) * Rotation.from_matrix(sk.SMPL_TO_ANNY)
    return r.as_rotvec()


def _rotmats(axis_angle: np.ndarray) -> np.ndarray:
    shape = axis_angle.shape[:-1]
    return rotvec_matrix(axis_angle.reshape(-1, 3)).reshape(*shape, 3, 3)


def check_motion(motion: Motion) -> None:
    """ValueError naming the motion and the part when a rotation is not finite or larger than
    :data:`MAX_ANGLE_RAD`, or the translation is not finite."""
    parts = {"root_orient": motion.root_orient, "body": motion.body, "hands": motion.hands}
    # Posing checks every motion it is given (hundreds of times per person): no component
    # past MAX_ANGLE_RAD / sqrt(3) bounds every vector's norm below MAX_ANGLE_RAD, and only
    # a motion that fails that bound pays for the norms and the part-by-part message.
    bound = MAX_ANGLE_RAD / np.sqrt(3.0)
    if (all(float(np.abs(v).max(initial=0.0)) <= bound for v in parts.values() if v is not None)
            and np.isfinite(motion.trans).all()):  # a NaN compares False: the full check
        return
    name = motion.source or "motion"
    for part, values in parts.items():
        if values is None:
            continue
        angle = largest_angle(values)
        if not angle <= MAX_ANGLE_RAD:
            raise ValueError(f"{name}: {part} has a joint angle of {angle:.3g} rad (at most "
                             f"{MAX_ANGLE_RAD:g}): not a plausible pose")
    if not np.isfinite(motion.trans).all():
        raise ValueError(f"{name}: trans has non-finite values")


def smpl_world_rotations(motion: Motion) -> np.ndarray:
    """(T, 52, 3, 3) world rotation of every SMPL-H joint (hands identity when absent); a
    motion :func:`check_motion` refuses raises its ValueError."""
    check_motion(motion)
    n_frames = motion.frames
    local = np.empty((n_frames, len(sk.ALL_JOINTS), 3, 3))
    # One conversion of every given rotation (each row's matrix as alone: the same numbers).
    given = motion.smpl_axis_angle()
    if given.shape[1:] not in ((sk.NUM_BODY, 3), (len(sk.ALL_JOINTS), 3)):
        raise ValueError(f"{motion.source or 'motion'}: {given.shape[1]} rotations per frame "
                         f"(root, body and hands: {sk.NUM_BODY} or {len(sk.ALL_JOINTS)})")
    local[:, :given.shape[1]] = _rotmats(given)
    local[:, given.shape[1]:] = np.eye(3)
    # One compiled pass down the tree, each 3x3 product as numpy's matmul rounds it.
    return chain_rotations(local, _SMPL_PARENTS)


def _parents_before_children(parents: tuple[int, ...]) -> np.ndarray:
    """(J,) ``parents`` (each joint's parent, -1: the root) as an index array, checked to have
    one root, joint 0, and every parent before its children (the chain is composed in order)."""
    for j, parent in enumerate(parents):
        if parent < 0 and j != 0:
            raise RuntimeError(f"SMPL joint {j}: a second root")
        if parent >= j:
            raise RuntimeError(f"SMPL joint {j}: parent {parent} not before it")
    return np.asarray(parents, dtype=np.int64)


_SMPL_PARENTS = _parents_before_children(tuple(sk.ALL_PARENTS))


# The head whose direction from a mapped bone's head is the SMPL bone's direction.
SEGMENT_END = {"clavicle": "upperarm01", "upperarm01": "lowerarm01", "lowerarm01": "wrist",
               "wrist": "finger3-1", "upperleg01": "lowerleg01", "lowerleg01": "foot"}


def rest_corrections(bone_labels: list[str], rest_bone_poses: np.ndarray) -> np.ndarray:
    """(B, 3, 3) per Anny bone: the rotation taking its rest (A-pose) direction to its SMPL
    T-pose direction, in Anny's frame (identity for the torso, neck, head and feet, which rest
    alike). Every hand bone takes the wrist's correction, so Anny's relaxed fingers are kept."""
    index = {name: i for i, name in enumerate(bone_labels)}
    heads = rest_bone_poses[:, :3, 3]
    corr = np.tile(np.eye(3), (len(bone_labels), 1, 1))

    def seg(base: str, side: str) -> np.ndarray:
        """Rest direction of a limb segment: this bone's head to the next mapped bone's head
        (spanning Anny's twist bones), as the SMPL bone it stands for."""
        end = SEGMENT_END[base]
        return heads[index[f"{end}.{side}"]] - heads[index[f"{base}.{side}"]]

    for side in ("L", "R"):
        for base, (direction, secondary) in sk.T_POSE_DIRECTIONS.items():
            i = index[f"{base}.{side}"]
            target = np.array(direction) if side == "L" else sk.mirror_x(direction)
            if base == "upperarm01":
                anny_secondary = seg("lowerarm01", side)
            elif base == "lowerarm01":
                anny_secondary = -seg("upperarm01", side)
            elif base == "wrist":
                anny_secondary = heads[index[f"finger2-1.{side}"]] - heads[index[f"finger5-1.{side}"]]
            else:
                anny_secondary = None
            rest_dir = seg(base, side)
            f_anny = sk.frame_from(rest_dir, anny_secondary)
            f_tpose = sk.frame_from(target, None if secondary is None else np.array(secondary))
            if f_anny is not None and f_tpose is not None:
                corr[i] = f_tpose @ f_anny.T
            else:
                corr[i] = sk.minimal_rotation(rest_dir, target)
        wrist = index[f"wrist.{side}"]
        for i, name in enumerate(bone_labels):
            if name.endswith(f".{side}") and name.startswith(("finger", "metacarpal")):
                corr[i] = corr[wrist]
    return corr


def anny_world_rotations(motion: Motion, bone_labels: list[str], bone_parents: list[int],
                         rest_bone_poses: np.ndarray) -> np.ndarray:
    """(T, B, 3, 3) world rotation delta of every Anny bone (rest -> posed), see module doc."""
    world = smpl_world_rotations(motion)
    joint, right = _bone_map(tuple(bone_labels), tuple(bone_parents),
                             np.ascontiguousarray(rest_bone_poses, dtype=np.float64).tobytes())
    return mapped_rotations(world, joint, right)


@functools.lru_cache(maxsize=64)
def _bone_map(bone_labels: tuple[str, ...], bone_parents: tuple[int, ...],
              rest_bytes: bytes) -> tuple[np.ndarray, np.ndarray]:
    """Per Anny bone the SMPL joint whose world rotation it takes (its own, or its nearest
    mapped ancestor's) (B,) and the factor ``SMPL_TO_ANNY^T @ C`` (B, 3, 3) applied after it;
    cached per rest skeleton (one per phenotype), as posing calls this hundreds of times."""
    rest_bone_poses = np.frombuffer(rest_bytes).reshape(len(bone_labels), 4, 4)
    corr = rest_corrections(list(bone_labels), rest_bone_poses)
    to_anny = sk.SMPL_TO_ANNY.T
    joint = np.empty(len(bone_labels), dtype=int)
    right = np.empty((len(bone_labels), 3, 3))
    for b, name in enumerate(bone_labels):
        j = sk.ANNY_FROM_SMPL.get(name)
        if j is not None:
            joint[b], right[b] = j, to_anny @ corr[b]
        else:
            parent = bone_parents[b]
            if parent < 0 or parent >= b:
                raise RuntimeError(f"Anny bone {name}: parent {parent} not before it")
            joint[b], right[b] = joint[parent], right[parent]
    joint.flags.writeable = False
    right.flags.writeable = False
    return joint, right
