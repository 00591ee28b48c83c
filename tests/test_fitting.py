"""The Anny fitter recovers a known pose and shape from its own sampled surface points."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from datagen.humans import body_model
from training.fitting import BONE_LIMITS_DEG, AnnyFitter


@pytest.fixture(scope="module")
def fitter():
    return AnnyFitter(body_model())


def sample_person(fitter, rng, n_points=2000):
    """A random pose (+-20 degrees per axis on the fitted bones), phenotype and placement; points
    sampled uniformly on the posed surface with their template coordinates."""
    bm = fitter.body
    rotvecs = torch.tensor(rng.uniform(-0.35, 0.35, (len(fitter.bone_names), 3)))
    phenotype = torch.tensor(rng.uniform(0.3, 0.7, len(fitter.phenotype_labels)))
    with torch.no_grad():
        out = bm.model(pose_parameters=fitter._pose_matrices(rotvecs), phenotype_kwargs=phenotype[None])
        joints, verts = bm.keypoints(out)[0].numpy(), out["vertices"][0].numpy()
    R = Rotation.from_rotvec(rng.normal(0, 1, 3)).as_matrix()
    t = np.array([1.0, 2.0, 0.9])
    verts, joints = verts @ R.T + t, joints @ R.T + t
    F = bm.faces
    area = np.linalg.norm(np.cross(verts[F[:, 1]] - verts[F[:, 0]], verts[F[:, 2]] - verts[F[:, 0]]), axis=1)
    face = rng.choice(len(F), n_points, p=area / area.sum())
    bary = rng.dirichlet([1.0, 1.0, 1.0], n_points)
    points = np.einsum("mk,mkd->md", bary, verts[F[face]])
    template = np.einsum("mk,mkd->md", bary, bm.template[F[face]])
    return points, template, joints


def test_fit_recovers_known_pose_within_2cm(fitter):
    rng = np.random.default_rng(1)
    points, template, joints = sample_person(fitter, rng)
    result = fitter.fit(points, template, iters=(150, 40))
    mpjpe = np.linalg.norm(result.joints - joints, axis=1).mean()
    assert mpjpe < 0.02, mpjpe
    assert result.residual < 0.01
    assert result.vertices.shape == (len(fitter.body.template), 3) and result.joints.shape == (23, 3)
    assert all(0.0 < v < 1.0 for v in result.phenotype.values())
    # Without the pose stages the neutral rigid fit is much worse: the stages do the work.
    rigid = fitter.fit(points, template, iters=(0, 0))
    assert np.linalg.norm(rigid.joints - joints, axis=1).mean() > 2 * mpjpe


def test_joint_limits_bound_the_bone_rotations(fitter):
    rng = np.random.default_rng(2)
    points, template, _ = sample_person(fitter, rng, n_points=600)
    tight = AnnyFitter(fitter.body, bones={b: 5.0 for b in BONE_LIMITS_DEG})
    limited = tight.fit(points, template, iters=(60, 0), limit_weight=100.0)
    free = tight.fit(points, template, iters=(60, 0), limit_weight=0.0)
    limited_deg = np.degrees([np.linalg.norm(r) for r in limited.pose.values()])
    free_deg = np.degrees([np.linalg.norm(r) for r in free.pose.values()])
    assert limited_deg.max() < 8.0, limited_deg.max()
    assert free_deg.max() > 15.0  # the target pose needs more: the limit is what held it


def test_bad_input_is_refused(fitter):
    with pytest.raises(ValueError, match="must be"):
        fitter.fit(np.zeros((5, 2)), np.zeros((5, 3)))
    far = np.full((50, 3), 5.0)  # template coordinates far outside the body
    with pytest.raises(ValueError, match="plausible template"):
        fitter.fit(np.zeros((50, 3)), far)
