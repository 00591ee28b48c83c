"""Recipe -> shards + ``dataset.json``: the generation driver.

A shard is a pure function of (recipe, shard index). Complete shards (sidecar present, checksum
matching) are skipped on a rerun, so an interrupted run resumes; ``dataset.json`` is assembled
from the sidecars at the end.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

import datagen
from datagen import humans
from datagen.recipe import Recipe
from datagen.scene import build_scene, scene_seed
from datagen.shards import (
    TMP_SUFFIX,
    SceneData,
    ShardWriter,
    ViewData,
    atomic_write_json,
    dataset_manifest,
    sha256_file,
    shard_name,
)
from datagen.spec import SceneSpec


class GenerateError(RuntimeError):
    pass


def keypoints2d(spec: SceneSpec, views: list[ViewData]) -> dict[int, dict[str, list]]:
    """Per person, per view: [u, v, visible] with visible 0 = out of frame, 1 = occluded,
    2 = the pixel at the keypoint shows this person."""
    out: dict[int, dict[str, list]] = {p.id: {} for p in spec.persons}
    for cam, view in zip(spec.cameras, views):
        for person in spec.persons:
            uv, z = cam.project(person.joints3d)
            rows = []
            for (u, v), depth in zip(uv, z):
                iu, iv = int(np.rint(u)), int(np.rint(v))
                if depth <= 0 or not (0 <= iu < cam.width and 0 <= iv < cam.height):
                    vis = 0
                else:
                    vis = 2 if int(view.inst[iv, iu]) == person.id else 1
                rows.append([round(float(u), 3), round(float(v), 3), vis])
            out[person.id][cam.name] = rows
    return out


def scene_record(spec: SceneSpec, views: list[ViewData]) -> dict[str, Any]:
    record = spec.to_json()
    kp = keypoints2d(spec, views)
    for person in record["persons"]:
        person["keypoints2d"] = kp[person["id"]]
    return record


def manifest_extra() -> dict[str, Any]:
    body = humans.body_model()
    return {
        "template_box": humans.TEMPLATE_BOX,
        "joint_names": body.joint_names,
        "part_names": humans.PART_NAMES,
    }


def generator_info() -> dict[str, str]:
    from datagen.blender.renderer import blender_version

    return {"version": datagen.__version__, "blender": blender_version(),
            "anny": humans.ANNY_VERSION}


def shard_scenes(recipe: Recipe, shard: int) -> range:
    start = shard * recipe.scenes_per_shard
    return range(start, min(start + recipe.scenes_per_shard, recipe.scenes))


def shard_is_complete(out: Path, shard: int) -> bool:
    tar, sidecar = out / shard_name(shard), (out / shard_name(shard)).with_suffix(".json")
    if not (tar.exists() and sidecar.exists()):
        return False
    try:
        info = json.loads(sidecar.read_text())
    except json.JSONDecodeError:
        return False
    return info.get("bytes") == tar.stat().st_size and info.get("sha256") == sha256_file(tar)


def _check_recipe_lock(out: Path, recipe: Recipe, force: bool) -> None:
    """Refuse to mix shards of two recipes in one folder."""
    lock = out / "recipe.json"
    if lock.exists():
        previous = json.loads(lock.read_text())
        if previous.get("recipe_sha256") != recipe.sha256():
            if not force:
                raise GenerateError(
                    f"{out} holds shards of another recipe (sha256 "
                    f"{previous.get('recipe_sha256', '?')[:12]}…, now {recipe.sha256()[:12]}…); "
                    "use a new --out folder or --force to discard them")
            for path in out.glob("shard-*"):
                path.unlink()
            (out / "dataset.json").unlink(missing_ok=True)
    atomic_write_json(lock, {"recipe_sha256": recipe.sha256(), "recipe": recipe.to_dict()})


def generate(recipe: Recipe, out: str | Path, *, force: bool = False, rgb: bool = True,
             shards: range | None = None,
             progress: Callable[[str], None] = lambda msg: print(msg, file=sys.stderr, flush=True),
             ) -> dict[str, Any] | None:
    """Render the recipe's shards into ``out``; returns the manifest once every shard exists."""
    from datagen.blender.renderer import BlenderRenderer, render_settings

    out = Path(out)
    shards = range(recipe.num_shards) if shards is None else shards
    if shards.start < 0 or shards.stop > recipe.num_shards or len(shards) == 0:
        raise GenerateError(f"--shards {shards.start}:{shards.stop} is outside the recipe's "
                            f"{recipe.num_shards} shard(s) (0:{recipe.num_shards})")
    out.mkdir(parents=True, exist_ok=True)
    _check_recipe_lock(out, recipe, force)
    # Only this run's shards: another machine may be writing other shards into the same folder.
    for shard in shards:
        (out / (shard_name(shard) + TMP_SUFFIX)).unlink(missing_ok=True)
    settings = render_settings(recipe.render, rgb=rgb)
    renderer = BlenderRenderer(settings)
    t_start = time.perf_counter()
    done_scenes = done_views = 0
    total = sum(len(shard_scenes(recipe, s)) for s in shards)
    for shard in shards:
        if shard_is_complete(out, shard):
            progress(f"shard {shard:06d}: complete, skipped")
            continue
        with ShardWriter(out, shard) as writer:
            for index in shard_scenes(recipe, shard):
                try:
                    spec = build_scene(recipe, index)
                    views = renderer.render(spec)
                except Exception as exc:
                    raise GenerateError(
                        f"scene {index} (seed {recipe.seed}, scene seed "
                        f"{scene_seed(recipe.seed, index)}) failed: {exc}") from exc
                writer.add(SceneData(index=index, record=scene_record(spec, views), views=views))
                done_scenes += 1
                done_views += len(views)
                elapsed = time.perf_counter() - t_start
                eta = elapsed / done_scenes * (total - done_scenes)
                progress(f"scene {index}: {done_scenes}/{total} scenes, "
                         f"{done_views / elapsed:.2f} views/s, ETA {eta:.0f} s")
    t = renderer.timings
    progress(f"render time: build {t.build_s:.1f} s, rgb {t.rgb_s:.1f} s, "
             f"data passes {t.data_s:.1f} s, read {t.read_s:.1f} s")
    return assemble_manifest(out, recipe)


def assemble_manifest(out: Path, recipe: Recipe) -> dict[str, Any] | None:
    """Write ``dataset.json`` from the shard sidecars if every shard of the recipe is there."""
    infos = []
    for shard in range(recipe.num_shards):
        sidecar = (out / shard_name(shard)).with_suffix(".json")
        if not sidecar.exists():
            return None
        infos.append(json.loads(sidecar.read_text()))
    manifest = dataset_manifest(
        name=recipe.name, seed=recipe.seed, recipe=recipe.to_dict(),
        recipe_sha256=recipe.sha256(), generator=generator_info(), shards=infos,
        extra=manifest_extra())
    atomic_write_json(out / "dataset.json", manifest)
    return manifest
