"""Recipe -> shards + ``dataset.json``: the generation driver.

A shard is a pure function of (recipe, shard index). Complete shards (sidecar present, checksum
matching) are skipped on a rerun, so an interrupted run resumes; ``dataset.json`` is assembled
from the sidecars at the end.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import datagen
from datagen import humans
from datagen.atomic import TMP_SUFFIX, atomic_write_json, sha256_file
from datagen.dataset.covisibility import covisibility
from datagen.dataset.shards import (
    SceneData,
    ShardWriter,
    ViewData,
    dataset_manifest,
    scene_key,
    shard_name,
)
from datagen.people.keypoints import keypoints2d as people_keypoints2d
from datagen.pipeline.progress import Progress
from datagen.recipe import Recipe
from datagen.scene import build_scene, scene_seed
from datagen.spec import SceneSpec


class GenerateError(RuntimeError):
    pass


def keypoints2d(spec: SceneSpec, views: list[ViewData]) -> dict[int, dict[str, list]]:
    """Per person, per view: [u, v, visible] with visible 0 = out of frame, 1 = occluded,
    2 = visible (depth-tested against the rendered depth, see datagen/people/keypoints.py)."""
    return people_keypoints2d(spec.persons, spec.cameras, [v.depth for v in views])


def scene_record(spec: SceneSpec, views: list[ViewData]) -> dict[str, Any]:
    record = spec.to_json()
    kp = keypoints2d(spec, views)
    for person in record["persons"]:
        person["keypoints2d"] = kp[person["id"]]
    record["covisibility"] = covisibility(spec.cameras, [v.depth for v in views]).round(4).tolist()
    from datagen.rooms.lighting import clipped_share  # exposure check, docs/rooms.md

    for view_record, view in zip(record["views"], views):
        view_record["clipped_share"] = round(clipped_share(view.rgb), 5)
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


class SceneFailure(GenerateError):
    """One scene that could not be built or rendered; names its index and seed."""

    def __init__(self, index: int, seed: int, error: str) -> None:
        super().__init__(f"scene {index} (scene seed {seed}) failed: {error}")
        self.index, self.seed, self.error = index, seed, error


def render_scene(recipe: Recipe, index: int, renderer) -> SceneData:
    """Build and render scene ``index``: a pure function of (recipe, index)."""
    try:
        spec = build_scene(recipe, index)
        views = renderer.render(spec)
        return SceneData(index=index, record=scene_record(spec, views), views=views)
    except Exception as exc:
        raise SceneFailure(index, scene_seed(recipe.seed, index),
                           f"{type(exc).__name__}: {exc}") from exc


def render_shard(recipe: Recipe, out: Path, shard: int, renderer,
                 on_scene_start: Callable[[int], None] = lambda index: None,
                 on_scene: Callable[[int, int, float], None] = lambda index, views, s: None,
                 ) -> dict[str, Any]:
    """Render shard ``shard`` into ``out`` (temp name, renamed when complete, then its sidecar);
    returns the sidecar. ``on_scene(index, views, seconds)`` follows each scene."""
    writer = ShardWriter(out, shard)
    try:
        for index in shard_scenes(recipe, shard):
            on_scene_start(index)
            t0 = time.perf_counter()
            scene = render_scene(recipe, index, renderer)
            writer.add(scene)
            on_scene(index, len(scene.views), time.perf_counter() - t0)
    except BaseException:
        writer.abort()
        raise
    return writer.close()


def render_one_scene(recipe: Recipe, out: str | Path, index: int, *, rgb: bool = True) -> Path:
    """Render scene ``index`` alone, in this process, into ``out/scenes/scene-NNNNNNN.tar``
    (same members as in a shard): for re-rendering the scene a failure report names."""
    from datagen.blender.renderer import BlenderRenderer, render_settings

    if not 0 <= index < recipe.scenes:
        raise GenerateError(f"--scene {index} is outside the recipe's scenes 0..{recipe.scenes - 1}")
    folder = Path(out) / "scenes"
    folder.mkdir(parents=True, exist_ok=True)
    renderer = BlenderRenderer(render_settings(recipe.render, rgb=rgb))
    path = folder / f"{scene_key(index)}.tar"
    writer = ShardWriter(folder, index, path=path)
    try:
        writer.add(render_scene(recipe, index, renderer))
    except BaseException:
        writer.abort()
        raise
    writer.close()
    return path


EXECUTORS = ("local", "ray")


def generate(recipe: Recipe, out: str | Path, *, force: bool = False, rgb: bool = True,
             shards: range | None = None, workers: int = 1, executor: str = "local",
             ray_address: str | None = None, progress: Progress | None = None,
             ) -> dict[str, Any] | None:
    """Render the recipe's shards into ``out``; returns the manifest once every shard exists.

    ``executor="local"``: a pool of ``workers`` Blender processes (0 = render in this process);
    ``"ray"``: one Ray task per shard, on a local instance of ``workers`` CPUs or the cluster at
    ``ray_address``. Complete shards are skipped; each failed scene is reported (index and seed)
    after the other shards are done, as one :class:`GenerateError`.
    """
    from datagen.pipeline import executors

    out = Path(out)
    shards = range(recipe.num_shards) if shards is None else shards
    if shards.start < 0 or shards.stop > recipe.num_shards or len(shards) == 0:
        raise GenerateError(f"--shards {shards.start}:{shards.stop} is outside the recipe's "
                            f"{recipe.num_shards} shard(s) (0:{recipe.num_shards})")
    if executor not in EXECUTORS:
        raise GenerateError(f"unknown executor {executor!r} (allowed: {', '.join(EXECUTORS)})")
    if workers < 0 or (executor == "ray" and workers == 0 and ray_address is None):
        raise GenerateError(f"--workers must be >= 1 (0: in this process, local only), got {workers}")
    out.mkdir(parents=True, exist_ok=True)
    _check_recipe_lock(out, recipe, force)
    # Only this run's shards: another machine may be writing other shards into the same folder.
    for shard in shards:
        (out / (shard_name(shard) + TMP_SUFFIX)).unlink(missing_ok=True)
    pending = []
    for shard in shards:
        if shard_is_complete(out, shard):
            if progress is not None:
                progress.note(f"shard {shard:06d}: complete, skipped")
            else:
                print(f"shard {shard:06d}: complete, skipped", file=sys.stderr, flush=True)
        else:
            pending.append(shard)
    log_dir = out / "logs" / f"{socket.gethostname()}-{os.getpid()}"
    if progress is None:
        progress = Progress(sum(len(shard_scenes(recipe, s)) for s in pending),
                            views_per_scene=recipe.cameras.views, log_dir=log_dir)
    failures: list[executors.Failure] = []
    try:
        if not pending:
            pass
        elif executor == "ray":
            failures = executors.run_ray(recipe, out, pending, rgb=rgb, progress=progress,
                                         address=ray_address, workers=workers, log_dir=log_dir)
        elif workers == 0:
            failures = executors.run_in_process(recipe, out, pending, rgb=rgb, progress=progress)
        else:
            failures = executors.LocalPool(workers, log_dir, recipe.workers).run(
                recipe, out, pending, rgb=rgb, progress=progress)
    finally:
        progress.close()
    if failures:
        raise GenerateError(
            f"{len(failures)} shard(s) failed (worker logs in {log_dir}):\n"
            + "\n".join(f"  {f}" for f in failures)
            + "\nrerun the same command to retry them; render one scene alone with --scene N")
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
