"""Synthetic, geometrically exact hamgen scenes and datasets for the tests (no Blender), shared by
the test modules (``tests/conftest.py`` wraps them in fixtures).

A scene is the inside of a box room [-sx/2, sx/2] x [-sy/2, sy/2] x [0, sz] (optionally without a
ceiling: those rays hit nothing, depth 0) with two "persons": rectangles on the wall y = +sy/2,
the top 0.2 m of each "hair" (instance but not body). Up to four cameras look at that wall;
depth, IDs and template coordinates are exact by analytic ray casting, and the record carries
what ``hamgen validate`` checks (persons with 23 joints on their rectangle, keypoints projected
with visibility from the depth). Also: the same scenes in dust3r's per-frame layout, a corrupt
shard, a tiny training config, and Blender scene specs of standing Anny people.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import tarfile
import uuid
from pathlib import Path

import numpy as np
import pytest

from datagen.atomic import atomic_write_json
from datagen.dataset.format import RGB_MEMBER, scene_key, view_member
from datagen.dataset.shards import (
    SceneData,
    ShardWriter,
    ViewData,
    dataset_manifest,
    encode_scene,
    shard_name,
)

NATIVE = (168, 112)  # W, H of the synthetic renders
ROOM = np.array([4.0, 3.0, 2.5])
# id -> (x range, z range) of the person's rectangle on the wall y = +sy/2
PERSONS = {1: ((-0.9, -0.1), (0.5, 1.7)), 2: ((0.2, 0.9), (0.4, 1.5))}
HAIR_M = 0.2
PART = 2.0  # every body pixel's DensePose part


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """OpenCV cam2world (4 x 4; x right, y down, z forward) at ``eye`` looking at ``target``."""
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
    """3 x 3 square-pixel K, principal point at the image centre ((W-1)/2, (H-1)/2)."""
    f = (w / 2) / math.tan(math.radians(fov_x_deg) / 2)
    return np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1.0]])


def box_cameras(index: int, views: int = 3) -> list[np.ndarray]:
    """``views`` (1..4) cam2world matrices (4 x 4) of scene ``index``, all seeing the persons' wall."""
    shift = 0.1 * index
    cams = [
        look_at((shift, -0.5, 1.2), (shift, 1.5, 1.2)),  # fronto-parallel to the wall y = +1.5
        look_at((-1.0 + shift, -0.8, 1.4), (0.3, 1.5, 1.0)),
        look_at((1.2, -0.6 + shift, 1.0), (-0.5, 1.5, 2.1)),  # tilted up: sees the ceiling (or none)
        look_at((0.6 - shift, -1.0, 1.7), (-0.2, 1.5, 0.9)),
    ]
    if not 1 <= views <= len(cams):
        raise ValueError(f"views must be 1..{len(cams)}, got {views}")
    return cams[:views]


def ray_hits(K: np.ndarray, cam2world: np.ndarray, w: int, h: int, ceiling: bool = False):
    """Analytic ray casting from inside the room through every pixel centre: (planar depth H x W,
    0 = no hit; world points H x W x 3; index of the face hit H x W: 2 * axis + (0 min, 1 max),
    -1 = none)."""
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    dirs_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    R, c = cam2world[:3, :3], cam2world[:3, 3]
    d = dirs_cam @ R.T  # world direction per unit of camera z: the ray parameter is planar depth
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
    hit = np.isfinite(best_t) & (ceiling | (wall != 5))
    wall = np.where(hit, wall, -1)
    depth = np.where(hit, best_t, 0.0)
    pts = c + d * depth[..., None]
    return depth, pts, wall


def person_mask(pts: np.ndarray, wall: np.ndarray, pid: int) -> np.ndarray:
    """H x W bool: the pixels whose hit lies on person ``pid``'s rectangle."""
    (x0, x1), (z0, z1) = PERSONS[pid]
    return (wall == 3) & (pts[..., 0] > x0) & (pts[..., 0] < x1) & (pts[..., 2] > z0) & (pts[..., 2] < z1)


def render_view(name: str, K: np.ndarray, cam2world: np.ndarray, w: int, h: int,
                ceiling: bool = False) -> ViewData:
    """The exact maps of one view: rgb uint8 H x W x 3 (a checker per wall, persons skin-toned),
    depth float32 H x W, inst/body uint16 H x W, dp float32 H x W x 6 (template = position in the
    person's rectangle, UV = its x/y template, part :data:`PART`)."""
    depth, pts, wall = ray_hits(K, cam2world, w, h, ceiling)
    hit = depth > 0
    palette = np.array([[200, 60, 60], [60, 200, 60], [60, 60, 200], [200, 200, 60], [120, 120, 120],
                        [90, 160, 160], [0, 0, 0]])
    checker = ((np.floor(pts[..., 0] * 2) + np.floor(pts[..., 1] * 2) + np.floor(pts[..., 2] * 2)) % 2)[..., None]
    rgb = np.where(hit[..., None], palette[np.where(wall >= 0, wall, 6)] * (0.6 + 0.4 * checker), 0)
    inst = np.zeros((h, w), dtype=np.uint16)
    body = np.zeros((h, w), dtype=np.uint16)
    dp = np.zeros((h, w, 6), dtype=np.float32)
    for pid, ((x0, x1), (z0, z1)) in PERSONS.items():
        person = person_mask(pts, wall, pid)
        b = person & (pts[..., 2] < z1 - HAIR_M)
        inst[person] = pid
        body[b] = pid
        tmpl = np.clip((pts - np.array([x0, 0, z0])) / np.array([x1 - x0, 1, z1 - z0]), 0, 1)
        dp[b] = np.concatenate([tmpl, tmpl[..., :2], np.full((h, w, 1), PART)], axis=-1)[b]
        rgb = np.where(person[..., None], np.array([240, 180, 150]) * (0.7 + 0.3 * pid / 2), rgb)
    return ViewData(name=name, rgb=rgb.astype(np.uint8), depth=depth.astype(np.float32), inst=inst,
                    body=body, dp=dp)


def person_joints(pid: int) -> np.ndarray:
    """23 x 3 world "joints" of person ``pid``: a grid on its rectangle, inside the body part."""
    (x0, x1), (z0, z1) = PERSONS[pid]
    xs = np.linspace(x0 + 0.05, x1 - 0.05, 5)
    zs = np.linspace(z0 + 0.05, z1 - HAIR_M - 0.05, 5)
    grid = np.array([[x, ROOM[1] / 2, z] for z in zs for x in xs])
    return grid[:23]


def keypoints(joints: np.ndarray, K: np.ndarray, cam2world: np.ndarray, depth: np.ndarray) -> list[list[float]]:
    """``[u, v, visible]`` per joint, visibility as the generator defines it: 0 outside the image
    or behind the camera, 2 when the joint is at most 12 cm behind the depth at its pixel, else 1."""
    h, w = depth.shape
    world2cam = np.linalg.inv(cam2world)
    cam = joints @ world2cam[:3, :3].T + world2cam[:3, 3]
    out = []
    for x, y, z in cam:
        if z <= 0:
            out.append([0.0, 0.0, 0])
            continue
        u, v = K[0, 0] * x / z + K[0, 2], K[1, 1] * y / z + K[1, 2]
        if not (-0.5 <= u < w - 0.5 and -0.5 <= v < h - 0.5):
            out.append([float(u), float(v), 0])
            continue
        d = depth[round(v), round(u)]
        out.append([float(u), float(v), 2 if 0 < d and z <= d + 0.12 else 1])
    return out


def box_scene(index: int, *, views: int = 3, size: tuple[int, int] = NATIVE, ceiling: bool = False,
              covisibility: bool = False, bad_pose_view: int | None = None) -> SceneData:
    """Scene ``index`` (cameras shifted with the index) at ``size`` = (W, H). ``covisibility``:
    the record says only views 0 and 1 see each other (3 views). ``bad_pose_view``: that view's
    recorded cam2world is 0.8 m off the pose its maps were rendered from."""
    w, h = size
    K = intrinsics(w, h)
    data, metas = [], []
    for i, T in enumerate(box_cameras(index, views)):
        name = f"v{i:02d}"
        data.append(render_view(name, K, T, w, h, ceiling))
        recorded = T.copy()
        if i == bad_pose_view:
            recorded[:3, 3] += [0.0, 0.8, 0.0]
        metas.append({"name": name, "width": w, "height": h, "K": K.tolist(), "cam2world": recorded.tolist(),
                      "frame": 0})
    persons = []
    for pid in PERSONS:
        joints = person_joints(pid)
        persons.append({"id": pid, "phenotype": {"age": 0.5}, "pose_source": "test#0",
                        "joints3d": joints.tolist(),
                        "keypoints2d": {m["name"]: keypoints(joints, K, np.asarray(m["cam2world"]), v.depth)
                                        for m, v in zip(metas, data)}})
    record = {"scene": index, "seed": 1000 + index, "room": {"type": "box", "size": ROOM.tolist()},
              "views": metas, "persons": persons}
    if covisibility:
        if views != 3:
            raise ValueError("the recorded covisibility is for 3 views")
        record["covisibility"] = [[1.0, 0.8, 0.0], [0.8, 1.0, 0.0], [0.0, 0.0, 1.0]]
    return SceneData(index=index, record=record, views=data)


CLOSED_SIZE = (64, 48)  # W, H of the closed-room scenes


def closed_box_scene(index: int, **kw) -> SceneData:
    """:func:`box_scene` of the closed room (every pixel has depth) at :data:`CLOSED_SIZE`."""
    return box_scene(index, size=CLOSED_SIZE, ceiling=True, **kw)


def make_scene(index: int, covisibility: bool = False) -> SceneData:
    """:func:`box_scene` with its defaults (the trainer tests' scene)."""
    return box_scene(index, covisibility=covisibility)


def write_scenes(root: Path, shards: list[list[SceneData]], name: str = "synthetic",
                 corrupt: int | None = None) -> Path:
    """A ``hamgen-shards/1`` dataset at ``root``: shard k holds ``shards[k]``; scene ``corrupt``
    (if any) gets a truncated v01 RGB member."""
    root.mkdir(parents=True, exist_ok=True)
    infos = []
    for k, scenes in enumerate(shards):
        if any(sc.index == corrupt for sc in scenes):
            infos.append(write_corrupt_shard(root / shard_name(k), scenes, corrupt))
            continue
        with ShardWriter(root, k) as writer:
            for scene in scenes:
                writer.add(scene)
        infos.append(json.loads((root / shard_name(k)).with_suffix(".json").read_text()))
    write_manifest(root, infos, name)
    return root


def write_manifest(root: Path, infos: list[dict], name: str = "synthetic") -> None:
    atomic_write_json(root / "dataset.json", dataset_manifest(
        name=name, seed=7, recipe={}, recipe_sha256="0" * 64,
        generator={"version": "test", "blender": "-", "anny": "-"}, shards=infos))


def tar_bytes(members: list[tuple[str, bytes]]) -> bytes:
    """A USTAR tar of ``(name, data)`` members in order, as bytes: for shards that
    :class:`ShardWriter` would refuse to write (damaged, reordered, missing members)."""
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.USTAR_FORMAT) as tar:
        for name, data in members:
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    return buf.getvalue()


def write_corrupt_shard(path: Path, scenes: list[SceneData], corrupt: int) -> dict:
    """A shard in which scene ``corrupt``'s view v01 RGB member is truncated to a third;
    returns its manifest entry."""
    bad = f"{scene_key(corrupt)}.{view_member('v01', RGB_MEMBER)}"
    path.write_bytes(tar_bytes([(name, data[: len(data) // 3] if name == bad else data)
                                for scene in scenes for name, data in encode_scene(scene)]))
    return {"file": path.name, "scenes": len(scenes), "views": sum(len(s.views) for s in scenes),
            "bytes": path.stat().st_size, "sha256": "-"}


@contextlib.contextmanager
def small_tmpfs(root: Path, size_kib: int):
    """A tmpfs of ``size_kib`` KiB mounted below ``root`` (needs root and mount rights; the
    test is skipped with the reason where it cannot mount one)."""
    mount = root / f"fs-{uuid.uuid4().hex[:6]}"
    mount.mkdir()
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(mount)],
                          capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip() or proc.returncode}): "
                    "the disk-full tests need root and mount rights")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def write_dataset(root: Path, n_shards: int = 2, per_shard: int = 2, corrupt: int | None = None,
                  covisibility: bool = False, name: str = "synthetic", **scene) -> Path:
    """A dataset of ``n_shards`` x ``per_shard`` :func:`box_scene` scenes (indices 0, 1, ...;
    ``scene`` keywords go to it); scene ``corrupt`` (if any) gets a truncated v01 RGB member."""
    shards = [[box_scene(s * per_shard + k, covisibility=covisibility, **scene) for k in range(per_shard)]
              for s in range(n_shards)]
    return write_scenes(root, shards, name, corrupt)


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


def arc_scene(rng: np.random.Generator, n: int, w: int, h: int, *, span: float = 1.8,
              principal_offset: tuple[float, float] = (0.0, 0.0), target_jitter_m: float = 0.0):
    """Array-level multi-view ground truth for the fusion tests: ``n`` cameras on an arc (radius
    3 m, 1.5 m up, angles 0..``span`` rad) looking at (0, 0, 1) (each target moved by
    N(0, ``target_jitter_m``) when given), focal 30 px, principal point ``principal_offset`` px
    off the image centre, smooth depth maps of 2-3.3 m. Returns (cam2world (n, 4, 4), K (3, 3),
    depth (n, h, w))."""
    from datagen.spec import look_at_cam2world

    target = np.array([0, 0, 1.0])
    c2w = np.stack([
        look_at_cam2world(np.array([3 * np.cos(a), 3 * np.sin(a), 1.5]),
                          target + (rng.normal(0, target_jitter_m, 3) if target_jitter_m else 0.0))
        for a in np.linspace(0.0, span, n)])
    K = np.array([[30.0, 0, (w - 1) / 2 + principal_offset[0]], [0, 30.0, (h - 1) / 2 + principal_offset[1]],
                  [0, 0, 1]])
    yy, xx = np.mgrid[0:h, 0:w]
    depth = np.stack([2.5 + 0.5 * np.sin(xx / 5 + k) + 0.3 * np.cos(yy / 4) for k in range(n)])
    return c2w, K, depth


def tiny_config(data: Path, **train):
    """A fast training config (:class:`training.config.TrainingConfig`) for the tests: tiny model at 112 x 84, no TensorBoard/progress."""
    from training.config import build_config
    flags = {"data": {"sources": [{"path": str(data)}], "resolutions": [[112, 84]], "shuffle_buffer": 4,
                      "pairs_per_scene": 2},
             "model": {"size": "tiny"},
             "loss": {"seg_points": 256, "match_max": 256},
             "train": {"steps": 4, "batch_size": 2, "tensorboard": False, "progress": False, "previews": 0,
                       "checkpoint_every": 2, "threads": 1, **train}}
    return build_config(None, flags)


# ------------------------------------------------------------------ Blender scene specs

def grey_material(c: float):
    """A plain grey :class:`datagen.spec.Material` of brightness ``c``."""
    from datagen.spec import Material

    return Material(base_color=(c, c, c), noise_color=(c / 2, c / 2, c / 2), noise_scale_m=0.2,
                    roughness=0.6)


def standing_person(pid: int, xy: tuple[float, float], yaw: float, arm_deg: float, garment: bool):
    """A :class:`datagen.spec.PersonSpec` of Anny standing (neutral phenotype, arms at
    ``arm_deg``) at ``xy`` turned by ``yaw``; ``garment``: a skirt (a cone frustum) over the hips."""
    import trimesh

    from datagen.humans import body_model
    from datagen.spec import MeshPart, PersonSpec

    body = body_model()
    verts, joints = body.standing({k: 0.5 for k in body.phenotype_labels}, arm_deg, 15.0)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shift = np.array([xy[0], xy[1], 0.0])
    verts, joints = verts @ rot.T + shift, joints @ rot.T + shift
    meshes = [MeshPart("body", verts.astype(np.float32), body.faces, body.template, body.face_uv,
                       body.face_part)]
    if garment:
        hips = verts[(verts[:, 2] > 0.75) & (verts[:, 2] < 1.05)]
        centre = hips[:, :2].mean(axis=0)
        radius = np.linalg.norm(hips[:, :2] - centre, axis=1).max() + 0.03
        skirt = trimesh.creation.cone(radius=radius + 0.12, height=0.9, sections=40)
        skirt.apply_transform(np.diag([1.0, 1.0, -1.0, 1.0]))  # apex up
        skirt = skirt.slice_plane([0, 0, -0.45], [0, 0, -1.0])  # cut to a frustum
        skirt.apply_translation([centre[0], centre[1], 0.5 + 0.9])
        meshes.append(MeshPart("garment", skirt.vertices.astype(np.float32),
                               skirt.faces.astype(np.int32)))
    return PersonSpec(id=pid, phenotype={}, pose_source="test", position=tuple(xy), yaw=yaw,
                      joints3d=joints, meshes=meshes, skin_color=(0.8, 0.6, 0.5),
                      footprint_radius=float(np.linalg.norm(verts[:, :2] - shift[:2], axis=1).max()))
