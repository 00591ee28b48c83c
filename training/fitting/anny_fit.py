"""Fit the Anny body model to a person's fused 3D points (the paper's SMPL fitting, with a free
body model).

Data term: every body point carries a predicted DensePose template coordinate, i.e. a location on
Anny's rest-pose neutral template (``datagen.humans``). That location is snapped to the closest
point of the template surface (a face and barycentric weights), and the same barycentric point of
the *posed, shaped* mesh is pulled towards the 3D point (Charbonnier distance, robust to stray
points). Unknowns: a global rotation and translation, rotations of the main body bones (fingers,
toes and eyes stay at rest) and the six phenotype values. Prior: a quadratic regulariser on the
bone rotations and joint limits (a penalty on each bone's rotation angle beyond a per-bone limit),
plus a weak pull of the phenotype to its mean.

Stages: (0) rigid Umeyama fit of the neutral template; (1) global transform + pose with the
phenotype fixed (the rest shape is computed once); (2) everything together.
Output: the fitted mesh and Anny's COCO-23 keypoints, in the points' frame.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import roma
import torch
import trimesh

from datagen.humans import TEMPLATE_BOX, BodyModel, body_model
from training.fusion.geometry import umeyama

# Bone -> rotation-angle limit (degrees): the joint-limit prior. Twist bones (…02) are limited
# like their parents; the root is not posed (the global transform moves the body).
BONE_LIMITS_DEG = {
    "pelvis.L": 20, "pelvis.R": 20,
    "upperleg01.L": 120, "upperleg01.R": 120, "upperleg02.L": 45, "upperleg02.R": 45,
    "lowerleg01.L": 150, "lowerleg01.R": 150, "lowerleg02.L": 30, "lowerleg02.R": 30,
    "foot.L": 50, "foot.R": 50,
    "spine05": 30, "spine04": 30, "spine03": 30, "spine02": 30, "spine01": 30,
    "clavicle.L": 25, "clavicle.R": 25, "shoulder01.L": 40, "shoulder01.R": 40,
    "upperarm01.L": 130, "upperarm01.R": 130, "upperarm02.L": 60, "upperarm02.R": 60,
    "lowerarm01.L": 150, "lowerarm01.R": 150, "lowerarm02.L": 60, "lowerarm02.R": 60,
    "wrist.L": 70, "wrist.R": 70,
    "neck01": 40, "neck02": 40, "neck03": 40, "head": 50,
}


@dataclasses.dataclass
class FitResult:
    """``joints`` (23, 3) COCO-23 keypoints; ``vertices`` (V, 3); ``faces`` (F, 3); ``rotation``
    (3, 3) and ``translation`` (3,) global transform; ``pose`` bone -> rotation vector (3,);
    ``phenotype`` label -> value; ``residual`` mean point-to-surface-correspondence distance (m);
    ``loss`` per-iteration losses."""

    joints: np.ndarray
    vertices: np.ndarray
    faces: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    pose: dict[str, np.ndarray]
    phenotype: dict[str, float]
    residual: float
    loss: list[float]

    def mesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, process=False)


class AnnyFitter:
    """Fits Anny to points with template coordinates. Build once, fit many persons."""

    def __init__(self, body: BodyModel | None = None, bones: dict[str, float] | None = None) -> None:
        self.body = body if body is not None else body_model()
        model = self.body.model
        self.dtype = model.dtype
        labels = list(model.bone_labels)
        limits = BONE_LIMITS_DEG if bones is None else bones
        missing = [b for b in limits if b not in labels]
        if missing:
            raise ValueError(f"Anny has no bone(s) {', '.join(missing)}")
        self.n_bones = len(labels)
        self.bone_names = list(limits)
        self.bone_index = torch.tensor([labels.index(b) for b in self.bone_names])
        self.limits = torch.tensor(np.radians([limits[b] for b in self.bone_names]), dtype=self.dtype)
        self.phenotype_labels = list(model.phenotype_labels)
        lo, hi = np.array(TEMPLATE_BOX["min"]), np.array(TEMPLATE_BOX["max"])
        self._lo, self._extent = lo, hi - lo
        self.template_mesh = trimesh.Trimesh(self.body.template_rest, self.body.faces, process=False)
        self.faces_t = torch.from_numpy(self.body.faces.astype(np.int64))

    # ------------------------------------------------------------------ correspondences
    def correspondences(self, template: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Template coordinates (M, 3) in [0, 1] -> closest template-surface points: face index
        (M,), barycentric weights (M, 3) and the distance (M,) in metres from the coordinate."""
        pts = self._lo + np.asarray(template, np.float64) * self._extent
        closest, dist, face = trimesh.proximity.closest_point(self.template_mesh, pts)
        tri = self.body.template_rest[self.body.faces[face]]
        bary = trimesh.triangles.points_to_barycentric(tri, closest)
        return face.astype(np.int64), np.clip(bary, 0.0, 1.0), dist

    # ------------------------------------------------------------------ model evaluation
    def _pose_matrices(self, rotvecs: torch.Tensor) -> torch.Tensor:
        """Rotation vectors (J_fit, 3) of the fitted bones -> Anny pose parameters (1, J, 4, 4)."""
        R = torch.eye(3, dtype=self.dtype).repeat(self.n_bones, 1, 1)
        R = R.index_copy(0, self.bone_index, roma.rotvec_to_rotmat(rotvecs))
        P = torch.eye(4, dtype=self.dtype).repeat(self.n_bones, 1, 1)
        P = torch.cat([torch.cat([R, P[:, :3, 3:]], dim=2), P[:, 3:]], dim=1)
        return P[None]

    def _posed(self, rotvecs: torch.Tensor, rest: dict[str, torch.Tensor] | None,
               phenotype: torch.Tensor | None) -> dict[str, torch.Tensor]:
        model = self.body.model
        P = self._pose_matrices(rotvecs)
        if rest is not None:  # phenotype fixed: reuse the rest shape
            bone_transforms, _ = model.get_bone_transforms(P, rest["rest_bone_poses"])
            return {"vertices": model.get_skinned_vertices(rest["rest_vertices"], bone_transforms)}
        return model(pose_parameters=P, phenotype_kwargs=phenotype[None])

    # ------------------------------------------------------------------ fitting
    def fit(self, points: np.ndarray, template: np.ndarray, weights: np.ndarray | None = None,
            iters: tuple[int, int] = (150, 40), lr: float = 0.03, pose_weight: float = 1e-3,
            limit_weight: float = 10.0, shape_weight: float = 1e-3, charbonnier_m: float = 0.01,
            max_snap_m: float = 0.05, max_points: int = 2000, rng: np.random.Generator | None = None,
            num_threads: int | None = 1) -> FitResult:
        """Fit to ``points`` (M, 3) with template coordinates ``template`` (M, 3) in [0, 1] and
        optional per-point ``weights`` (M,). ``iters`` = (pose stage, joint stage) Adam steps.
        Points whose template coordinate is more than ``max_snap_m`` from the template surface are
        ignored (not a plausible body location). At most ``max_points`` points are used, a random
        subset drawn from ``rng`` (default: a generator seeded 0, so fits are repeatable). ``num_threads``: torch threads while fitting
        (restored after; small tensors, see :func:`training.fusion.alignment.global_align`)."""
        previous = torch.get_num_threads()
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        try:
            points, template = np.asarray(points, np.float64), np.asarray(template, np.float64)
            if len(points) > max_points:
                pick = np.sort((rng or np.random.default_rng(0)).choice(len(points), max_points, replace=False))
                points, template = points[pick], template[pick]
                weights = None if weights is None else np.asarray(weights)[pick]
            return self._fit(points, template, weights, iters, lr, pose_weight, limit_weight,
                             shape_weight, charbonnier_m, max_snap_m)
        finally:
            torch.set_num_threads(previous)

    def _fit(self, points, template, weights, iters, lr, pose_weight, limit_weight, shape_weight,
             charbonnier_m, max_snap_m) -> FitResult:
        points = np.asarray(points, np.float64)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) != len(template):
            raise ValueError(f"fit: points {points.shape} and template {np.shape(template)} must be (M, 3)")
        face, bary, dist = self.correspondences(template)
        keep = dist <= max_snap_m
        if keep.sum() < 10:
            raise ValueError(f"fit: only {int(keep.sum())} points have a plausible template coordinate")
        points, face, bary = points[keep], face[keep], bary[keep]
        w = np.ones(len(points)) if weights is None else np.asarray(weights, np.float64)[keep]
        # Stage 0: rigid fit of the neutral template points.
        rest_pts = np.einsum("mk,mkd->md", bary, self.body.template_rest[self.body.faces[face]])
        _, R0, t0 = umeyama(rest_pts, points, w, with_scale=False)

        dt = self.dtype
        target = torch.tensor(points, dtype=dt)
        wt = torch.tensor(w / w.sum(), dtype=dt)
        fidx = self.faces_t[torch.from_numpy(face)]  # M x 3 vertex indices
        bary_t = torch.tensor(bary, dtype=dt)
        R0_t = torch.tensor(R0, dtype=dt)
        glob_rot = torch.zeros(3, dtype=dt, requires_grad=True)
        glob_t = torch.tensor(t0, dtype=dt, requires_grad=True)
        rotvecs = torch.zeros(len(self.bone_names), 3, dtype=dt, requires_grad=True)
        pheno_logit = torch.zeros(len(self.phenotype_labels), dtype=dt, requires_grad=True)  # sigmoid -> 0.5
        model = self.body.model
        with torch.no_grad():
            rest = model(phenotype_kwargs={k: 0.5 for k in self.phenotype_labels})
        losses: list[float] = []

        def objective(rest_or_none) -> tuple[torch.Tensor, torch.Tensor]:
            out = self._posed(rotvecs, rest_or_none, torch.sigmoid(pheno_logit))
            verts = out["vertices"][0]
            R = R0_t @ roma.rotvec_to_rotmat(glob_rot)
            verts_w = verts @ R.T + glob_t
            surf = (bary_t[..., None] * verts_w[fidx]).sum(dim=1)  # M x 3
            d2 = ((surf - target) ** 2).sum(dim=-1)
            data = (wt * (torch.sqrt(d2 + charbonnier_m ** 2) - charbonnier_m)).sum()
            angle = rotvecs.norm(dim=-1)
            prior = pose_weight * (rotvecs ** 2).sum() + limit_weight * (torch.relu(angle - self.limits) ** 2).sum()
            shape = shape_weight * (torch.sigmoid(pheno_logit) - 0.5).pow(2).sum()
            return data + prior + shape, torch.sqrt(d2).detach()

        stages = [(iters[0], [glob_rot, glob_t, rotvecs], rest), (iters[1], [glob_rot, glob_t, rotvecs, pheno_logit], None)]
        for n_iter, params, rest_or_none in stages:
            if n_iter <= 0:
                continue
            opt = torch.optim.Adam(params, lr=lr)
            sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=n_iter, eta_min=lr * 0.05)
            for _ in range(n_iter):
                opt.zero_grad()
                loss, _ = objective(rest_or_none)
                loss.backward()
                opt.step()
                sched.step()
                losses.append(float(loss.detach()))
        with torch.no_grad():
            phen = torch.sigmoid(pheno_logit)
            out = model(pose_parameters=self._pose_matrices(rotvecs), phenotype_kwargs=phen[None])
            joints = self.body.keypoints(out)[0]
            R = R0_t @ roma.rotvec_to_rotmat(glob_rot)
            verts_w = (out["vertices"][0] @ R.T + glob_t).numpy()
            joints_w = (joints @ R.T + glob_t).numpy()
            _, resid = objective(None) if iters[1] > 0 else objective(rest)
        return FitResult(
            joints=joints_w, vertices=verts_w, faces=self.body.faces.copy(), rotation=R.numpy(),
            translation=glob_t.detach().numpy().copy(),
            pose={b: rotvecs[k].detach().numpy().copy() for k, b in enumerate(self.bone_names)},
            phenotype={k: float(v) for k, v in zip(self.phenotype_labels, phen)},
            residual=float(resid.mean()), loss=losses)
