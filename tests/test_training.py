"""Loader and CLI tests of the trainer on synthetic exact shards (tests/synthetic.py)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from synthetic import (
    NATIVE,
    make_scene,
    tiny_config,
    write_dataset,
    write_dust3r_dir,
)
from torch.utils.data import DataLoader

from datagen.dataset.shards import ShardFormatError
from training.cli import main
from training.config import (
    ConfigError,
    OptimConfig,
    build_config,
    config_from_dict,
    parse_override,
)
from training.data import PairStream, SourceSpec, StreamConfig, first_pairs
from training.data.geometry import crop_resize_plan, depth_to_world
from training.data.pairs import covisibility, estimate_covisibility, sample_pairs
from training.data.sources import HamgenSource, SkipCounter
from training.data.stream import SceneViews
from training.data.views import PIXEL_KEYS, Augment, make_view, pixel_tensors
from training.engine import fit

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory) -> Path:
    return write_dataset(tmp_path_factory.mktemp("data") / "ds")


def batches(stream: PairStream, n: int) -> list:
    it = iter(stream)
    return [next(it) for _ in range(n)]


# ----------------------------------------------------------------------------------- loader

def test_view_dicts_shapes_and_conventions(dataset_dir):
    stream = PairStream([SourceSpec(str(dataset_dir))], batch_size=2,
                        config=StreamConfig(resolutions=((112, 84),), shuffle_buffer=2), seed=3)
    v1, v2, info = batches(stream, 1)[0]
    for v in (v1, v2):
        assert v["img"].shape == (2, 3, 84, 112) and v["img"].dtype == torch.float32
        assert -1.0 <= float(v["img"].min()) and float(v["img"].max()) <= 1.0
        assert v["depthmap"].shape == v["valid_mask"].shape == v["instances"].shape == (2, 84, 112)
        assert v["pts3d"].shape == v["densepose"].shape == (2, 84, 112, 3)
        assert v["camera_intrinsics"].shape == (2, 3, 3) and v["camera_pose"].shape == (2, 4, 4)
        assert v["true_shape"].tolist() == [[84, 112]] * 2
        assert v["instances"].dtype == torch.int64 and v["body_mask"].dtype == torch.bool
        assert set(v["instances"].unique().tolist()) <= {0, 1, 2}
        assert bool((v["body_mask"] <= (v["instances"] > 0)).all())  # body inside the person
        assert bool((v["densepose"][~v["body_mask"]] == 0).all())
        assert all(bool(v["supervise"][t].all()) for t in ("pts3d", "match", "seg", "densepose", "body"))
        assert v["valid_mask"].any()
    assert v1["label"][0].startswith("synthetic/scene-") and info["skipped"] == 0
    assert v1["rng_seed"].shape == (2,)


def test_labels_are_resized_nearest_and_intrinsics_follow(dataset_dir):
    """Labels keep their values (nearest), and a resized view's depth unprojects to the same
    world points as the native view at the pixels it came from."""
    scene = make_scene(1)
    meta = scene.record["views"][1]
    K = np.asarray(meta["K"])
    T = np.asarray(meta["cam2world"])
    plan = crop_resize_plan(NATIVE, (112, 70), zoom=1.3, shift=(0.2, 0.7))
    K2 = plan.intrinsics(K)
    world = depth_to_world(scene.views[1].depth, K, T)
    # pixel (u, v) of the crop corresponds to native continuous coordinate ((u+left+0.5)/s - 0.5)
    u, v = 40, 30
    un = (u + plan.left + 0.5) / plan.scale_x - 0.5
    vn = (v + plan.top + 0.5) / plan.scale_y - 0.5
    ray2 = np.linalg.inv(K2) @ np.array([u, v, 1.0])
    ray1 = np.linalg.inv(K) @ np.array([un, vn, 1.0])
    assert np.allclose(ray1, ray2, atol=1e-9)
    # and the unprojection is exact at native resolution
    d = scene.views[1].depth
    vv, uu = 50, 80
    p = T[:3, :3] @ (np.linalg.inv(K) @ np.array([uu, vv, 1.0]) * d[vv, uu]) + T[:3, 3]
    assert np.allclose(world[vv, uu], p, atol=1e-9)


def test_readers_split_scenes_and_mixing_follows_weights(tmp_path, dataset_dir):
    """Two readers (ranks) see disjoint shards whose union is everything; a second source with
    weight 3 gives about three quarters of the pairs and is flagged generic."""
    seen = []
    for rank in range(2):
        s = PairStream([SourceSpec(str(dataset_dir))], batch_size=1, seed=0, rank=rank, world_size=2,
                       config=StreamConfig(resolutions=((56, 42),), shuffle_buffer=0, pairs_per_scene=1))
        seen.append({b[0]["label"][0] for b in batches(s, 4)})
    assert not (seen[0] & seen[1]) and len(seen[0] | seen[1]) == 4
    other = write_dataset(tmp_path / "rooms", n_shards=1, per_shard=2, name="rooms")
    mixed = PairStream([SourceSpec(str(dataset_dir), weight=1.0), SourceSpec(str(other), weight=3.0, generic=True)],
                       batch_size=1, seed=1, config=StreamConfig(resolutions=((56, 42),), shuffle_buffer=0))
    got = batches(mixed, 60)
    generic = [b for b in got if b[0]["dataset"][0] == "rooms"]
    assert 35 <= len(generic) <= 55
    assert all(not bool(b[0]["supervise"]["seg"][0]) and bool(b[0]["supervise"]["match"][0]) for b in generic)


def test_one_aspect_ratio_per_batch(dataset_dir):
    s = PairStream([SourceSpec(str(dataset_dir))], batch_size=2, seed=5,
                   config=StreamConfig(resolutions=((112, 84), (84, 112), (98, 98)), shuffle_buffer=2))
    shapes = {tuple(b[0]["img"].shape[2:]) for b in batches(s, 12)}
    assert len(shapes) >= 2 and shapes <= {(84, 112), (112, 84), (98, 98)}


def test_covisibility_key_is_used_and_estimate_is_sane(tmp_path):
    rec = make_scene(0, covisibility=True).record
    rng = np.random.default_rng(0)
    pairs = sample_pairs(covisibility(rec), 10, rng, min_covis=0.1)
    assert sorted(pairs) == [(0, 1), (1, 0)]  # the only co-visible pair, both orders
    est = estimate_covisibility(make_scene(0).record)
    assert est.shape == (3, 3) and np.allclose(np.diag(est), 1) and (est >= 0).all() and (est <= 1).all()
    ds = write_dataset(tmp_path / "cov", n_shards=1, per_shard=2, covisibility=True)
    s = PairStream([SourceSpec(str(ds))], batch_size=1, config=StreamConfig(resolutions=((56, 42),)))
    assert all({b[0]["instance"][0], b[1]["instance"][0]} == {"v00", "v01"} for b in batches(s, 6))


def test_corrupt_shard_sample_is_skipped_and_counted(tmp_path):
    ds = write_dataset(tmp_path / "bad", n_shards=2, per_shard=2, corrupt=2)
    s = PairStream([SourceSpec(str(ds))], batch_size=2, seed=0,
                   config=StreamConfig(resolutions=((56, 42),), shuffle_buffer=0, pairs_per_scene=6))
    got = batches(s, 12)  # more than one epoch: the bad scene comes by
    assert got[-1][2]["skipped"] >= 1
    assert any("scene-0000002" in e for e in got[-1][2]["errors"])
    assert all(b[0]["img"].shape[0] == 2 for b in got)  # batches were refilled


def test_resume_skips_to_the_same_batches(dataset_dir):
    cfg = StreamConfig(resolutions=((56, 42), (42, 56)), shuffle_buffer=3)
    full = batches(PairStream([SourceSpec(str(dataset_dir))], batch_size=2, seed=9, config=cfg), 7)
    resumed = batches(PairStream([SourceSpec(str(dataset_dir))], batch_size=2, seed=9, config=cfg, start_batch=4), 3)
    for a, b in zip(full[4:], resumed):
        assert a[0]["label"] == b[0]["label"] and a[0]["instance"] == b[0]["instance"]
        assert torch.equal(a[0]["img"], b[0]["img"]) and torch.equal(a[1]["pts3d"], b[1]["pts3d"])


def test_dust3r_layout_adapter_supervises_geometry_only(tmp_path):
    root = write_dust3r_dir(tmp_path / "mvs")
    s = PairStream([SourceSpec(str(root), kind="dust3r")], batch_size=2,
                   config=StreamConfig(resolutions=((112, 84),), shuffle_buffer=0))
    v1, _, _ = batches(s, 1)[0]
    assert v1["valid_mask"].any() and v1["pts3d"].shape == (2, 84, 112, 3)
    assert bool(v1["supervise"]["pts3d"].all()) and not bool(v1["supervise"]["seg"].any())
    assert int(v1["instances"].max()) == 0


def test_first_pairs_is_deterministic(dataset_dir):
    a = first_pairs(SourceSpec(str(dataset_dir)), 3, resolution=(56, 42))
    b = first_pairs(SourceSpec(str(dataset_dir)), 3, resolution=(56, 42))
    assert len(a) == 3 and all(torch.equal(x[0]["img"], y[0]["img"]) for x, y in zip(a, b))


def test_scene_views_decode_each_view_once_and_batch_slots_match(dataset_dir):
    """A view shared by pairs of a scene is decoded once (and let go after its last pair); a
    view made into a batch slot equals one made on its own."""
    _, _, load = next(HamgenSource(dataset_dir).scenes(seed=0, reader=0, readers=1, skips=SkipCounter()))
    calls = []

    def counting(i):
        calls.append(i)
        return load(i)

    views = SceneViews(counting, [(0, 1), (1, 2), (2, 1)])
    raws = [views(v) for pair in [(0, 1), (1, 2), (2, 1)] for v in pair]
    assert calls == [0, 1, 2] and not views.kept and raws[1] is raws[2] is raws[5]
    kw = {"resolution": (112, 84), "dataset": "d", "label": "l", "supervise": {},
          "augment": Augment(1.2, 0.3, 0.3, 0.3)}
    alone = make_view(raws[1], rng=np.random.default_rng(4), **kw)
    batch = pixel_tensors((112, 84), 3)
    slot = make_view(raws[1], rng=np.random.default_rng(4), out={k: t[1] for k, t in batch.items()}, **kw)
    for key in PIXEL_KEYS:
        assert slot[key].data_ptr() == batch[key][1].data_ptr() and torch.equal(slot[key], alone[key])


# ----------------------------------------------------------------------------------- config + CLI

def test_config_overrides_are_typed_and_checked(tmp_path):
    assert parse_override("optim.lr=3e-4") == {"optim": {"lr": 3e-4}}
    assert parse_override("data.resolutions=[[224, 168]]") == {"data": {"resolutions": [[224, 168]]}}
    assert parse_override("train.minutes=null") == {"train": {"minutes": None}}
    cfg = build_config(None, {"data": {"sources": [{"path": "x"}]}}, ["train.batch_size=4", "model.size=small"])
    assert cfg.train.batch_size == 4 and cfg.model.size == "small"
    assert cfg.data.sources == (SourceSpec("x"),) and cfg.data.stream == StreamConfig()
    with pytest.raises(ConfigError, match="optim.lrr"):
        build_config(None, None, ["optim.lrr=1"])
    with pytest.raises(ConfigError, match="train.batch_size"):
        build_config(None, None, ["train.batch_size=two"])
    with pytest.raises(ConfigError, match="__import__"):
        build_config(None, None, ["__import__('os')=1"])
    yml = tmp_path / "c.yaml"
    yml.write_text("train:\n  steps: 7\nmodel:\n  overrides: {inst_queries: 4}\noptim:\n  lr: 3e-4\n")
    cfg = build_config(yml)
    assert cfg.train.steps == 7 and cfg.optim.lr == 3e-4 and cfg.model.model_config().inst_queries == 4
    yml.write_text("model:\n  overrides: {not_a_field: 4}\n")
    with pytest.raises(ConfigError, match="not_a_field"):
        build_config(yml)
    yml.write_text("optim:\n  lr: 3e-4\n  lr: 1e-3\n")  # YAML forbids it; PyYAML keeps the last
    with pytest.raises(ConfigError, match=r"duplicate key optim\.lr \(line 3; first on line 2\)"):
        build_config(yml)
    yml.write_text("# nothing but a comment\n")
    with pytest.raises(ConfigError, match="empty training config"):
        build_config(yml)


@pytest.mark.parametrize("override, message", [
    ("data.sources=[{kind: hamgen}]", "data.sources[0].path: required key missing"),
    ("data.sources=[{path: a, wieght: 2}]", "data.sources[0].wieght: unknown key"),
    ("data.sources=[{path: a, supervise: [pts3d, pose]}]", "data.sources[0].supervise: unknown terms pose"),
    ("data.sources=[{path: a, kind: zip}]", "data.sources[0].kind: must be one of hamgen, dust3r"),
    ("data.resolutions=[[224]]", "data.resolutions[0]: expected a list of 2"),
    ("data.zoom_max=0.5", "data.zoom_max: must be >= 1"),
    ("model.overrides.inst_queries=many", "model.overrides.inst_queries: expected an integer"),
    ("model.freeze_encoder=maybe", "model.freeze_encoder: expected true or false or 'auto'"),
    ("model.size=huge", "model.size: must be one of tiny, small, base"),
    ("loss.match_temperature=0", "loss.match_temperature: must be > 0"),
    ("loss.lambda_sge=1", "loss.lambda_sge: unknown key"),
    ("optim.betas=[0.9]", "optim.betas: expected a list of 2"),
    ("optim.accum_steps=0", "optim.accum_steps: must be >= 1"),
    ("train.steps=null", "train.steps / train.minutes: give at least one"),
    ("train.steps=2.5", "train.steps: expected an integer"),
    ("train.device=tpu", "train.device: must be auto, cpu, cuda"),
    ("train=3", "train: expected a mapping"),
])
def test_a_bad_config_value_is_one_error_naming_its_path(override, message):
    with pytest.raises(ConfigError) as err:
        build_config(None, None, [override])
    assert str(err.value).startswith(message), str(err.value)


@pytest.mark.parametrize("name", ["demo.yaml", "cpu_learning_signal.yaml", "hamst3r_base.yaml"])
def test_shipped_configs_load_and_their_plain_data_round_trips(name):
    cfg = build_config(ROOT / "training" / "configs" / name)
    data = cfg.to_dict()
    assert json.loads(json.dumps(data)) == data  # plain data only
    assert config_from_dict(data) == cfg
    assert data["data"]["resolutions"] == [list(r) for r in cfg.data.stream.resolutions]
    stored = {**data, "model": {**data["model"], "resolved": cfg.model.model_config().to_dict()}}
    assert config_from_dict(stored) == cfg  # a checkpoint's stored config reads back too


def test_config_layers_later_wins():
    """Defaults <- flags <- overrides: sections merge key by key, a dict-valued field is replaced whole."""
    cfg = build_config(None, {"train": {"steps": 5, "seed": 3}, "model": {"overrides": {"inst_queries": 4}}},
                       ["train.steps=9", "model.overrides={inst_layers: 1}", "train.minutes=2", "train.steps=null"])
    assert (cfg.train.steps, cfg.train.minutes, cfg.train.seed) == (None, 2.0, 3)
    assert cfg.model.overrides == {"inst_layers": 1}
    assert cfg.optim == OptimConfig() and cfg.model.frozen_encoder is False
    assert build_config(None, {"model": {"encoder_weights": "w.pth"}}).model.frozen_encoder is True


def test_cli_help_and_errors(capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        main(["fit", "--help"])
    assert exc.value.code == 0 and "--minutes" in capsys.readouterr().out
    assert main(["fit", "--data", str(tmp_path / "nope"), "--out", str(tmp_path / "o"), "--steps", "1"]) == 1
    assert "nope" in capsys.readouterr().err
    assert main(["fit", "--out", str(tmp_path / "o"), "--steps", "1", "optim.nope=1"]) == 1
    assert "optim.nope" in capsys.readouterr().err


def test_fit_cli_writes_outputs_and_learns_signal_keys(dataset_dir, tmp_path):
    out = tmp_path / "run"
    rc = main(["fit", "--data", str(dataset_dir), "--heldout", str(dataset_dir), "--out", str(out),
               "--steps", "2", "--resolution", "112x84", "--threads", "1",
               "train.progress=false", "train.previews=1", "train.image_every=1", "data.heldout_pairs=2",
               "loss.seg_points=128", "loss.match_max=128", "data.shuffle_buffer=2"])
    assert rc == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 2 and summary["heldout_init"]["pairs"] == 2
    assert {"depth_absrel", "inst_iou", "regr"} <= set(summary["heldout_final"])
    log = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    assert [r["step"] for r in log] == [1, 2] and all(np.isfinite(r["loss"]) for r in log)
    assert (out / "previews" / "pair-00.png").is_file() and any((out / "tb").iterdir())
    # a second call resumes and stops at once: the step budget is a total
    assert main(["fit", "--data", str(dataset_dir), "--out", str(out), "--steps", "2", "--resolution", "112x84",
                 "train.progress=false", "train.previews=0", "train.tensorboard=false"]) == 0
    assert json.loads((out / "summary.json").read_text())["steps_run"] == 0


def test_fit_counts_corrupt_samples(tmp_path):
    ds = write_dataset(tmp_path / "bad", n_shards=1, per_shard=2, corrupt=1)
    cfg = tiny_config(ds, steps=6)
    cfg = dataclasses.replace(cfg, data=dataclasses.replace(
        cfg.data, stream=dataclasses.replace(cfg.data.stream, pairs_per_scene=6, resolutions=((56, 42),))))
    summary = fit(cfg, tmp_path / "o", log=None)
    assert summary["steps"] == 6 and summary["skipped_samples"] >= 1


def test_a_source_without_readable_scenes_is_one_clear_error(tmp_path):
    ds = write_dataset(tmp_path / "allbad", n_shards=1, per_shard=1)
    (ds / "shard-000000.tar").write_bytes(b"\0" * 2048)  # two empty tar blocks: no members
    s = PairStream([SourceSpec(str(ds))], batch_size=1, config=StreamConfig(resolutions=((56, 42),)))
    with pytest.raises(ShardFormatError, match="no readable scene"):
        next(iter(s))


def test_resume_with_loader_workers_keeps_the_batch_order(dataset_dir):
    cfg = StreamConfig(resolutions=((56, 42),), shuffle_buffer=2)

    def labels(start: int, n: int) -> list:
        stream = PairStream([SourceSpec(str(dataset_dir))], batch_size=1, seed=4, config=cfg, start_batch=start)
        it = iter(DataLoader(stream, batch_size=None, num_workers=2))
        return [(tuple(b[0]["label"]), tuple(b[0]["instance"]), tuple(b[1]["instance"])) for b in (next(it) for _ in range(n))]

    full = labels(0, 7)
    assert labels(3, 4) == full[3:]  # resumed at an odd batch: worker 1's turn comes first
