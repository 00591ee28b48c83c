"""Our losses against naver/dust3r's and naver/mast3r's own, on the seeded inputs and outputs
stored in tests/fixtures/reference/loss_reference.npz (how it was made: README.md there). With
``reduction: pooled`` the numbers are theirs to 1e-5 relative."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from training.data.correspondences import reciprocal_correspondences
from training.losses import HAMSt3RLoss, LossConfig
from training.losses.common import reduce_parts
from training.losses.matching import infonce_proper, matching_parts
from training.losses.regression import conf_regression_parts

FIXTURE = Path(__file__).parent / "fixtures" / "reference" / "loss_reference.npz"
RTOL = 1e-5


@pytest.fixture(scope="module")
def ref() -> dict[str, np.ndarray]:
    with np.load(FIXTURE, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def views(ref: dict, corres: bool = False) -> tuple[dict, dict, dict, dict]:
    """(view1, view2, pred1, pred2) as our losses take them, batched over the fixture's B."""
    t = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in ref.items() if np.ndim(v)}
    out = []
    for v in range(2):
        b, _, h, w = t["depth"].shape
        out.append({"img": torch.zeros(b, 3, h, w), "camera_pose": t["pose"][:, v], "camera_intrinsics": t["K"][:, v],
                    "pts3d": t["pts3d"][:, v], "valid_mask": t["valid"][:, v], "sky_mask": t["sky"][:, v],
                    "depthmap": t["depth"][:, v], "is_metric_scale": t["is_metric_scale"]})
        if corres:
            out[-1]["corres"] = t["corres"][:, v]
            out[-1]["valid_corres"] = t["valid_corres"]
    preds = []
    for v in range(2):
        p = {"conf": t["pred_conf"][:, v], "desc": t["pred_desc"][:, v], "desc_conf": t["pred_desc_conf"][:, v]}
        p["pts3d" if v == 0 else "pts3d_in_other_view"] = t["pred_pts3d"][:, v]
        preds.append(p)
    return out[0], out[1], preds[0], preds[1]


@pytest.mark.parametrize("name, sky, metric", [("mast3r_regr_sky", 2.0, True), ("mast3r_regr_nosky", 0.0, True),
                                               ("dust3r_regr", 0.0, False)])
def test_conf_regression_pooled_is_the_references(ref, name, sky, metric):
    v1, v2, p1, p2 = views(ref)
    metric_scale = v1["is_metric_scale"].bool() if metric else False
    sums, counts, _ = conf_regression_parts(v1, v2, p1, p2, alpha=0.2, metric_scale=metric_scale, sky_loss_value=sky)
    ours = float(reduce_parts(sums, counts, "pooled"))
    assert ours == pytest.approx(float(ref[name]), rel=RTOL)


def test_the_sky_changes_the_reference_loss(ref):
    # the fixture has sky pixels: without them the two MASt3R numbers would coincide
    assert ref["sky"].any()
    assert abs(float(ref["mast3r_regr_sky"]) - float(ref["mast3r_regr_nosky"])) > 0.1


def test_infonce_rows_with_negatives_are_the_references(ref):
    _, _, p1, p2 = views(ref)
    rows = []
    for b in range(ref["corres"].shape[0]):
        (x1, y1), (x2, y2) = ref["corres"][b, 0].T, ref["corres"][b, 1].T
        d1 = p1["desc"][b][torch.from_numpy(y1), torch.from_numpy(x1)]
        d2 = p2["desc"][b][torch.from_numpy(y2), torch.from_numpy(x2)]
        rows.append(infonce_proper(d1, d2, 0.05, torch.from_numpy(ref["valid_corres"][b])))
    np.testing.assert_allclose(torch.cat(rows).numpy(), ref["mast3r_infonce_rows"], rtol=RTOL, atol=0)
    # the negatives matter: the same positives without them give other numbers
    b0 = torch.from_numpy(ref["valid_corres"][0])
    (x1, y1), (x2, y2) = ref["corres"][0, 0][b0.numpy()].T, ref["corres"][0, 1][b0.numpy()].T
    alone = infonce_proper(p1["desc"][0][torch.from_numpy(y1), torch.from_numpy(x1)],
                           p2["desc"][0][torch.from_numpy(y2), torch.from_numpy(x2)], 0.05)
    assert not np.allclose(alone.numpy(), ref["mast3r_infonce_rows"][: len(alone)], rtol=1e-3)


def test_conf_matching_pooled_is_the_references(ref):
    v1, v2, p1, p2 = views(ref, corres=True)
    sums, counts, det = matching_parts(v1, v2, p1, p2, temperature=0.05, alpha=10.0)
    assert det["matches"].tolist() == ref["valid_corres"].sum(1).tolist()
    assert float(reduce_parts(sums, counts, "pooled")) == pytest.approx(float(ref["mast3r_match"]), rel=RTOL)


def test_hamst3r_loss_pooled_reproduces_the_mast3r_criterion(ref):
    """The paper's MASt3R criterion, ``ConfLoss(Regr3D(L21, '?avg_dis'), alpha=0.2) + 0.075 *
    ConfMatchingLoss(...)``, through the whole criterion with only those two terms on."""
    v1, v2, p1, p2 = views(ref, corres=True)
    cfg = LossConfig(reduction="pooled", metric_scale=True, sky_loss_value=2.0, lambda_seg=0.0, lambda_dp=0.0,
                     lambda_mask=0.0)
    total, det = HAMSt3RLoss(cfg)(v1, v2, p1, p2)
    expected = float(ref["mast3r_regr_sky"]) + 0.075 * float(ref["mast3r_match"])
    assert float(total) == pytest.approx(expected, rel=RTOL)
    assert det["raw_pts3d"] == pytest.approx(float(ref["mast3r_regr_sky"]), rel=RTOL)
    # per-sample averaging (the default) weighs the two samples equally instead: another number
    per, _ = HAMSt3RLoss(LossConfig(metric_scale=True, sky_loss_value=2.0, lambda_seg=0.0, lambda_dp=0.0,
                                    lambda_mask=0.0))(v1, v2, p1, p2)
    assert abs(float(per) - expected) > 1e-4 * abs(expected)


def test_reciprocal_correspondences_are_mast3rs(ref):
    """Our port of mast3r's extract_correspondences_from_pts3d draws the same pixels from the
    same numpy generator."""
    n, nneg, seed = int(ref["n_corres"]), float(ref["nneg"]), int(ref["corres_seed"])
    for b in range(ref["corres"].shape[0]):
        pair = [{"pts3d": ref["pts3d"][b, v], "camera_intrinsics": ref["K"][b, v], "camera_pose": ref["pose"][b, v]}
                for v in range(2)]
        c1, c2, valid = reciprocal_correspondences(pair[0], pair[1], n, np.random.default_rng(seed + b), nneg=nneg)
        np.testing.assert_array_equal(c1, ref["corres"][b, 0])
        np.testing.assert_array_equal(c2, ref["corres"][b, 1])
        np.testing.assert_array_equal(valid, ref["valid_corres"][b])
