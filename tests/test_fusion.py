"""Person-ID association across pairs, semantic fusion and exports."""

import io
import json

import numpy as np
import trimesh

from training.fusion.export import (
    contact_sheet,
    glb_bytes,
    ply_bytes,
    read_glb,
    read_ply,
    write_cameras,
)
from training.fusion.instances import PairInstances, associate, from_logits
from training.fusion.pairs import pair_graph
from training.fusion.semantics import ViewSemantics, fuse_views, label_points

H, W, N = 20, 30, 4


def gt_labels(rng):
    """Three persons as rectangles moving across 4 images (person 3 absent from image 0)."""
    labels = np.zeros((N, H, W), np.uint16)
    for n in range(N):
        labels[n, 2:12, 1 + n:7 + n] = 1
        labels[n, 5:18, 12 + n:18 + n] = 2
        if n > 0:
            labels[n, 10:19, 22:28] = 3
    return labels


def shuffled_pairs(rng, labels, flip=0.02):
    """Per pair: the persons visible in either image as queries in a random order, with 2 % of
    the mask pixels flipped, plus a no-object query."""
    out = []
    for i, j in pair_graph(N):
        pids = [p for p in (1, 2, 3) if (labels[i] == p).any() or (labels[j] == p).any()]
        perm = rng.permutation(len(pids))
        masks_i, masks_j = [], []
        for k in perm:
            for dst, img in ((masks_i, labels[i]), (masks_j, labels[j])):
                m = (img == pids[k]).astype(float)
                noise = rng.random(m.shape) < flip
                dst.append(np.where(noise, 1 - m, m))
        # logits as the model would give them: +-6 mask logits, a rejected extra query
        inst_masks = np.stack([np.stack([mi, mj]) for mi, mj in zip(masks_i, masks_j)]) * 12 - 6
        inst_masks = np.concatenate([inst_masks, np.zeros((1, 2, H, W))])
        inst_logits = np.array([[3.0, -3.0]] * len(pids) + [[-3.0, 3.0]])
        out.append((from_logits(i, j, inst_logits, inst_masks), [pids[k] for k in perm]))
    return out


def test_association_recovers_ids_from_shuffled_queries():
    rng = np.random.default_rng(0)
    labels = gt_labels(rng)
    pairs = shuffled_pairs(rng, labels)
    assoc = associate([p for p, _ in pairs], N, (H, W))
    assert assoc.prob.shape[0] == 3
    # One bijection predicted ID -> true ID over all images, and every pixel follows it.
    mapping = {}
    for pid in (1, 2, 3):
        true = labels[assoc.labels == pid]
        values, counts = np.unique(true, return_counts=True)
        mapping[pid] = int(values[counts.argmax()])
    assert sorted(mapping.values()) == [1, 2, 3]
    remapped = np.vectorize(lambda v: mapping.get(int(v), 0))(assoc.labels)
    assert (remapped == labels).mean() > 0.99
    # Each pair's shuffled queries got the person they show.
    for e, (_, truth) in enumerate(pairs):
        assert [mapping[g] for g in assoc.assignment[e]] == truth


def test_association_drops_rejected_queries_and_handles_no_people():
    inst_logits = np.array([[-4.0, 4.0]])
    det = from_logits(0, 1, inst_logits, np.zeros((1, 2, H, W)))
    assert len(det.scores) == 0
    assoc = associate([det], 2, (H, W))
    assert assoc.labels.shape == (2, H, W) and not assoc.labels.any()


def test_association_splits_different_people():
    a = np.zeros((1, H, W)); a[0, :5, :5] = 1
    b = np.zeros((1, H, W)); b[0, 10:, 10:] = 1
    p1 = PairInstances(0, 1, np.array([0.9]), a, a)
    p2 = PairInstances(0, 1, np.array([0.9]), b, b)
    assoc = associate([p1, p2], 2, (H, W))
    assert set(np.unique(assoc.labels)) == {0, 1, 2}


def test_semantic_fusion_is_confidence_weighted():
    dp_a, dp_b = np.full((H, W, 3), 0.2), np.full((H, W, 3), 0.8)
    preds = [ViewSemantics(0, dp_a, np.full((H, W), 0.9), np.full((H, W), 3.0)),
             ViewSemantics(0, dp_b, np.full((H, W), 0.3), np.full((H, W), 1.0)),
             ViewSemantics(1, dp_b, np.full((H, W), 0.1), np.full((H, W), 2.0))]
    dp, body = fuse_views(preds, 2)
    assert np.allclose(dp[0], 0.35) and np.allclose(body[0], 0.75)
    assert np.allclose(dp[1], 0.8) and np.allclose(body[1], 0.1)


def _points():
    rng = np.random.default_rng(1)
    labels = np.zeros((2, H, W), np.uint16)
    labels[:, 5:10, 5:10] = 2
    body = np.where(labels > 0, 0.9, 0.1)
    return label_points(rng.normal(size=(2, H, W, 3)), rng.integers(0, 255, (2, H, W, 3)).astype(np.uint8),
                        rng.uniform(1, 5, (2, H, W)), labels, body, rng.uniform(0, 1, (2, H, W, 3)), min_conf=2.0)


def test_labelled_points_and_ply_glb_round_trip(tmp_path):
    pts = _points()
    assert 0 < len(pts) < 2 * H * W and (pts.conf >= 2.0).all()
    assert (pts.template[~pts.body] == 0).all() and (pts.person[pts.body] == 2).all()
    ply = read_ply(ply_bytes(pts))
    raw = trimesh.load(io.BytesIO(ply_bytes(pts)), file_type="ply").metadata["_ply_raw"]["vertex"]["data"]
    assert (raw["person_id"] == pts.person).all()  # a third-party reader sees the attributes too
    assert np.allclose(ply["x"], pts.xyz[:, 0], atol=1e-6) and (ply["person_id"] == pts.person).all()
    assert np.allclose(np.stack([ply["tx"], ply["ty"], ply["tz"]], 1), pts.template)
    gltf, attrs = read_glb(glb_bytes(pts))
    assert gltf["meshes"][0]["primitives"][0]["mode"] == 0
    assert np.allclose(attrs["POSITION"], pts.xyz, atol=1e-6)
    assert (attrs["COLOR_0"] == pts.rgb).all() and (attrs["_PERSON_ID"] == pts.person).all()
    assert (attrs["_BODY"] == pts.body).all() and np.allclose(attrs["_TEMPLATE"], pts.template)
    scene = trimesh.load(io.BytesIO(glb_bytes(pts)), file_type="glb")  # a third-party reader agrees
    loaded = next(iter(scene.geometry.values()))
    assert np.allclose(np.sort(loaded.vertices[:, 0]), np.sort(pts.xyz[:, 0]), atol=1e-5)


def test_cameras_json_and_contact_sheet(tmp_path):
    K = np.stack([np.eye(3)] * 2)
    c2w = np.stack([np.eye(4)] * 2)
    path = write_cameras(tmp_path / "cameras.json", ["a", "b"], K, c2w, (H, W))
    data = json.loads(path.read_text())
    assert [v["name"] for v in data["views"]] == ["a", "b"] and data["views"][1]["width"] == W
    sheet = contact_sheet(np.zeros((2, H, W, 3), np.uint8), np.ones((2, H, W)), np.full((2, H, W), 2.0),
                          np.ones((2, H, W), np.uint16), np.ones((2, H, W)), np.full((2, H, W, 3), 0.5))
    assert sheet.size == (6 * W, 14 + 2 * (H + 2))
