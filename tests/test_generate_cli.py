"""hamgen generate / validate / preview end to end on a tiny recipe (renders through bpy)."""

import json

import numpy as np
import pytest
import yaml

from datagen.cli import main
from datagen.dataset.shards import FORMAT, iter_shard, load_manifest
from datagen.seeds import SEED_SCHEME

pytestmark = pytest.mark.blender

TINY = {
    "name": "tiny", "seed": 5, "scenes": 2, "scenes_per_shard": 1,
    # One small furnished room: the rooms engine at its lightest, to keep renders quick.
    "room": {"types": {"bedroom": 1.0}, "area_m2": {"bedroom": [9.0, 11.0]},
             "apartment_prob": 0.0, "clutter": [0.0, 0.3]},
    "persons": {"count": [1, 2]},
    "cameras": {"views": 2, "width": 64, "height": 48, "rigs": {"arc": 1.0}},
    "render": {"samples": 2, "denoise": False},
}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen")
    recipe = root / "tiny.yaml"
    recipe.write_text(yaml.safe_dump(TINY))
    out = root / "out"
    assert main(["generate", str(recipe), "--out", str(out)]) == 0
    return recipe, out


def test_layout_and_manifest_follow_the_format(dataset):
    _, out = dataset
    names = sorted(p.name for p in out.iterdir())
    assert names == ["dataset.json", "logs", "recipe.json", "shard-000000.json",
                     "shard-000000.tar", "shard-000001.json", "shard-000001.tar"]
    (run_logs,) = (out / "logs").iterdir()  # one folder per generator run: host-pid
    assert (run_logs / "worker-00.log").exists()
    scenes_log = [json.loads(line) for line in (run_logs / "scenes.jsonl").read_text().splitlines()]
    assert sorted(e["scene"] for e in scenes_log) == [0, 1]
    assert all(e["peak_rss_mb"] > 100 and e["views"] == 2 for e in scenes_log)
    m = load_manifest(out)
    assert m["format"] == FORMAT and m["scenes"] == 2 and m["views"] == 4
    assert m["generator"]["blender"].startswith("5.0") and m["generator"]["anny"] == "0.6.2"
    assert m["generator"]["seed_scheme"] == SEED_SCHEME
    assert m["recipe"]["cameras"]["width"] == 64 and len(m["recipe_sha256"]) == 64
    assert len(m["joint_names"]) == 23 and len(m["part_names"]) == 25
    for entry in m["shards"]:
        scenes = list(iter_shard(out / entry["file"]))
        assert len(scenes) == entry["scenes"] == 1
        rec = scenes[0].record
        for person in rec["persons"]:
            kp = person["keypoints2d"]
            assert set(kp) == {"v00", "v01"} and all(len(rows) == 23 for rows in kp.values())
            assert any(row[2] == 2 for rows in kp.values() for row in rows)
        for view in scenes[0].views:
            ids = {p["id"] for p in rec["persons"]}
            assert set(np.unique(view.inst)) - {0} <= ids
            assert view.rgb.mean() > 5, "lit, not black"


def test_validate_passes_then_catches_a_flipped_byte(dataset, tmp_path, capsys):
    _, out = dataset
    assert main(["validate", str(out)]) == 0
    assert "OK" in capsys.readouterr().out
    bad = tmp_path / "bad"
    bad.mkdir()
    for p in out.glob("*.*"):
        (bad / p.name).write_bytes(p.read_bytes())
    tar = bad / "shard-000001.tar"
    data = bytearray(tar.read_bytes())
    data[2000] ^= 0x10
    tar.write_bytes(bytes(data))
    assert main(["validate", str(bad)]) == 1
    text = capsys.readouterr().out
    assert "shard-000001.tar" in text and "shard-000000.tar:" not in text


def test_rerun_skips_complete_shards_and_refuses_another_recipe(dataset, capsys):
    recipe, out = dataset
    before = {p.name: p.read_bytes() for p in out.glob("shard-*.tar")}
    assert main(["generate", str(recipe), "--out", str(out)]) == 0
    assert capsys.readouterr().err.count("complete, skipped") == 2
    assert before == {p.name: p.read_bytes() for p in out.glob("shard-*.tar")}
    other = recipe.with_name("other.yaml")
    other.write_text(yaml.safe_dump({**TINY, "seed": 6}))
    assert main(["generate", str(other), "--out", str(out)]) == 2
    assert "another recipe" in capsys.readouterr().err


def test_shard_slice_outside_the_recipe_is_refused(dataset, tmp_path, capsys):
    recipe, _ = dataset
    assert main(["generate", str(recipe), "--out", str(tmp_path / "o"), "--shards", "2:4"]) == 2
    assert "outside the recipe's 2 shard(s)" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_bad_recipe_is_one_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**TINY, "cameras": {"viewz": 2}}))
    assert main(["generate", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "recipe.cameras.viewz: unknown key" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_preview_writes_a_png(dataset, tmp_path):
    _, out = dataset
    png = tmp_path / "sheet.png"
    assert main(["preview", str(out), "--out", str(png)]) == 0
    from PIL import Image

    img = Image.open(png)
    assert img.width == 6 * 64 and img.height > 2 * 48


def test_views_agree_in_3d_and_the_trainer_loader_reads_them(dataset):
    """Depth + K + cam2world of two rendered views describe the same surfaces."""
    from training.data.stream import SourceSpec, first_pairs

    _, out = dataset
    scene = next(iter_shard(out / "shard-000000.tar"))
    (a, b), (ra, rb) = scene.views[:2], scene.record["views"][:2]
    Ka, Kb = np.array(ra["K"]), np.array(rb["K"])
    Ta, Tb = np.array(ra["cam2world"]), np.array(rb["cam2world"])
    v, u = np.nonzero(a.depth > 0)
    rays = np.stack([u, v, np.ones_like(u)], -1) @ np.linalg.inv(Ka).T
    world = (rays * a.depth[v, u][:, None]) @ Ta[:3, :3].T + Ta[:3, 3]
    cam_b = (world - Tb[:3, 3]) @ Tb[:3, :3]
    pix = cam_b @ Kb.T
    fu, fv = pix[:, 0] / pix[:, 2], pix[:, 1] / pix[:, 2]
    ub, vb = np.rint(fu).astype(int), np.rint(fv).astype(int)
    inside = (cam_b[:, 2] > 0) & (ub >= 0) & (ub < b.depth.shape[1]) & (vb >= 0) & (vb < b.depth.shape[0])
    assert inside.mean() > 0.2, "the two views overlap"
    # Points landing near a pixel centre of view b must be what b sees there (up to occlusion).
    centred = inside & (np.abs(fu - ub) < 0.1) & (np.abs(fv - vb) < 0.1)
    assert centred.sum() > 20
    err = np.abs(b.depth[vb[centred], ub[centred]] - cam_b[centred, 2]) / cam_b[centred, 2]
    # A wrong convention (ray length, transposed pose, pixel-edge K) breaks nearly every point;
    # occlusion between these widely spaced views breaks a minority.
    assert np.median(err) < 5e-3 and (err < 0.01).mean() > 0.5

    pairs = first_pairs(SourceSpec(str(out)), 2, resolution=(56, 42), pairs_per_scene=1)
    assert len(pairs) == 2, "one pair from each rendered scene"
    v1, _ = pairs[0]
    assert v1["img"].shape == (3, 42, 56) and v1["pts3d"].shape == (42, 56, 3)


def without_rgb_stats(record: dict) -> dict:
    """The scene record less what is measured on the RGB render (``clipped_share``)."""
    views = [{k: v for k, v in view.items() if k != "clipped_share"} for view in record["views"]]
    return {**record, "views": views}


def test_no_rgb_rerender_gives_identical_annotations(dataset, tmp_path):
    """Same recipe and seed -> byte-identical exact maps; --no-rgb skips only the beauty pass."""
    recipe, out = dataset
    again = tmp_path / "again"
    assert main(["generate", str(recipe), "--out", str(again), "--no-rgb"]) == 0
    for shard in ("shard-000000.tar", "shard-000001.tar"):
        first, second = next(iter_shard(out / shard)), next(iter_shard(again / shard))
        assert without_rgb_stats(first.record) == without_rgb_stats(second.record)
        for a, b in zip(first.views, second.views):
            for field in ("depth", "inst", "body", "dp"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
            assert b.rgb.max() == 0 and a.rgb.max() > 0
