"""Where a standing person's pose comes from: the library families, the prior, or AMASS clips.

A recipe's ``persons.motion`` (:class:`~datagen.recipe.MotionRecipe`) weighs three sources; each
pose draw picks one from its own stream:

- ``library``: a pose family of :mod:`datagen.people.poses` (weights ``persons.pose_families``);
- ``prior``: the parametric prior of :mod:`datagen.people.prior`, levelled and leaned until it
  balances (redrawn up to :data:`PRIOR_TRIES` times);
- ``amass``: a frame of a clip from the AMASS files under ``motion.amass.path`` (a folder searched
  recursively for ``*.npz``, or a glob), resampled to ``fps`` and taken every ``stride``-th
  frame, turned to face the person's local forward; frames that do not balance are redrawn.

The clip list is sorted, so the same files give the same poses on every machine. AMASS data is
never shipped: its licence forbids redistribution; users point a recipe at their own copy.
"""

from __future__ import annotations

import functools
import glob
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from datagen.humans import BodyModel
from datagen.people import skeleton as sk
from datagen.people.amass import load_amass
from datagen.people.poses import ARM_GESTURES, JOINT_LIMITS, side_mirror
from datagen.people.prior import RAISED_GESTURES, balanced, lean_to_balance, prior_pose
from datagen.people.retarget import (
    Motion,
    anny_world_rotations,
    smpl_world_rotations,
    upright_root,
)

PRIOR_TRIES = 6
AMASS_TRIES = 6
SOURCES = ("library", "prior", "amass")


class MotionSourceError(ValueError):
    """A motion source a recipe names that cannot be used (no files, unreadable files)."""


@functools.lru_cache(maxsize=16)
def amass_files(pattern: str) -> tuple[Path, ...]:
    """The AMASS ``.npz`` files of ``pattern`` (a folder, searched recursively, or a glob),
    sorted; a missing folder or one without files is a :class:`MotionSourceError`."""
    path = Path(pattern).expanduser()
    if path.is_dir():
        files = sorted(p for p in path.rglob("*.npz") if p.is_file())
    elif any(ch in pattern for ch in "*?["):
        files = sorted(Path(p) for p in glob.glob(str(path), recursive=True)
                       if Path(p).is_file())
    elif path.is_file():
        files = [path]
    else:
        raise MotionSourceError(f"persons.motion.amass.path: {pattern!r} is neither a folder, "
                                "a file nor a glob that matches anything")
    if not files:
        raise MotionSourceError(f"persons.motion.amass.path: no .npz motion files under "
                                f"{pattern!r}")
    return tuple(files)


@functools.lru_cache(maxsize=64)
def _clip(path: Path) -> Motion:
    return load_amass(path)


def clip_frames(motion: Motion, fps: float, stride: int) -> np.ndarray:
    """Indices of the frames a clip offers: resampled from its own rate to ``fps`` (nearest
    frame), then every ``stride``-th."""
    step = max(motion.fps / fps, 1.0)
    idx = np.unique(np.round(np.arange(0.0, motion.frames, step)).astype(int))
    idx = idx[idx < motion.frames]
    return idx[::max(stride, 1)]


def facing_forward(motion: Motion) -> Motion:
    """One frame with its root turned about +Z so the body faces the local forward of
    :func:`~datagen.people.retarget.upright_root` (a clip's own heading is where its subject
    walked in the capture volume; placement sets the heading in the room)."""
    forward = Rotation.from_rotvec(motion.root_orient[0]).apply([0.0, 0.0, 1.0])
    want = Rotation.from_rotvec(upright_root(0.0)).apply([0.0, 0.0, 1.0])
    turn = np.arctan2(want[1], want[0]) - np.arctan2(forward[1], forward[0])
    root = (Rotation.from_rotvec([0.0, 0.0, turn])
            * Rotation.from_rotvec(motion.root_orient[0])).as_rotvec()[None]
    return Motion(root, motion.body, np.zeros_like(motion.trans), motion.fps, motion.hands,
                  motion.source, dict(motion.meta))


class BodyPoser:
    """Poses one phenotype's bare body (no garments) in the local frame, for balance tests."""

    def __init__(self, body: BodyModel, phenotype: dict[str, float]) -> None:
        self.body = body
        self.rest = body.rest(phenotype)

    def __call__(self, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
        """(joints (23, 3), vertices (V, 3)) of the first frame."""
        posed = self.body.pose(self.rest, self._rotations(motion))
        return posed.joints[0], posed.vertices[0]

    def joints(self, motion: Motion) -> np.ndarray:
        """(23, 3) the COCO-23 joints of the first frame, as :meth:`__call__` gives them (to
        float rounding) without skinning the mesh: ~10x cheaper, for fits that read joints
        only."""
        return self.body.pose_joints(self.rest, self._rotations(motion))[0]

    def vertices(self, motion: Motion, index: np.ndarray) -> np.ndarray:
        """(K, 3) the vertices ``index`` (K,) of :meth:`__call__`'s first frame, the same
        numbers, skinning those alone: for fits that follow a few vertices (a hand)."""
        return self.body.pose_vertices(self.rest, self._rotations(motion), index)[0]

    def _rotations(self, motion: Motion) -> np.ndarray:
        return anny_world_rotations(motion.frame(0) if motion.frames > 1 else motion,
                                    self.body.bone_labels, self.body.bone_parents,
                                    self.rest.bone_poses)


class PoseWithJoints:
    """A pose callable (``motion -> (joints (23, 3), vertices (V, 3))``) with its joints-only
    path ``joints(motion) -> (23, 3)``, which fits such as
    :func:`~datagen.people.interactions.reach` read when they need no mesh."""

    def __init__(self, pose, joints) -> None:
        self._pose, self.joints = pose, joints

    def __call__(self, motion: Motion) -> tuple[np.ndarray, np.ndarray]:
        return self._pose(motion)


def pick_source(rng: np.random.Generator, cfg) -> str:
    """``"library"``, ``"prior"`` or ``"amass"`` by the weights of ``cfg`` (a
    :class:`~datagen.recipe.MotionRecipe`)."""
    weights = {"library": cfg.library, "prior": cfg.prior,
               "amass": cfg.amass.weight if cfg.amass is not None else 0.0}
    names = [n for n in SOURCES if weights[n] > 0]
    if not names:
        return "library"
    w = np.array([weights[n] for n in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def prior_motion(rng: np.random.Generator, poser: BodyPoser,
                 activity: str | None = None) -> Motion | None:
    """A balanced prior pose (of ``activity`` when given, e.g. ``"standing"`` for a wall
    leaner; drawn otherwise), or None when :data:`PRIOR_TRIES` draws all topple."""
    for _ in range(PRIOR_TRIES):
        motion, ok = lean_to_balance(prior_pose(rng, activity=activity), poser,
                                     poser.body.faces)
        if ok:
            return motion
    return None


def amass_motion(rng: np.random.Generator, cfg, poser: BodyPoser) -> Motion | None:
    """A balanced frame of a random clip of ``cfg`` (a :class:`~datagen.recipe.AmassMotions`),
    or None when :data:`AMASS_TRIES` frames all topple."""
    files = amass_files(cfg.path)
    for _ in range(AMASS_TRIES):
        clip = _clip(files[int(rng.integers(len(files)))])
        frames = clip_frames(clip, cfg.fps, cfg.stride)
        frame = facing_forward(clip.frame(int(frames[rng.integers(len(frames))])))
        joints, verts = poser(frame)
        if balanced(joints, verts, poser.body.faces):
            return frame
    return None


# A wall leaner's arm whose recorded gesture (``meta["<side>_arm"]``) is one of these goes to
# the gesture it maps to (:func:`_calm_leaners_arms`): a hand raised or pointing behind the back
# (against the wall), a hand at the face or the ear into a pocket. A hand placed at an upright
# head ends up on the top of it once the leaner's head comes forward to level the gaze
# (:func:`level_gaze`).
LEANER_CALMED_ARMS = {**{g: "behind" for g in RAISED_GESTURES + ("pointing",)},
                      "face": "pocket", "phone": "pocket", "high": "pocket"}


def _calm_leaners_arms(motion: Motion, body: np.ndarray) -> dict[str, str]:
    """A pose's arm raised to or over the head, pointing, or with the hand at the face
    (:data:`LEANER_CALMED_ARMS`; the prior and the standing family record their arms) brought
    down, in place on ``body`` (1, 21, 3): someone leaning back on a wall with a hand up reads
    as falling, and a hand at the chin goes to the top of the head. Deterministic (the middle
    of the new gesture's ranges): a leaner's pose was drawn before it was leaned. Returns the
    meta of the arms changed."""
    changed = {}
    for side in ("left", "right"):
        calm = LEANER_CALMED_ARMS.get(motion.meta.get(f"{side}_arm", ""))
        if calm is None:
            continue
        sx, sy, sz, elbow = ARM_GESTURES[calm]
        mirror = side_mirror(side)
        for joint, euler in ((f"{side}_shoulder", [np.mean(sx), np.mean(sy), np.mean(sz)]),
                             (f"{side}_elbow", [0.0, np.mean(elbow), 0.0]),
                             (f"{side}_wrist", [0.0, 0.0, 0.0])):
            body[0, sk.BODY_JOINTS.index(joint) - 1] = Rotation.from_euler(
                "xyz", np.asarray(euler) * mirror, degrees=True).as_rotvec()
        changed[f"{side}_arm"] = calm
    return changed


def lean_back(motion: Motion, degrees: float) -> Motion:
    """One frame tilted back by ``degrees`` about the feet (a turn about +X: the person faces
    -Y), the ankles flexing so the soles stay flat: leaning against a wall behind. A raised or
    pointing hand goes behind the back, one at the face into a pocket (:func:`_calm_leaners_arms`;
    poses that record their arms: the prior's, the standing family's), and the
    head of any pose comes forward until the gaze is within :data:`LEANER_GAZE_DEG`
    (:func:`level_gaze`): a head turned up, tilted back with the whole body, looked at the
    ceiling."""
    alpha = -np.radians(degrees)
    body = motion.body.copy()
    calmed = _calm_leaners_arms(motion, body)
    for ankle in ("left_ankle", "right_ankle"):
        k = sk.BODY_JOINTS.index(ankle) - 1
        euler = Rotation.from_rotvec(body[0, k]).as_euler("xyz")
        euler[0] -= alpha
        body[0, k] = Rotation.from_euler("xyz", euler).as_rotvec()
    root = (Rotation.from_rotvec([alpha, 0.0, 0.0])
            * Rotation.from_rotvec(motion.root_orient[0])).as_rotvec()[None]
    return level_gaze(Motion(root, body, motion.trans, motion.fps, motion.hands, motion.source,
                             {**motion.meta, **calmed, "lean_back_deg": round(float(degrees), 2)}),
                      *LEANER_GAZE_DEG)


# How far a wall leaner's gaze may point up or down (degrees, up > 0): about level, or down at
# something in the hands.
LEANER_GAZE_DEG = (-30.0, 8.0)
# The neck's and the head's shares of a gaze correction (as the prior splits a head tilt).
_GAZE_SHARES = (("neck", 0.6), ("head", 0.4))
_HEAD = sk.BODY_JOINTS.index("head")


def gaze_elevation(motion: Motion) -> float:
    """Degrees (up > 0) above the horizontal of the way the face of ``motion``'s first frame
    points: the head joint's forward axis (SMPL's +Z) in the world."""
    forward = smpl_world_rotations(motion.frame(0) if motion.frames > 1 else motion)[
        0, _HEAD] @ np.array([0.0, 0.0, 1.0])
    return float(np.degrees(np.arcsin(np.clip(forward[2], -1.0, 1.0))))


def level_gaze(motion: Motion, lowest_deg: float, highest_deg: float) -> Motion:
    """One frame with the neck and head bent forward or back (about their own x, within the
    joint limits) until :func:`gaze_elevation` is between ``lowest_deg`` and ``highest_deg``;
    the motion itself when it already is. Records the correction as ``meta["gaze_deg"]``."""
    body = motion.body.copy()
    total = 0.0
    current = motion
    for _ in range(4):  # the head's pitch is not quite additive over a turned or rolled neck
        elevation = gaze_elevation(current)
        excess = max(elevation - highest_deg, 0.0) + min(elevation - lowest_deg, 0.0)
        if abs(excess) < 0.5:
            break
        for joint, share in _GAZE_SHARES:
            k = sk.BODY_JOINTS.index(joint) - 1
            euler = Rotation.from_rotvec(body[0, k]).as_euler("xyz", degrees=True)
            lo, hi = JOINT_LIMITS[joint][0]
            euler[0] = float(np.clip(euler[0] + share * excess, lo, hi))
            body[0, k] = Rotation.from_euler("xyz", euler, degrees=True).as_rotvec()
        total += excess
        current = Motion(motion.root_orient, body.copy(), motion.trans, motion.fps,
                         motion.hands, motion.source, motion.meta)
    if current is motion:
        return motion
    return Motion(motion.root_orient, current.body, motion.trans, motion.fps, motion.hands,
                  motion.source, {**motion.meta, "gaze_deg": round(float(total), 1)})


ANKLES = (15, 16)  # COCO-23
# The widest stance (ankle to ankle across the floor, m) of someone standing close to something
# or someone (at furniture, a partner): a step ahead or aside there is a lunge, or a foot by the
# other's feet.
CLOSE_STANCE_M = 0.42


def feet_apart(joints: np.ndarray) -> float:
    """Metres between the two ankles of ``joints`` (23, 3) across the floor: a stance a step
    ahead or aside is wide."""
    feet = np.asarray(joints)[list(ANKLES), :2]
    return float(np.linalg.norm(feet[0] - feet[1]))
