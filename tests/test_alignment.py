"""Global alignment recovers known cameras from ground-truth pairwise pointmaps with noise."""

import itertools

import numpy as np
import pytest
from synthetic import arc_scene

from training.fusion.alignment import PairPrediction, global_align
from training.fusion.geometry import (
    invert_rigid,
    rotation_angle_deg,
    transform,
    umeyama,
    unproject,
)
from training.fusion.pairs import is_connected, pair_graph

H, W, N = 24, 32, 4


def synthetic_scene(rng):
    """N cameras on an arc looking at the middle (targets jittered), focal 30 px, principal point
    2 px off the image centre (as in the renders), smooth depth maps."""
    return arc_scene(rng, N, W, H, span=2.0, principal_offset=(1.5, -2.0), target_jitter_m=0.2)


def pair_predictions(rng, c2w, K, depth, pairs, noise_m):
    """GT pointmaps of each pair in its first camera's frame, times a random per-pair scale
    (the network's unknown scale), plus Gaussian noise."""
    preds = []
    for i, j in pairs:
        s = rng.uniform(0.7, 1.4)
        to_i = invert_rigid(c2w[i]) @ c2w[j]
        pi = unproject(depth[i], K) * s + rng.normal(0, noise_m, (H, W, 3))
        pj = transform(to_i, unproject(depth[j], K)) * s + rng.normal(0, noise_m, (H, W, 3))
        conf = np.full((H, W), 3.0)
        preds.append(PairPrediction(i, j, pi, pj, conf, conf))
    return preds


@pytest.mark.parametrize("graph", ["complete", "swin"])
def test_alignment_recovers_cameras(graph):
    rng = np.random.default_rng(3)
    c2w, K, depth = synthetic_scene(rng)
    preds = pair_predictions(rng, c2w, K, depth, pair_graph(N, graph, window=1), noise_m=0.01)
    al = global_align(preds, N, iters=200)
    assert np.allclose(al.cam2world[0], np.eye(4), atol=1e-6)  # world = first camera
    # Relative rotations within 0.5 degrees.
    for a, b in itertools.combinations(range(N), 2):
        rel_g = c2w[a, :3, :3].T @ c2w[b, :3, :3]
        rel_p = al.cam2world[a, :3, :3].T @ al.cam2world[b, :3, :3]
        assert rotation_angle_deg(rel_g.T @ rel_p) < 0.5
    # Camera centres within 2 cm (scene ~3 m across) after a similarity fit (the scale is free).
    s, R, t = umeyama(al.cam2world[:, :3, 3], c2w[:, :3, 3])
    err = np.linalg.norm(s * al.cam2world[:, :3, 3] @ R.T + t - c2w[:, :3, 3], axis=1)
    assert err.max() < 0.02, err
    # Focal lengths within 1 %, depth maps within 1 % once the scale is applied.
    assert np.abs(al.K[:, 0, 0] / 30.0 - 1).max() < 0.01
    assert np.abs(al.K[:, :2, 2] - K[:2, 2]).max() < 0.3  # principal point (pixels)
    for n in range(N):
        assert np.median(np.abs(s * al.depth[n] / depth[n] - 1)) < 0.01
    assert al.loss[-1] < al.loss[0]


def test_known_intrinsics_are_kept_and_refine_poses():
    rng = np.random.default_rng(4)
    c2w, K, depth = synthetic_scene(rng)
    preds = pair_predictions(rng, c2w, K, depth, pair_graph(N, "oneref"), noise_m=0.01)
    al = global_align(preds, N, known_K=np.stack([K] * N), iters=100)
    assert np.allclose(al.K, K)
    s, R, t = umeyama(al.cam2world[:, :3, 3], c2w[:, :3, 3])
    assert np.linalg.norm(s * al.cam2world[:, :3, 3] @ R.T + t - c2w[:, :3, 3], axis=1).max() < 0.02


def test_disconnected_pairs_are_refused():
    rng = np.random.default_rng(5)
    c2w, K, depth = synthetic_scene(rng)
    preds = pair_predictions(rng, c2w, K, depth, [(0, 1), (1, 0), (2, 3), (3, 2)], noise_m=0.0)
    with pytest.raises(ValueError, match="do not connect"):
        global_align(preds, N, iters=1)


def test_pair_graphs():
    assert pair_graph(1) == [(0, 0)]
    complete = pair_graph(4)
    assert len(complete) == 12 and len(set(complete)) == 12
    assert sorted(pair_graph(5, "swin", window=1)) == sorted(
        [(i, (i + 1) % 5) for i in range(5)] + [((i + 1) % 5, i) for i in range(5)])
    oneref = pair_graph(4, "oneref", ref=2)
    assert all(2 in p for p in oneref) and len(oneref) == 6
    for kind in ("complete", "swin", "oneref"):
        assert is_connected(6, pair_graph(6, kind))
    assert not is_connected(4, [(0, 1), (2, 3)])
    with pytest.raises(ValueError, match="unknown pair graph"):
        pair_graph(3, "star")
