"""The map-style dataset in dust3r's / mast3r's view-list format: keys, shapes and dtypes, the sky
convention, MASt3R's correspondence rule, portrait views, the batched sampler and collate, and
the losses consuming a batch. With a reference work tree (naver/mast3r with its dust3r
submodule, path in HAMGEN_REFERENCE_TREE) their ``loss_of_one_batch`` and criterion run on it too."""

from __future__ import annotations

import importlib
import os
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import torch
from synthetic import NATIVE, ray_hits, write_dataset
from torch.utils.data import DataLoader

from training.data.dust3r_dataset import BatchedPairSampler, HamgenPairs
from training.losses import HAMSt3RLoss, LossConfig

# dust3r's loss_of_one_batch moves every other key to the device
IGNORED_BY_DUST3R = {"depthmap", "dataset", "label", "instance", "idx", "true_shape", "rng"}


@pytest.fixture(scope="module")
def pairs(synthetic_dataset) -> HamgenPairs:
    return HamgenPairs(synthetic_dataset, resolution=[NATIVE, (112, 84)], n_corres=256, nneg=0.5, seed=5)


def test_views_have_dust3rs_keys_shapes_and_dtypes(pairs):
    assert len(pairs) == 4 * 4  # 4 scenes of 3 views: pairs_per_scene=4 of their 6 ordered pairs each
    views = pairs[3, 1]
    assert isinstance(views, list) and len(views) == 2
    w, h = 112, 84
    for v, view in enumerate(views):
        assert isinstance(view["img"], torch.Tensor) and view["img"].dtype == torch.float32
        assert view["img"].shape == (3, h, w) and -1 <= float(view["img"].min()) <= float(view["img"].max()) <= 1
        for key, dtype, shape in (("depthmap", np.float32, (h, w)), ("camera_pose", np.float32, (4, 4)),
                                  ("camera_intrinsics", np.float32, (3, 3)), ("pts3d", np.float32, (h, w, 3)),
                                  ("valid_mask", np.bool_, (h, w)), ("sky_mask", np.bool_, (h, w)),
                                  ("true_shape", np.int32, (2,)), ("corres", np.int64, (256, 2)),
                                  ("instances", np.int64, (h, w)), ("body_mask", np.bool_, (h, w)),
                                  ("densepose", np.float32, (h, w, 3))):
            assert isinstance(view[key], np.ndarray) and view[key].dtype == dtype and view[key].shape == shape, key
        assert view["true_shape"].tolist() == [h, w]
        assert view["idx"] == (3, 1, v)
        assert all(isinstance(view[k], str) for k in ("instance", "label", "dataset"))
        assert view["dataset"] == "synthetic" and view["label"].startswith("synthetic/scene-")
        assert isinstance(view["rng"], int) and view["is_metric_scale"] is True
        assert "supervise" not in view and "rng_seed" not in view  # would break dust3r's .to(device)
    assert views[0]["valid_corres"].dtype == np.bool_ and views[0]["valid_corres"].shape == (256,)
    assert views[0]["valid_corres"] is views[1]["valid_corres"]
    assert views[0]["instance"] != views[1]["instance"] and views[0]["label"] == views[1]["label"]


def test_pointmaps_are_the_depth_unprojected(pairs):
    view = pairs[0, 0][0]
    K, T, d = view["camera_intrinsics"].astype(np.float64), view["camera_pose"].astype(np.float64), view["depthmap"]
    v, u = np.nonzero(view["valid_mask"])
    cam = np.stack([(u - K[0, 2]) / K[0, 0] * d[v, u], (v - K[1, 2]) / K[1, 1] * d[v, u], d[v, u]], -1)
    np.testing.assert_allclose(cam @ T[:3, :3].T + T[:3, 3], view["pts3d"][v, u], atol=1e-4)
    assert np.array_equal(view["valid_mask"], d > 0)


def test_sky_is_every_ray_that_hits_nothing(pairs):
    """The open-top room: the rays through the missing ceiling hit nothing, depth 0, and exactly
    those are sky (at the native size the crop is the identity, so the analytic cast applies)."""
    found = 0
    for idx in range(len(pairs)):
        for view in pairs[idx, 0]:
            depth, _, _ = ray_hits(view["camera_intrinsics"].astype(np.float64),
                                   view["camera_pose"].astype(np.float64), *NATIVE)
            assert np.array_equal(view["sky_mask"], depth == 0)
            assert not (view["sky_mask"] & view["valid_mask"]).any()
            found += int(view["sky_mask"].sum())
    assert found > 0


def test_correspondences_follow_mast3rs_rule(pairs):
    v1, v2 = pairs[1, 1]
    c1, c2, valid = v1["corres"], v2["corres"], v1["valid_corres"]
    assert valid.sum() == 128  # n_corres * (1 - nneg): the box views share far more pixels than that

    def project(view, pts):
        K, T = view["camera_intrinsics"].astype(np.float64), view["camera_pose"].astype(np.float64)
        cam = (pts - T[:3, 3]) @ T[:3, :3]
        return np.rint(np.stack([K[0, 0] * cam[:, 0] / cam[:, 2] + K[0, 2],
                                 K[1, 1] * cam[:, 1] / cam[:, 2] + K[1, 2]], -1)).astype(np.int64)

    p1 = v1["pts3d"][c1[valid, 1], c1[valid, 0]].astype(np.float64)
    p2 = v2["pts3d"][c2[valid, 1], c2[valid, 0]].astype(np.float64)
    for got, want in ((project(v2, p1), c2[valid]), (project(v1, p2), c1[valid])):
        # each projects onto the other (float32 rounding may move a pixel centre's tie)
        assert np.abs(got - want).max() <= 1 and (got == want).all(1).mean() > 0.95
    assert np.abs(p1 - p2).max() < 0.05  # the same surface point, up to a pixel
    # the negatives are pixels without a reciprocal partner, no two alike
    neg1 = c1[~valid]
    assert len({tuple(x) for x in neg1}) == len(neg1) == 128
    assert not {tuple(x) for x in neg1} & {tuple(x) for x in c1[valid]}


def test_seeded_items_repeat(pairs):
    a, b = pairs[2, 0], pairs[2, 0]
    for va, vb in zip(a, b, strict=True):
        assert va["rng"] == vb["rng"]
        assert np.array_equal(va["corres"], vb["corres"]) and torch.equal(va["img"], vb["img"])
    assert pairs[3, 0][0]["rng"] != a[0]["rng"]
    again = HamgenPairs(pairs.index.root, resolution=pairs._resolutions, n_corres=256, nneg=0.5, seed=5)
    assert np.array_equal(again[2, 0][0]["corres"], a[0]["corres"])  # another instance (a worker) agrees
    again.set_epoch(1)
    assert not np.array_equal(again[2, 0][0]["corres"], a[0]["corres"])  # a new epoch draws anew


def test_without_corres_mast3rs_placeholder(synthetic_dataset):
    view = HamgenPairs(synthetic_dataset, resolution=NATIVE, people=False)[0][0]
    assert view["corres"].shape == (0, 2) and view["corres"].dtype == np.float32
    assert "valid_corres" not in view and "instances" not in view
    with pytest.raises(ValueError, match="width >= height"):
        HamgenPairs(synthetic_dataset, resolution=(84, 112))


def test_portrait_views_are_stored_landscape(tmp_path):
    root = write_dataset(tmp_path / "portrait", n_shards=1, per_shard=1, size=(112, 168))
    ds = HamgenPairs(root, resolution=(168, 112), n_corres=64, seed=3)
    v1, v2 = ds[0]
    assert v1["true_shape"].tolist() == [168, 112]  # the real (portrait) shape
    assert v1["img"].shape == (3, 112, 168) and v1["depthmap"].shape == (112, 168)
    assert v1["pts3d"].shape == (112, 168, 3) and v1["sky_mask"].shape == (112, 168)
    K = v1["camera_intrinsics"]
    assert K[0, 0] == 0 and K[1, 1] == 0 and K[0, 1] > 0  # rows 0 and 1 swapped, as dust3r's
    # corres address the transposed maps: both ends of a correspondence are one surface point
    valid = v1["valid_corres"]
    c1, c2 = v1["corres"][valid], v2["corres"][valid]
    assert c1[:, 0].max() < 168 and c1[:, 1].max() < 112
    p1, p2 = v1["pts3d"][c1[:, 1], c1[:, 0]], v2["pts3d"][c2[:, 1], c2[:, 0]]
    assert len(c1) == 64 and np.abs(p1 - p2).max() < 0.05


def test_batched_sampler_keeps_one_aspect_ratio_per_batch():
    s = BatchedPairSampler(40, 4, 3, seed=1)
    items = list(s)
    assert len(items) == len(s) == 40 and sorted(i for i, _ in items) == list(range(40))
    for k in range(0, 40, 4):
        assert len({a for _, a in items[k:k + 4]}) == 1
    s.set_epoch(1)
    assert list(s) != items
    ranks = [list(BatchedPairSampler(42, 4, 3, world_size=2, rank=r, seed=1)) for r in range(2)]
    assert len(ranks[0]) == len(ranks[1]) == 20  # 42 -> 40: whole batches for every process
    assert not {i for i, _ in ranks[0]} & {i for i, _ in ranks[1]}


def collated_batch(pairs: HamgenPairs, batch_size: int = 3):
    loader = DataLoader(pairs, batch_size=batch_size, sampler=pairs.make_sampler(batch_size, seed=2), drop_last=True)
    return next(iter(loader))


def fake_predictions(view1: dict, view2: dict) -> tuple[dict, dict]:
    """The ground truth in view 1's frame, scaled, with confidences and descriptors."""
    w2c = torch.linalg.inv(view1["camera_pose"].double())

    def in1(pts):
        return (torch.einsum("bij,bhwj->bhwi", w2c[:, :3, :3], pts.double()) + w2c[:, None, None, :3, 3]).float()

    g = torch.Generator().manual_seed(0)
    preds = []
    for view, key in ((view1, "pts3d"), (view2, "pts3d_in_other_view")):
        b, h, w = view["depthmap"].shape
        preds.append({key: 1.2 * in1(view["pts3d"]), "conf": 1 + torch.rand((b, h, w), generator=g),
                      "desc": torch.nn.functional.normalize(torch.randn((b, h, w, 8), generator=g), dim=-1),
                      "desc_conf": 1 + torch.rand((b, h, w), generator=g)})
    return preds[0], preds[1]


def test_collated_batches_go_to_the_device_and_into_the_losses(pairs):
    view1, view2 = collated_batch(pairs)
    shapes = {tuple(view1["img"].shape), tuple(view2["img"].shape)}
    assert len(shapes) == 1 and next(iter(shapes))[0] == 3  # one aspect ratio per batch
    assert view1["true_shape"].dtype == torch.int32 and view1["true_shape"].shape == (3, 2)
    assert view1["corres"].dtype == torch.int64 and view1["valid_corres"].dtype == torch.bool
    assert isinstance(view1["idx"], list) and len(view1["idx"]) == 3
    for view in (view1, view2):  # what loss_of_one_batch does to every key it does not ignore
        for key, value in view.items():
            if key not in IGNORED_BY_DUST3R:
                view[key] = value.to("cpu", non_blocking=True)
    pred1, pred2 = fake_predictions(view1, view2)
    cfg = {"metric_scale": True, "sky_loss_value": 2.0, "lambda_seg": 0.0, "lambda_dp": 0.0, "lambda_mask": 0.0}
    total, det = HAMSt3RLoss(LossConfig(reduction="pooled", **cfg))(view1, view2, pred1, pred2)
    assert torch.isfinite(total) and det["matches"] == float(view1["valid_corres"].sum()) / 3
    per, _ = HAMSt3RLoss(LossConfig(**cfg))(view1, view2, pred1, pred2)
    assert torch.isfinite(per)


def reference_tree() -> Path | None:
    root = os.environ.get("HAMGEN_REFERENCE_TREE")
    if not root or not (Path(root) / "mast3r" / "losses.py").is_file() \
            or not (Path(root) / "dust3r" / "dust3r" / "inference.py").is_file():
        return None
    return Path(root)


@pytest.mark.skipif(reference_tree() is None,
                    reason="no reference work tree: set HAMGEN_REFERENCE_TREE to naver/mast3r with its dust3r submodule")
def test_their_loss_of_one_batch_trains_on_it(pairs, monkeypatch):
    root = reference_tree()
    monkeypatch.syspath_prepend(str(root / "dust3r"))
    monkeypatch.syspath_prepend(str(root))
    if importlib.util.find_spec("sklearn") is None:  # only their APLoss needs it
        stub = types.ModuleType("sklearn.metrics")
        stub.average_precision_score = None
        monkeypatch.setitem(sys.modules, "sklearn", types.ModuleType("sklearn"))
        monkeypatch.setitem(sys.modules, "sklearn.metrics", stub)
    inference = importlib.import_module("dust3r.inference")
    dlosses = importlib.import_module("dust3r.losses")
    mlosses = importlib.import_module("mast3r.losses")
    criterion = (mlosses.ConfLoss(mlosses.Regr3D(dlosses.L21, norm_mode="?avg_dis"), alpha=0.2)
                 + 0.075 * mlosses.ConfMatchingLoss(mlosses.MatchingLoss(
                     mlosses.InfoNCE(mode="proper", temperature=0.05), negatives_padding=0, blocksize=8192),
                     alpha=10.0, confmode="mean"))

    class GroundTruthModel(torch.nn.Module):
        def forward(self, view1, view2):
            return fake_predictions(view1, view2)

    # as their train_one_epoch calls it: both orders of every pair in one batch
    out = inference.loss_of_one_batch(collated_batch(pairs), GroundTruthModel(), criterion, "cpu",
                                      symmetrize_batch=True)
    theirs, _ = out["loss"]
    assert out["view1"]["img"].shape[0] == 6 and torch.isfinite(theirs)
    ours, _ = HAMSt3RLoss(LossConfig(reduction="pooled", metric_scale=True, sky_loss_value=2.0, lambda_seg=0.0,
                                     lambda_dp=0.0, lambda_mask=0.0))(out["view1"], out["view2"], out["pred1"],
                                                                      out["pred2"])
    assert float(ours) == pytest.approx(float(theirs), rel=1e-5)


# ----------------------------------------------------------------------------------- the training loader's sky

def test_the_training_stream_marks_sky(synthetic_dataset):
    from training.data import SourceSpec, first_pairs

    found = 0
    for pair in first_pairs(SourceSpec(str(synthetic_dataset)), 8, resolution=NATIVE, pairs_per_scene=2):
        for view in pair:
            assert view["sky_mask"].dtype == torch.bool and view["sky_mask"].shape == view["valid_mask"].shape
            assert torch.equal(view["sky_mask"], view["depthmap"] == 0)
            found += int(view["sky_mask"].sum())
    assert found > 0


def test_dust3r_layout_mask_sky(tmp_path):
    """mask_sky: a <frame>.sky.png where there is one, else negative depth; without it no sky."""
    from PIL import Image
    from synthetic import write_dust3r_dir

    from training.data.sources import Dust3rDirSource

    root = write_dust3r_dir(tmp_path / "d3", scenes=1)
    frame = root / "scene00" / "v00"
    depth = np.load(frame.with_suffix(".npy"))
    depth[:5] = -1.0  # MASt3R's datasets' sky
    np.save(frame.with_suffix(".npy"), depth)
    sky = Dust3rDirSource(root, mask_sky=True).read(frame).sky
    assert np.array_equal(sky, depth < 0) and sky[:5].all()
    assert Dust3rDirSource(root).read(frame).sky is None
    mask = np.zeros(depth.shape, dtype=np.uint8)
    mask[-3:] = 255
    Image.fromarray(mask).save(frame.with_suffix(".sky.png"))
    raw = Dust3rDirSource(root, mask_sky=True).read(frame)
    assert np.array_equal(raw.sky, mask > 0) and np.all(raw.depth[-3:] == 0)
