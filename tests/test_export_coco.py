"""``hamgen export-coco``: the export loaded and scored by pycocotools, its masks, keypoints and
DensePose fields checked against the synthetic scenes' exact maps."""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
import tarfile
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from synthetic import box_scene, write_dataset, write_scenes

from datagen.atomic import atomic_write_json
from datagen.cli import main
from datagen.dataset.format import RGB_MEMBER, view_member
from datagen.dataset.shards import iter_dataset
from datagen.export import coco

mask_utils = pytest.importorskip("pycocotools.mask")
COCO = pytest.importorskip("pycocotools.coco").COCO
COCOeval = pytest.importorskip("pycocotools.cocoeval").COCOeval


def _load(path: Path):
    with contextlib.redirect_stdout(io.StringIO()):
        return COCO(str(path))


def _export(dataset: Path, out: Path, *args: str) -> dict:
    assert main(["export-coco", str(dataset), "--out", str(out), "--no-progress", *args]) == 0
    return json.loads((out / "annotations" / f"{dataset.name}.json").read_text())


def _views(dataset: Path) -> dict[tuple[int, str], object]:
    return {(s.index, s.view_records[i]["name"]): s.view(i)
            for s in iter_dataset(dataset) for i in range(len(s.view_records))}


@pytest.fixture(scope="module")
def exported(synthetic_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("coco")
    return out, _export(synthetic_dataset, out)


def test_rle_is_pycocotools_rle():
    rng = np.random.default_rng(3)
    masks = [np.zeros((5, 7), bool), np.ones((5, 7), bool), np.eye(6, dtype=bool)]
    for _ in range(40):
        h, w = rng.integers(1, 50, 2)
        masks.append(rng.random((h, w)) < rng.random())
    for mask in masks:
        ours = coco.encode_rle(mask)
        ref = mask_utils.encode(np.asfortranarray(mask.astype(np.uint8)))
        assert ours == {"size": list(ref["size"]), "counts": ref["counts"].decode()}
        if mask.any():
            assert coco.mask_bbox(mask) == mask_utils.toBbox(ref).tolist()


def test_self_evaluation_scores_ap_one(exported):
    out, data = exported
    gt = _load(out / "annotations" / "ds.json")
    assert len(data["annotations"]) > 0 and gt.getCatIds() == [coco.PERSON_CATEGORY_ID]
    detections = [{**{k: a[k] for k in ("image_id", "category_id", "segmentation", "bbox", "keypoints")},
                   "score": 1.0} for a in data["annotations"]]
    for iou_type in ("segm", "bbox", "keypoints"):
        with contextlib.redirect_stdout(io.StringIO()):
            evaluation = COCOeval(gt, gt.loadRes(detections), iou_type)
            evaluation.evaluate()
            evaluation.accumulate()
            evaluation.summarize()
        assert evaluation.stats[0] == pytest.approx(1.0), iou_type


def test_masks_boxes_and_images_are_the_shards(exported, synthetic_dataset):
    out, data = exported
    gt = _load(out / "annotations" / "ds.json")
    views = _views(synthetic_dataset)
    images = {im["id"]: im for im in data["images"]}
    assert len(images) == len(views) == 4 * 3
    samples = {s.index: s for s in iter_dataset(synthetic_dataset)}
    for image in images.values():
        view = views[(image["hamgen_scene"], image["hamgen_view"])]
        member = samples[image["hamgen_scene"]].members[view_member(image["hamgen_view"], RGB_MEMBER)]
        assert (out / "images" / "ds" / image["file_name"]).read_bytes() == member
        assert (image["height"], image["width"]) == view.inst.shape
        record = samples[image["hamgen_scene"]].record["views"]
        assert image["hamgen_K"] == next(v["K"] for v in record if v["name"] == image["hamgen_view"])
    seen = set()
    for ann in data["annotations"]:
        image = images[ann["image_id"]]
        view = views[(image["hamgen_scene"], image["hamgen_view"])]
        pid = ann["hamgen_person"]
        seen.add((ann["image_id"], pid))
        np.testing.assert_array_equal(gt.annToMask(ann), view.inst == pid)
        np.testing.assert_array_equal(mask_utils.decode(ann["hamgen_body_segmentation"]), view.body == pid)
        assert ann["area"] == int((view.inst == pid).sum())
        rows, cols = np.nonzero(view.inst == pid)
        assert ann["bbox"] == [cols.min(), rows.min(), cols.max() - cols.min() + 1, rows.max() - rows.min() + 1]
    # every person visible in an image has its annotation
    assert seen == {(i, pid) for i, im in images.items()
                    for pid in np.unique(views[(im["hamgen_scene"], im["hamgen_view"])].inst) if pid}


def test_keypoints_are_coco17_with_coco_visibility_inside_their_mask(exported, synthetic_dataset):
    out, data = exported
    gt = _load(out / "annotations" / "ds.json")
    category = data["categories"][0]
    assert category["keypoints"] == list(coco.COCO_KEYPOINT_NAMES) and len(category["skeleton"]) == 19
    records = {s.index: s.record for s in iter_dataset(synthetic_dataset)}
    images = {im["id"]: im for im in data["images"]}
    visible = 0
    for ann in data["annotations"]:
        image = images[ann["image_id"]]
        person = next(p for p in records[image["hamgen_scene"]]["persons"] if p["id"] == ann["hamgen_person"])
        ours = np.array(person["keypoints2d"][image["hamgen_view"]])
        kps = np.array(ann["keypoints"]).reshape(17, 3)
        np.testing.assert_array_equal(kps[:, 2], ours[:17, 2])
        labelled = kps[:, 2] > 0
        np.testing.assert_allclose(kps[labelled, :2], ours[:17][labelled, :2], atol=1e-3)
        assert (kps[~labelled, :2] == 0).all() and ann["num_keypoints"] == int(labelled.sum())
        foot = np.array(ann["hamgen_foot_keypoints"]).reshape(6, 3)
        np.testing.assert_array_equal(foot[:, 2], ours[17:, 2])
        mask = gt.annToMask(ann)
        for x, y, v in kps:
            if v == 2:
                visible += 1
                assert mask[round(y), round(x)]
    assert visible > 50


def test_keypoints_follow_the_datasets_joint_names():
    names = ["left_heel", *coco.COCO_KEYPOINT_NAMES[::-1], "right_heel", "a", "b", "c", "d"]
    layout = coco.KeypointLayout.from_joint_names(names)
    assert [names[i] for i in layout.coco] == list(coco.COCO_KEYPOINT_NAMES)
    assert layout.foot_names == ("left_heel", "right_heel", "a", "b", "c", "d")
    with pytest.raises(coco.CocoExportError, match="lack COCO keypoints nose"):
        coco.KeypointLayout.from_joint_names([n for n in names if n != "nose"])


def _striped_parts_dataset(root: Path) -> Path:
    """One scene whose body pixels carry every DensePose part, in vertical stripes."""
    scene = box_scene(0)
    for view in scene.views:
        cols = np.broadcast_to(np.arange(view.body.shape[1]), view.body.shape)
        view.dp[..., 5] = np.where(view.body > 0, 1 + (cols // 3) % 24, 0)
    return write_scenes(root, [[scene]])


def test_densepose_points_and_masks_read_back_as_densepose_reads_them(tmp_path):
    dataset = _striped_parts_dataset(tmp_path / "ds")
    data = _export(dataset, tmp_path / "out", "--dp-points", "50")
    views = _views(dataset)
    images = {im["id"]: im for im in data["images"]}
    assert data["categories"][0]["hamgen_dp_coarse_parts"] == list(coco.COARSE_PART_NAMES)
    for ann in data["annotations"]:
        view = views[(0, images[ann["image_id"]]["hamgen_view"])]
        body = view.body == ann["hamgen_person"]
        x0, y0, w, h = ann["bbox"]
        n = len(ann["dp_x"])
        assert n == min(50, int(body.sum()))
        assert all(len(ann[k]) == n for k in ("dp_y", "dp_I", "dp_U", "dp_V", "hamgen_dp_template"))
        # DensePose's loaders: pixel = box corner + dp * size / 256 (pixel edges)
        cols = np.round(x0 + np.array(ann["dp_x"]) * w / 256 - 0.5).astype(int)
        rows = np.round(y0 + np.array(ann["dp_y"]) * h / 256 - 0.5).astype(int)
        assert body[rows, cols].all() and len(set(zip(rows, cols))) == n
        np.testing.assert_array_equal(ann["dp_I"], view.part[rows, cols])
        np.testing.assert_allclose(ann["dp_U"], view.dp[rows, cols, 3], atol=1e-6)
        np.testing.assert_allclose(ann["dp_V"], view.dp[rows, cols, 4], atol=1e-6)
        np.testing.assert_allclose(ann["hamgen_dp_template"], view.template[rows, cols], atol=1e-6)
        # dp_masks: 14 coarse parts over the box at 256 x 256; resized back to the box they
        # are the body mask with each pixel's coarse part
        assert len(ann["dp_masks"]) == 14
        labels = np.zeros((256, 256), np.uint8)
        for k, rle in enumerate(ann["dp_masks"], start=1):
            if rle:
                labels[mask_utils.decode(rle) > 0] = k
        ys = ((np.arange(h) + 0.5) * 256 / h).astype(int)
        xs = ((np.arange(w) + 0.5) * 256 / w).astype(int)
        back = labels[np.ix_(ys, xs)]
        box = np.s_[y0:y0 + h, x0:x0 + w]
        expected = np.where(body[box], coco.COARSE_OF_PART[view.part[box].astype(int)], 0)
        assert (back == expected).mean() > 0.97
        assert set(np.unique(expected)) - {0} <= set(np.unique(labels))


def test_coarse_parts_are_densepose_groups():
    fine_names = ["torso", "torso", "right_hand", "left_hand", "left_foot", "right_foot",
                  "upper_leg_right", "upper_leg_left", "upper_leg_right", "upper_leg_left",
                  "lower_leg_right", "lower_leg_left", "lower_leg_right", "lower_leg_left",
                  "upper_arm_left", "upper_arm_right", "upper_arm_left", "upper_arm_right",
                  "lower_arm_left", "lower_arm_right", "lower_arm_left", "lower_arm_right",
                  "head", "head"]
    assert [coco.COARSE_PART_NAMES[c - 1] for c in coco.COARSE_OF_PART[1:]] == fine_names


def test_small_persons_are_crowd_or_skipped_and_hidden_ones_counted(tmp_path, capsys):
    scene = box_scene(0)
    ghost = dict(scene.record["persons"][0], id=3)  # in the record, on no pixel
    scene.record["persons"].append(ghost)
    dataset = write_scenes(tmp_path / "ds", [[scene]])
    areas = sorted(int((v.inst == pid).sum()) for v in scene.views for pid in (1, 2) if (v.inst == pid).any())
    threshold = areas[len(areas) // 2]
    hidden = 3 * len(scene.views) - len(areas)  # the ghost in every view, the others where out of frame
    capsys.readouterr()
    data = _export(dataset, tmp_path / "crowd", "--min-pixels", str(threshold))
    crowd = [a for a in data["annotations"] if a["iscrowd"]]
    assert len(data["annotations"]) == len(areas)
    assert sorted(a["area"] for a in crowd) == [a for a in areas if a < threshold] and crowd
    printed = capsys.readouterr().out
    assert f"{len(crowd)} small as iscrowd" in printed and f"skipped {hidden} hidden and 0 small" in printed
    data = _export(dataset, tmp_path / "skip", "--min-pixels", str(threshold), "--small", "skip")
    assert all(a["area"] >= threshold and not a["iscrowd"] for a in data["annotations"])
    assert f"skipped {hidden} hidden and {len(crowd)} small" in capsys.readouterr().out


def test_views_and_linked_images(synthetic_dataset, tmp_path):
    data = _export(synthetic_dataset, tmp_path, "--views", "v01", "2", "--images", "link")
    assert sorted({im["hamgen_view"] for im in data["images"]}) == ["v01", "v02"]
    assert len(data["images"]) == 8 and not (tmp_path / "images").exists()
    for image in data["images"]:
        with tarfile.open(synthetic_dataset / image["hamgen_shard"]) as tar:
            assert image["hamgen_member"] in tar.getnames()


def test_unknown_view_and_duplicate_split_are_one_clear_error(synthetic_dataset, tmp_path, capsys):
    assert main(["export-coco", str(synthetic_dataset), "--out", str(tmp_path), "--views", "v07"]) == 2
    assert "no view 'v07' (it has v00, v01, v02)" in capsys.readouterr().err
    twin = tmp_path / "other" / synthetic_dataset.name
    shutil.copytree(synthetic_dataset, twin)
    assert main(["export-coco", str(synthetic_dataset), str(twin), "--out", str(tmp_path)]) == 2
    assert "both be split ds" in capsys.readouterr().err


def _rename_view(scene):
    scene.record["views"][1]["name"] = scene.views[1].name = "../../escape"
    for person in scene.record["persons"]:
        person["keypoints2d"]["../../escape"] = person["keypoints2d"].pop("v01")


def _nan_densepose(scene):
    scene.views[0].dp[..., 3] = np.where(scene.views[0].body > 0, np.nan, 0.0)


def _no_person_id(scene):
    del scene.record["persons"][1]["id"]


@pytest.mark.parametrize(("spoil", "message"), [
    (_rename_view, r"scene-0000000.*\.\./\.\./escape"),
    (_nan_densepose, "shard-000000.tar: scene-0000000: unusable scene record or map .*JSON"),
    (_no_person_id, "scene-0000000.*id"),
])
def test_a_bad_record_is_one_error_naming_the_scene(tmp_path, capsys, spoil, message):
    scene = box_scene(0)
    spoil(scene)
    dataset = write_scenes(tmp_path / "ds", [[scene]])
    assert main(["export-coco", str(dataset), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "escape.png").exists() and not list(tmp_path.rglob("*.json*.tmp"))


def test_a_scene_twice_is_refused(tmp_path, capsys):
    dataset = write_scenes(tmp_path / "ds", [[box_scene(0)], [box_scene(0)]])
    assert main(["export-coco", str(dataset), "--out", str(tmp_path / "out"), "--no-progress"]) == 2
    assert "shard-000001.tar: scene-0000000 appears twice" in capsys.readouterr().err


def test_splits_and_repeatable_output(synthetic_dataset, tmp_path):
    val = tmp_path / "val"
    shutil.copytree(synthetic_dataset, val)
    manifest = json.loads((val / "dataset.json").read_text())
    atomic_write_json(val / "dataset.json", {**manifest, "joint_names": [
        *coco.COCO_KEYPOINT_NAMES, *coco.FOOT_KEYPOINT_NAMES]})
    for out in ("a", "b"):
        assert main(["export-coco", str(synthetic_dataset), str(val), "--out", str(tmp_path / out),
                     "--no-progress"]) == 0
    for split in ("ds", "val"):
        first = (tmp_path / "a" / "annotations" / f"{split}.json").read_bytes()
        assert first == (tmp_path / "b" / "annotations" / f"{split}.json").read_bytes()
    assert sorted(p.name for p in (tmp_path / "a" / "images").iterdir()) == ["ds", "val"]
    assert not list((tmp_path / "a").rglob("*.tmp"))


def _peak_bytes(dataset: Path, out: Path) -> int:
    tracemalloc.start()
    coco.export_dataset(dataset, out)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def test_memory_does_not_grow_with_the_dataset(tmp_path):
    small = write_dataset(tmp_path / "small", n_shards=1, per_shard=2, views=2)
    large = write_dataset(tmp_path / "large", n_shards=4, per_shard=6, views=2)
    coco.export_dataset(small, tmp_path / "out")  # one-time allocations (imports, caches) first
    assert _peak_bytes(large, tmp_path / "out") < 1.3 * _peak_bytes(small, tmp_path / "out")
