"""Clothing as separate meshes grown from the posed body.

Tight garments (t-shirt, long sleeve, tank, jacket, trousers, shorts, shoes, the fitted variant of
skirts) are offset shells: the body faces of a region (:mod:`datagen.people.regions`) copied and
pushed out along the posed vertex normals by the garment's thickness, so they follow any pose
and carry Anny's UVs for their fabric pattern. Loose skirts and dress skirts on people who stand
are drapes: rings from the waist to the hem, each the outline of the hips/legs at that height
(angular max radius) plus thickness, flaring outward below the hips.

Layering: tops (6-8 mm) are thicker than bottoms (4-5 mm) where they overlap at the waist, the
jacket is 14-22 mm; shoes 8-14 mm.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.people.regions import BodyRegions
from datagen.spec import Material, MeshPart

TOPS = ("tshirt", "long_sleeve", "tank", "jacket")
BOTTOMS = ("trousers", "shorts", "skirt")
GARMENTS = TOPS + BOTTOMS + ("dress", "shoes")
# Patterns of the fabric shader (datagen/blender/materials.py) used for clothes.
FABRIC_PATTERNS = ("plain", "stripes", "checks", "noise", "waves")

# Linear-RGB clothing colours: neutrals, denim, muted and saturated hues.
PALETTE = np.array([
    [0.02, 0.02, 0.02], [0.8, 0.8, 0.78], [0.3, 0.3, 0.3], [0.1, 0.1, 0.12], [0.55, 0.45, 0.32],
    [0.03, 0.05, 0.15], [0.06, 0.12, 0.3], [0.12, 0.2, 0.06], [0.3, 0.03, 0.04], [0.6, 0.05, 0.04],
    [0.7, 0.45, 0.05], [0.05, 0.25, 0.2], [0.7, 0.3, 0.4], [0.25, 0.45, 0.7], [0.4, 0.1, 0.4],
    [0.15, 0.08, 0.04], [0.9, 0.6, 0.35],
])
DENIM = np.array([[0.04, 0.07, 0.16], [0.08, 0.13, 0.26], [0.15, 0.22, 0.35]])


@dataclasses.dataclass(frozen=True)
class Outfit:
    top: str | None  # one of TOPS; None with a dress
    bottom: str | None  # one of BOTTOMS; None with a dress
    dress: bool
    shoes: bool

    def names(self) -> list[str]:
        out = [n for n in (self.top, self.bottom) if n]
        return out + (["dress"] if self.dress else []) + (["shoes"] if self.shoes else [])


def sample_outfit(rng: np.random.Generator, gender: float, weights: dict[str, float],
                  ) -> Outfit:
    """``weights`` (recipe ``persons.garments``) scales how often each garment is chosen."""
    def pick(options: tuple[str, ...], bias: dict[str, float]) -> str:
        w = np.array([weights.get(o, 1.0) * bias.get(o, 1.0) for o in options], dtype=float)
        if w.sum() <= 0:
            w = np.ones(len(options))
        return options[int(rng.choice(len(options), p=w / w.sum()))]

    feminine = gender
    shoes = rng.random() < weights.get("shoes", 1.0) * 0.9
    if rng.random() < 0.25 * feminine * weights.get("dress", 1.0):
        return Outfit(top=None, bottom=None, dress=True, shoes=shoes)
    top = pick(TOPS, {"tshirt": 1.5, "long_sleeve": 1.2, "tank": 0.5, "jacket": 0.45})
    bottom = pick(BOTTOMS, {"trousers": 2.0, "shorts": 0.7, "skirt": 0.2 + 1.0 * feminine})
    return Outfit(top=top, bottom=bottom, dress=False, shoes=shoes)


def fabric(rng: np.random.Generator, denim: bool = False) -> Material:
    base = DENIM[rng.integers(len(DENIM))] if denim else PALETTE[rng.integers(len(PALETTE))]
    base = np.clip(base * rng.uniform(0.8, 1.2, 3), 0.005, 0.95)
    pattern = "plain" if denim else str(rng.choice(FABRIC_PATTERNS,
                                                    p=[0.5, 0.2, 0.14, 0.1, 0.06]))
    if pattern == "plain":
        second = np.clip(base * rng.uniform(0.7, 0.9), 0.003, 0.95)  # weave shading
    else:
        second = np.clip(PALETTE[rng.integers(len(PALETTE))] * rng.uniform(0.8, 1.2, 3), 0.005, 0.95)
    return Material(base_color=tuple(float(c) for c in base),
                    noise_color=tuple(float(c) for c in second),
                    noise_scale_m=float(rng.uniform(0.008, 0.05) if pattern != "plain"
                                        else rng.uniform(0.002, 0.006)),
                    roughness=float(rng.uniform(0.6, 0.95)), kind="fabric", pattern=pattern,
                    params={"angle_deg": float(rng.choice([0.0, 90.0, 45.0])),
                            "duty": float(rng.uniform(0.3, 0.6))})


def region_mask(regions: BodyRegions, garment: str, rng: np.random.Generator) -> np.ndarray:
    """(V,) bool: the body vertices a tight garment covers; cut positions vary with ``rng``."""
    r, lm = regions, regions.landmarks
    z = r.pos[:, 2]
    torso = r.segment == "torso"
    arm = ~np.isnan(r.arm_s)
    leg = ~np.isnan(r.leg_s) & ~r.is_("foot")
    hem_z = lm["hip_z"] - rng.uniform(0.0, 0.04)
    if garment in ("tshirt", "long_sleeve", "tank", "jacket", "dress_top"):
        neck = {"tank": 0.08, "jacket": 0.35}.get(garment, 0.18)
        body = torso & (r.head_weight < neck)
        if garment == "jacket":
            body &= z >= hem_z - rng.uniform(0.05, 0.1)
        elif garment != "dress_top":
            body &= z >= hem_z
        else:
            body &= z >= lm["waist_z"] - 0.03
        sleeve = {"tshirt": rng.uniform(0.15, 0.3), "long_sleeve": rng.uniform(0.88, 0.96),
                  "jacket": rng.uniform(0.92, 0.97), "tank": -1.0,
                  "dress_top": rng.choice([-1.0, rng.uniform(0.1, 0.25)])}[garment]
        if sleeve < 0:
            body &= r.upper_arm_weight < 0.2
            return body
        return body | (arm & (r.arm_s <= sleeve) & ~r.is_("hand"))
    if garment in ("trousers", "shorts", "skirt_fitted"):
        length = {"trousers": rng.uniform(0.9, 0.97), "shorts": rng.uniform(0.22, 0.42),
                  "skirt_fitted": rng.uniform(0.3, 0.42)}[garment]
        return (torso & (z <= lm["waist_z"])) | (leg & (r.leg_s <= length))
    if garment == "shoes":
        return r.is_("foot") | (leg & (r.leg_s >= rng.uniform(0.93, 0.96)))
    raise ValueError(f"no region for garment {garment!r}")


# Normal smoothing iterations: thick or creased garments fold without it.
SMOOTHING = {"jacket": 6, "shoes": 12}
THICKNESS = {"tshirt": (0.006, 0.008), "long_sleeve": (0.006, 0.008), "tank": (0.006, 0.007),
             "dress_top": (0.006, 0.008), "jacket": (0.014, 0.022), "trousers": (0.004, 0.005),
             "shorts": (0.004, 0.005), "skirt_fitted": (0.005, 0.006), "shoes": (0.008, 0.014)}


def smooth_normals(normals: np.ndarray, faces: np.ndarray, iterations: int) -> np.ndarray:
    """Average each vertex normal with its mesh neighbours ``iterations`` times: offsets along
    smoothed normals do not fold in creases (toe gaps, armpits) the way raw normals do."""
    from scipy.sparse import coo_matrix

    a, b = faces.ravel(), faces[:, [1, 2, 0]].ravel()  # every directed face edge
    n_vert = len(normals)
    rows = np.concatenate([a, b, np.arange(n_vert)])
    cols = np.concatenate([b, a, np.arange(n_vert)])
    adj = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_vert, n_vert)).tocsr()
    adj = adj.multiply(1.0 / np.asarray(adj.sum(axis=1))).tocsr()
    n = normals
    for _ in range(iterations):
        n = adj @ n
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return n


def shell(name: str, vertices: np.ndarray, normals: np.ndarray, regions: BodyRegions,
          face_uv: np.ndarray, mask: np.ndarray, thickness: float, material: Material,
          smoothing: int = 0) -> MeshPart:
    """The region's body faces, offset outward by ``thickness`` along the posed normals
    (smoothed ``smoothing`` times over the region)."""
    faces = regions.faces_within(mask)
    keep = np.zeros(len(vertices), dtype=bool)
    keep[regions.faces[faces].ravel()] = True
    used = np.flatnonzero(keep)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[used] = np.arange(len(used))
    local_faces = remap[regions.faces[faces]]
    offset = normals[used]
    if smoothing:
        offset = smooth_normals(offset, local_faces, smoothing)
    return MeshPart(role="garment", vertices=(vertices[used] + thickness * offset).astype(
                        np.float32),
                    faces=local_faces.astype(np.int32),
                    uv=face_uv[faces], material=material, name=name)


def drape(name: str, vertices: np.ndarray, regions: BodyRegions, hem_s: float, thickness: float,
          flare: float, material: Material, rings: int = 14, bins: int = 40) -> MeshPart:
    """A skirt hanging from the waist to the hem (fraction ``hem_s`` of the leg) around the
    posed hips and legs, ``flare`` metres wider at the hem than the body outline."""
    r, lm = regions, regions.landmarks
    torso_low = (r.segment == "torso") & (r.pos[:, 2] <= lm["waist_z"])
    legs = ~np.isnan(r.leg_s) & (r.leg_s <= hem_s + 0.12)
    region = vertices[torso_low | legs]
    waist_band = vertices[(r.segment == "torso") & (np.abs(r.pos[:, 2] - lm["waist_z"]) < 0.015)]
    top = float(waist_band[:, 2].mean())
    hem_band = vertices[~np.isnan(r.leg_s) & (np.abs(r.leg_s - hem_s) < 0.03)]
    bottom = float(hem_band[:, 2].mean())
    centre = waist_band[:, :2].mean(axis=0)
    zs = np.linspace(top, bottom, rings)
    dz = abs(top - bottom) / (rings - 1)
    ang = np.arctan2(region[:, 1] - centre[1], region[:, 0] - centre[0])
    rad = np.linalg.norm(region[:, :2] - centre, axis=1)
    bin_of = np.floor((ang + np.pi) / (2 * np.pi) * bins).astype(int) % bins
    radius = np.zeros((rings, bins))
    for k, zk in enumerate(zs):
        near = np.abs(region[:, 2] - zk) <= dz
        prof = np.zeros(bins)
        np.maximum.at(prof, bin_of[near], rad[near])
        if (prof > 0).any():  # fill empty bins from their neighbours, circularly
            good = np.flatnonzero(prof > 0)
            prof = np.interp(np.arange(bins), good, prof[good], period=bins)
        # Max over neighbouring bins: the polygon's chords stay outside the body.
        prof = np.maximum(prof, np.maximum(np.roll(prof, 1), np.roll(prof, -1)))
        radius[k] = prof
    widest = int(np.argmax(radius.mean(axis=1)))
    for k in range(widest + 1, rings):  # hangs: never narrower below the hips
        radius[k] = np.maximum(radius[k], radius[k - 1])
    depth = np.clip((np.arange(rings) - widest) / max(rings - 1 - widest, 1), 0.0, 1.0)
    radius += thickness + flare * depth[:, None] ** 1.5
    theta = (np.arange(bins) + 0.5) / bins * 2 * np.pi - np.pi
    verts = np.zeros((rings, bins, 3))
    verts[..., 0] = centre[0] + radius * np.cos(theta)
    verts[..., 1] = centre[1] + radius * np.sin(theta)
    verts[..., 2] = zs[:, None]
    vid = np.arange(rings * bins).reshape(rings, bins)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    # Outward winding: going round counter-clockwise seen from above, downwards.
    faces = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3),
                            np.stack([b, c, d], -1).reshape(-1, 3)])
    u = np.arange(bins + 1) / bins
    uv_grid = np.stack(np.meshgrid(u, np.linspace(0, 1, rings)), -1)  # (rings, bins+1, 2)
    ui, ki = np.meshgrid(np.arange(bins), np.arange(rings - 1))
    ca, cb, cc, cd = (uv_grid[ki, ui], uv_grid[ki, ui + 1], uv_grid[ki + 1, ui],
                      uv_grid[ki + 1, ui + 1])
    uv = np.concatenate([np.stack([ca, cc, cb], -2).reshape(-1, 3, 2),
                         np.stack([cb, cc, cd], -2).reshape(-1, 3, 2)])
    # Scale UVs to metres of circumference so the pattern period is physical.
    uv = uv * np.array([2 * np.pi * radius.mean(), abs(top - bottom)])
    return MeshPart(role="garment", vertices=verts.reshape(-1, 3).astype(np.float32),
                    faces=faces.astype(np.int32), uv=uv.astype(np.float32), material=material,
                    name=name)


def dress_person(rng: np.random.Generator, outfit: Outfit, vertices: np.ndarray,
                 normals: np.ndarray, regions: BodyRegions, face_uv: np.ndarray,
                 loose_ok: bool) -> list[MeshPart]:
    """The garment meshes of ``outfit`` on one posed body (V, 3) with normals (V, 3);
    ``loose_ok``: the pose lets a skirt hang (standing families), else skirts are fitted."""
    parts = []

    def tight(name: str, kind: str, material: Material) -> None:
        lo, hi = THICKNESS[kind]
        parts.append(shell(name, vertices, normals, regions, face_uv,
                           region_mask(regions, kind, rng), float(rng.uniform(lo, hi)), material,
                           SMOOTHING.get(kind, 2)))

    def skirt(name: str, material: Material) -> None:
        if loose_ok:
            parts.append(drape(name, vertices, regions, hem_s=float(rng.uniform(0.3, 0.7)),
                               thickness=float(rng.uniform(0.006, 0.01)),
                               flare=float(rng.uniform(0.02, 0.12)), material=material))
        else:
            tight(name, "skirt_fitted", material)

    if outfit.dress:
        mat = fabric(rng)
        tight("dress_top", "dress_top", mat)
        skirt("dress_skirt", mat)
    if outfit.top:
        tight(outfit.top, outfit.top, fabric(rng))
    if outfit.bottom == "skirt":
        skirt("skirt", fabric(rng))
    elif outfit.bottom:
        tight(outfit.bottom, outfit.bottom, fabric(rng, denim=outfit.bottom == "trousers"
                                                   and rng.random() < 0.5))
    if outfit.shoes:
        shoe = Material(base_color=tuple(float(c) for c in PALETTE[rng.integers(5)] * 0.6),
                        noise_color=(0.02, 0.02, 0.02), noise_scale_m=0.003,
                        roughness=float(rng.uniform(0.3, 0.7)), kind="fabric", pattern="plain")
        tight("shoes", "shoes", shoe)
    return parts
