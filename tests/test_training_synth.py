"""Synthetic, geometrically exact hamgen shards for the trainer tests (no Blender): each scene is
the inside of a box room (no ceiling: those rays hit nothing) with two "persons" — rectangles on
the wall y = +sy/2 — seen by three cameras; depth by analytic ray casting. Helpers only."""

from __future__ import annotations

import io
import json
import math
import tarfile
from pathlib import Path

import numpy as np

from datagen.atomic import atomic_write_json
from datagen.dataset.shards import (
    SceneData,
    ShardWriter,
    ViewData,
    dataset_manifest,
    encode_scene,
    shard_name,
)

NATIVE = (168, 112)  # W, H of the synthetic renders
ROOM = np.array([4.0, 3.0, 2.5])  # box [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz], no ceiling
PERSONS = {1: ((-0.9, -0.1), (0.5, 1.7)), 2: ((0.2, 0.9), (0.4, 1.5))}  # id -> (x range, z range) on y = +sy/2


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """OpenCV cam2world (x right, y down, z forward) at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(a, dtype=np.float64) for a in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, z, eye
    return T


def intrinsics(w: int, h: int, fov_x_deg: float = 70.0) -> np.ndarray:
    f = (w / 2) / math.tan(math.radians(fov_x_deg) / 2)
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


def ray_hits(K: np.ndarray, cam2world: np.ndarray, w: int, h: int):
    """Analytic ray casting from inside the room: (planar depth H x W, 0 = no hit; world points
    H x W x 3; index of the wall hit H x W, -1 = none)."""
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    dirs_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    R, c = cam2world[:3, :3], cam2world[:3, 3]
    d = dirs_cam @ R.T
    lo, hi = np.array([-ROOM[0] / 2, -ROOM[1] / 2, 0.0]), ROOM / 2 * np.array([1, 1, 2])
    best_t = np.full((h, w), np.inf)
    wall = np.full((h, w), -1)
    for axis in range(3):
        for k, bound in enumerate((lo[axis], hi[axis])):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (bound - c[axis]) / d[..., axis]
            ok = np.isfinite(t) & (t > 1e-9) & (t < best_t)
            best_t = np.where(ok, t, best_t)
            wall = np.where(ok, 2 * axis + k, wall)
    hit = np.isfinite(best_t) & (wall != 5)  # leaving through the (absent) ceiling: no hit
    wall = np.where(hit, wall, -1)
    depth = np.where(hit, best_t, 0.0)
    pts = c + d * np.where(hit, best_t, 0.0)[..., None]
    return depth, pts, wall


def render_view(name: str, K: np.ndarray, cam2world: np.ndarray, w: int, h: int) -> ViewData:
    depth, pts, wall = ray_hits(K, cam2world, w, h)
    hit = depth > 0
    palette = np.array([[200, 60, 60], [60, 200, 60], [60, 60, 200], [200, 200, 60], [120, 120, 120], [0, 0, 0]])
    checker = ((np.floor(pts[..., 0] * 2) + np.floor(pts[..., 1] * 2) + np.floor(pts[..., 2] * 2)) % 2)[..., None]
    rgb = np.where(hit[..., None], palette[np.where(wall >= 0, wall, 5)] * (0.6 + 0.4 * checker), 0)
    inst = np.zeros((h, w), dtype=np.uint16)
    body = np.zeros((h, w), dtype=np.uint16)
    dp = np.zeros((h, w, 6), dtype=np.float32)
    for pid, ((x0, x1), (z0, z1)) in PERSONS.items():
        person = hit & (wall == 3) & (pts[..., 0] > x0) & (pts[..., 0] < x1) & (pts[..., 2] > z0) & (pts[..., 2] < z1)
        b = person & (pts[..., 2] < z1 - 0.2)
        inst[person] = pid
        body[b] = pid
        tmpl = np.clip((pts - np.array([x0, 0, z0])) / np.array([x1 - x0, 1, z1 - z0]), 0, 1)
        dp[b] = np.concatenate([tmpl, tmpl[..., :2], np.full((h, w, 1), 2.0)], axis=-1)[b]
        rgb = np.where(person[..., None], np.array([240, 180, 150]) * (0.7 + 0.3 * pid / 2), rgb)
    return ViewData(name=name, rgb=rgb.astype(np.uint8), depth=depth.astype(np.float32), inst=inst, body=body, dp=dp)


def make_scene(index: int, covisibility: bool = False) -> SceneData:
    w, h = NATIVE
    K = intrinsics(w, h)
    shift = 0.1 * index
    cams = [
        look_at((shift, -0.5, 1.2), (shift, 1.5, 1.2)),  # fronto-parallel to the wall y = +1.5
        look_at((-1.0 + shift, -0.8, 1.4), (0.3, 1.5, 1.0)),
        look_at((1.2, -0.6 + shift, 1.0), (-0.5, 1.5, 2.1)),  # tilted up: sees the open top
    ]
    views, metas = [], []
    for i, T in enumerate(cams):
        name = f"v{i:02d}"
        views.append(render_view(name, K, T, w, h))
        metas.append({"name": name, "width": w, "height": h, "K": K.tolist(), "cam2world": T.tolist(), "frame": 0})
    record = {"scene": index, "seed": 1000 + index, "room": {"type": "box", "size": ROOM.tolist()},
              "views": metas, "persons": []}
    if covisibility:  # only the pair (0, 1) is co-visible
        record["covisibility"] = [[1.0, 0.8, 0.0], [0.8, 1.0, 0.0], [0.0, 0.0, 1.0]]
    return SceneData(index=index, record=record, views=views)


def write_corrupt_shard(path: Path, scenes: list[SceneData], corrupt: int) -> dict:
    """A shard written member by member in which scene ``corrupt``'s ``v01.rgb.png`` is
    truncated to a third (ShardWriter only writes good members)."""
    with tarfile.open(path, "w", format=tarfile.USTAR_FORMAT) as tar:
        for scene in scenes:
            for name, data in encode_scene(scene):
                if scene.index == corrupt and name.endswith("v01.rgb.png"):
                    data = data[: len(data) // 3]
                info = tarfile.TarInfo(name)
                info.size = len(data)
                tar.addfile(info, io.BytesIO(data))
    return {"file": path.name, "scenes": len(scenes), "views": sum(len(s.views) for s in scenes),
            "bytes": path.stat().st_size, "sha256": "-"}


def write_dataset(root: Path, n_shards: int = 2, per_shard: int = 2, corrupt: int | None = None,
                  covisibility: bool = False, name: str = "synthetic") -> Path:
    """A ``hamgen-shards/1`` dataset; scene ``corrupt`` (if any) gets a truncated ``v01.rgb.png``."""
    root.mkdir(parents=True, exist_ok=True)
    infos = []
    for s in range(n_shards):
        scenes = [make_scene(s * per_shard + k, covisibility) for k in range(per_shard)]
        if corrupt is not None and any(sc.index == corrupt for sc in scenes):
            infos.append(write_corrupt_shard(root / shard_name(s), scenes, corrupt))
            continue
        with ShardWriter(root, s) as writer:
            for scene in scenes:
                writer.add(scene)
        infos.append(json.loads((root / shard_name(s)).with_suffix(".json").read_text()))
    manifest = dataset_manifest(name=name, seed=7, recipe={}, recipe_sha256="-",
                                generator={"version": "test"}, shards=infos)
    atomic_write_json(root / "dataset.json", manifest)
    return root


def write_dust3r_dir(root: Path, scenes: int = 2) -> Path:
    """The same synthetic scenes in dust3r's per-frame layout (jpg + npy depth + npz cameras)."""
    from PIL import Image
    for s in range(scenes):
        scene = make_scene(s)
        d = root / f"scene{s:02d}"
        d.mkdir(parents=True, exist_ok=True)
        for view, meta in zip(scene.views, scene.record["views"]):
            Image.fromarray(view.rgb).save(d / f"{view.name}.jpg", quality=95)
            np.save(d / f"{view.name}.npy", view.depth)
            np.savez(d / f"{view.name}.npz", camera_intrinsics=np.asarray(meta["K"]),
                     camera_pose=np.asarray(meta["cam2world"]))
    return root


def tiny_config(data: Path, **train) -> dict:
    """A fast training config for the tests: tiny model at 112 x 84, no TensorBoard/progress."""
    from training.config import build_config
    flags = {"data": {"sources": [{"path": str(data)}], "resolutions": [[112, 84]], "shuffle_buffer": 4,
                      "pairs_per_scene": 2},
             "model": {"size": "tiny"},
             "loss": {"seg_points": 256, "match_max": 256},
             "train": {"steps": 4, "batch_size": 2, "tensorboard": False, "progress": False, "previews": 0,
                       "checkpoint_every": 2, "threads": 1, **train}}
    return build_config(None, flags)
