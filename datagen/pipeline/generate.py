"""Recipe -> shards + ``dataset.json``: the generation driver.

A shard is a pure function of (recipe, shard index) (:mod:`datagen.pipeline.work`). The driver
locks the output folder to one recipe, skips complete shards (sidecar present, checksum
matching) so an interrupted run resumes, takes the lock of each shard it renders
(:mod:`datagen.pipeline.locks`; a shard another run holds is waited for, then skipped or
rendered), hands its shards to an executor (:mod:`datagen.pipeline.executors`) and, once every
shard of the recipe is complete, merges ``dataset.json`` from the sidecars. Several runs may
share a folder (a second run on the same ``--out``, the slices of a SLURM array): each file is
written under a temporary name of its own, and the manifest lists only verified shards.
"""

from __future__ import annotations

import json
import os
import socket
import sys
import time
from pathlib import Path
from typing import Any

import datagen
from datagen import humans
from datagen.atomic import (
    DiskFullError,
    atomic_write_json,
    remove_stale_temps,
    sha256_file,
)
from datagen.dataset.shards import dataset_manifest, shard_name
from datagen.pipeline import executors
from datagen.pipeline.errors import GenerateError
from datagen.pipeline.events import Failure
from datagen.pipeline.locks import LockOwner, ShardLocks, lock_path
from datagen.pipeline.progress import Progress
from datagen.pipeline.work import shard_scenes
from datagen.recipe import Recipe
from datagen.seeds import SEED_SCHEME

EXECUTORS = ("local", "ray")
WAIT_POLL_S = 1.0  # how often a run waiting on another run's shards looks again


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


def _sidecar(out: Path, shard: int) -> dict[str, Any] | None:
    """Shard ``shard``'s sidecar record if it is one (a JSON object with the sidecar's fields of
    the right types) and its tar has the recorded size; None otherwise."""
    tar = out / shard_name(shard)
    try:
        info = json.loads(tar.with_suffix(".json").read_text())
        size = tar.stat().st_size
    except (OSError, ValueError):  # missing, unreadable, not JSON (UnicodeDecodeError is one)
        return None
    if not (isinstance(info, dict) and info.get("file") == tar.name
            and all(isinstance(info.get(k), int) for k in ("scenes", "views", "bytes"))
            and isinstance(info.get("sha256"), str) and len(info["sha256"]) == 64):
        return None
    return info if info["bytes"] == size > 0 else None


def shard_is_complete(out: Path, shard: int) -> bool:
    """Whether shard ``shard``'s tar and sidecar are there and agree (size and sha256)."""
    info = _sidecar(out, shard)
    return info is not None and info["sha256"] == sha256_file(out / shard_name(shard))


def _read_recipe_lock(lock: Path) -> str | None:
    """The recipe sha256 ``recipe.json`` records (None: no such file)."""
    try:
        previous = json.loads(lock.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        raise GenerateError(f"{lock} cannot be read as the folder's recipe lock ({exc}); "
                            "use a new --out folder, or --force to discard its shards") from None
    sha = previous.get("recipe_sha256") if isinstance(previous, dict) else None
    if not isinstance(sha, str):
        raise GenerateError(f"{lock} is not a recipe lock (no recipe_sha256 string); use a new "
                            "--out folder, or --force to discard its shards")
    return sha


def _check_recipe_lock(out: Path, recipe: Recipe, force: bool) -> None:
    """Refuse to mix shards of two recipes in one folder."""
    lock = out / "recipe.json"
    remove_stale_temps(out, lock.name)
    try:
        previous = _read_recipe_lock(lock)
    except GenerateError:
        if not force:
            raise
        previous = "unreadable"
    if previous == recipe.sha256():
        return  # already locked to this recipe: nothing to write (six slices may be reading it)
    if previous is not None:
        if not force:
            raise GenerateError(
                f"{out} holds shards of another recipe (sha256 "
                f"{previous[:12]}…, now {recipe.sha256()[:12]}…); "
                "use a new --out folder or --force to discard them")
        for path in out.glob("shard-*"):
            path.unlink()
        (out / "dataset.json").unlink(missing_ok=True)
    atomic_write_json(lock, {"recipe_sha256": recipe.sha256(), "recipe": recipe.to_dict()})


def _prepare_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise GenerateError(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise GenerateError(f"--out {out}: cannot make the folder ({exc.strerror})") from None


def generate(recipe: Recipe, out: str | Path, *, force: bool = False, rgb: bool = True,
             shards: range | None = None, workers: int = 1, executor: str = "local",
             ray_address: str | None = None, progress: Progress | None = None,
             ) -> dict[str, Any] | None:
    """Render the recipe's shards into ``out``; returns the manifest once every shard exists.

    ``executor="local"``: a pool of ``workers`` Blender processes (0 = render in this process);
    ``"ray"``: one Ray task per shard, on a local instance of ``workers`` CPUs or the cluster at
    ``ray_address``. Complete shards are skipped; shards another run is rendering are waited
    for. Each failed scene is reported (index and seed) after the other shards are done, as one
    :class:`GenerateError`; an error every scene would meet (no render device, a full disk)
    stops the run at once as :class:`~datagen.pipeline.errors.RunStoppedError`.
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
    _prepare_out(out)
    log_dir = out / "logs" / f"{socket.gethostname()}-{os.getpid()}"
    try:
        _check_recipe_lock(out, recipe, force)
        with ShardLocks(out) as locks:
            todo = []
            for shard in shards:
                if shard_is_complete(out, shard):
                    _note(progress, f"shard {shard:06d}: complete, skipped")
                    # A killed run's lock on a shard it had finished: claiming breaks it.
                    if lock_path(out, shard).exists() and locks.claim(shard) is None:
                        locks.release(shard)
                else:
                    todo.append(shard)
            if progress is None:
                progress = Progress(sum(len(shard_scenes(recipe, s)) for s in todo),
                                    views_per_scene=recipe.cameras.views, log_dir=log_dir)
            try:
                failures = _render(recipe, out, todo, locks, progress, rgb=rgb,
                                   executor=executor, workers=workers, ray_address=ray_address,
                                   log_dir=log_dir)
            finally:
                progress.close()
        if failures:
            raise GenerateError(
                f"{len(failures)} shard(s) failed (worker logs in {log_dir}):\n"
                + "\n".join(f"  {f}" for f in failures)
                + "\nrerun the same command to retry them; render one scene alone with --scene N")
        manifest = assemble_manifest(out, recipe)
    except DiskFullError as exc:
        raise GenerateError(str(exc)) from None
    except PermissionError as exc:
        raise GenerateError(f"{exc.filename or out}: permission denied") from None
    if manifest is None and len(shards) == recipe.num_shards:
        raise GenerateError(f"{out}: every shard was rendered but dataset.json could not be "
                            "assembled (a sidecar changed meanwhile?); run the same command again")
    return manifest


def _note(progress: Progress | None, message: str) -> None:
    if progress is not None:
        progress.note(message)
    else:
        print(message, file=sys.stderr, flush=True)


def _render(recipe: Recipe, out: Path, todo: list[int], locks: ShardLocks, progress: Progress,
            *, rgb: bool, executor: str, workers: int, ray_address: str | None,
            log_dir: Path) -> list[Failure]:
    """Render the shards of ``todo`` this run can lock, in rounds; wait for those another run
    holds, and skip each that run completes (or render it, if that run gave it up)."""
    failures: list[Failure] = []
    told: dict[int, LockOwner] = {}
    while todo:
        mine, others = [], []
        for shard in todo:
            holder = locks.claim(shard)
            if holder is not None:
                others.append(shard)
                if told.get(shard) != holder:
                    progress.note(f"shard {shard:06d}: being rendered by another run ({holder}); "
                                  "waiting for it")
                    told[shard] = holder
            elif shard_is_complete(out, shard):  # completed by another run just before
                locks.release(shard)
                progress.note(f"shard {shard:06d}: complete, skipped")
            else:
                mine.append(shard)
        try:
            for shard in mine:  # leftovers of runs that died: no one else writes these now
                for name in (shard_name(shard), (out / shard_name(shard)).with_suffix(".json").name):
                    remove_stale_temps(out, name, any_owner=True)
            if mine:
                failures += _execute(recipe, out, mine, progress, rgb=rgb, executor=executor,
                                     workers=workers, ray_address=ray_address, log_dir=log_dir)
        finally:
            for shard in mine:
                for name in (shard_name(shard), (out / shard_name(shard)).with_suffix(".json").name):
                    remove_stale_temps(out, name, any_owner=True)
                locks.release(shard)
        todo = [s for s in others if not shard_is_complete(out, s)]
        for shard in set(others) - set(todo):
            progress.note(f"shard {shard:06d}: completed by another run, skipped")
        if todo and not mine:
            time.sleep(WAIT_POLL_S)
    return failures


def _execute(recipe: Recipe, out: Path, shards: list[int], progress: Progress, *, rgb: bool,
             executor: str, workers: int, ray_address: str | None, log_dir: Path) -> list[Failure]:
    if executor == "ray":
        return executors.run_ray(recipe, out, shards, rgb=rgb, progress=progress,
                                 address=ray_address, workers=workers, log_dir=log_dir)
    if workers == 0:
        return executors.run_in_process(recipe, out, shards, rgb=rgb, progress=progress)
    return executors.LocalPool(workers, log_dir, recipe.workers).run(
        recipe, out, shards, rgb=rgb, progress=progress)


def _existing_manifest(out: Path, recipe: Recipe) -> dict[str, Any] | None:
    """The folder's ``dataset.json`` if it is one of this recipe with a list of shard entries."""
    try:
        manifest = json.loads((out / "dataset.json").read_text())
    except (OSError, ValueError):
        return None
    if (not isinstance(manifest, dict) or manifest.get("recipe_sha256") != recipe.sha256()
            or not isinstance(manifest.get("shards"), list)):
        return None
    return manifest


def assemble_manifest(out: Path, recipe: Recipe) -> dict[str, Any] | None:
    """Write ``dataset.json`` if every shard of the recipe is there; None (nothing written) if
    one is not. Each entry is the shard's sidecar, or the entry an existing ``dataset.json`` of
    the same recipe has for it, whichever matches the tar's size: so a manifest written by one
    of several concurrent runs never drops or zeroes an entry another run wrote."""
    existing = _existing_manifest(out, recipe)
    listed = {e["file"]: e for e in (existing or {}).get("shards", [])
              if isinstance(e, dict) and isinstance(e.get("file"), str)}
    infos = []
    for shard in range(recipe.num_shards):
        info = _sidecar(out, shard)
        if info is None:
            entry, tar = listed.get(shard_name(shard)), out / shard_name(shard)
            if entry is None or not tar.is_file() or entry.get("bytes") != tar.stat().st_size:
                return None
            info = entry
        infos.append(info)
    if existing is not None and existing["shards"] == sorted(infos, key=lambda s: s["file"]):
        return existing  # already says all this (a slice of a complete folder): left untouched
    manifest = dataset_manifest(
        name=recipe.name, seed=recipe.seed, recipe=recipe.to_dict(),
        recipe_sha256=recipe.sha256(), generator=generator_info(), shards=infos,
        extra=manifest_extra())
    remove_stale_temps(out, "dataset.json")
    atomic_write_json(out / "dataset.json", manifest)
    return manifest
