"""Recipe -> shards + ``dataset.json``: the generation driver.

A shard is a pure function of (recipe, shard index) (:mod:`datagen.pipeline.work`). The driver
locks the output folder to one recipe, skips complete shards (sidecar present, checksum
matching) so an interrupted run resumes, hands the rest to an executor
(:mod:`datagen.pipeline.executors`) and assembles ``dataset.json`` from the sidecars at the end.
"""

from __future__ import annotations

import json
import os
import socket
import sys
from pathlib import Path
from typing import Any

import datagen
from datagen import humans
from datagen.atomic import TMP_SUFFIX, atomic_write_json, sha256_file
from datagen.dataset.shards import dataset_manifest, shard_name
from datagen.pipeline import executors
from datagen.pipeline.errors import GenerateError
from datagen.pipeline.events import Failure
from datagen.pipeline.progress import Progress
from datagen.pipeline.work import shard_scenes
from datagen.recipe import Recipe
from datagen.seeds import SEED_SCHEME

EXECUTORS = ("local", "ray")


def manifest_extra() -> dict[str, Any]:
    body = humans.body_model()
    return {
        "template_box": humans.TEMPLATE_BOX,
        "joint_names": body.joint_names,
        "part_names": humans.PART_NAMES,
    }


def generator_info() -> dict[str, str]:
    """What made the data: hamgen's, Blender's and Anny's versions and the seed-stream scheme
    (:data:`datagen.seeds.SEED_SCHEME`), any of which changes the scenes of a seed."""
    from datagen.blender.renderer import blender_version

    return {"version": datagen.__version__, "blender": blender_version(),
            "anny": humans.ANNY_VERSION, "seed_scheme": SEED_SCHEME}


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
             shards: range | None = None, workers: int = 1, executor: str = "local",
             ray_address: str | None = None, progress: Progress | None = None,
             ) -> dict[str, Any] | None:
    """Render the recipe's shards into ``out``; returns the manifest once every shard exists.

    ``executor="local"``: a pool of ``workers`` Blender processes (0 = render in this process);
    ``"ray"``: one Ray task per shard, on a local instance of ``workers`` CPUs or the cluster at
    ``ray_address``. Complete shards are skipped; each failed scene is reported (index and seed)
    after the other shards are done, as one :class:`GenerateError`.
    """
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
    failures: list[Failure] = []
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
