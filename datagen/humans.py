"""Anny bodies: the model, rest and posed meshes, and the per-vertex DensePose attributes
(phenotype priors live in datagen/people/phenotypes.py).

The DensePose template is Anny's rest-pose mesh at the neutral phenotype (every phenotype 0.5):
vertex i of every person gets the same template coordinate, normalised to [0, 1]^3 by the fixed
:data:`TEMPLATE_BOX`, so a template coordinate is a body-surface correspondence across people.

Part indices follow DensePose's 24 parts. Each face takes the body segment that dominates its
vertices' skinning weights (bones grouped into torso, upper/lower arm, upper/lower leg, hand,
foot and head, left and right), then front/back from the sign of its rest-pose normal along the
body's forward axis (-Y), and head left/right from the side of the body's midplane (x = 0).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import scipy.sparse

from datagen.anny_model import new_anny
from datagen.people.pose_kernels import bone_turns, skin_vertices, skinning_transforms

ANNY_VERSION = "0.6.2"
NUM_JOINTS = 23
REST_CACHE_SIZE = 32  # rest bodies kept by BodyModel.rest (a scene has a handful of people)

# Fixed normalisation box of the template coordinates, metres in Anny's rest frame
# (x: body left, y: body back, z: up). Written to dataset.json; never change it within a format.
TEMPLATE_BOX = {"min": [-0.60, -0.40, -0.95], "max": [0.60, 0.20, 0.85]}

# MakeHuman target offsets (decimetres, y up) -> Anny's frame (metres, z up), as Anny loads them.
_MAKEHUMAN_TO_ANNY = 0.1 * np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

# DensePose part indices (0 = background).
PART_NAMES = [
    "background", "torso_back", "torso_front", "right_hand", "left_hand", "left_foot",
    "right_foot", "upper_leg_right_back", "upper_leg_left_back", "upper_leg_right_front",
    "upper_leg_left_front", "lower_leg_right_back", "lower_leg_left_back",
    "lower_leg_right_front", "lower_leg_left_front", "upper_arm_left_front",
    "upper_arm_right_front", "upper_arm_left_back", "upper_arm_right_back",
    "lower_arm_left_front", "lower_arm_right_front", "lower_arm_left_back",
    "lower_arm_right_back", "head_right", "head_left",
]

# Segment -> (front part, back part). Segments are named by the side of the person.
_SEGMENT_PARTS = {
    "torso": (2, 1),
    "upper_leg.R": (9, 7), "upper_leg.L": (10, 8),
    "lower_leg.R": (13, 11), "lower_leg.L": (14, 12),
    "upper_arm.L": (15, 17), "upper_arm.R": (16, 18),
    "lower_arm.L": (19, 21), "lower_arm.R": (20, 22),
    "hand.R": (3, 3), "hand.L": (4, 4),
    "foot.L": (5, 5), "foot.R": (6, 6),
}


def _bone_segment(label: str) -> str:
    side = label.rsplit(".", 1)[1] if "." in label else ""
    base = label.rsplit(".", 1)[0]
    if base.startswith(("neck", "head", "eye")):
        return "head"
    if base.startswith(("upperleg",)):
        return f"upper_leg.{side}"
    if base.startswith(("lowerleg",)):
        return f"lower_leg.{side}"
    if base.startswith(("foot", "toe")):
        return f"foot.{side}"
    if base.startswith(("upperarm", "shoulder")):
        return f"upper_arm.{side}"
    if base.startswith(("lowerarm",)):
        return f"lower_arm.{side}"
    if base.startswith(("wrist", "finger", "metacarpal")):
        return f"hand.{side}"
    return "torso"  # root, pelvis, spine, clavicle


@contextlib.contextmanager
def single_thread() -> Iterator[None]:
    """Run torch on one thread: Anny's small ops are 5-10x slower when two threads fight over
    shared cores, and generation runs one process per core anyway."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


@dataclasses.dataclass
class RestBody:
    """One phenotype in Anny's rest pose. vertices (V, 3); bone_poses (B, 4, 4) rest bone frames
    (local +Y along the bone); ``torch_rest`` Anny's rest-model tensors, reused by posing."""

    phenotype: dict[str, float]
    torch_rest: dict
    vertices: np.ndarray
    bone_poses: np.ndarray
    # What posing derives from the rest mesh alone (the keypoints' skinning basis), built once.
    derived: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)


@dataclasses.dataclass
class PosedBody:
    """T posed frames: vertices (T, V, 3), joints (T, 23, 3) COCO-23, bone_poses (T, B, 4, 4),
    all in Anny's world frame (z up, the rest pelvis near the origin)."""

    vertices: np.ndarray
    joints: np.ndarray
    bone_poses: np.ndarray


class BodyModel:
    """Anny with its keypoint regressor and the fixed DensePose attributes of its topology."""

    def __init__(self) -> None:
        import torch

        import anny

        self._torch = torch
        self.model = new_anny()
        self.keypoints = anny.KeypointsRegressor.coco(self.model)
        if len(self.keypoints.labels) != NUM_JOINTS:
            raise RuntimeError(f"Anny COCO regressor has {len(self.keypoints.labels)} keypoints")
        self.joint_names = list(self.keypoints.labels)
        self.faces = self.model.faces.cpu().numpy().astype(np.int32)
        uv = self.model.texture_coordinates.cpu().numpy()
        self.face_uv = uv[self.model.face_texture_coordinate_indices.cpu().numpy()].astype(
            np.float32
        )
        with torch.no_grad():
            rest = self.model(phenotype_kwargs={k: 0.5 for k in self.model.phenotype_labels})
        self.template_rest = rest["rest_vertices"][0].cpu().numpy()
        with torch.no_grad():
            # COCO-23 keypoints of the neutral rest template (23, 3), landmarks for garment cuts.
            self.template_joints = self.keypoints({"vertices": rest["rest_vertices"]})[0].numpy()
        lo, hi = np.array(TEMPLATE_BOX["min"]), np.array(TEMPLATE_BOX["max"])
        if (self.template_rest < lo).any() or (self.template_rest > hi).any():
            raise RuntimeError("Anny's neutral template does not fit TEMPLATE_BOX")
        self.template = ((self.template_rest - lo) / (hi - lo)).astype(np.float32)
        self.face_part = self._face_parts()
        self.bone_labels = list(self.model.bone_labels)
        self.bone_parents = [int(p) for p in self.model.bone_parents]
        # Per-vertex skinning, for garments that follow the body: (V, K) bone indices / weights.
        self.vertex_bone_indices = self.model.vertex_bone_indices.cpu().numpy()
        self.vertex_bone_weights = self.model.vertex_bone_weights.cpu().numpy()
        n_vert, n_bones = len(self.vertex_bone_indices), len(self.bone_labels)
        # The same skinning weights as a sparse (V, B) matrix: posing then blends each vertex's
        # <= 9 bones (pose_kernels.skin_vertices) instead of Anny's dense (V, B) product.
        self._skin_weights = scipy.sparse.csr_matrix(
            (self.vertex_bone_weights.ravel(),
             (np.repeat(np.arange(n_vert), self.vertex_bone_indices.shape[1]),
              self.vertex_bone_indices.ravel())), shape=(n_vert, n_bones))
        self._every_vertex = np.arange(n_vert, dtype=np.int64)
        # (23, V) the keypoint regressor's weights (linear in the posed vertices).
        self._keypoint_weights = self.keypoints.regression_weights.cpu().numpy().astype(np.float64)
        self._keypoint_weights_t = np.ascontiguousarray(self._keypoint_weights.T)  # (V, 23)
        self._bone_parent_index = _parents_before_children(self.bone_parents)
        self._rest_cache: dict[tuple, RestBody] = {}

    @functools.cached_property
    def face_units(self) -> tuple[list[str], np.ndarray]:
        """Anny's 52 face units (ARKit-named MakeHuman targets, ``anny/data/faceunits01``) on this
        topology: their labels and (52, V, 3) float32 rest-vertex offsets in metres, Anny's frame
        (read from the package's target files once, ~0.05 s)."""
        from anny.models.facial_actions import FACIAL_ACTION_LABELS
        from anny.paths import get_anny_root_dir

        folder = Path(get_anny_root_dir()) / "data" / "faceunits01" / "targets" / "faceunits"
        base_index = self.model.base_mesh_vertex_indices.cpu().numpy()
        ours = np.full(int(base_index.max()) + 1, -1)
        ours[base_index] = np.arange(len(base_index))
        offsets = np.zeros((len(FACIAL_ACTION_LABELS), len(base_index), 3), dtype=np.float32)
        for k, label in enumerate(FACIAL_ACTION_LABELS):
            rows = np.loadtxt(folder / f"{label}.target", ndmin=2)
            index = rows[:, 0].astype(np.int64)
            keep = index < len(ours)
            index, delta = ours[index[keep]], rows[keep, 1:] @ _MAKEHUMAN_TO_ANNY.T
            # Rows on MakeHuman helper geometry (lashes, teeth) have no vertex in Anny's mesh.
            offsets[k, index[index >= 0]] = delta[index >= 0]
        # The targets carry sub-millimetre noise far from the face (shoulders, chest): only the
        # head and neck may move.
        head_bones = np.array([_bone_segment(b) == "head" for b in self.bone_labels])
        head_weight = (self.vertex_bone_weights * head_bones[self.vertex_bone_indices]).sum(1)
        offsets[:, head_weight < 0.5] = 0.0
        return list(FACIAL_ACTION_LABELS), offsets

    def with_expression(self, rest: RestBody, weights: dict[str, float]) -> RestBody:
        """``rest`` with face-unit ``weights`` (label -> weight, usually in [0, 1]) added to its
        vertices; the bones are unchanged, so posing moves the expression with the head."""
        if not weights:
            return rest
        key = ("expression", tuple(sorted((k, float(w)) for k, w in weights.items())))
        if key in rest.derived:
            return rest.derived[key]
        labels, offsets = self.face_units
        unknown = sorted(set(weights) - set(labels))
        if unknown:
            raise ValueError(f"unknown face units {unknown}; Anny's are {', '.join(labels)}")
        delta = np.zeros(offsets.shape[1:], dtype=np.float64)
        for label, weight in weights.items():
            delta += float(weight) * offsets[labels.index(label)]
        torch_rest = dict(rest.torch_rest)
        torch_rest["rest_vertices"] = rest.torch_rest["rest_vertices"] + self._torch.as_tensor(
            delta, dtype=rest.torch_rest["rest_vertices"].dtype)[None]
        out = _read_only(RestBody(dict(rest.phenotype), torch_rest,
                                  torch_rest["rest_vertices"][0].cpu().numpy(), rest.bone_poses))
        rest.derived[key] = out
        return out

    @functools.cached_property
    def eye_coordinates(self) -> np.ndarray:
        """(V, 3) float32 eye-shader coordinates from the neutral template: on each eyeball
        (vertices skinned to ``eye.L`` / ``eye.R``) the vertex's direction from the eyeball's
        centre projected on the plane across its gaze, (x to the person's left, y up) in units
        of the radius, and z = 1; (2, 2, 1) on the back half; 0 off the eyes. The gaze is the
        mean direction of the eyeball's front-most vertices."""
        out = np.zeros((len(self.template_rest), 3), dtype=np.float32)
        for side in ("L", "R"):
            bone = self.bone_labels.index(f"eye.{side}")
            on_eye = ((self.vertex_bone_indices == bone) * self.vertex_bone_weights).sum(1) > 0.5
            points = self.template_rest[on_eye]
            centre = points.mean(axis=0)
            unit = points - centre
            unit /= np.linalg.norm(unit, axis=1, keepdims=True)
            front = unit[np.argsort(unit[:, 1])[:8]]  # the body looks along -Y
            gaze = front.mean(axis=0) / np.linalg.norm(front.mean(axis=0))
            across = np.cross([0.0, 0.0, 1.0], gaze)  # +X for a gaze along -Y
            across /= np.linalg.norm(across)
            up = np.cross(gaze, across)
            coords = np.stack([unit @ across, unit @ up, np.ones(len(unit))], axis=1)
            coords[unit @ gaze <= 0.0, :2] = 2.0
            out[on_eye] = coords
        return out

    def rest(self, phenotype: dict[str, float]) -> RestBody:
        """The rest-pose mesh and bone frames of one phenotype. The last
        :data:`REST_CACHE_SIZE` are kept (placement poses one person hundreds of times): the
        same object comes back, its arrays read-only."""
        key = tuple(sorted((k, float(v)) for k, v in phenotype.items()))
        cached = self._rest_cache.pop(key, None)
        if cached is None:
            torch = self._torch
            with torch.no_grad(), single_thread():
                coeffs = self.model.get_phenotype_blendshape_coefficients(
                    **{k: float(v) for k, v in phenotype.items()})
                out = self.model.get_rest_model(coeffs)
            cached = _read_only(RestBody(dict(phenotype), out,
                                         out["rest_vertices"][0].cpu().numpy(),
                                         out["rest_bone_poses"][0].cpu().numpy()))
            while len(self._rest_cache) >= REST_CACHE_SIZE:
                self._rest_cache.pop(next(iter(self._rest_cache)))
        self._rest_cache[key] = cached  # most recent last
        return cached

    def bone_transforms(self, rest: RestBody, world_rotations: np.ndarray,
                        root_offset: np.ndarray | None = None) -> np.ndarray:
        """(T, B, 3, 4) skinning transforms (rest -> posed) of world rotation deltas
        (T, B, 3, 3): Anny's "world-orient" forward kinematics, each bone turned by its delta
        about its head and its head carried by its parent's transform; the root head moves by
        ``root_offset`` (T, 3)."""
        rotations = np.asarray(world_rotations, dtype=np.float64)
        heads = rest.bone_poses[:, :3, 3]
        root = heads[0] if root_offset is None else heads[0] + np.asarray(root_offset, float)
        # Compiled passes over the bones, the numbers of the numpy products they replaced:
        # G = (delta @ rest orientation) @ rest orientation^T, as Anny computes it, and
        # t_c = T_p h_c - G_c h_c (the head rides on the parent, the bone turns about it).
        turn = bone_turns(rotations, rest.bone_poses[:, :3, :3])
        root_shift = root - turn[:, 0] @ heads[0]
        return skinning_transforms(turn, heads, self._bone_parent_index,
                                   np.ascontiguousarray(root_shift))

    def pose(self, rest: RestBody, world_rotations: np.ndarray,
             root_offset: np.ndarray | None = None) -> PosedBody:
        """Pose ``rest`` with per-bone world rotation deltas (T, B, 3, 3) (rest -> posed, see
        :mod:`datagen.people.retarget`); the root head moves by ``root_offset`` (T, 3). Linear
        blend skinning in float64, equal to Anny's own to float rounding."""
        transforms = self.bone_transforms(rest, world_rotations, root_offset)
        n_frames, n_bones = transforms.shape[:2]
        verts = self._skin(rest, transforms, self._every_vertex)
        joints = np.einsum("kbc,tbic->tki", self._joint_basis(rest), transforms)
        poses = np.empty((n_frames, n_bones, 4, 4))
        poses[..., :3, :] = transforms[..., :3] @ rest.bone_poses[:, :3, :]  # T @ rest pose
        poses[..., :3, 3] += transforms[..., 3]
        poses[..., 3, :] = (0.0, 0.0, 0.0, 1.0)
        return PosedBody(verts, joints, poses)

    def pose_vertices(self, rest: RestBody, world_rotations: np.ndarray,
                      index: np.ndarray) -> np.ndarray:
        """(T, K, 3) the vertices ``index`` (K,) of :meth:`pose` (the same numbers: each
        vertex's blend reads its own row of the skinning weights alone), for fits that follow
        a few vertices (a hand) and would otherwise skin the whole mesh at every step."""
        transforms = self.bone_transforms(rest, world_rotations)
        return self._skin(rest, transforms, np.asarray(index, dtype=np.int64))

    def _skin(self, rest: RestBody, transforms: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """(T, K, 3) the vertices ``rows`` (K,) skinned by ``transforms`` (T, B, 3, 4): one
        compiled pass per vertex over its <= 9 bones, the numbers of the sparse product and
        einsum it replaced (each vertex's blend reads its own row of the weights alone)."""
        weights = self._skin_weights
        return skin_vertices(weights.indptr, weights.indices, weights.data, rows, transforms,
                             rest.vertices.astype(np.float64, copy=False))

    def pose_joints(self, rest: RestBody, world_rotations: np.ndarray,
                    root_offset: np.ndarray | None = None) -> np.ndarray:
        """(T, 23, 3) the COCO-23 keypoints of :meth:`pose` without skinning the mesh: the
        regressor and the skinning are both linear, so per rest body the keypoints' share of
        every bone's rest vertices is summed once (a (23, B, 4) basis) and each pose costs a
        (23, B) x (B, 3, 4) product. Equal to :meth:`pose`'s joints to float rounding."""
        transforms = self.bone_transforms(rest, world_rotations, root_offset)
        return np.einsum("kbc,tbic->tki", self._joint_basis(rest), transforms)

    def _joint_basis(self, rest: RestBody) -> np.ndarray:
        """(23, B, 4): basis[k, b, c] = sum_v regressor[k, v] weight[v, b] rest_h[v, c], the
        rest vertices homogeneous (V, 4); a keypoint is then sum_b transform_b @ basis[k, b]."""
        basis = rest.derived.get("joint_basis")
        if basis is None:
            # One homogeneous coordinate c at a time: (B, V) @ (V, 23) products of the same
            # terms, summed in the same vertex order, as one over the whole (V, 23, 4) array,
            # which costs 5x more to build than the products themselves.
            rest_v = rest.vertices.astype(np.float64)
            weights_t, skin_t = self._keypoint_weights_t, self._skin_weights.T
            basis = np.empty((weights_t.shape[1], skin_t.shape[0], 4))
            for c in range(3):
                basis[:, :, c] = (skin_t @ (weights_t * rest_v[:, c:c + 1])).T
            basis[:, :, 3] = (skin_t @ weights_t).T  # the homogeneous 1
            rest.derived["joint_basis"] = basis
        return basis

    @property
    def phenotype_labels(self) -> list[str]:
        return list(self.model.phenotype_labels)

    def _face_parts(self) -> np.ndarray:
        labels = list(self.model.bone_labels)
        segments = sorted({_bone_segment(b) for b in labels})
        seg_index = np.array([segments.index(_bone_segment(b)) for b in labels])
        bone_idx = self.model.vertex_bone_indices.cpu().numpy()
        bone_w = self.model.vertex_bone_weights.cpu().numpy()
        n_vert = bone_idx.shape[0]
        seg_w = np.zeros((n_vert, len(segments)))
        np.add.at(seg_w, (np.repeat(np.arange(n_vert), bone_idx.shape[1]), seg_index[bone_idx].ravel()),
                  bone_w.ravel())
        face_seg = seg_w[self.faces].sum(axis=1).argmax(axis=1)
        tri = self.template_rest[self.faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        front = normal[:, 1] < 0.0  # the body faces -Y
        left = tri.mean(axis=1)[:, 0] > 0.0
        parts = np.zeros(len(self.faces), dtype=np.int32)
        for s, name in enumerate(segments):
            sel = face_seg == s
            if name == "head":
                parts[sel & left] = 24
                parts[sel & ~left] = 23
            else:
                f_part, b_part = _SEGMENT_PARTS[name]
                parts[sel & front] = f_part
                parts[sel & ~front] = b_part
        return parts

    def standing(self, phenotype: dict[str, float], arm_down_deg: float, elbow_deg: float,
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Vertices (V, 3) and COCO-23 joints (23, 3) of a standing person in Anny's frame,
        translated so the lowest vertex touches z = 0 and the pelvis is above the origin."""
        torch = self._torch
        import roma

        def rot(axis: int, deg: float) -> torch.Tensor:
            vec = torch.zeros(3, dtype=torch.float64)
            vec[axis] = np.deg2rad(deg)
            m = torch.eye(4, dtype=torch.float64)[None]
            m[0, :3, :3] = roma.rotvec_to_rotmat(vec)
            return m

        pose = {
            "upperarm01.L": rot(1, arm_down_deg), "upperarm01.R": rot(1, -arm_down_deg),
            "lowerarm01.L": rot(2, elbow_deg), "lowerarm01.R": rot(2, -elbow_deg),
        }
        with torch.no_grad():
            out = self.model(pose_parameters=pose, phenotype_kwargs=dict(phenotype))
            joints = self.keypoints(out)[0].cpu().numpy()
        verts = out["vertices"][0].cpu().numpy()
        offset = np.array([0.0, 0.0, -verts[:, 2].min()])
        return verts + offset, joints + offset


def _read_only(rest: RestBody) -> RestBody:
    """``rest`` with its arrays read-only: a cached rest body is shared by every caller."""
    rest.vertices.flags.writeable = False
    rest.bone_poses.flags.writeable = False
    return rest


def _parents_before_children(parents: list[int]) -> np.ndarray:
    """(B,) ``parents`` as an index array, checked to list each bone's parent before it (the
    kinematic chain is composed in bone order)."""
    for b, p in enumerate(parents):
        if b > 0 and not 0 <= p < b:
            raise RuntimeError(f"Anny bone {b}: parent {p} not before it")
    return np.asarray(parents, dtype=np.int64)


@functools.lru_cache(maxsize=1)
def body_model() -> BodyModel:
    """The process-wide Anny model (building it costs ~0.5 s once the cache exists)."""
    return BodyModel()
