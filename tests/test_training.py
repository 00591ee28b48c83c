"""Tests of the torch training side (loader, model, loss, fit, CLI) on synthetic but geometrically
exact shards: each scene is the inside of a box room (no ceiling: those rays hit nothing) seen by
three cameras, with depth computed analytically by ray-plane intersection."""

from __future__ import annotations

import io
import json
import math
import tarfile
from pathlib import Path

import numpy as np
import pytest
import torch

from datagen.shards import (SceneData, ShardWriter, ViewData, atomic_write_json, dataset_manifest,
                            encode_scene, shard_name)
from training.cli import main
from training.data.shards import PairDataset, adjust_intrinsics, collate_pairs, crop_resize_plan
from training.losses import conf_regr3d_loss
from training.model import build_model
from training.train import CheckpointError, fit, load_checkpoint

NATIVE = (168, 112)  # W, H of the synthetic renders
ROOM = np.array([4.0, 3.0, 2.5])  # box [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz], no ceiling
PERSON_BOX = ((-0.6, 0.6), (0.5, 1.7))  # "person" = a rectangle on the wall y = +sy/2 (x, z ranges)


# ----------------------------------------------------------------------------------- synthetic scenes

def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """OpenCV cam2world (x right, y down, z forward) at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def intrinsics(w: int, h: int, fov_x_deg: float = 70.0) -> np.ndarray:
    f = (w / 2) / math.tan(math.radians(fov_x_deg) / 2)
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


def ray_hits(K: np.ndarray, cam2world: np.ndarray, w: int, h: int):
    """Analytic ray casting from inside the room (the exit face is the nearest plane crossed): (depth HxW planar z, 0 = no hit; world points HxWx3;
    index of the wall hit HxW, -1 = none)."""
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    dirs_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)  # z = 1
    R, c = cam2world[:3, :3], cam2world[:3, 3]
    d = dirs_cam @ R.T
    lo, hi = np.array([-ROOM[0] / 2, -ROOM[1] / 2, 0.0]), ROOM / 2 * np.array([1, 1, 2])
    best_t = np.full((h, w), np.inf)
    wall = np.full((h, w), -1)
    for axis in range(3):
        for k, bound in enumerate((lo[axis], hi[axis])):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (bound - c[axis]) / d[..., axis]
            ok = np.isfinite(t) & (t > 1e-9) & (t < best_t)
            best_t = np.where(ok, t, best_t)
            wall = np.where(ok, 2 * axis + k, wall)
    hit = np.isfinite(best_t) & (wall != 5)  # leaving through the (absent) ceiling: no hit
    wall = np.where(hit, wall, -1)
    depth = np.where(hit, best_t, 0.0)  # z of dirs_cam is 1, so t is planar depth
    pts = c + d * np.where(hit, best_t, 0.0)[..., None]
    return depth, pts, wall


def render_view(name: str, K: np.ndarray, cam2world: np.ndarray, w: int, h: int) -> ViewData:
    depth, pts, wall = ray_hits(K, cam2world, w, h)
    hit = depth > 0
    palette = np.array([[200, 60, 60], [60, 200, 60], [60, 60, 200], [200, 200, 60], [120, 120, 120], [0, 0, 0]])
    checker = ((np.floor(pts[..., 0] * 2) + np.floor(pts[..., 1] * 2) + np.floor(pts[..., 2] * 2)) % 2)[..., None]
    rgb = np.where(hit[..., None], palette[np.where(wall >= 0, wall, 5)] * (0.6 + 0.4 * checker), 0).astype(np.uint8)
    (x0, x1), (z0, z1) = PERSON_BOX
    person = hit & (wall == 3) & (pts[..., 0] > x0) & (pts[..., 0] < x1) & (pts[..., 2] > z0) & (pts[..., 2] < z1)
    body = person & (pts[..., 2] < z1 - 0.2)
    tmpl = np.clip((pts - np.array([x0, 0, z0])) / np.array([x1 - x0, 1, z1 - z0]), 0, 1)
    dp = np.concatenate([tmpl, tmpl[..., :2], np.full((h, w, 1), 2.0)], axis=-1) * body[..., None]
    return ViewData(name=name, rgb=rgb, depth=depth.astype(np.float32), inst=person.astype(np.uint16),
                    body=body.astype(np.uint16), dp=dp.astype(np.float32))


def make_scene(index: int) -> SceneData:
    w, h = NATIVE
    K = intrinsics(w, h)
    shift = 0.1 * index
    cams = [
        look_at((shift, -0.5, 1.2), (shift, 1.5, 1.2)),  # fronto-parallel to the wall y = +1.5
        look_at((-1.0 + shift, -0.8, 1.4), (0.3, 1.5, 1.0)),
        look_at((1.2, -0.6 + shift, 1.0), (-0.5, 1.5, 2.1)),  # tilted up: sees the open top
    ]
    views, metas = [], []
    for i, T in enumerate(cams):
        name = f"v{i:02d}"
        views.append(render_view(name, K, T, w, h))
        metas.append({"name": name, "width": w, "height": h, "K": K.tolist(), "cam2world": T.tolist(), "frame": 0})
    record = {"scene": index, "seed": 1000 + index, "room": {"type": "box", "size": ROOM.tolist()},
              "views": metas, "persons": []}
    return SceneData(index=index, record=record, views=views)


def write_corrupt_shard(path: Path, scenes: list[SceneData], corrupt: int) -> dict:
    """A shard written member by member (ShardWriter only writes good members), in which scene
    ``corrupt``'s ``v01.rgb.png`` is truncated to a third."""
    with tarfile.open(path, "w", format=tarfile.USTAR_FORMAT) as tar:
        for scene in scenes:
            for name, data in encode_scene(scene):
                if scene.index == corrupt and name.endswith("v01.rgb.png"):
                    data = data[: len(data) // 3]
                info = tarfile.TarInfo(name)
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))
    return {"file": path.name, "scenes": len(scenes), "views": sum(len(s.views) for s in scenes),
            "bytes": path.stat().st_size, "sha256": "-"}


def write_dataset(root: Path, n_shards: int = 2, per_shard: int = 2, corrupt: int | None = None) -> Path:
    """A ``hamgen-shards/1`` dataset; scene ``corrupt`` (if any) gets a truncated ``v01.rgb.png``."""
    root.mkdir(parents=True, exist_ok=True)
    infos = []
    for s in range(n_shards):
        scenes = [make_scene(s * per_shard + k) for k in range(per_shard)]
        if corrupt is not None and any(sc.index == corrupt for sc in scenes):
            infos.append(write_corrupt_shard(root / shard_name(s), scenes, corrupt))
            continue
        with ShardWriter(root, s) as writer:
            for scene in scenes:
                writer.add(scene)
        infos.append(json.loads((root / shard_name(s)).with_suffix(".json").read_text()))  # the sidecar
    manifest = dataset_manifest(name="synthetic", seed=7, recipe={}, recipe_sha256="-",
                                generator={"version": "test"}, shards=infos)
    atomic_write_json(root / "dataset.json", manifest)
    return root


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("data") / "ds")


# ----------------------------------------------------------------------------------- loader

def test_loader_shapes_and_conventions(dataset_dir):
    ds = PairDataset(dataset_dir, resolution=(112, 84), pairs_per_scene=2, seed=3)
    pairs = list(ds)
    assert len(pairs) == 4 * 2 * 2  # 4 scenes x 2 pairs x both orders
    assert ds.skipped == 0
    v1, v2 = pairs[0]
    H, W = 84, 112
    expect = {"img": ((3, H, W), torch.float32), "depthmap": ((H, W), torch.float32),
              "camera_intrinsics": ((3, 3), torch.float32), "camera_pose": ((4, 4), torch.float32),
              "pts3d": ((H, W, 3), torch.float32), "valid_mask": ((H, W), torch.bool),
              "true_shape": ((2,), torch.int64), "instances": ((H, W), torch.int64),
              "body_mask": ((H, W), torch.bool), "densepose": ((3, H, W), torch.float32)}
    for key, (shape, dtype) in expect.items():
        assert tuple(v1[key].shape) == shape, key
        assert v1[key].dtype == dtype, key
    assert v1["true_shape"].tolist() == [H, W]
    assert -1.0 <= float(v1["img"].min()) and float(v1["img"].max()) <= 1.0
    assert v1["dataset"] == "synthetic" and v1["label"] == v2["label"] and v1["instance"] != v2["instance"]
    # no ceiling: some rays miss, and exactly those are invalid
    assert not all(bool(a["valid_mask"].all()) for a, _ in pairs)
    assert all(bool(a["valid_mask"].float().mean() > 0.5) for a, _ in pairs)
    assert all(torch.equal(a["valid_mask"], a["depthmap"] > 0) for a, _ in pairs)
    # labels stay integers after the nearest-neighbour resize
    assert set(torch.unique(v1["instances"]).tolist()) <= {0, 1}
    assert not bool((v1["body_mask"] & (v1["instances"] == 0)).any())
    # both orders of each pair appear
    names = {(a["label"], a["instance"], b["instance"]) for a, b in pairs}
    assert all((l, j, i) in names for l, i, j in names)
    batch1, batch2 = collate_pairs(pairs[:3])
    assert tuple(batch1["pts3d"].shape) == (3, H, W, 3) and tuple(batch2["true_shape"].shape) == (3, 2)
    assert batch1["label"] == [p[0]["label"] for p in pairs[:3]]


def test_loader_with_workers_covers_every_shard_once(dataset_dir):
    ds = PairDataset(dataset_dir, resolution=(56, 42), pairs_per_scene=1, seed=0)
    loader = torch.utils.data.DataLoader(ds, batch_size=2, num_workers=2, collate_fn=collate_pairs)
    labels = sorted(label for v1, _ in loader for label in v1["label"])
    assert labels == sorted(f"scene-{i:07d}" for i in range(4) for _ in range(2))


def _views_by_name(ds: PairDataset, label: str) -> dict[str, dict]:
    out = {}
    for a, b in ds:
        for v in (a, b):
            if v["label"] == label:
                out[v["instance"]] = v
    return out


def test_pts3d_match_known_world_points_at_native_resolution(dataset_dir):
    ds = PairDataset(dataset_dir, resolution=NATIVE, pairs_per_scene=3, seed=0, shuffle_buffer=0)
    views = _views_by_name(ds, "scene-0000001")
    scene = make_scene(1)
    for meta in scene.record["views"]:
        v = views[meta["name"]]
        depth, pts, _ = ray_hits(np.array(meta["K"]), np.array(meta["cam2world"]), *NATIVE)
        valid = depth > 0
        assert np.array_equal(v["valid_mask"].numpy(), valid)
        assert np.allclose(v["pts3d"].numpy()[valid], pts[valid], atol=1e-4)
        assert np.allclose(v["camera_intrinsics"].numpy(), meta["K"], atol=1e-5)
    # two views of the same wall agree: every valid point lies on a wall of the room
    for v in views.values():
        p = v["pts3d"].numpy()[v["valid_mask"].numpy()]
        lo, hi = np.array([-2.0, -1.5, 0.0]), np.array([2.0, 1.5, 2.5])
        dist_to_wall = np.minimum(np.abs(p - lo), np.abs(p - hi)).min(axis=1)
        assert dist_to_wall.max() < 1e-4


def test_intrinsics_after_resize_and_crop(dataset_dir):
    res = (112, 56)  # from 168x112: scale 2/3 -> 112x75, crop 9 rows off the top
    sx, sy, rw, rh, left, top = crop_resize_plan(NATIVE, res)
    assert (rw, rh, left, top) == (112, 75, 0, 9)
    ds = PairDataset(dataset_dir, resolution=res, pairs_per_scene=3, seed=0, shuffle_buffer=0)
    views = _views_by_name(ds, "scene-0000000")
    meta = make_scene(0).record["views"][0]
    K0, T = np.array(meta["K"]), np.array(meta["cam2world"])
    v = views["v00"]
    K1 = v["camera_intrinsics"].numpy().astype(np.float64)
    # independent expectation: pixel edges scale, so u' = (u + 0.5) * s - 0.5 - offset
    s = 112 / 168
    assert np.allclose(K1, [[K0[0, 0] * s, 0, (K0[0, 2] + 0.5) * s - 0.5],
                            [0, K0[1, 1] * 75 / 112, (K0[1, 2] + 0.5) * 75 / 112 - 0.5 - 9], [0, 0, 1]], atol=1e-4)
    # a known 3D point projects to the corresponding pixel in both images
    X = np.array([0.3, 1.5, 1.5])
    cam = np.linalg.inv(T) @ np.append(X, 1.0)
    u0, v0 = (K0 @ cam[:3])[:2] / cam[2]
    u1, v1 = (K1 @ cam[:3])[:2] / cam[2]
    assert np.isclose(u1, (u0 + 0.5) * s - 0.5) and np.isclose(v1, (v0 + 0.5) * 75 / 112 - 0.5 - 9)
    # camera 0 faces the wall y = 1.5 squarely: depth is constant there, so every wall pixel's
    # unprojection through the adjusted K must be the exact ray-wall intersection
    depth, pts, wall = ray_hits(K1, T, *res)
    on_wall = (wall == 3) & v["valid_mask"].numpy()
    on_wall[1:-1, 1:-1] &= (wall[:-2, 1:-1] == 3) & (wall[2:, 1:-1] == 3) & (wall[1:-1, :-2] == 3) & (wall[1:-1, 2:] == 3)
    assert on_wall.sum() > 1000
    assert np.allclose(v["pts3d"].numpy()[on_wall], pts[on_wall], atol=1e-4)
    assert np.allclose(adjust_intrinsics(K0, sx, sy, left, top), K1, atol=1e-4)


def test_corrupt_sample_is_skipped_and_counted(tmp_path):
    root = write_dataset(tmp_path / "bad", n_shards=2, per_shard=2, corrupt=2)
    ds = PairDataset(root, resolution=(112, 84), pairs_per_scene=1, seed=0)
    with pytest.warns(RuntimeWarning, match="skipping"):
        pairs = list(ds)
    assert ds.skipped == 1
    assert len(pairs) == 3 * 2
    assert "scene-0000002" not in {p[0]["label"] for p in pairs}


# ----------------------------------------------------------------------------------- loss

def _hand_views(pts1, pts2, pose1=None):
    """B=1, H=1, W=2 views from 2x3 world point lists."""
    pose1 = torch.eye(4, dtype=torch.float64) if pose1 is None else pose1
    mk = lambda p, pose: {"pts3d": torch.tensor(p, dtype=torch.float64).view(1, 1, 2, 3),
                          "camera_pose": pose.view(1, 4, 4), "valid_mask": torch.ones(1, 1, 2, dtype=torch.bool)}
    return mk(pts1, pose1), mk(pts2, torch.eye(4, dtype=torch.float64))


def _pred(p1, p2, conf=1.0):
    c = torch.full((1, 1, 2), conf, dtype=torch.float64)
    return ({"pts3d": torch.tensor(p1, dtype=torch.float64).view(1, 1, 2, 3), "conf": c},
            {"pts3d_in_other_view": torch.tensor(p2, dtype=torch.float64).view(1, 1, 2, 3), "conf": c.clone()})


GT1, GT2 = [[1, 0, 0], [0, 1, 0]], [[0, 0, 1], [-1, 0, 0]]  # all at distance 1: norm factor 1


def test_loss_perfect_prediction_is_zero():
    v1, v2 = _hand_views(GT1, GT2)
    loss, det = conf_regr3d_loss(v1, v2, *_pred(GT1, GT2, conf=1.0))
    assert abs(float(loss)) < 1e-9 and det["regr"] < 1e-9


def test_loss_known_offset_values():
    v1, v2 = _hand_views(GT1, GT2)
    wrong1 = [[0, 1, 0], [0, 1, 0]]  # first pixel off by sqrt(2), still at distance 1
    loss, det = conf_regr3d_loss(v1, v2, *_pred(wrong1, GT2, conf=1.0))
    assert math.isclose(float(loss), math.sqrt(2) / 2, rel_tol=1e-9)
    assert math.isclose(det["regr1"], math.sqrt(2) / 2) and det["regr2"] == 0
    assert math.isclose(det["regr"], math.sqrt(2) / 4)
    loss, _ = conf_regr3d_loss(v1, v2, *_pred(wrong1, GT2, conf=2.0), alpha=0.2)
    # view 1: mean(2*sqrt2 - 0.2 log 2, -0.2 log 2); view 2: -0.2 log 2
    assert math.isclose(float(loss), math.sqrt(2) - 0.4 * math.log(2), rel_tol=1e-9)


def test_loss_uses_view1_camera_frame():
    # view 1's camera is rotated 90 deg about z and moved; the prediction is in its frame
    c, s = 0.0, 1.0
    pose = torch.tensor([[c, -s, 0, 2.0], [s, c, 0, -1.0], [0, 0, 1, 0.5], [0, 0, 0, 1]], dtype=torch.float64)
    to_world = lambda pts: (torch.tensor(pts, dtype=torch.float64) @ pose[:3, :3].T + pose[:3, 3]).tolist()
    v1, v2 = _hand_views(to_world(GT1), to_world(GT2), pose1=pose)
    loss, det = conf_regr3d_loss(v1, v2, *_pred(GT1, GT2, conf=1.0))
    assert abs(float(loss)) < 1e-9 and det["regr"] < 1e-9


def test_loss_is_scale_invariant():
    gen = torch.Generator().manual_seed(5)
    B, H, W = 2, 4, 5
    pose = torch.eye(4).repeat(B, 1, 1)
    gt = [torch.randn(B, H, W, 3, generator=gen) + torch.tensor([0, 0, 3.0]) for _ in range(2)]
    valid = [torch.rand(B, H, W, generator=gen) > 0.2 for _ in range(2)]
    pred = [g + 0.3 * torch.randn(B, H, W, 3, generator=gen) for g in gt]
    conf = [1 + torch.rand(B, H, W, generator=gen) for _ in range(2)]
    views = lambda k: ({"pts3d": gt[0] * k, "camera_pose": pose, "valid_mask": valid[0]},
                       {"pts3d": gt[1] * k, "camera_pose": pose, "valid_mask": valid[1]})
    preds = lambda k: ({"pts3d": pred[0] * k, "conf": conf[0]}, {"pts3d_in_other_view": pred[1] * k, "conf": conf[1]})
    base, _ = conf_regr3d_loss(*views(1.0), *preds(1.0))
    assert float(base) > 0
    for kg, kp in ((1.0, 3.7), (0.25, 1.0), (10.0, 0.1)):
        other, _ = conf_regr3d_loss(*views(kg), *preds(kp))
        assert torch.isclose(other, base, rtol=1e-5)


# ----------------------------------------------------------------------------------- model

def test_model_forward_shapes():
    model = build_model("tiny", seed=0)
    gen = torch.Generator().manual_seed(0)
    img1, img2 = torch.rand(2, 3, 84, 112, generator=gen) * 2 - 1, torch.rand(2, 3, 84, 112, generator=gen) * 2 - 1
    state = torch.random.get_rng_state()
    res1, res2 = model(img1, img2)
    assert tuple(res1["pts3d"].shape) == (2, 84, 112, 3) and tuple(res1["conf"].shape) == (2, 84, 112)
    assert tuple(res2["pts3d_in_other_view"].shape) == (2, 84, 112, 3) and tuple(res2["conf"].shape) == (2, 84, 112)
    assert bool((res1["conf"] > 1).all()) and bool(torch.isfinite(res2["pts3d_in_other_view"]).all())
    # init is a function of the seed and leaves the global RNG alone
    assert torch.equal(torch.random.get_rng_state(), state)
    again = build_model("tiny", seed=0)
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), again.state_dict().values()))
    with pytest.raises(ValueError):
        model(img1[..., :100], img2[..., :100])


def test_overfit_one_batch(dataset_dir):
    ds = PairDataset(dataset_dir, resolution=(56, 42), pairs_per_scene=1, seed=0)
    v1, v2 = collate_pairs(list(ds)[:2])
    model = build_model("tiny", seed=1)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-3)
    losses, regrs = [], []
    for _ in range(40):
        p1, p2 = model(v1["img"], v2["img"])
        loss, det = conf_regr3d_loss(v1, v2, p1, p2)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
        regrs.append(det["regr"])
    assert losses[-1] < losses[0] - 0.5 * abs(losses[0]), losses
    assert min(regrs[-5:]) < 0.6 * regrs[0], regrs


# ----------------------------------------------------------------------------------- fit / CLI

def test_fit_writes_outputs_and_resumes(dataset_dir, tmp_path):
    out = tmp_path / "run"
    rc = main(["fit", "--data", str(dataset_dir), "--out", str(out), "--steps", "3", "--resolution", "112x84",
               "--batch-size", "2", "--seed", "4", "--previews", "2"])
    assert rc == 0
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2, 3] and all(math.isfinite(r["loss"]) for r in log)
    ckpt = load_checkpoint(out / "checkpoint.pt")
    assert ckpt["step"] == 3 and ckpt["config"]["size"] == "tiny"
    previews = sorted((out / "previews").glob("*.png"))
    assert len(previews) == 2
    from PIL import Image
    with Image.open(previews[0]) as im:
        assert im.size == (4 * 112, 84)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 3 and summary["first_loss"] == log[0]["loss"] and summary["last_loss"] == log[-1]["loss"]
    assert summary["time_per_step_s"] > 0
    assert not list(out.glob("*.tmp"))

    summary = fit(dataset_dir, out, steps=5, resolution=(112, 84), seed=4, resume=True, previews=1, log=None)
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2, 3, 4, 5]
    assert summary["steps"] == 5 and summary["steps_run"] == 2
    assert load_checkpoint(out / "checkpoint.pt")["step"] == 5


def test_bad_checkpoints_are_one_clear_error(dataset_dir, tmp_path):
    out = tmp_path / "bad"
    out.mkdir()
    (out / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="checkpoint.pt"):
        fit(dataset_dir, out, steps=1, resolution=(56, 42), resume=True, log=None)
    torch.save({"weights": torch.zeros(2)}, out / "checkpoint.pt")
    with pytest.raises(CheckpointError, match=r"checkpoint\.pt.*not a hamtrain"):
        fit(dataset_dir, out, steps=1, resolution=(56, 42), resume=True, log=None)
    # the CLI reports it as one line and exit code 1
    assert main(["fit", "--data", str(dataset_dir), "--out", str(out), "--steps", "1", "--resume"]) == 1


def test_cli_help_and_arguments(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fit", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--data", "--out", "--steps", "--minutes", "--size", "--batch-size", "--lr",
                 "--resolution", "--seed", "--resume"):
        assert flag in text
    with pytest.raises(SystemExit):
        main(["fit", "--data", "x", "--out", "y", "--steps", "1", "--resolution", "100x50"])


def test_fit_stops_on_minutes_and_needs_a_limit(dataset_dir, tmp_path):
    summary = fit(dataset_dir, tmp_path / "m", minutes=0.0, resolution=(56, 42), previews=1, log=None)
    assert summary["steps"] == 0 and summary["stopped_by"] == "minutes" and summary["first_loss"] is None
    assert load_checkpoint(tmp_path / "m" / "checkpoint.pt")["step"] == 0
    with pytest.raises(ValueError):
        fit(dataset_dir, tmp_path / "n", log=None)
