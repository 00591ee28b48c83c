"""Body regions on Anny's fixed topology, for growing garments and hair from the body surface.

Every vertex gets, from the neutral rest template (so the same cut lands on the same vertices for
every phenotype and pose): its dominant body segment (from the skinning weights, the segments of
:func:`datagen.humans._bone_segment`), the neck/head weight, its template position, and a
coordinate along its limb: ``arm_s`` 0 at the shoulder, 0.5 at the elbow, 1 at the wrist;
``leg_s`` 0 at the hip, 0.5 at the knee, 1 at the ankle.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from datagen.humans import BodyModel, _bone_segment
from datagen.people.kernels import area_weighted_normals


@dataclasses.dataclass
class BodyRegions:
    segment: np.ndarray  # (V,) str dominant segment: torso, head, upper_arm.L, foot.R, ...
    head_weight: np.ndarray  # (V,) skinning weight on neck/head bones
    upper_arm_weight: np.ndarray  # (V,) skinning weight on shoulder/upper-arm bones
    pos: np.ndarray  # (V, 3) neutral rest template (x left, y back, z up)
    arm_s: np.ndarray  # (V,) along the arm (nan off the arms)
    leg_s: np.ndarray  # (V,) along the leg (nan off the legs)
    landmarks: dict[str, float]  # template heights/depths: hip_z, waist_z, eye_z, ear_y, ...
    faces: np.ndarray  # (F, 3)
    # Vertex indices near rest bone heads, for frames on the posed hands: "wrist.L",
    # "index.L" (finger2-1), "pinky.L" (finger5-1) and the same for R.
    hand_points: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)

    @functools.cached_property
    def _segment_masks(self) -> dict[str, np.ndarray]:
        return {name: self.segment == name for name in np.unique(self.segment)}

    def is_(self, *prefixes: str) -> np.ndarray:
        """(V,) bool: vertices whose segment name starts with one of ``prefixes``."""
        out = np.zeros(len(self.segment), dtype=bool)
        for name, mask in self._segment_masks.items():
            if name.startswith(prefixes):
                out |= mask
        return out

    def faces_within(self, mask: np.ndarray) -> np.ndarray:
        """Indices of the faces whose three vertices are all in ``mask`` (V,) bool."""
        return np.flatnonzero(mask[self.faces].all(axis=1))


@dataclasses.dataclass(frozen=True)
class BodySurface:
    """One posed person as garments and hair are built on it."""

    vertices: np.ndarray  # (V, 3) posed
    normals: np.ndarray  # (V, 3) unit outward normals of the posed mesh
    regions: BodyRegions
    face_uv: np.ndarray  # (F, 3, 2) Anny's UVs per face corner
    rest_vertices: np.ndarray  # (V, 3) the same person in the rest pose
    head_transform: np.ndarray  # (4, 4) rest -> posed, Anny's skinning transform of the head bone


def _polyline_s(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    def seg(u, v):
        d = v - u
        t = np.clip(((p - u) @ d) / (d @ d), 0.0, 1.0)
        return t, np.linalg.norm(p - (u + t[:, None] * d), axis=1)

    t1, d1 = seg(a, b)
    t2, d2 = seg(b, c)
    return np.where(d1 <= d2, 0.5 * t1, 0.5 + 0.5 * t2)


@functools.lru_cache(maxsize=2)
def body_regions(body: BodyModel) -> BodyRegions:
    labels = body.bone_labels
    seg_names = [_bone_segment(b) for b in labels]
    segments = sorted(set(seg_names))
    idx, w = body.vertex_bone_indices, body.vertex_bone_weights
    n_vert = len(idx)
    seg_of_bone = np.array([segments.index(s) for s in seg_names])
    seg_w = np.zeros((n_vert, len(segments)))
    np.add.at(seg_w, (np.repeat(np.arange(n_vert), idx.shape[1]), seg_of_bone[idx].ravel()),
              w.ravel())
    segment = np.array(segments)[seg_w.argmax(axis=1)]
    upper_arm_bones = np.array([b.startswith(("shoulder", "upperarm")) for b in labels])
    upper_arm_w = (w * upper_arm_bones[idx]).sum(axis=1)
    pos = body.template_rest
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})
    heads = {b: rest.bone_poses[i, :3, 3] for i, b in enumerate(labels)}
    arm_s = np.full(n_vert, np.nan)
    leg_s = np.full(n_vert, np.nan)
    for side in ("L", "R"):
        on_arm = np.isin(segment, [f"upper_arm.{side}", f"lower_arm.{side}", f"hand.{side}"])
        arm_s[on_arm] = _polyline_s(pos[on_arm], heads[f"upperarm01.{side}"],
                                    heads[f"lowerarm01.{side}"], heads[f"wrist.{side}"])
        on_leg = np.isin(segment, [f"upper_leg.{side}", f"lower_leg.{side}", f"foot.{side}"])
        leg_s[on_leg] = _polyline_s(pos[on_leg], heads[f"upperleg01.{side}"],
                                    heads[f"lowerleg01.{side}"], heads[f"foot.{side}"])
    joints = dict(zip(body.joint_names, body.template_joints))
    landmarks = {
        "hip_z": float(heads["upperleg01.L"][2]),
        "waist_z": float(heads["spine04"][2]) - 0.01,
        "shoulder_z": float(joints["left_shoulder"][2]),
        "eye_z": float(joints["left_eye"][2]),
        "ear_y": float(joints["left_ear"][1]),
        "ear_z": float(joints["left_ear"][2]),
        "ear_x": float(joints["left_ear"][0]),
    }
    head_w = seg_w[:, segments.index("head")]
    hand_points = {}
    for side in ("L", "R"):
        for name, bone in (("wrist", "wrist"), ("index", "finger2-1"), ("pinky", "finger5-1")):
            distance = np.linalg.norm(pos - heads[f"{bone}.{side}"], axis=1)
            hand_points[f"{name}.{side}"] = np.argsort(distance)[:12]
    return BodyRegions(segment, head_w, upper_arm_w, pos, arm_s, leg_s, landmarks, body.faces,
                       hand_points)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float64 unit area-weighted vertex normals (faces wound counter-clockwise outward),
    the cross products in the vertices' dtype
    (:func:`~datagen.people.kernels.area_weighted_normals`)."""
    vertices = np.ascontiguousarray(vertices)
    if vertices.dtype not in (np.float32, np.float64):
        vertices = vertices.astype(float)
    return area_weighted_normals(vertices, np.ascontiguousarray(faces, dtype=np.int64))
