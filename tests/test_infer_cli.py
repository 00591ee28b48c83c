"""``hamtrain infer`` and ``hamtrain eval`` end to end: a tiny untrained checkpoint on a small
synthetic hamgen dataset written without Blender (the numbers are meaningless; the plumbing,
outputs and error handling are what is checked)."""

import json

import numpy as np
import pytest
from PIL import Image

from training.cli import main

W, H = 56, 42  # the model resolution (multiples of the patch size); the data is resized to it


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    from training.config import build_config
    from training.engine.checkpoint import model_config_of, save_checkpoint
    from training.model.hamst3r import build_model

    config = build_config(None, {"data": {"resolutions": [[W, H]]}})
    path = tmp_path_factory.mktemp("ckpt") / "checkpoint.pt"
    save_checkpoint(path, model=build_model(model_config_of(config)), optimizer=None, scheduler=None,
                    step=0, config=config)
    return path


def test_infer_cli_writes_scene(tmp_path, closed_box_dataset, checkpoint, capsys):
    images = []
    for k in range(3):
        images.append(tmp_path / f"img{k}.png")
        Image.fromarray(np.random.default_rng(k).integers(0, 255, (60, 80, 3)).astype(np.uint8)).save(images[-1])
    out = tmp_path / "scene"
    rc = main(["infer", *map(str, images), "--ckpt", str(checkpoint), "--out", str(out),
               "--align-iters", "5", "--no-fit", "--graph", "swin", "--window", "1"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["points"] == 3 * W * H and set(summary["timings_s"]) >= {"pairs", "alignment", "fusion"}
    for name in ("points.ply", "points.glb", "cameras.json", "views.png", "persons.json"):
        assert (out / name).is_file(), name
    cams = json.loads((out / "cameras.json").read_text())
    assert [v["name"] for v in cams["views"]] == ["img0", "img1", "img2"]


def test_eval_cli_writes_json_and_table(tmp_path, closed_box_dataset, checkpoint, capsys):
    out = tmp_path / "eval"
    rc = main(["eval", "--ckpt", str(checkpoint), "--data", str(closed_box_dataset), "--out", str(out),
               "--align-iters", "5", "--no-fit", "--untrained", "--oracle"])
    assert rc == 0
    result = json.loads((out / "eval.json").read_text())
    assert set(result) == {"meta", "trained", "untrained", "oracle (GT pairs)"}
    oracle = result["oracle (GT pairs)"]["mean"]
    assert oracle["instance_iou"] == 1.0 and oracle["RRA@15"] == 1.0  # exact pairs: exact IDs, rotations
    mean = result["trained"]["mean"]
    assert 0 <= mean["depth_tau"] <= 1 and mean["depth_rel"] >= 0 and 0 <= mean["RRA@15"] <= 1
    assert np.isnan(mean["W-MPJPE"])  # no fitting asked
    table = (out / "eval.md").read_text()
    assert table.startswith("| metric | trained | untrained | oracle (GT pairs) |") and "RRA@15" in table


def test_cli_errors_are_one_line(tmp_path, closed_box_dataset, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    assert main(["eval", "--ckpt", str(bad), "--data", str(closed_box_dataset)]) == 1
    err = capsys.readouterr().err
    assert "hamtrain eval: error:" in err and "bad.pt" in err
    assert main(["infer", str(tmp_path / "missing.png"), "--ckpt", str(bad), "--out", str(tmp_path / "o")]) == 1
