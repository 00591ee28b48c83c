"""hamgen stats and the per-scene previews (sheet + point cloud) on exact synthetic geometry."""

import json

import numpy as np
import trimesh
from PIL import Image
from synthetic import CLOSED_SIZE, ROOM, closed_box_scene, write_scenes

from datagen.cli import main
from datagen.dataset.stats import dataset_stats

W, H = CLOSED_SIZE
BOX_MIN, BOX_MAX = np.array([-ROOM[0] / 2, -ROOM[1] / 2, 0.0]), np.array([ROOM[0] / 2, ROOM[1] / 2, ROOM[2]])


def test_stats_count_what_the_shards_hold(closed_box_dataset, tmp_path, capsys):
    scenes = [closed_box_scene(0), closed_box_scene(1)]
    stats = dataset_stats(closed_box_dataset)
    s = stats.series
    assert (stats.shards, stats.scenes, stats.views) == (2, 2, 6)
    assert s["persons per scene"] == [2, 2] and s["views per scene"] == [3, 3]
    views = [v for scene in scenes for v in scene.views]
    np.testing.assert_allclose(s["person pixels per view (%)"], [100 * (v.inst > 0).mean() for v in views])
    per_person = [float((v.inst == pid).sum()) for v in views for pid in (1, 2) if (v.inst == pid).any()]
    assert s["pixels per visible person"] == per_person and len(per_person) >= 6
    scene = scenes[0]
    centres = [np.array(v["cam2world"])[:3, 3] for v in scene.record["views"]]
    expected = sorted(np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i + 1, 3))
    np.testing.assert_allclose(sorted(s["camera baseline (m)"][:3]), expected)
    assert min(s["depth min (m)"]) > 0 and max(s["depth max (m)"]) < np.linalg.norm(BOX_MAX - BOX_MIN)
    assert stats.covisibility_source == "computed from depth"
    assert len(s["co-visibility"]) == 2 * 6 and 0.2 < np.median(s["co-visibility"]) <= 1.0

    png, summary = tmp_path / "stats.png", tmp_path / "stats.json"
    assert main(["stats", str(closed_box_dataset), "--plot", str(png), "--json", str(summary)]) == 0
    out = capsys.readouterr().out
    assert "camera baseline (m)" in out and "2 scene(s), 6 view(s)" in out
    assert Image.open(png).size[0] > 300
    assert json.loads(summary.read_text())["persons per scene"]["n"] == 2


def test_stats_use_the_covisibility_the_generator_recorded(tmp_path):
    scene = closed_box_scene(0)
    scene.record["covisibility"] = [[1.0, 0.25, 0.5], [0.125, 1.0, 0.75], [0.0, 0.5, 1.0]]
    write_scenes(tmp_path, [[scene]])
    stats = dataset_stats(tmp_path)
    assert stats.covisibility_source == "scene records"
    assert sorted(stats.series["co-visibility"]) == [0.0, 0.125, 0.25, 0.5, 0.5, 0.75]


def test_scene_preview_writes_a_sheet_and_a_cloud_inside_the_room(closed_box_dataset, tmp_path, capsys):
    scene = closed_box_scene(1)
    folder = tmp_path / "prev"
    assert main(["preview", str(closed_box_dataset), "--out", str(folder), "--scene", "1",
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
    assert person.sum() == sum(int((v.inst > 0).sum()) for v in scene.views)  # persons' pixels, own colours

    assert main(["preview", str(closed_box_dataset), "--out", str(folder), "--scene", "9"]) == 2
    assert "no scene [9]" in capsys.readouterr().err
