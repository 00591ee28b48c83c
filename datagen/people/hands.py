"""Hands: finger poses within joint limits, and wrist watches.

Finger poses are SMPL-H hand joint rotations (``Motion.hands``, the layout AMASS clips carry), so
they go through the same retargeting as any pose (zero = Anny's rest fingers). Angles are
degrees in the SMPL joint frames, composed extrinsically x, y, z like
:mod:`datagen.people.poses`, for the LEFT hand; the right hand mirrors (y and z negated). For
the index .. pinky joints z < 0 flexes the finger towards the palm and y > 0 spreads it towards
the pinky side; for the thumb x > 0 bends it across and into the palm, and z > 0 (first
segment) swings it towards the finger tips.

A watch is a band (the angular-max outline of the posed forearm a little above the wrist, 1.5 mm
off the skin) and a case on the back of the wrist; two ``MeshPart`` s of role "accessory".
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from datagen.people import skeleton as sk
from datagen.people.regions import BodySurface
from datagen.spec import Material, MeshPart

HAND_POSES = ("relaxed", "fist", "pointing", "holding", "open")
# How often a person's hands take each pose; "" keeps Anny's rest fingers.
HAND_POSE_PRIOR: dict[str, float] = {
    "": 0.05, "relaxed": 0.5, "holding": 0.16, "fist": 0.08, "pointing": 0.07, "open": 0.14,
}
FINGERS = ("index", "middle", "ring", "pinky")

# (min, max) degrees per axis (x, y, z), left hand, by finger and segment 1..3.
FINGER_LIMITS: dict[str, tuple[tuple[float, float], ...]] = {
    "finger1": ((-5.0, 5.0), (-20.0, 20.0), (-95.0, 15.0)),
    "finger2": ((-5.0, 5.0), (-5.0, 5.0), (-115.0, 5.0)),
    "finger3": ((-5.0, 5.0), (-5.0, 5.0), (-85.0, 5.0)),
    "thumb1": ((-25.0, 70.0), (-25.0, 30.0), (-30.0, 40.0)),
    "thumb2": ((-10.0, 55.0), (-10.0, 10.0), (-30.0, 15.0)),
    "thumb3": ((-10.0, 60.0), (-5.0, 5.0), (-20.0, 15.0)),
}

# Flexion (MCP, PIP, DIP) per finger index..pinky and spread per finger, then the thumb's three
# segments as (x, y, z); degrees, left hand, on top of Anny's rest hand (fingers fanned, nearly
# straight). For the thumb x > 0 bends it across and into the palm, thumb1 z > 0 swings it
# towards the finger tips.
_POSES: dict[str, dict] = {
    "relaxed": {"flex": ((8, 12, 6), (11, 16, 8), (14, 20, 10), (17, 24, 12)),
                "spread": (4, 1, -2, -5),
                "thumb": ((10, 0, 5), (8, 0, 0), (8, 0, 0))},
    "fist": {"flex": ((82, 100, 60), (86, 102, 60), (88, 102, 58), (90, 100, 56)),
             "spread": (4, 1, -2, -5),
             "thumb": ((40, 0, 22), (30, 0, -5), (25, 0, 0))},
    "pointing": {"flex": ((3, 4, 2), (86, 102, 60), (88, 102, 58), (90, 100, 56)),
                 "spread": (2, 1, -2, -5),
                 "thumb": ((38, 0, 20), (28, 0, -5), (20, 0, 0))},
    "holding": {"flex": ((40, 48, 24), (44, 50, 24), (48, 52, 24), (52, 52, 24)),
                "spread": (3, 0, -2, -4),
                "thumb": ((30, 0, 18), (15, 0, 0), (10, 0, 0))},
    "open": {"flex": ((-4, 2, 1), (-3, 2, 1), (-2, 2, 1), (-2, 2, 1)),
             "spread": (-8, -2, 4, 10),
             "thumb": ((-12, 0, -10), (0, 0, 0), (0, 0, 0))},
}
# Per-joint random variation (sd, degrees) around a pose, then clipped to FINGER_LIMITS.
JITTER_DEG = 4.0


def _limit_key(finger: str, segment: int) -> str:
    return f"thumb{segment}" if finger == "thumb" else f"finger{segment}"


def pose_angles(name: str, rng: np.random.Generator | None = None) -> dict[str, np.ndarray]:
    """Left-hand Euler angles (degrees, (3,) x y z) per joint name without side ("index1", ...,
    "thumb3") of the hand pose ``name``, jittered by ``rng`` (None: the pose itself), within
    :data:`FINGER_LIMITS`."""
    if name not in _POSES:
        raise ValueError(f"unknown hand pose {name!r}; the hand poses are {', '.join(HAND_POSES)}")
    pose = _POSES[name]
    curl = 1.0 if rng is None else rng.uniform(0.85, 1.15)
    angles: dict[str, np.ndarray] = {}
    for f, finger in enumerate(FINGERS):
        for k in range(3):
            spread = pose["spread"][f] if k == 0 else 0.0
            angles[f"{finger}{k + 1}"] = np.array([0.0, spread, -pose["flex"][f][k] * curl])
    for k in range(3):
        angles[f"thumb{k + 1}"] = np.array(pose["thumb"][k], dtype=float) * curl
    for joint, value in angles.items():
        if rng is not None:
            value = value + rng.normal(0.0, JITTER_DEG, 3) * (value != 0.0)
        limits = np.array(FINGER_LIMITS[_limit_key(joint.rstrip("123"), int(joint[-1]))])
        angles[joint] = np.clip(value, limits[:, 0], limits[:, 1])
    return angles


def hand_pose_rotations(name: str, rng: np.random.Generator | None, side: str = "left",
                        ) -> dict[str, np.ndarray]:
    """The hand pose ``name`` of one hand (``side`` "left" or "right") as SMPL-H local joint
    rotations: joint name (``skeleton.HAND_JOINTS``, e.g. "left_index1") -> axis-angle (3,)
    radians, ready for ``Motion.hands``. ``rng`` jitters the pose (None: exactly the pose)."""
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right', not {side!r}")
    out = {}
    for joint, xyz in pose_angles(name, rng).items():
        euler = xyz if side == "left" else xyz * np.array([1.0, -1.0, -1.0])
        out[f"{side}_{joint}"] = Rotation.from_euler("xyz", euler, degrees=True).as_rotvec()
    return out


@dataclasses.dataclass(frozen=True)
class HandPose:
    """A person's finger pose: the pose name of each hand and ``axis_angle`` (30, 3) SMPL-H hand
    rotations (``skeleton.HAND_JOINTS`` order)."""

    name: str  # the recorded pose: "" (Anny's rest fingers) or one of HAND_POSES
    left: str
    right: str
    axis_angle: np.ndarray

    def __eq__(self, other: object) -> bool:
        return isinstance(other, HandPose) and (self.name, self.left, self.right) == (
            other.name, other.left, other.right) and np.array_equal(self.axis_angle,
                                                                    other.axis_angle)


def hands_axis_angle(left: str, right: str, rng: np.random.Generator | None) -> np.ndarray:
    """(30, 3) SMPL-H hand rotations of a left hand in pose ``left`` and a right one in pose
    ``right`` ("" = Anny's rest fingers), jittered by ``rng``."""
    out = np.zeros((sk.NUM_HAND, 3))
    for side, name in (("left", left), ("right", right)):
        if name:
            for joint, rotvec in hand_pose_rotations(name, rng, side).items():
                out[sk.HAND_JOINTS.index(joint)] = rotvec
    return out


def sample_hand_pose(rng: np.random.Generator, name: str | None = None) -> HandPose:
    """A finger pose from the "hand_pose" stream (:data:`HAND_POSE_PRIOR`, or ``name``). Both
    hands take it, except "pointing": one hand points, the other is relaxed."""
    if name is None:
        names = list(HAND_POSE_PRIOR)
        prior = np.array([HAND_POSE_PRIOR[n] for n in names])
        name = names[int(rng.choice(len(names), p=prior / prior.sum()))]
    left = right = name
    if name == "pointing":
        left, right = ("pointing", "relaxed") if rng.random() < 0.3 else ("relaxed", "pointing")
    return HandPose(name, left, right, hands_axis_angle(left, right, rng))


# --- watches -------------------------------------------------------------------------------

WATCH_SHARE = {"child": 0.05, "adult": 0.25, "elder": 0.3}
_BAND_COLOURS = {"leather_brown": ((0.12, 0.05, 0.02), "leather"),
                 "leather_black": ((0.015, 0.013, 0.012), "leather"),
                 "steel": ((0.6, 0.6, 0.62), "metal"), "gold": ((0.75, 0.5, 0.2), "metal"),
                 "sport": ((0.02, 0.02, 0.025), "plastic")}


@dataclasses.dataclass(frozen=True)
class WatchParams:
    """A wrist watch: which wrist, where along the forearm (``arm_s``, 1 = wrist joint), band
    width and thickness (m), case radius and height (m), band and case materials."""

    side: str  # "L" or "R" (the person's)
    arm_s: float
    band_width: float
    band_thickness: float
    case_radius: float
    case_height: float
    band: Material
    case: Material


def sample_watch(rng: np.random.Generator, group: str) -> WatchParams | None:
    """A watch for some people (:data:`WATCH_SHARE` by age group) from the "watch" stream, else
    None; mostly on the left wrist."""
    if rng.random() >= WATCH_SHARE.get(group, 0.2):
        return None
    side = "L" if rng.random() < 0.85 else "R"
    names = list(_BAND_COLOURS)
    band_name = names[int(rng.integers(len(names)))]
    colour, kind = _BAND_COLOURS[band_name]
    metallic = 1.0 if kind == "metal" else 0.0
    band = Material(colour, tuple(c * 0.8 for c in colour), 0.004, 0.35 if metallic else 0.55,
                    kind=kind, metallic=metallic)
    case_colour = colour if metallic else (0.62, 0.62, 0.64)
    case = Material(case_colour, (0.02, 0.02, 0.03), 0.01, 0.2, kind="metal", metallic=1.0)
    return WatchParams(side, float(rng.uniform(0.93, 0.96)), float(rng.uniform(0.016, 0.022)),
                       float(rng.uniform(0.0025, 0.0035)), float(rng.uniform(0.015, 0.021)),
                       float(rng.uniform(0.007, 0.011)), band, case)


_BAND_SEGMENTS = 32
_CASE_SEGMENTS = 24
SKIN_GAP_M = 0.0015  # the band's inner face off the skin


def _forearm_frame(surface: BodySurface, side: str, arm_s: float,
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Posed (centre, axis, across, dorsal) of the forearm at ``arm_s``: axis towards the hand,
    dorsal the back of the wrist (the side the back of the hand faces)."""
    regions = surface.regions
    on_arm = regions.segment == f"lower_arm.{side}"
    s = regions.arm_s

    def ring(lo: float, hi: float) -> np.ndarray:
        sel = on_arm & (s >= lo) & (s <= hi)
        return surface.vertices[sel]

    # The forearm has a vertex loop every ~0.05 of arm_s (about 1 cm): rings span two loops.
    centre = ring(arm_s - 0.03, arm_s + 0.03).mean(0)
    axis = centre - ring(arm_s - 0.16, arm_s - 0.06).mean(0)
    axis /= np.linalg.norm(axis)
    # The back of the hand faces (wrist -> index knuckle) x (wrist -> pinky knuckle) on the
    # left hand, the other way round on the right (mirror images).
    points = {name: surface.vertices[regions.hand_points[f"{name}.{side}"]].mean(0)
              for name in ("wrist", "index", "pinky")}
    dorsal = np.cross(points["index"] - points["wrist"], points["pinky"] - points["wrist"])
    dorsal *= 1.0 if side == "L" else -1.0
    dorsal -= axis * (dorsal @ axis)
    dorsal /= np.linalg.norm(dorsal)
    across = np.cross(axis, dorsal)
    return centre, axis, across, dorsal


def build_watch(params: WatchParams, surface: BodySurface) -> list[MeshPart]:
    """The band and case meshes of ``params`` on the posed ``surface`` (draws nothing)."""
    centre, axis, across, dorsal = _forearm_frame(surface, params.side, params.arm_s)
    regions = surface.regions
    sel = (regions.segment == f"lower_arm.{params.side}") & \
        (np.abs(regions.arm_s - params.arm_s) < 0.04)
    rel = surface.vertices[sel] - centre
    along = rel @ axis
    rel = rel[np.abs(along) < params.band_width]
    angle = np.arctan2(rel @ across, rel @ dorsal)
    radius = np.hypot(rel @ across, rel @ dorsal)
    bins = ((angle + np.pi) / (2 * np.pi) * _BAND_SEGMENTS).astype(int) % _BAND_SEGMENTS
    outline = np.zeros(_BAND_SEGMENTS)
    np.maximum.at(outline, bins, radius)
    # Empty bins (coarse mesh) take the larger neighbour; then a light smoothing.
    for _ in range(3):
        empty = outline == 0.0
        outline[empty] = np.maximum(np.roll(outline, 1), np.roll(outline, -1))[empty]
    outline = np.maximum(outline, 0.5 * (np.roll(outline, 1) + np.roll(outline, -1)))
    theta = (np.arange(_BAND_SEGMENTS) + 0.5) / _BAND_SEGMENTS * 2 * np.pi - np.pi
    direction = np.cos(theta)[:, None] * dorsal + np.sin(theta)[:, None] * across
    inner_r = outline + SKIN_GAP_M
    outer_r = inner_r + params.band_thickness
    half = 0.5 * params.band_width
    rings = [centre + direction * r[:, None] + axis * a
             for r, a in ((inner_r, -half), (outer_r, -half), (outer_r, half), (inner_r, half))]
    band_v = np.concatenate(rings)
    n = _BAND_SEGMENTS
    faces = []
    for k in range(4):  # a closed rectangular tube: inner, two sides, outer
        a, b = k * n, ((k + 1) % 4) * n
        for i in range(n):
            j = (i + 1) % n
            faces += [[a + i, b + i, b + j], [a + i, b + j, a + j]]
    band_f = np.array(faces, dtype=np.int32)
    top = float(outer_r[np.argmin(np.abs(theta))])
    case_v, case_f = _cylinder(centre + dorsal * (top - 0.001), dorsal, axis,
                               params.case_radius, params.case_height)
    return [_part("watch_band", band_v, band_f, params.band),
            _part("watch_case", case_v, case_f, params.case)]


def _cylinder(base: np.ndarray, up: np.ndarray, axis: np.ndarray, radius: float,
              height: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder standing on ``base`` along ``up``: vertices (2n + 2, 3), faces."""
    n = _CASE_SEGMENTS
    other = np.cross(up, axis)
    theta = np.arange(n) / n * 2 * np.pi
    circle = np.cos(theta)[:, None] * axis + np.sin(theta)[:, None] * other
    verts = np.concatenate([base + radius * circle, base + up * height + radius * circle,
                            [base, base + up * height]])
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [[i, j, n + j], [i, n + j, n + i], [2 * n, j, i], [2 * n + 1, n + i, n + j]]
    return verts, np.array(faces, dtype=np.int32)


def _part(name: str, verts: np.ndarray, faces: np.ndarray, material: Material) -> MeshPart:
    """An accessory mesh with UVs from its two principal axes (metres / 5 cm), for the
    material's grain."""
    verts = np.asarray(verts, dtype=np.float32)
    centred = verts - verts.mean(axis=0)
    axes = np.linalg.svd(centred, full_matrices=False)[2][:2]
    uv = (centred @ axes.T / 0.05)[faces].astype(np.float32)
    return MeshPart(role="accessory", vertices=verts, faces=faces, uv=uv, material=material,
                    name=name)
