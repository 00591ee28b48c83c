"""The inference pipeline (pairs -> alignment -> fusion -> exports) with a stand-in network that
returns ground-truth-derived predictions in the model's output contract
(:class:`training.fusion.oracle.OracleModel`, queries shuffled per pair): this tests the fusion,
not the network."""

import json

import numpy as np
from PIL import Image
from synthetic import arc_scene

from training.fusion.export import read_glb, read_ply
from training.fusion.geometry import umeyama
from training.fusion.oracle import OracleModel
from training.infer import load_images, reconstruct, write_reconstruction

H, W, N, Q = 24, 32, 4, 5


def synthetic_scene(rng):
    """Arc cameras and smooth depth (:func:`synthetic.arc_scene`) with three persons as moving
    rectangles, person 3 hidden in image 1; DensePose random on the persons."""
    c2w, K, depth = arc_scene(rng, N, W, H)
    inst = np.zeros((N, H, W), np.int64)
    for n in range(N):
        inst[n, 3:15, 2 + n:9 + n] = 1
        inst[n, 8:22, 14 + n:20 + n] = 2
        inst[n, 12:20, 24:30] = 3 if n != 1 else 0  # person 3 hidden in image 1
    dp = np.where((inst > 0)[..., None], rng.uniform(0, 1, (N, H, W, 3)), 0.0)
    return c2w, K, depth, inst, dp


def test_reconstruct_and_export_with_stand_in_network(tmp_path):
    rng = np.random.default_rng(0)
    c2w, K, depth, inst, dp = synthetic_scene(rng)
    names = [f"cam{k}" for k in range(N)]
    rgb = rng.integers(0, 255, (N, H, W, 3)).astype(np.uint8)
    model = OracleModel(names, depth, np.stack([K] * N), c2w, inst, inst > 0, dp, queries=Q)
    rec = reconstruct(model, rgb, names, batch_size=5, align_iters=100, fit=False)
    assert set(rec.timings) == {"pairs", "alignment", "fusion", "fitting", "total"}
    # Cameras: exact predictions -> centres within 1 cm after a similarity fit, focal within 1 %.
    s, R, t = umeyama(rec.alignment.cam2world[:, :3, 3], c2w[:, :3, 3])
    assert np.linalg.norm(s * rec.alignment.cam2world[:, :3, 3] @ R.T + t - c2w[:, :3, 3], axis=1).max() < 0.01
    assert np.abs(rec.alignment.K[:, 0, 0] / 30 - 1).max() < 0.01
    # Persons: three IDs, one consistent relabelling of the truth in every image.
    labels = rec.association.labels
    mapping = {int(p): int(np.bincount(inst[labels == p]).argmax()) for p in np.unique(labels) if p}
    assert sorted(mapping.values()) == [1, 2, 3]
    assert (np.vectorize(lambda v: mapping.get(int(v), 0))(labels) == inst).all()
    # DensePose fused from identical predictions is the prediction, on body points only.
    assert np.allclose(rec.densepose, dp, atol=1e-5)
    assert rec.points.body.sum() == (inst > 0).sum() and len(rec.points) == N * H * W
    paths = write_reconstruction(rec, tmp_path)
    assert {p.name for p in paths} >= {"points.ply", "points.glb", "cameras.json", "views.png", "persons.json"}
    ply = read_ply((tmp_path / "points.ply").read_bytes())
    assert len(ply) == N * H * W and set(np.unique(ply["person_id"])) == {0, 1, 2, 3}
    _, attrs = read_glb((tmp_path / "points.glb").read_bytes())
    assert (attrs["_PERSON_ID"] == ply["person_id"]).all()
    cams = json.loads((tmp_path / "cameras.json").read_text())
    assert np.allclose(cams["views"][0]["cam2world"], np.eye(4), atol=1e-6)
    assert Image.open(tmp_path / "views.png").size[1] > N * H


def test_load_images_resizes_like_the_loader(tmp_path):
    path = tmp_path / "a.png"
    Image.fromarray(np.zeros((60, 100, 3), np.uint8)).save(path)
    K = np.array([[50.0, 0, 49.5], [0, 50.0, 29.5], [0, 0, 1]])
    rgb, Ks = load_images([path], (56, 28), [K])
    assert rgb.shape == (1, 28, 56, 3)
    # Scale 0.56 to cover 56 wide (100 -> 56, 60 -> 34), then a 3-row centre crop.
    assert np.isclose(Ks[0, 0, 0], 50 * 0.56) and np.isclose(Ks[0, 0, 2], (56 - 1) / 2, atol=0.3)
