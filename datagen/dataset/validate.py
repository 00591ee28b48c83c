"""``hamgen validate``: checksums, members, decodability and value conventions of a dataset."""

from __future__ import annotations

import dataclasses
import json
import tarfile
from pathlib import Path

import numpy as np

from datagen.atomic import TMP_SUFFIX, sha256_file
from datagen.dataset.format import (
    MANIFEST_FILE,
    regular_file,
    shard_path,
)
from datagen.dataset.shards import (
    ShardFormatError,
    iter_samples,
    load_manifest,
    scene_key,
)
from datagen.geometry import reprojection_agreement

MANIFEST_KEYS = ("format", "name", "seed", "recipe", "recipe_sha256", "generator", "scenes",
                 "views", "shards")
SCENE_KEYS = ("scene", "seed", "room", "views", "persons")
VIEW_KEYS = ("name", "width", "height", "K", "cam2world")
PERSON_KEYS = ("id", "phenotype", "pose_source", "joints3d", "keypoints2d")
NUM_PARTS = 24
# Multi-view check: views v0->v1->...->v0, this many sampled pixels each. A pair fails
# when more than IN_FRONT_LIMIT of the checked points lie in front of what the other view sees
# (occlusion only ever puts them behind); too few checked points (little overlap) skip the pair.
REPROJECT_PIXELS = 400
REPROJECT_MIN_CHECKED = 40
IN_FRONT_LIMIT = 0.15


@dataclasses.dataclass
class Problem:
    where: str  # "shard-000000.tar" or "shard-000000.tar:scene-0000003"
    what: str

    def __str__(self) -> str:
        return f"{self.where}: {self.what}"


@dataclasses.dataclass
class Report:
    scenes: int = 0
    views: int = 0
    shards: int = 0
    reprojected_pairs: int = 0
    problems: list[Problem] = dataclasses.field(default_factory=list)
    notes: list[str] = dataclasses.field(default_factory=list)  # worth knowing, not errors

    @property
    def ok(self) -> bool:
        return not self.problems

    def text(self) -> str:
        lines = [(f"checked {self.shards} shard(s), {self.scenes} scene(s), {self.views} "
                  f"view(s); multi-view reprojection on {self.reprojected_pairs} view pair(s)")]
        lines += [f"note: {n}" for n in self.notes]
        if self.ok:
            lines.append("OK")
        else:
            bad_shards = sorted({p.where.split(":")[0] for p in self.problems})
            lines.append(f"FAILED: {len(self.problems)} problem(s) in {', '.join(bad_shards)}")
            lines += [f"  {p}" for p in self.problems]
        return "\n".join(lines)


def validate_dataset(out_dir: str | Path) -> Report:
    out = Path(out_dir)
    report = Report()
    try:
        manifest = load_manifest(out)
    except ShardFormatError as exc:
        report.problems.append(Problem(MANIFEST_FILE, str(exc)))
        return report
    missing = [k for k in MANIFEST_KEYS if k not in manifest]
    if missing:
        report.problems.append(Problem(MANIFEST_FILE, f"missing keys {missing}"))
        return report
    seen_scenes: set[int] = set()
    for entry in manifest["shards"]:
        report.shards += 1
        _validate_shard(out, entry, report, seen_scenes)
    stray = sorted(p.name for p in out.glob(f"*{TMP_SUFFIX}"))
    if stray:
        report.notes.append(f"temporary files (a run in progress or interrupted): "
                            f"{', '.join(stray)}")
    if report.scenes != manifest["scenes"]:
        report.problems.append(Problem(
            MANIFEST_FILE, f"says {manifest['scenes']} scenes, shards hold {report.scenes}"))
    if report.views != manifest["views"]:
        report.problems.append(Problem(
            MANIFEST_FILE, f"says {manifest['views']} views, shards hold {report.views}"))
    return report


def _validate_shard(out: Path, entry: dict, report: Report, seen: set[int]) -> None:
    """``entry``: one entry of a checked manifest (:func:`check_manifest`)."""
    name = entry["file"]
    try:
        path = shard_path(out, entry)
    except ShardFormatError as exc:
        report.problems.append(Problem(name, str(exc)))
        return
    sidecar = path.with_suffix(".json")
    if sidecar.exists() or sidecar.is_symlink():
        try:
            if json.loads(regular_file(sidecar, "sidecar").read_bytes()) != entry:
                report.problems.append(Problem(name, f"sidecar {sidecar.name} disagrees with "
                                                     f"{MANIFEST_FILE}"))
        except ShardFormatError as exc:
            report.problems.append(Problem(name, str(exc)))
        except (ValueError, RecursionError):
            report.problems.append(Problem(name, f"sidecar {sidecar.name} is not valid JSON"))
    size = path.stat().st_size
    if size != entry.get("bytes"):
        report.problems.append(Problem(name, f"size {size} bytes, manifest says {entry.get('bytes')}"))
    digest = sha256_file(path)
    if digest != entry.get("sha256"):
        report.problems.append(Problem(name, f"sha256 mismatch (file {digest[:12]}…, manifest "
                                             f"{str(entry.get('sha256'))[:12]}…)"))
    scenes = views = 0
    try:
        for sample in iter_samples(path):
            key = sample.key
            where = f"{name}:{key}"
            try:
                scene = sample.decode()
            except ShardFormatError as exc:
                report.problems.append(Problem(where, str(exc)))
                continue
            scenes += 1
            views += len(scene.views)
            if scene.index in seen:
                report.problems.append(Problem(where, f"scene {scene.index} appears twice"))
            seen.add(scene.index)
            for problem in check_scene(key, scene):
                report.problems.append(Problem(where, problem))
            pairs, problems = check_reprojection(scene)
            report.reprojected_pairs += pairs
            for problem in problems:
                report.problems.append(Problem(where, problem))
    except ShardFormatError as exc:
        report.problems.append(Problem(name, str(exc)))
    except (tarfile.TarError, OSError, EOFError) as exc:
        report.problems.append(Problem(name, f"unreadable tar ({exc})"))
    report.scenes += scenes
    report.views += views
    if scenes != entry.get("scenes") or views != entry.get("views"):
        report.problems.append(Problem(
            name, f"holds {scenes} scenes / {views} views, manifest says "
                  f"{entry.get('scenes')} / {entry.get('views')}"))


def check_scene(key: str, scene) -> list[str]:
    """Convention checks of one decoded scene (its record's types checked by
    :func:`datagen.dataset.format.check_record`); returns human-readable problems."""
    problems = []
    rec = scene.record
    missing = [k for k in SCENE_KEYS if k not in rec]
    if missing:
        return [f"scene JSON lacks {missing}"]
    lacking = [f"{vrec['name']} lacks {[k for k in VIEW_KEYS if k not in vrec]}"
               for vrec in rec["views"] if any(k not in vrec for k in VIEW_KEYS)]
    if lacking:
        return [f"view records: {'; '.join(lacking)}"]
    if key != scene_key(rec["scene"]):
        problems.append(f"key {key} does not match scene index {rec['scene']}")
    person_ids = set()
    for person in rec["persons"]:
        lacking = [k for k in PERSON_KEYS if k not in person]
        if lacking:
            problems.append(f"person {person.get('id')} lacks {lacking}")
            continue
        person_ids.add(int(person["id"]))
        if np.asarray(person["joints3d"]).shape != (23, 3):
            problems.append(f"person {person['id']}: joints3d is not 23x3")
    for vrec, view in zip(rec["views"], scene.views):
        tag = vrec["name"]
        h, w = vrec["height"], vrec["width"]
        K = np.asarray(vrec["K"], dtype=float)
        c2w = np.asarray(vrec["cam2world"], dtype=float)
        if K.shape != (3, 3) or K[0, 0] <= 0 or K[1, 1] <= 0 or K[2].tolist() != [0, 0, 1] \
                or not (-0.5 <= K[0, 2] <= w - 0.5 and -0.5 <= K[1, 2] <= h - 0.5):
            problems.append(f"{tag}: K is not a sane pinhole matrix")
        if c2w.shape != (4, 4) or not np.allclose(c2w[:3, :3] @ c2w[:3, :3].T, np.eye(3), atol=1e-5) \
                or not np.isclose(np.linalg.det(c2w[:3, :3]), 1.0, atol=1e-5) \
                or c2w[3].tolist() != [0, 0, 0, 1]:
            problems.append(f"{tag}: cam2world is not a rigid transform")
        wrong_shape = [f"{tag}: {what} is {arr.shape[:2]}, expected {(h, w)}"
                       for arr, what in ((view.rgb, "rgb"), (view.depth, "depth"),
                                         (view.inst, "inst"), (view.body, "body"),
                                         (view.dp, "dp"))
                       if arr.shape[:2] != (h, w)]
        if wrong_shape:
            problems += wrong_shape
            continue
        if not np.isfinite(view.depth).all() or (view.depth < 0).any():
            problems.append(f"{tag}: depth has non-finite or negative values")
        ids = set(np.unique(view.inst).tolist()) - {0}
        if not ids <= person_ids:
            problems.append(f"{tag}: inst ids {sorted(ids - person_ids)} are not persons")
        body_ids = set(np.unique(view.body).tolist()) - {0}
        if not body_ids <= person_ids:
            problems.append(f"{tag}: body ids {sorted(body_ids - person_ids)} are not persons")
        if ((view.body > 0) & (view.inst == 0)).any():
            problems.append(f"{tag}: body mask not inside the instance mask")
        off_body = view.body == 0
        if np.abs(view.dp[off_body]).max(initial=0.0) != 0.0:
            problems.append(f"{tag}: dp is not exactly 0 outside the body mask")
        on = ~off_body
        tpl = view.template[on]
        if tpl.size and (tpl.min() < 0.0 or tpl.max() > 1.0):
            problems.append(f"{tag}: template coordinates outside [0, 1]")
        part = view.part[on]
        if part.size and (np.any(part != np.rint(part)) or part.min() < 1 or part.max() > NUM_PARTS):
            problems.append(f"{tag}: part index not an integer in 1..{NUM_PARTS} on the body")
    if len(rec["views"]) != len(scene.views):
        problems.append("view records and view members differ")
    return problems


def check_reprojection(scene, pixels: int = REPROJECT_PIXELS) -> tuple[int, list[str]]:
    """Sampled multi-view consistency of depth + K + cam2world: (pairs checked, problems).
    The sample is drawn from a generator seeded by the scene index, so reports are repeatable."""
    rec = scene.record
    views = list(zip(rec.get("views", []), scene.views))
    if len(views) < 2:
        return 0, []
    rng = np.random.default_rng(int(rec.get("scene", 0)))
    # A ring: every view is the source once, so a wrong camera anywhere shows up.
    ring = [(a, (a + 1) % len(views)) for a in range(len(views))]
    checked, problems = 0, []
    moving = any(p.get("frames") for p in rec.get("persons", []) if isinstance(p, dict))
    for a, b in ring:
        (ra, va), (rb, vb) = views[a], views[b]
        try:
            Ka, Ta = np.asarray(ra["K"], float), np.asarray(ra["cam2world"], float)
            Kb, Tb = np.asarray(rb["K"], float), np.asarray(rb["cam2world"], float)
            if Ka.shape != (3, 3) or Kb.shape != (3, 3) or Ta.shape != (4, 4) or Tb.shape != (4, 4):
                continue  # reported by check_scene
            w = va.depth.shape[1]
            static = va.depth > 0
            if moving and ra.get("frame", 0) != rb.get("frame", 0) and va.inst is not None:
                static &= va.inst == 0  # people moved between these two video frames
            valid = np.flatnonzero(static & np.isfinite(va.depth))
            if len(valid) == 0:
                continue
            pick = rng.choice(valid, size=min(pixels, len(valid)), replace=False)
            result = reprojection_agreement(va.depth, Ka, Ta, vb.depth, Kb, Tb,
                                            pick % w, pick // w)
        except (KeyError, IndexError, ValueError, np.linalg.LinAlgError):
            continue
        if result.checked < REPROJECT_MIN_CHECKED:
            continue
        checked += 1
        if result.in_front_share > IN_FRONT_LIMIT:
            problems.append(
                f"{ra['name']}->{rb['name']}: {100 * result.in_front_share:.0f} % of "
                f"{result.checked} reprojected points lie in front of what {rb['name']} sees "
                f"(depth, K or cam2world disagree; {100 * result.agree_share:.0f} % agree)")
    return checked, problems
