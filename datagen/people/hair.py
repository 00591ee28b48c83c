"""Hair as meshes: a scalp shell (offset from the posed head like a garment) plus, by style, a
shell over the nape and upper back (long), a tapered tube (ponytail) or an ellipsoid (bun) that
ride rigidly on Anny's posed head bone. ``bald`` has no hair mesh.
"""

from __future__ import annotations

import numpy as np

from datagen.people.garments import shell
from datagen.people.regions import BodyRegions
from datagen.spec import Material, MeshPart

HAIR_STYLES = ("short", "long", "ponytail", "bun", "bald")
# Linear-RGB hair colours: black, dark/medium brown, auburn, blonde, light blonde, grey, white.
HAIR_COLOURS = np.array([[0.01, 0.008, 0.006], [0.03, 0.017, 0.01], [0.08, 0.04, 0.02],
                         [0.18, 0.06, 0.02], [0.35, 0.24, 0.1], [0.55, 0.42, 0.22],
                         [0.35, 0.34, 0.33], [0.7, 0.7, 0.68]])


def sample_style(rng: np.random.Generator, gender: float, group: str,
                 weights: dict[str, float]) -> str:
    bias = {"short": 1.0 + 1.2 * (1 - gender), "long": 0.15 + 1.3 * gender,
            "ponytail": 0.1 + 0.7 * gender, "bun": 0.05 + 0.4 * gender,
            "bald": (0.05 + 0.5 * (group == "elder")) * (1 - gender) + 0.01}
    w = np.array([bias[s] * weights.get(s, 1.0) for s in HAIR_STYLES])
    if w.sum() <= 0:
        w = np.ones(len(HAIR_STYLES))
    return HAIR_STYLES[int(rng.choice(len(HAIR_STYLES), p=w / w.sum()))]


def hair_material(rng: np.random.Generator, group: str) -> Material:
    if group == "elder" and rng.random() < 0.7:
        base = HAIR_COLOURS[6 + rng.integers(2)]
    elif group == "child":
        base = HAIR_COLOURS[rng.integers(6)]
    else:
        base = HAIR_COLOURS[rng.choice(6, p=[0.3, 0.25, 0.2, 0.07, 0.1, 0.08])]
    base = np.clip(base * rng.uniform(0.85, 1.15, 3), 0.004, 0.9)
    return Material(base_color=tuple(float(c) for c in base),
                    noise_color=tuple(float(c) for c in np.clip(base * 1.6, 0.005, 0.95)),
                    noise_scale_m=float(rng.uniform(0.002, 0.006)),
                    roughness=float(rng.uniform(0.3, 0.5)), kind="fabric", pattern="hair")


def scalp_mask(regions: BodyRegions, hairline: float) -> np.ndarray:
    r, lm = regions, regions.landmarks
    y, z = r.pos[:, 1], r.pos[:, 2]
    head = (r.segment == "head") & (r.head_weight > 0.5)
    # The ears stay out: their folds would poke through a shell, and most hair shows them.
    ears = np.minimum(*(np.linalg.norm(r.pos - [sx * lm["ear_x"], lm["ear_y"], lm["ear_z"]], axis=1)
                        for sx in (1.0, -1.0))) < 0.035
    return head & ~ears & ((z > lm["eye_z"] + hairline)
                           | ((y > lm["ear_y"] - 0.01) & (z > lm["ear_z"] - 0.05)))


def nape_mask(regions: BodyRegions, rng: np.random.Generator) -> np.ndarray:
    """The nape and upper back that long hair covers besides the scalp."""
    r, lm = regions, regions.landmarks
    return (r.pos[:, 1] > 0.0) & (r.pos[:, 2] > lm["shoulder_z"] - rng.uniform(0.05, 0.15)) \
        & (np.abs(r.pos[:, 0]) < rng.uniform(0.09, 0.13)) & ~np.isin(r.segment, ["head"]) \
        & np.isnan(r.arm_s)


def _tube(anchor: np.ndarray, direction: np.ndarray, length: float, r0: float, r1: float,
          rings: int = 8, bins: int = 12) -> tuple[np.ndarray, np.ndarray]:
    d = direction / np.linalg.norm(direction)
    side = np.cross(d, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    up = np.cross(side, d)
    t = np.linspace(0.0, 1.0, rings)
    theta = np.arange(bins) / bins * 2 * np.pi
    rad = r0 + (r1 - r0) * t
    verts = (anchor + length * t[:, None, None] * d
             + rad[:, None, None] * (np.cos(theta)[None, :, None] * side
                                     + np.sin(theta)[None, :, None] * up))
    vid = np.arange(rings * bins).reshape(rings, bins)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, e = vid[1:], np.roll(vid[1:], -1, axis=1)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([b, e, c], -1).reshape(-1, 3)])
    tip = len(verts.reshape(-1, 3))
    cap = np.stack([vid[-1], np.roll(vid[-1], -1), np.full(bins, tip)], -1)
    verts = np.concatenate([verts.reshape(-1, 3), [anchor + length * 1.05 * d]])
    return verts, np.concatenate([faces, cap])


def _ellipsoid(centre: np.ndarray, radii: np.ndarray, n: int = 10) -> tuple[np.ndarray, np.ndarray]:
    phi = np.linspace(0, np.pi, n)[1:-1]
    theta = np.arange(2 * n) / (2 * n) * 2 * np.pi
    ring = np.stack([np.sin(phi)[:, None] * np.cos(theta), np.sin(phi)[:, None] * np.sin(theta),
                     np.cos(phi)[:, None] * np.ones_like(theta)], -1).reshape(-1, 3)
    verts = np.concatenate([[[0, 0, 1.0]], ring, [[0, 0, -1.0]]]) * radii + centre
    m = 2 * n
    vid = 1 + np.arange(len(phi) * m).reshape(len(phi), m)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    faces = [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3),
             np.stack([np.zeros(m, int), vid[0], np.roll(vid[0], -1)], -1)[:, [0, 2, 1]],
             np.stack([np.full(m, len(verts) - 1), np.roll(vid[-1], -1), vid[-1]], -1)[:, [0, 2, 1]]]
    return verts, np.concatenate(faces)


def _rigid_part(name: str, verts_rest: np.ndarray, faces: np.ndarray, head_transform: np.ndarray,
                material: Material) -> MeshPart:
    v = verts_rest @ head_transform[:3, :3].T + head_transform[:3, 3]
    uv = np.zeros((len(faces), 3, 2), dtype=np.float32)
    uv[..., 0] = (v[faces][..., 0] - v[:, 0].min()) * 1.0
    uv[..., 1] = (v[faces][..., 2] - v[:, 2].min()) * 1.0
    return MeshPart(role="hair", vertices=v.astype(np.float32), faces=faces.astype(np.int32),
                    uv=uv, material=material, name=name)


def hair_parts(rng: np.random.Generator, style: str, group: str, vertices: np.ndarray,
               normals: np.ndarray, rest_vertices: np.ndarray, regions: BodyRegions,
               face_uv: np.ndarray, head_transform: np.ndarray) -> list[MeshPart]:
    """Hair meshes of ``style`` on a posed body; ``head_transform`` (4, 4) maps the person's
    rest pose to the posed head (Anny's skinning transform of its head bone)."""
    if style not in HAIR_STYLES:
        raise ValueError(f"unknown hair style {style!r} (have {', '.join(HAIR_STYLES)})")
    if style == "bald":
        return []
    mat = hair_material(rng, group)
    mask = scalp_mask(regions, hairline=float(rng.uniform(0.035, 0.055)))
    thick = float(rng.uniform(0.008, 0.016))
    parts = []
    if style == "long":
        parts.append(shell("hair_long", vertices, normals, regions, face_uv,
                           mask | nape_mask(regions, rng), thick + 0.008, mat))
    else:
        parts.append(shell("hair_" + style, vertices, normals, regions, face_uv, mask, thick, mat))
    parts[-1].role = "hair"
    scalp = rest_vertices[mask]
    back = scalp[np.argmax(scalp[:, 1])]
    crown = scalp[np.argmax(scalp[:, 2])]
    if style == "ponytail":
        anchor = back + np.array([0.0, 0.01, 0.02])
        v, f = _tube(anchor, np.array([0.0, 0.35, -1.0]), float(rng.uniform(0.14, 0.3)),
                     float(rng.uniform(0.025, 0.035)), 0.008)
        parts.append(_rigid_part("ponytail", v, f, head_transform, mat))
    elif style == "bun":
        centre = 0.5 * (back + crown) + np.array([0.0, 0.03, 0.02])
        v, f = _ellipsoid(centre, np.array([0.045, 0.04, 0.038]) * rng.uniform(0.85, 1.2))
        parts.append(_rigid_part("bun", v, f, head_transform, mat))
    return parts
