"""hamgen stats and the per-scene previews (sheet + point cloud) on exact synthetic geometry."""

import json

import numpy as np
import trimesh
from PIL import Image
from test_validate import BOX_MAX, BOX_MIN, H, W, box_scene, write_box_dataset

from datagen.atomic import atomic_write_json
from datagen.cli import main
from datagen.dataset.shards import ShardWriter, dataset_manifest
from datagen.dataset.stats import dataset_stats


def test_stats_count_what_the_shards_hold(tmp_path, capsys):
    write_box_dataset(tmp_path, shards=2)
    stats = dataset_stats(tmp_path)
    s = stats.series
    assert (stats.shards, stats.scenes, stats.views) == (2, 2, 6)
    assert s["persons per scene"] == [1, 1] and s["views per scene"] == [3, 3]
    np.testing.assert_allclose(s["person pixels per view (%)"], 100 * 60 / (H * W))
    assert s["pixels per visible person"] == [60.0] * 6
    scene = box_scene(0)
    centres = [np.array(v["cam2world"])[:3, 3] for v in scene.record["views"]]
    expected = sorted(np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i + 1, 3))
    np.testing.assert_allclose(sorted(s["camera baseline (m)"][:3]), expected)
    assert min(s["depth min (m)"]) > 0 and max(s["depth max (m)"]) < np.linalg.norm(BOX_MAX - BOX_MIN)
    assert stats.covisibility_source == "computed from depth"
    assert len(s["co-visibility"]) == 2 * 6 and 0.2 < np.median(s["co-visibility"]) <= 1.0

    png, summary = tmp_path / "stats.png", tmp_path / "stats.json"
    assert main(["stats", str(tmp_path), "--plot", str(png), "--json", str(summary)]) == 0
    out = capsys.readouterr().out
    assert "camera baseline (m)" in out and "2 scene(s), 6 view(s)" in out
    assert Image.open(png).size[0] > 300
    assert json.loads(summary.read_text())["persons per scene"]["n"] == 2


def test_stats_use_the_covisibility_the_generator_recorded(tmp_path):
    scene = box_scene(0)
    scene.record["covisibility"] = [[1.0, 0.25, 0.5], [0.125, 1.0, 0.75], [0.0, 0.5, 1.0]]
    writer = ShardWriter(tmp_path, 0)
    writer.add(scene)
    atomic_write_json(tmp_path / "dataset.json", dataset_manifest(
        name="box", seed=0, recipe={}, recipe_sha256="0" * 64,
        generator={"version": "t", "blender": "-", "anny": "-"}, shards=[writer.close()]))
    stats = dataset_stats(tmp_path)
    assert stats.covisibility_source == "scene records"
    assert sorted(stats.series["co-visibility"]) == [0.0, 0.125, 0.25, 0.5, 0.5, 0.75]


def test_scene_preview_writes_a_sheet_and_a_cloud_inside_the_room(tmp_path, capsys):
    write_box_dataset(tmp_path / "data", shards=2)
    folder = tmp_path / "prev"
    assert main(["preview", str(tmp_path / "data"), "--out", str(folder), "--scene", "1",
                 "--color", "person"]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["scene-0000001.ply", "scene-0000001.png"]
    sheet = Image.open(folder / "scene-0000001.png")
    assert sheet.width >= 7 * W and sheet.height > 3 * H
    cloud = trimesh.load(folder / "scene-0000001.ply")
    assert len(cloud.vertices) == 3 * H * W  # every pixel of the 3 views has depth
    assert (cloud.vertices >= BOX_MIN - 1e-4).all() and (cloud.vertices <= BOX_MAX + 1e-4).all()
    # Points of the wall the box is closed by lie on that wall: depth and cameras agree.
    on_walls = np.isclose(cloud.vertices, BOX_MIN, atol=1e-4) | np.isclose(cloud.vertices, BOX_MAX, atol=1e-4)
    assert on_walls.any(axis=1).all()
    colours = np.asarray(cloud.colors)[:, :3]
    person = ~(colours == 128).all(axis=1)
    assert person.sum() == 3 * 60  # the person's pixels, in its own colour

    assert main(["preview", str(tmp_path / "data"), "--out", str(folder), "--scene", "9"]) == 2
    assert "no scene [9]" in capsys.readouterr().err
