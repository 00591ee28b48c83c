"""Hair as meshes, in two steps like garments: :func:`sample_hair` draws a style's colour and cut
into :class:`HairParams`, :func:`build_hair` turns them and one posed body into meshes without
drawing anything.

A scalp shell (offset from the posed head like a garment) plus, by style (the catalogue,
:mod:`datagen.people.catalogue`), a shell over the nape and upper back (long), a tapered tube
(ponytail) or an ellipsoid (bun) that ride rigidly on Anny's posed head bone. ``bald`` has no
hair mesh.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.people.catalogue import HAIR_CATALOGUE, HAIR_STYLES, hair_style
from datagen.people.regions import BodyRegions, BodySurface
from datagen.people.shells import shell
from datagen.spec import Material, MeshPart

__all__ = ["HAIR_COLOURS", "HAIR_STYLES", "HairParams", "build_hair", "hair_material",
           "nape_mask", "sample_hair", "sample_style", "scalp_mask"]

# Linear-RGB hair colours: black, dark/medium brown, auburn, blonde, light blonde, grey, white.
HAIR_COLOURS = np.array([[0.01, 0.008, 0.006], [0.03, 0.017, 0.01], [0.08, 0.04, 0.02],
                         [0.18, 0.06, 0.02], [0.35, 0.24, 0.1], [0.55, 0.42, 0.22],
                         [0.35, 0.34, 0.33], [0.7, 0.7, 0.68]])
HAIRLINE = (0.035, 0.055)  # metres above the eyes where the scalp shell starts at the front
THICKNESS = (0.008, 0.016)  # metres, the scalp shell
NAPE_DROP = (0.05, 0.15)  # long hair: metres below the shoulder line it reaches down the back
NAPE_HALF_WIDTH = (0.09, 0.13)  # long hair: metres either side of the spine
PONYTAIL_LENGTH = (0.14, 0.3)  # metres
PONYTAIL_RADIUS = (0.025, 0.035)  # metres at the root, 8 mm at the tip
BUN_SCALE = (0.85, 1.2)  # times a 9 x 8 x 7.6 cm ellipsoid


@dataclasses.dataclass(frozen=True)
class HairParams:
    """Everything drawn about one person's hair; :func:`build_hair` makes its meshes."""

    style: str  # catalogue name
    material: Material | None = None  # None: bald
    hairline: float = 0.0  # metres above the eyes
    thickness: float = 0.0  # metres, the scalp (and nape) shell
    nape: tuple[float, float] | None = None  # long: (drop below the shoulders, half width) m
    ponytail: tuple[float, float] | None = None  # (length, root radius) m
    bun_scale: float | None = None


def sample_style(rng: np.random.Generator, gender: float, group: str,
                 weights: dict[str, float]) -> str:
    """``weights`` (recipe ``persons.hair``) scales each style's catalogue prior."""
    def prior(name: str) -> float:
        s = HAIR_CATALOGUE[name]
        return (s.prior + s.feminine * gender
                + (s.masculine + s.elder_masculine * (group == "elder")) * (1 - gender))

    w = np.array([prior(s) * weights.get(s, 1.0) for s in HAIR_STYLES])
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


def sample_hair(rng: np.random.Generator, style: str, group: str) -> HairParams:
    """Step one: colour (by age ``group``) and cut of one person's hair in ``style``."""
    kind = hair_style(style)
    if not kind.scalp:
        return HairParams(style)
    material = hair_material(rng, group)
    hairline = float(rng.uniform(*HAIRLINE))
    thickness = float(rng.uniform(*THICKNESS)) + kind.extra_thickness
    nape = ponytail = bun = None
    if kind.nape:
        nape = (float(rng.uniform(*NAPE_DROP)), float(rng.uniform(*NAPE_HALF_WIDTH)))
    if kind.attachment == "tube":
        ponytail = (float(rng.uniform(*PONYTAIL_LENGTH)), float(rng.uniform(*PONYTAIL_RADIUS)))
    elif kind.attachment == "ellipsoid":
        bun = float(rng.uniform(*BUN_SCALE))
    return HairParams(style, material, hairline, thickness, nape, ponytail, bun)


def scalp_mask(regions: BodyRegions, hairline: float) -> np.ndarray:
    r, lm = regions, regions.landmarks
    y, z = r.pos[:, 1], r.pos[:, 2]
    head = (r.segment == "head") & (r.head_weight > 0.5)
    # The ears stay out: their folds would poke through a shell, and most hair shows them.
    ears = np.minimum(*(np.linalg.norm(r.pos - [sx * lm["ear_x"], lm["ear_y"], lm["ear_z"]], axis=1)
                        for sx in (1.0, -1.0))) < 0.035
    return head & ~ears & ((z > lm["eye_z"] + hairline)
                           | ((y > lm["ear_y"] - 0.01) & (z > lm["ear_z"] - 0.05)))


def nape_mask(regions: BodyRegions, drop: float, half_width: float) -> np.ndarray:
    """The nape and upper back that long hair covers besides the scalp: down to ``drop`` m
    below the shoulder line, ``half_width`` m either side of the spine."""
    r, lm = regions, regions.landmarks
    return (r.pos[:, 1] > 0.0) & (r.pos[:, 2] > lm["shoulder_z"] - drop) \
        & (np.abs(r.pos[:, 0]) < half_width) & ~np.isin(r.segment, ["head"]) \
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


def build_hair(params: HairParams, surface: BodySurface) -> list[MeshPart]:
    """Step two: the hair meshes on one posed body (none when bald)."""
    kind = hair_style(params.style)
    if not kind.scalp:
        return []
    s, mat = surface, params.material
    mask = scalp_mask(s.regions, params.hairline)
    covered = mask if params.nape is None else mask | nape_mask(s.regions, *params.nape)
    scalp_shell = shell("hair_" + params.style, s.vertices, s.normals, s.regions, s.face_uv,
                        covered, params.thickness, mat)
    parts = [dataclasses.replace(scalp_shell, role="hair")]
    scalp = s.rest_vertices[mask]
    back = scalp[np.argmax(scalp[:, 1])]
    crown = scalp[np.argmax(scalp[:, 2])]
    if params.ponytail is not None:
        length, radius = params.ponytail
        anchor = back + np.array([0.0, 0.01, 0.02])
        v, f = _tube(anchor, np.array([0.0, 0.35, -1.0]), length, radius, 0.008)
        parts.append(_rigid_part("ponytail", v, f, s.head_transform, mat))
    if params.bun_scale is not None:
        centre = 0.5 * (back + crown) + np.array([0.0, 0.03, 0.02])
        v, f = _ellipsoid(centre, np.array([0.045, 0.04, 0.038]) * params.bun_scale)
        parts.append(_rigid_part("bun", v, f, s.head_transform, mat))
    return parts
