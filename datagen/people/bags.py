"""Bags people carry: a shoulder bag, a backpack or a handbag, in two steps like garments.

:func:`sample_bag` draws whether a person carries one (some share, :mod:`datagen.people.wardrobe`)
and its kind, size and material into :class:`BagParams`; :func:`build_bag` makes the meshes on
one posed body and draws nothing. The bag is a rounded box built in the rest pose and carried onto
the pose with the body part it rests on (:class:`~datagen.people.drape.BodyFrames`: the upper back,
the hip, the hand), then pushed out of the body if the pose sank it in; straps are shells over a
band of the body (:func:`~datagen.people.shells.shell`). All meshes have role "accessory" (in the
instance mask, not the body mask) and are named ``<kind>`` or ``<kind>_<piece>``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.people.drape import BodyFrames
from datagen.people.garments import PALETTE, fabric
from datagen.people.regions import BodyRegions, BodySurface
from datagen.people.shells import shell
from datagen.people.wardrobe import BAG_CHANCE, BAG_FEMININE, BAG_PRIOR, BAGS
from datagen.spec import Material, MeshPart

__all__ = ["BagParams", "build_bag", "sample_bag", "torso_scale"]

# Mesh names of the kinds (one word: the scene JSON's accessories are the names' first words).
MESH_NAME = {"shoulder_bag": "shoulderbag", "backpack": "backpack", "handbag": "handbag"}


@dataclasses.dataclass(frozen=True)
class BagParams:
    kind: str  # one of BAGS
    size: tuple[float, float, float]  # metres: width, height, depth
    side: int  # +1 left, -1 right: the hip or hand it hangs at (backpack: 0)
    material: Material
    strap: Material


def sample_bag(rng: np.random.Generator, gender: float, group: str,
               weights: dict[str, float] | None = None) -> BagParams | None:
    """A bag or None. ``weights`` scales each kind's prior (default 1)."""
    weights = weights or {}
    chance = BAG_CHANCE * (0.5 if group == "child" else 1.0)
    if rng.random() >= chance:
        return None
    w = np.array([weights.get(k, 1.0) * (BAG_PRIOR[k] + BAG_FEMININE[k] * gender) for k in BAGS])
    if group == "child":
        w = np.array([0.0, 1.0, 0.0])
    if w.sum() <= 0:
        return None
    kind = BAGS[int(rng.choice(len(BAGS), p=w / w.sum()))]
    if kind == "backpack":
        size = (rng.uniform(0.26, 0.33), rng.uniform(0.34, 0.44), rng.uniform(0.11, 0.17))
        if group == "child":
            size = tuple(0.8 * s for s in size)
    elif kind == "shoulder_bag":
        size = (rng.uniform(0.24, 0.32), rng.uniform(0.18, 0.26), rng.uniform(0.06, 0.1))
    else:
        size = (rng.uniform(0.22, 0.3), rng.uniform(0.15, 0.22), rng.uniform(0.07, 0.11))
    side = 0 if kind == "backpack" else int(rng.choice([-1, 1]))
    if kind == "handbag":
        base = PALETTE[rng.integers(len(PALETTE))] * rng.uniform(0.5, 1.0)
        material = Material(tuple(float(c) for c in base), tuple(float(c) for c in base * 0.8),
                            0.004, float(rng.uniform(0.3, 0.55)), kind="fabric", pattern="plain")
    else:
        material = fabric(rng)
    strap = Material(tuple(float(c) for c in np.array(material.base_color) * 0.7),
                     tuple(float(c) for c in np.array(material.base_color) * 0.5), 0.003,
                     0.7, kind="fabric", pattern="plain")
    return BagParams(kind, tuple(float(s) for s in size), side, material, strap)


def _rounded_box(centre: np.ndarray, size: np.ndarray, rows: int = 10, cols: int = 16,
                 power: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """A closed rounded box (superellipsoid), (V, 3) vertices and (F, 3) outward faces."""
    lat = np.linspace(-np.pi / 2, np.pi / 2, rows + 1)[1:-1]
    lon = np.linspace(-np.pi, np.pi, cols, endpoint=False)

    def spow(a):
        return np.sign(a) * np.abs(a) ** power

    cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
    x = spow(cl) * spow(np.cos(lon))[None]
    y = spow(cl) * spow(np.sin(lon))[None]
    z = np.broadcast_to(spow(sl), x.shape)
    ring = np.stack([x, y, z], -1).reshape(-1, 3)
    v = np.vstack([ring, [[0, 0, -1]], [[0, 0, 1]]]) * (size / 2) + centre
    vid = np.arange(len(ring)).reshape(rows - 1, cols)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    bottom, top = len(ring), len(ring) + 1
    f = [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([b, d, c], -1).reshape(-1, 3),
         np.stack([np.full(cols, bottom), np.roll(vid[0], -1), vid[0]], -1),
         np.stack([np.full(cols, top), vid[-1], np.roll(vid[-1], -1)], -1)]
    return v, np.concatenate(f)


def _tube(points: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """A tube of ``radius`` along the polyline ``points`` (P, 3), open at both ends."""
    t = np.gradient(points, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
    ref = np.where(np.abs(t[:, 2:3]) < 0.9, [[0, 0, 1.0]], [[1.0, 0, 0]])
    u = np.cross(t, ref)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-9)
    w = np.cross(t, u)
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    v = (points[:, None] + radius * (np.cos(ang)[None, :, None] * u[:, None]
                                     + np.sin(ang)[None, :, None] * w[:, None])).reshape(-1, 3)
    vid = np.arange(len(v)).reshape(len(points), sides)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    return v, np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                              np.stack([b, d, c], -1).reshape(-1, 3)])


def _planar_uv(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    return np.stack([v[f][..., 0] + v[f][..., 1], v[f][..., 2]], -1).astype(np.float32)


def _push_out(v: np.ndarray, frames: BodyFrames, clearance: float = 0.008) -> np.ndarray:
    """Moves the rigid ``v`` (N, 3) out of the body along the normal at its deepest point."""
    for _ in range(12):
        sd, n = frames.signed_distance(v)
        worst = int(np.argmin(sd))
        if sd[worst] >= clearance:
            break
        v = v + (clearance - sd[worst]) * n[worst]
    return v


def torso_scale(regions: BodyRegions, rest: np.ndarray) -> tuple[float, float]:
    """(scale, offset): this person's rest torso heights (m) over the template's, a least-squares
    line through the torso vertices (rest z ~ scale * template z + offset; a 3-year-old's
    scale is ~0.6), so heights named in template coordinates land on this body. ``rest``:
    (V, 3) rest vertices."""
    torso = regions.segment == "torso"
    a = np.c_[regions.pos[torso, 2], np.ones(int(torso.sum()))]
    (scale, offset), *_ = np.linalg.lstsq(a, rest[torso, 2], rcond=None)
    return float(scale), float(offset)


def build_bag(params: BagParams, surface: BodySurface) -> list[MeshPart]:
    """Step two: the bag's meshes on one posed body. A backpack on a small child shrinks with
    its torso (below 0.8 of the template's)."""
    r, lm = surface.regions, surface.regions.landmarks
    rest = np.asarray(surface.rest_vertices, dtype=float)
    frames = BodyFrames(surface)
    torso = r.segment == "torso"
    scale, offset = torso_scale(r, rest)
    w, h, d = params.size
    name = MESH_NAME[params.kind]
    parts = []
    if params.kind == "backpack":
        w, h, d = (c * float(np.clip(scale / 0.8, 0.6, 1.0)) for c in (w, h, d))
        top = lm["shoulder_z"] - 0.06  # template z of the bag's top
        band = torso & (r.pos[:, 2] < top) & (r.pos[:, 2] > top - h / scale) & (
            np.abs(r.pos[:, 0]) < w / 2 / scale)
        back = float(rest[band, 1].max()) if band.any() else 0.1
        centre = np.array([0.0, back + d / 2 + 0.012, scale * top + offset - h / 2])
        v, f = _rounded_box(centre, np.array([w, d, h]))
        follows = torso & (r.pos[:, 2] > lm["waist_z"])
        strap = torso & (r.head_weight < 0.3) & (r.pos[:, 2] > lm["shoulder_z"] - 0.24) & (
            np.abs(np.abs(r.pos[:, 0]) - 0.085) < 0.016)
    elif params.kind == "shoulder_bag":
        s = params.side
        hips = torso & (np.abs(r.pos[:, 2] - lm["hip_z"]) < 0.05)
        half = float(np.abs(rest[hips, 0]).max()) if hips.any() else 0.17
        # Slid round to the back of the hip, clear of the hanging hand.
        behind = hips & (r.pos[:, 0] * s > 0.3 * half)
        back = float(rest[behind, 1].max()) if behind.any() else 0.1
        centre = np.array([s * 0.55 * half, back + d / 2 + 0.012,
                           scale * lm["hip_z"] + offset + 0.02])
        v, f = _rounded_box(centre, np.array([w, d, h]))
        follows = torso & (r.pos[:, 2] < lm["waist_z"] + 0.05) & (r.pos[:, 0] * s > 0)
        # A band from the other shoulder across the chest and back down to the bag's hip.
        a = np.array([-s * 0.1, lm["shoulder_z"] + 0.03])
        b = np.array([s * (half - 0.02), lm["hip_z"] + 0.1])
        along = b - a
        p = np.c_[r.pos[:, 0], r.pos[:, 2]] - a
        t = np.clip(p @ along / (along @ along), 0, 1)
        dist = np.linalg.norm(p - t[:, None] * along, axis=1)
        strap = torso & (r.head_weight < 0.3) & (dist < 0.016)
    else:
        s = params.side
        hand = r.is_(f"hand.{'L' if s > 0 else 'R'}")
        grip = rest[hand]
        top = float(grip[:, 2].min()) - 0.03
        centre = np.array([grip[:, 0].mean() + s * 0.01, grip[:, 1].mean(), top - h / 2])
        v, f = _rounded_box(centre, np.array([d, w, h]))
        follows = hand
        strap = None
        handle_pts = np.array([[centre[0], centre[1] - w * 0.3, top],
                               [centre[0], centre[1] - w * 0.2, top + 0.05],
                               [centre[0], centre[1], float(grip[:, 2].mean()) + 0.01],
                               [centre[0], centre[1] + w * 0.2, top + 0.05],
                               [centre[0], centre[1] + w * 0.3, top]])
        hv, hf = _tube(handle_pts, 0.006)
        handle = frames.carry(hv, follows)
    posed = _push_out(frames.carry(v, follows), frames)
    parts.append(MeshPart(role="accessory", vertices=posed.astype(np.float32),
                          faces=f.astype(np.int32), uv=_planar_uv(posed, f),
                          material=params.material, name=name))
    if strap is not None and strap.any():
        piece = shell(f"{name}_strap", surface.vertices, surface.normals, r, surface.face_uv,
                      strap, 0.013, params.strap, 2, clean_edges=True)
        parts.append(dataclasses.replace(piece, role="accessory"))
    if params.kind == "handbag":
        parts.append(MeshPart(role="accessory", vertices=handle.astype(np.float32),
                              faces=hf.astype(np.int32), uv=_planar_uv(handle, hf),
                              material=params.strap, name=f"{name}_handle"))
    return parts
