"""A contact sheet of people with furniture and with each other (docs/people.md "Poses and
activities"): sitting at a table, lying on a bed or sofa, leaning on a wall, standing at a
counter, and every pair kind the recipe draws (a hand on a shoulder, holding hands, a
handshake, a child holding an adult's hand, in conversation, side by side...).

Each kind is sought in the scene specs (bpy-free, ``datagen.scene.build_scene``) of its own
showcase recipe (:func:`kind_recipe`: the default recipe with that kind made likely and few
people, so a spec costs seconds, not minutes), scene index by index from ``--first``, in
``--workers`` processes; the scan stops as soon as every kind has a well framed scene (its best
camera scores :data:`WELL_FRAMED` or more), and a scene that shows several sought kinds serves
them all. Only the chosen tiles are rendered: one 518 x 392 view at the default render preset
per kind, from a camera of its own in the free space (``FreeSpace.camera_ok``), beside the
pair's axis or in front of the person, scored by how many of their keypoints it sees
unoccluded, how squarely it faces their faces (a back view costs) and how little other people
get in the way (:func:`framing_camera`). The label
names the kind, then says per person in view what they do (activity, seat, contacts); each
person's id is written over their head.

    .venv/bin/python bench/people_scenes_sheet.py --workers 2 --out docs/people-activities.png
    .venv/bin/python bench/people_scenes_sheet.py --workers 2 --scan-only
    .venv/bin/python bench/people_scenes_sheet.py --tiles lying=3,handshake=0 --out /tmp/s.png

``--scan-only`` prints each scanned spec's interactions and the pick as a ``--tiles`` argument,
which renders those tiles later without scanning again (while the code builds the same specs;
with ``--count 12`` too, the kinds it lacks are sought from ``--first``).
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from datagen.cameras import FACE, FreeSpace, keypoints_in_frame
from datagen.recipe import Recipe, RenderRecipe, recipe_from_dict
from datagen.scene import build_scene
from datagen.spec import (
    CameraSpec,
    PersonSpec,
    SceneSpec,
    intrinsics,
    look_at_cam2world,
)

WIDTH, HEIGHT = 518, 392
HFOV_DEG = 62.0
# What the sheet must show, each at least once (docs/people.md "Poses and activities"): the
# activities with furniture and walls, then every pair kind the recipe draws (pair_kinds).
ACTIVITY_KINDS = ("sitting at a table", "lying", "leaning on a wall", "at a counter")
PAIR_KINDS = tuple(k for k, w in Recipe().persons.pair_kinds.items() if w > 0)
KINDS = ACTIVITY_KINDS + PAIR_KINDS
# Sought only to fill a sheet of more tiles than KINDS, in this order, with one more as a spare
# for a kind of KINDS no scanned scene shows ("seated at a table": facing a table, the hands
# not on it).
EXTRA_KINDS = ("sitting", "at furniture", "seated at a table")
# People on the floor do what the pose prior drew (standing, walking, reaching, bending,
# crouching, kneeling, waving): any of those may stand at a counter or talk.
OFF_FOOT = ("sitting", "lying", "leaning")
TABLES = ("dining_table", "desk", "coffee_table", "side_table")
COUNTERS = ("kitchen_counter",)
# Conversation and side-by-side partners touch no one, so the spec records no contact for them:
# they are recognised by where they stand (datagen/people/pairs.py: facing one another
# 0.8-1.3 m apart, each within 0.6 rad of facing the other; side by side 0.65-0.9 m apart
# facing the same way).
CONVERSATION_M = (0.75, 1.35)
SIDE_BY_SIDE_M = (0.6, 0.95)
# A person's joints block a line of sight within this of them (a coarse body for occlusion).
JOINT_RADIUS_M = 0.1
HEAD_TOP_M = 0.14  # the top of the head above the centre of the face keypoints
# Another person this little behind the nearest framed keypoint still stands in front of them.
INTRUDER_MARGIN_M = 0.3
# Another person nearer the camera than this share of the framed people's depth blocks them.
NEAR_CAMERA_SHARE = 0.6
# A tile's camera scoring less than this (framing_camera) makes the scan look on for a scene
# that shows the kind better: seen from behind, or with a third person in the way.
WELL_FRAMED = 1.0


def _facing(p: PersonSpec) -> np.ndarray:
    return np.array([np.cos(p.yaw), np.sin(p.yaw)])


def _on_foot(p: PersonSpec) -> bool:
    """Whether ``p`` is on its feet (or knees) on the floor: not seated, lying or leaning."""
    return p.activity not in OFF_FOOT and not p.seat


def _free_standing(p: PersonSpec) -> bool:
    return _on_foot(p) and not p.contacts


def _faces_a_table(p: PersonSpec, scene: SceneSpec) -> bool:
    """Whether a table's box lies 35-65 cm in front of the sitter's hips, its top 10-45 cm above
    them (where ``datagen.people.seating`` looks for a table to rest the hands on)."""
    category = {m.name: m.category for m in scene.room.meshes}
    hips = np.asarray(p.joints3d, dtype=float)[[11, 12]].mean(axis=0)
    for name, lo, hi in scene.room.obstacles():
        if category.get(name) not in TABLES or not 0.1 <= hi[2] - hips[2] <= 0.45:
            continue
        for reach_m in (0.35, 0.5, 0.65):
            ahead = hips[:2] + reach_m * _facing(p)
            if np.all(ahead >= lo[:2]) and np.all(ahead <= hi[:2]):
                return True
    return False


def scene_kinds(scene: SceneSpec) -> dict[str, list[int]]:
    """The interactions of :data:`KINDS` and :data:`EXTRA_KINDS` the scene shows, each with the
    ids of the people showing it (the first pair found of a pair kind)."""
    category = {m.name: m.category for m in scene.room.meshes}
    kinds: dict[str, list[int]] = {}

    def add(kind: str, *ids: int) -> None:
        if kind not in kinds:
            kinds[kind] = list(ids)

    for p in scene.persons:
        touched = {category.get(c["with"], c["with"]) for c in p.contacts
                   if isinstance(c["with"], str)}
        if p.activity == "lying" and p.seat and p.seat.get("category") in ("bed", "sofa"):
            add("lying", p.id)
        elif p.activity == "sitting":
            add("sitting at a table" if touched & set(TABLES) else
                "seated at a table" if _faces_a_table(p, scene) else "sitting", p.id)
        elif p.activity == "leaning" and "wall" in touched:
            add("leaning on a wall", p.id)
        elif _on_foot(p) and touched:
            add("at a counter" if touched & set(COUNTERS) else "at furniture", p.id)
        for c in p.contacts:
            if isinstance(c["with"], int) and c.get("kind"):
                add(c["kind"], p.id, c["with"])
    free = [p for p in scene.persons if _free_standing(p)]
    for a in free:
        for b in free:
            if a.id >= b.id:
                continue
            ab = np.asarray(b.position, dtype=float) - np.asarray(a.position, dtype=float)
            dist = float(np.linalg.norm(ab))
            if dist < 1e-6:
                continue
            towards = ab / dist
            if CONVERSATION_M[0] <= dist <= CONVERSATION_M[1] and \
                    min(_facing(a) @ towards, -_facing(b) @ towards) > np.cos(0.6):
                add("conversation", a.id, b.id)
            elif SIDE_BY_SIDE_M[0] <= dist <= SIDE_BY_SIDE_M[1] and \
                    _facing(a) @ _facing(b) > np.cos(0.45) and abs(_facing(a) @ towards) < 0.3:
                add("side_by_side", a.id, b.id)
    return kinds


def sought_kinds(count: int) -> tuple[str, ...]:
    """The kinds a sheet of ``count`` tiles seeks: :data:`KINDS`, then :data:`EXTRA_KINDS` to
    fill it, and one more as a spare."""
    return (KINDS + EXTRA_KINDS)[:max(count, len(KINDS)) + 1]


def kind_recipe(kind: str, seed: int) -> Recipe:
    """The showcase recipe ``kind`` is sought in: the default recipe in single rooms of the
    types that offer it, with 2-3 people and ``kind`` made likely (a pair kind: three people,
    the second and third each joining one standing in that kind, each pair kind with a seed of
    its own)."""
    never = {"sitting_prob": 0.0, "lying_prob": 0.0, "near_furniture_prob": 0.0,
             "pair_prob": 0.0}
    two_or_three = {"count": [2, 3], "count_mode": 2.0}
    if kind in PAIR_KINDS:
        # The second and the third person each try to join one standing.
        types = {"living": 1.0, "office": 0.5, "gym": 0.5, "hall": 0.5, "studio": 0.5}
        persons = {**never, "count": [3, 3], "pair_prob": 1.0,
                   "pair_kinds": {k: float(k == kind) for k in Recipe().persons.pair_kinds}}
    elif kind in ("sitting at a table", "seated at a table", "sitting"):
        types = ({"dining": 1.0, "kitchen": 1.0, "office": 0.5} if kind != "sitting"
                 else {"living": 1.0})
        persons = {**never, **two_or_three, "sitting_prob": 1.0}
    elif kind == "lying":
        types = {"bedroom": 1.0, "living": 0.5}
        persons = {**never, **two_or_three, "lying_prob": 1.0}
    elif kind in ("leaning on a wall", "at a counter", "at furniture"):
        types = {"kitchen": 1.0} if kind == "at a counter" else \
            {"living": 1.0, "bedroom": 1.0, "office": 1.0}
        persons = {**never, **two_or_three, "near_furniture_prob": 1.0}
    else:
        raise ValueError(f"kind_recipe: unknown kind {kind!r} (one of "
                         f"{', '.join(KINDS + EXTRA_KINDS)})")
    if kind in PAIR_KINDS:
        # The pair kinds' recipes differ in nothing else, so each has its own seed (with one
        # seed every pair tile showed the same room and the same two people).
        seed += 1 + PAIR_KINDS.index(kind)
    return recipe_from_dict({"name": "showcase-" + kind.replace(" ", "_"), "seed": seed,
                             "room": {"types": types, "apartment_prob": 0.0},
                             "persons": persons})


def _scan_one(kind: str, seed: int, index: int) -> tuple[str, int, SceneSpec, float]:
    """The scene spec ``index`` of ``kind``'s recipe, with its build's CPU seconds."""
    t0 = time.process_time()
    scene = build_scene(kind_recipe(kind, seed), index)
    return kind, index, scene, time.process_time() - t0


def _warm() -> None:
    from datagen.humans import body_model

    body_model()


@dataclasses.dataclass
class Tile:
    """A kind's tile: the scene showing it (built by ``recipe_kind``'s recipe), the people
    showing it, and the camera framing them with its :func:`framing_camera` score."""

    recipe_kind: str
    scene: SceneSpec
    people: list[PersonSpec]
    camera: CameraSpec
    score: float


def scan(kinds: tuple[str, ...], seed: int, first: int, scan_per_kind: int, workers: int,
         clearance: float, pinned: dict[str, tuple[str, int]] | None = None,
         seconds: float = float("inf"), spare: tuple[str, ...] = ()) -> dict[str, Tile]:
    """Per kind of ``kinds``, the first scene (of ``scan_per_kind`` indices from ``first`` of
    its :func:`kind_recipe`) showing it from a camera scoring :data:`WELL_FRAMED` or more
    (cameras keep ``clearance`` from everything), else the best framed of those showing it. A
    ``pinned`` kind tries its (recipe kind, index) first and is scanned for from the next index
    when that scene does not show it well. Specs are built round-robin over the kinds still
    missing, ``workers`` at a time, until every kind has one (or, after ``seconds``, the specs
    in flight are built); a scene showing several missing kinds serves them all. The scan
    stops when every kind but those of ``spare`` has a well framed scene."""
    found: dict[str, Tile] = {}
    poor: dict[str, Tile] = {}  # the best framed so far of a kind not yet found
    pinned = pinned or {}
    queue = [(kind, *pinned[kind]) for kind in kinds if kind in pinned]
    next_index = {k: pinned[k][1] + 1 if k in pinned else first for k in kinds}
    last_index = {k: next_index[k] + scan_per_kind for k in kinds}
    in_flight_kinds: list[str] = []

    def next_job() -> tuple[str, str, int] | None:
        # Pinned scenes first; then the missing kind with the fewest specs in flight, then the
        # fewest built.
        if queue:
            return queue.pop(0)
        if time.perf_counter() - start > seconds:
            return None
        left = [k for k in kinds if k not in found and next_index[k] < last_index[k]]
        if not left:
            return None
        kind = min(left, key=lambda k: (in_flight_kinds.count(k), next_index[k]))
        next_index[kind] += 1
        return kind, kind, next_index[kind] - 1

    start = time.perf_counter()
    in_flight: dict[Future, str] = {}
    ctx = multiprocessing.get_context("spawn")  # torch threads: no fork
    pool = ProcessPoolExecutor(max(1, workers), mp_context=ctx, initializer=_warm)
    try:
        while True:
            while len(in_flight) < max(1, workers):
                job = next_job()
                if job is None:
                    break
                in_flight[pool.submit(_scan_one, job[1], seed, job[2])] = job[0]
                in_flight_kinds.append(job[0])
            if not in_flight:
                break
            done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in done:
                in_flight_kinds.remove(in_flight.pop(future))
                recipe_kind, index, scene, cpu = future.result()
                shown = scene_kinds(scene)
                by_id = {p.id: p for p in scene.persons}
                took, scores = [], {}
                for k in kinds:
                    if k not in shown or k in found:
                        continue
                    people = [by_id[i] for i in shown[k]]
                    framed = framing_camera(scene, people, k, clearance)
                    if framed is None:
                        scores[k] = "no camera"
                        continue
                    tile = Tile(recipe_kind, scene, people, framed[1], framed[0])
                    scores[k] = f"{tile.score:.2f}"
                    if tile.score >= WELL_FRAMED:
                        found[k] = tile
                        poor.pop(k, None)
                        took.append(k)
                    elif k not in poor or tile.score > poor[k].score:
                        poor[k] = tile
                print(f"{recipe_kind} #{index} {scene.room.room_type} ({cpu:.0f} CPU-s): "
                      + (", ".join(f"{k} {shown[k]}" + (f" ({scores[k]})" if k in scores else "")
                                   for k in shown) or "-")
                      + (f"  -> tile for {', '.join(took)}" if took else ""), flush=True)
            if all(k in found for k in kinds if k not in spare):
                break
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
    lost = [k for k in kinds if k not in found and k not in poor]
    print(f"scan: {len(found)} of {len(kinds)} kinds well framed in "
          f"{time.perf_counter() - start:.0f} s"
          + (f"; poorly framed: {', '.join(f'{k} ({t.score:.2f})' for k, t in poor.items())}"
             if poor else "")
          + (f"; not found: {', '.join(lost)}" if lost else ""), flush=True)
    return {k: found.get(k) or poor[k] for k in kinds if k in found or k in poor}


def _face_direction(p: PersonSpec) -> np.ndarray:
    """(3,) unit vector the face points along: from between the ears through the nose."""
    j = np.asarray(p.joints3d, dtype=float)
    d = j[0] - (j[3] + j[4]) / 2
    return d / max(float(np.linalg.norm(d)), 1e-6)


def people_occluded(eye: np.ndarray, points: np.ndarray, owners: np.ndarray,
                    persons: list[PersonSpec]) -> np.ndarray:
    """(N,) bool: the segment eye -> point (N, 3) passes within :data:`JOINT_RADIUS_M` of a
    joint of a person other than the point's owner (``owners`` (N,), person ids)."""
    hit = np.zeros(len(points), dtype=bool)
    d = points - eye
    dd = np.maximum((d * d).sum(axis=1), 1e-9)
    for p in persons:
        q = np.asarray(p.joints3d, dtype=float)  # (M, 3)
        t = np.clip(((q[None] - eye) * d[:, None]).sum(axis=2) / dd[:, None], 0.0, 0.9)
        closest = eye + t[..., None] * d[:, None]  # (N, M, 3)
        near = (np.linalg.norm(closest - q[None], axis=2) < JOINT_RADIUS_M).any(axis=1)
        hit |= near & (owners != p.id)
    return hit


def intruding(cam: CameraSpec, joints: np.ndarray, others: list[np.ndarray]) -> float:
    """How much other people get in the way of the people framed (keypoints ``joints`` (N, 3)):
    per other person (keypoints (M, 3) each), the share of its keypoints in the image inside
    the framed people's image box, those behind the nearest framed keypoint (plus
    :data:`INTRUDER_MARGIN_M`) counting half, summed. A third person in front of a pair hides
    it though the pair's keypoints may stay in sight; one just behind muddles who is who."""
    if not others:
        return 0.0
    uv, z = cam.project(joints)
    inside = keypoints_in_frame(cam, joints)
    if not inside.any():
        return 0.0
    lo, hi = uv[inside].min(axis=0), uv[inside].max(axis=0)
    pad = 0.1 * (hi - lo)
    lo, hi = lo - pad, hi + pad
    near = float(z.min()) + INTRUDER_MARGIN_M
    size = np.array([cam.width, cam.height], dtype=float)
    share = 0.0
    for q in others:
        uvq, zq = cam.project(q)
        boxed = keypoints_in_frame(cam, q) & np.all((uvq >= lo) & (uvq <= hi), axis=1)
        share += float((boxed * np.where(zq < near, 1.0, 0.5)).mean())
        # Someone right by the camera fills the image though its keypoints lie outside it.
        by_camera = (zq > 0) & (zq < NEAR_CAMERA_SHARE * float(z.min())) & \
            np.all((uvq > -0.5 * size) & (uvq < 1.5 * size), axis=1)
        share += float(by_camera.any())
    return share


def preferred_azimuths(people: list[PersonSpec], kind: str | None) -> list[float]:
    """World azimuths (radians, from the people towards the camera) a tile of ``kind`` is best
    seen from: beside a pair's axis on the side both face (either side when they face each
    other), across a lying person's body, from the front of one person, or from the front
    side of one facing a counter or a table."""
    if len(people) >= 2:
        a, b = (np.asarray(p.position, dtype=float) for p in people[:2])
        axis = (b - a) / max(float(np.linalg.norm(b - a)), 1e-6)
        normal = np.array([-axis[1], axis[0]])
        facing = _facing(people[0]) + _facing(people[1])
        sides = [float(np.sign(normal @ facing))] if np.linalg.norm(facing) > 0.6 else [1.0, -1.0]
        return [float(np.arctan2(s * normal[1], s * normal[0])) for s in sides]
    p = people[0]
    if kind == "lying":
        j = np.asarray(p.joints3d, dtype=float)
        along = j[0, :2] - (j[15, :2] + j[16, :2]) / 2  # ankles to nose
        across = np.arctan2(along[1], along[0]) + np.pi / 2
        return [float(across), float(across + np.pi)]
    if kind in ("at a counter", "at furniture"):
        # Nearly side-on: a counter stands against a wall, so a camera further round stands
        # in the counter or the wall.
        return [p.yaw + 1.3, p.yaw - 1.3]
    if kind in ("sitting at a table", "seated at a table", "sitting"):
        return [p.yaw + 0.6, p.yaw - 0.6, p.yaw]
    return [p.yaw]


def framing_camera(scene: SceneSpec, people: list[PersonSpec], kind: str | None,
                   clearance: float) -> tuple[float, CameraSpec] | None:
    """The best camera in the free space framing the keypoints (N, 3) of ``people``, with its
    score (at most 1.5; :data:`WELL_FRAMED` and more is a good tile): candidates around them
    (every 15 degrees, 4 distances, 2-3 heights), scored by the share of keypoints in the image
    and seen past furniture, walls and other people, by how squarely it faces their faces (a
    back view costs), by how close it is to a :func:`preferred_azimuths` azimuth, and by how
    little other people get in the way (:func:`intruding`); None when no candidate is free."""
    heads = np.array([np.asarray(p.joints3d, dtype=float)[FACE].mean(axis=0) for p in people])
    # The keypoints and the tops of the heads (above the eyes: a frame must not cut them).
    joints = np.concatenate([np.asarray(p.joints3d, dtype=float) for p in people]
                            + [heads + [0.0, 0.0, HEAD_TOP_M]])
    owners = np.concatenate([np.full(len(p.joints3d), p.id) for p in people]
                            + [np.array([p.id for p in people])])
    faces = np.array([_face_direction(p) for p in people])
    lo, hi = joints.min(axis=0), joints.max(axis=0)
    target = (lo + hi) / 2
    size = max(float(np.linalg.norm((hi - lo)[:2])), (hi - lo)[2] * WIDTH / HEIGHT, 0.8) + 0.5
    fit = 0.5 * size / np.tan(np.deg2rad(HFOV_DEG) / 2)
    prefs = preferred_azimuths(people, kind)
    lifts = (0.55, 0.15, 0.9) if kind == "lying" else (0.55, 0.15)
    space = FreeSpace(scene.room, scene.persons, clearance)
    K = intrinsics(WIDTH, HEIGHT, HFOV_DEG)
    ids = {p.id for p in people}
    others = [np.asarray(p.joints3d, dtype=float) for p in scene.persons if p.id not in ids]
    best = None
    for k in range(24):
        az = prefs[0] + np.deg2rad(15.0) * k
        off = min(abs(np.angle(np.exp(1j * (az - p)))) for p in prefs)
        for scale in (1.0, 1.25, 0.8, 1.6):
            for lift in lifts:
                eye = np.array([target[0] + np.cos(az) * fit * scale,
                                target[1] + np.sin(az) * fit * scale,
                                min(max(target[2] + lift, 0.9), scene.room.height - 0.35)])
                if not space.camera_ok(eye, close=True):
                    continue
                cam = CameraSpec("v00", WIDTH, HEIGHT, K, look_at_cam2world(eye, target))
                seen = keypoints_in_frame(cam, joints)
                seen[seen] = space.unoccluded(eye, joints[seen])
                seen[seen] = ~people_occluded(eye, joints[seen], owners[seen], scene.persons)
                to_eye = eye - heads
                to_eye /= np.linalg.norm(to_eye, axis=1, keepdims=True)
                # Signed: a view of the back of a head costs what a view of a face earns
                # (the keypoint test cannot tell a back from a front).
                facing = (faces * to_eye).sum(axis=1).mean()
                score = seen.mean() + 0.35 * facing + 0.15 * np.cos(off) - 0.02 * scale \
                    - 0.8 * intruding(cam, joints, others)
                if best is None or score > best[0]:
                    best = (score, cam)
    return best


def describe(p: PersonSpec) -> str:
    """One person's label: id, activity, seat and contacts."""
    text = f"{p.id} {p.activity or '?'}"
    if p.seat:
        text += f" on {p.seat.get('category')}"
    for c in p.contacts:
        other = f"P{c['with']}" if isinstance(c["with"], int) else str(c["with"]).split("_", 1)[-1]
        text += f", {c['part']}>{other}"
    return text


def _tiles_argument(found: dict[str, Tile]) -> str:
    return ",".join(f"{k}={t.scene.index}" if t.recipe_kind == k
                    else f"{k}={t.recipe_kind}:{t.scene.index}" for k, t in found.items())


def parse_tiles(text: str) -> dict[str, tuple[str, int]]:
    """``kind=index`` (an index of the kind's own recipe) or ``kind=recipe_kind:index`` items,
    comma-separated, as (recipe kind, index) per kind."""
    pinned = {}
    for item in text.split(","):
        kind, _, where = item.partition("=")
        recipe_kind, _, index = where.rpartition(":")
        recipe_kind = recipe_kind or kind
        if kind not in KINDS + EXTRA_KINDS or recipe_kind not in KINDS + EXTRA_KINDS \
                or not index.isdigit():
            raise ValueError(f"--tiles: {item!r} is not KIND=INDEX or KIND=RECIPE_KIND:INDEX "
                             f"(kinds: {', '.join(KINDS + EXTRA_KINDS)})")
        pinned[kind] = (recipe_kind, int(index))
    return pinned


def main() -> None:
    from sheets import write_sheet

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=None,
                        help="tiles: one per kind of KINDS, then EXTRA_KINDS to fill (default "
                             "12; with --tiles, only those)")
    parser.add_argument("--seed", type=int, default=7, help="the showcase recipes' seed")
    parser.add_argument("--first", type=int, default=0,
                        help="the first scene index to scan (of kinds not in --tiles)")
    parser.add_argument("--scan", type=int, default=16,
                        help="scene indices to scan at most per kind")
    parser.add_argument("--scan-seconds", type=float, default=float("inf"),
                        help="start no new spec after this long; render what was found")
    parser.add_argument("--workers", type=int, default=1, help="processes building scene specs")
    parser.add_argument("--tiles", default="",
                        help="scenes to try first (KIND=INDEX items, as a scan prints them): "
                             "a kind its scene no longer shows is scanned for from the next "
                             "index; the other kinds of --count from --first")
    parser.add_argument("--columns", type=int, default=4)
    parser.add_argument("--scan-only", action="store_true",
                        help="print each scanned spec's interactions and the pick; render nothing")
    parser.add_argument("--out", type=Path, default=Path("docs/people-activities.png"))
    args = parser.parse_args()

    if args.count is None and not args.tiles:
        args.count = 12
    try:
        pinned = parse_tiles(args.tiles) if args.tiles else {}
    except ValueError as exc:
        parser.error(str(exc))
    sought = sought_kinds(args.count) if args.count is not None else ()
    kinds = tuple(k for k in KINDS + EXTRA_KINDS if k in sought or k in pinned)
    spare = sought[-1:] if args.count is not None and len(sought) > args.count else ()
    found = scan(kinds, args.seed, args.first, args.scan, args.workers,
                 Recipe().cameras.clearance_m, pinned, args.scan_seconds, spare)
    tiles = [(k, found[k]) for k in kinds if k in found]
    if args.count is not None:
        tiles = tiles[:max(args.count, len(pinned))]
    print(f"tiles: --tiles {_tiles_argument(found)}", flush=True)
    if args.scan_only or not tiles:
        return

    from datagen.blender.renderer import BlenderRenderer, render_settings

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    images = [Image.new("RGB", (WIDTH, HEIGHT), (128, 128, 128)) for _ in tiles]
    # A scene's tiles are views of one render (one Blender build per scene).
    by_scene: dict[int, list[int]] = {}
    for k, (_, tile) in enumerate(tiles):
        by_scene.setdefault(id(tile.scene), []).append(k)
    for slots in by_scene.values():
        scene = tiles[slots[0]][1].scene
        cams = {k: dataclasses.replace(tiles[k][1].camera, name=f"v{n:02d}")
                for n, k in enumerate(slots)}
        t0 = time.perf_counter()
        views = renderer.render(dataclasses.replace(scene, cameras=list(cams.values())))
        for (k, cam), view in zip(cams.items(), views):
            kind, tile = tiles[k]
            in_view = [p for p in scene.persons
                       if keypoints_in_frame(cam, np.asarray(p.joints3d)).mean() > 0.3]
            title = f"{kind}: {scene.room.room_type}, {tile.recipe_kind} recipe #{scene.index}"
            lines = [title] + [describe(p) for p in in_view]
            rgb = np.asarray(view.rgb[..., :3])
            print(" | ".join(lines) + f"  (framing {tile.score:.2f}, mean RGB "
                  f"{rgb.mean():.0f}; {time.perf_counter() - t0:.0f} s for the scene's "
                  f"{len(cams)} tile(s), load {os.getloadavg()[0]:.1f})", flush=True)
            img = Image.fromarray(rgb)
            draw = ImageDraw.Draw(img)
            for n, line in enumerate(lines):
                draw.text((4, 3 + 11 * n), line, fill=(255, 255, 255), stroke_width=2,
                          stroke_fill=(0, 0, 0))
            for p in in_view:
                uv, z = cam.project(np.asarray(p.joints3d, dtype=float)[:1] + [0.0, 0.0, 0.25])
                if z[0] > 0:
                    draw.text((float(uv[0, 0]) - 3, float(uv[0, 1])), str(p.id),
                              fill=(255, 255, 0), stroke_width=2, stroke_fill=(0, 0, 0))
            images[k] = img
        # Written after every scene, so a long run leaves a partial sheet to look at.
        write_sheet(images, args.columns, args.out)
    print(f"wrote {args.out} ({len(tiles)} tiles of {len(by_scene)} scenes)")


if __name__ == "__main__":
    main()
