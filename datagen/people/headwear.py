"""Hats and glasses, in two steps like garments: :func:`sample_headwear` draws which (if any) and
their colours into :class:`HeadwearParams`, :func:`build_headwear` makes their meshes on one
posed body without drawing anything.

Both ride on the posed head (:func:`datagen.people.hair.head_frame`: the ellipsoid enclosing
the scalp). A hat's dome sits on that ellipsoid inflated by 8 mm, and presses the hair under
it: every hair point above the hat's rim is pulled inside, so hair never pokes through; its rim
is a tilted ring, lower at the back. Glasses are measured from the person's own face: lens centres
in front of the eyes clear of brows, cheeks and nose, temples clear of the head's sides back to
the ears. Every mesh has role ``accessory`` and is named after its accessory (``cap``,
``beanie``, ``sunhat``, ``glasses``/``sunglasses`` with ``<name>_lenses``): part of the
person's instance, not of the body.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.people.hair import HeadFrame, hair_cut, head_frame
from datagen.people.regions import BodySurface
from datagen.spec import Material, MeshPart

HATS = ("cap", "beanie", "sunhat")
GLASSES = ("glasses", "sunglasses")
HAT_SHARE = {"child": 0.12, "adult": 0.1, "elder": 0.15}  # of people whose hair takes a hat
HAT_WEIGHTS = (0.45, 0.35, 0.2)  # cap, beanie, sunhat
GLASSES_SHARE = {"child": 0.06, "adult": 0.22, "elder": 0.55}
SUNGLASSES_SHARE = 0.12  # of the glasses
HAT_COLOURS = np.array([[0.02, 0.02, 0.025], [0.05, 0.07, 0.15], [0.25, 0.03, 0.03],
                        [0.3, 0.25, 0.17], [0.5, 0.5, 0.48], [0.05, 0.15, 0.06],
                        [0.6, 0.45, 0.15]])
FRAME_COLOURS = np.array([[0.01, 0.01, 0.01], [0.08, 0.04, 0.02], [0.2, 0.1, 0.04],
                          [0.5, 0.45, 0.4]])
HAT_HAIR_ROOM = 0.005  # metres of hair under a hat, outside the scalp's ellipsoid
HAT_THICKNESS = 0.003  # metres between the pressed hair and the hat's surface
LENS_GAP = 0.006  # metres in front of the face (the brow ridge) the lenses keep
FRAME_RADIUS = 0.0016  # metres, the frame's rim tube


@dataclasses.dataclass(frozen=True)
class HeadwearParams:
    """Everything drawn about one person's headwear."""

    hat: str | None = None  # one of HATS
    hat_material: Material | None = None
    brim: float = 0.0  # metres: the cap's peak or the sunhat's brim
    glasses: str | None = None  # one of GLASSES
    frame_material: Material | None = None
    lens_material: Material | None = None
    lens_size: float = 1.0  # times 5.2 x 3.6 cm
    squareness: float = 0.5  # lens outline: 0 round (ellipse) .. 1 rounded rectangle

    def names(self) -> list[str]:
        return [n for n in (self.hat, self.glasses) if n is not None]


def sample_headwear(rng: np.random.Generator, group: str, hair_style: str) -> HeadwearParams:
    """A hat for some people (by age ``group``; never on styles whose catalogue record says no
    hat, e.g. an afro or a bun), glasses for more with age; then :func:`headwear_of`."""
    hat = glasses = None
    if hair_cut(hair_style).hat and rng.random() < HAT_SHARE.get(group, 0.1):
        hat = HATS[int(rng.choice(len(HATS), p=HAT_WEIGHTS))]
    if rng.random() < GLASSES_SHARE.get(group, 0.2):
        glasses = GLASSES[int(rng.random() < SUNGLASSES_SHARE)]
    return headwear_of(rng, group, hat, glasses)


def headwear_of(rng: np.random.Generator, group: str, hat: str | None,
                glasses: str | None) -> HeadwearParams:
    """This ``hat`` (one of HATS or None) and these ``glasses`` (one of GLASSES or None), their
    colours, brim and lens shape drawn from ``rng``."""
    if hat is not None and hat not in HATS or glasses is not None and glasses not in GLASSES:
        raise ValueError(f"unknown headwear {hat!r}/{glasses!r} (hats {', '.join(HATS)}; "
                         f"glasses {', '.join(GLASSES)})")
    hat_material = frame = lens = None
    brim, size, square = 0.0, 1.0, 0.5
    if hat is not None:
        colour = np.clip(HAT_COLOURS[rng.integers(len(HAT_COLOURS))] * rng.uniform(0.8, 1.2, 3),
                         0.005, 0.9)
        hat_material = Material(tuple(float(c) for c in colour),
                                tuple(float(c) for c in np.clip(colour * 1.3, 0.0, 0.95)),
                                float(rng.uniform(0.002, 0.005)), float(rng.uniform(0.6, 0.9)),
                                kind="fabric", pattern="plain" if hat != "beanie" else "noise")
        brim = float(rng.uniform(0.06, 0.08) if hat == "cap" else rng.uniform(0.05, 0.09))
    if glasses is not None:
        metal = rng.random() < 0.3
        colour = FRAME_COLOURS[3 if metal else rng.integers(3)] * rng.uniform(0.8, 1.2, 3)
        frame = Material(tuple(float(c) for c in colour), tuple(float(c) for c in colour), 0.01,
                         0.25 if metal else 0.35, kind="metal" if metal else "plastic",
                         metallic=1.0 if metal else 0.0)
        tint = (0.04, 0.035, 0.03) if glasses == "sunglasses" else (0.92, 0.95, 0.95)
        lens = Material(tint, tint, 1.0, 0.02, kind="glass", transmission=1.0)
        size = float(rng.uniform(0.85, 1.1) * (0.85 if group == "child" else 1.0))
        square = float(rng.uniform(0.0, 1.0))
    return HeadwearParams(hat, hat_material, brim, glasses, frame, lens, size, square)


def build_headwear(params: HeadwearParams, surface: BodySurface, hair: list[MeshPart]
                   ) -> tuple[list[MeshPart], list[MeshPart]]:
    """Step two: the ``hair`` parts as the hat presses them (unchanged without a hat) and the
    headwear's meshes, on one posed body."""
    if params.hat is None and params.glasses is None:
        return hair, []
    head = head_frame(surface)
    parts = []
    if params.hat is not None:
        inner = head.radii + HAT_HAIR_ROOM
        hair = [_pressed(m, head, params.hat, inner) for m in hair]
        parts.append(_hat(params, head, inner + HAT_THICKNESS))
    if params.glasses is not None:
        parts += _glasses(params, surface, head)
    return hair, parts


def _pressed(part: MeshPart, head: HeadFrame, kind: str, inner: np.ndarray) -> MeshPart:
    """``part`` with every point above the hat's rim pulled inside the ellipsoid of radii
    ``inner`` (3,): the hat presses the hair flat."""
    q = head.local(part.vertices.astype(float)) / inner
    r = np.linalg.norm(q, axis=1)
    u = q / np.maximum(r[:, None], 1e-9)
    rim = _rim_height(kind, u[:, 1] / np.maximum(np.linalg.norm(u[:, :2], axis=1), 1e-9))
    press = (u[:, 2] > rim - 0.05) & (r > 0.97)
    if not press.any():
        return part
    q[press] = u[press] * 0.97
    v = part.vertices.copy()
    v[press] = head.world(q[press] * inner)
    return dataclasses.replace(part, vertices=v.astype(np.float32))


def _rim_height(kind: str, qy: np.ndarray) -> np.ndarray:
    """The rim's height on the unit ellipsoid (local z) over its depth ``qy`` (-1 front, +1
    back): a beanie comes down to the brows and over the ears, a cap sits higher in front."""
    if kind == "cap":
        return 0.32 - 0.3 * qy
    if kind == "beanie":
        return 0.18 - 0.3 * qy
    return 0.22 - 0.2 * qy  # sunhat


def _hat(params: HeadwearParams, head: HeadFrame, radii: np.ndarray) -> MeshPart:
    """The hat's dome on the ellipsoid of ``radii`` (3,) from its tilted rim to the top, with a
    cap's peak or a sunhat's brim."""
    kind = params.hat
    az = np.arange(48) / 48 * 2 * np.pi
    rim_dir = np.stack([np.cos(az), np.sin(az)], axis=1)
    rim_z = np.clip(_rim_height(kind, rim_dir[:, 1]), -0.6, 0.8)
    rings = 12
    elev0 = np.arcsin(rim_z)
    t = np.linspace(0.0, 1.0, rings)[:, None]
    elev = elev0[None, :] + (np.pi / 2 - elev0[None, :]) * t  # (rings, 48)
    dirs = np.stack([np.cos(elev) * np.cos(az), np.cos(elev) * np.sin(az), np.sin(elev)], -1)
    bulge = np.ones_like(elev)
    if kind == "beanie":
        bulge = 1.0 + 0.03 * (t < 0.2)  # a folded cuff
    dome = head.world((dirs * bulge[..., None] * radii).reshape(-1, 3))
    verts, faces = _grid(dome.reshape(rings, 48, 3), closed=True)
    apex = head.world(np.array([[0.0, 0.0, radii[2]]]))
    top = np.arange(48) + (rings - 1) * 48
    cap_faces = np.stack([top, np.roll(top, -1), np.full(48, len(verts))], axis=1)
    verts = np.concatenate([verts, apex])
    faces = np.concatenate([faces, cap_faces])
    rim = dome.reshape(rings, 48, 3)[0]
    if kind == "cap":
        front = np.flatnonzero(rim_dir[:, 1] < -0.45)  # the peak spans the front
        front = front[np.argsort(np.mod(az[front] - np.pi / 2, 2 * np.pi))]
        verts, faces = _append_brim(verts, faces, rim[front], head, params.brim, 0.3, False,
                                    np.abs(rim_dir[front, 0]))
    elif kind == "sunhat":
        verts, faces = _append_brim(verts, faces, rim, head, params.brim, 0.35, True, None)
    return _part(kind, verts, faces, params.hat_material)


def _append_brim(verts: np.ndarray, faces: np.ndarray, rim: np.ndarray, head: HeadFrame,
                 width: float, droop: float, closed: bool, narrow: np.ndarray | None):
    """A brim of ``width`` m out from the rim points ``rim`` (K, 3), sloping down by ``droop``
    (metres per metre); ``narrow`` (K,) in [0, 1] shortens a cap's peak towards its sides."""
    out = rim - head.centre
    out -= np.einsum("ij,j->i", out, head.axes[:, 2])[:, None] * head.axes[:, 2]
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    reach = np.full(len(rim), width) if narrow is None else width * np.sqrt(
        np.clip(1.0 - narrow ** 2, 0.05, 1.0))
    steps = np.linspace(0.0, 1.0, 4)[:, None, None]
    ring = rim[None] + steps * reach[None, :, None] * out[None] \
        - steps * droop * width * head.axes[:, 2]
    v, f = _grid(ring, closed=closed)
    return np.concatenate([verts, v]), np.concatenate([faces, f + len(verts)])


def _grid(points: np.ndarray, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Quads (as two triangles each) between rows of ``points`` (R, C, 3), wrapping round the
    columns if ``closed``."""
    r, c = points.shape[:2]
    vid = np.arange(r * c).reshape(r, c)
    right = np.roll(vid, -1, axis=1) if closed else vid[:, 1:]
    left = vid if closed else vid[:, :-1]
    a, b, d, e = left[:-1], right[:-1], left[1:], right[1:]
    faces = np.concatenate([np.stack([a, b, e], -1).reshape(-1, 3),
                            np.stack([a, e, d], -1).reshape(-1, 3)])
    return points.reshape(-1, 3), faces


def _glasses(params: HeadwearParams, surface: BodySurface, head: HeadFrame) -> list[MeshPart]:
    """Two lenses in one plane in front of the eyes, rims, a bridge and two temples to the ears,
    measured on the posed face in the head's frame."""
    r, lm = surface.regions, surface.regions.landmarks
    headv = r.segment == "head"
    local = head.local(np.asarray(surface.vertices, float))
    eye_tpl = headv & (np.abs(r.pos[:, 2] - lm["eye_z"]) < 0.01) & (
        np.abs(np.abs(r.pos[:, 0]) - 0.45 * lm["ear_x"]) < 0.012) & (r.pos[:, 1] < lm["ear_y"] - 0.05)
    centres = []
    for sx in (1.0, -1.0):
        sel = eye_tpl & (np.sign(r.pos[:, 0]) == sx)
        centres.append(local[sel].mean(axis=0))
    centres = np.array(centres)
    half = np.array([0.026, 0.018]) * params.lens_size * (head.radii[0] / 0.085)
    p = 2.0 + 6.0 * params.squareness  # superellipse exponent
    # The lens plane: in front of everything of the face behind the lenses' outlines (brows,
    # eyes, cheeks, the nose's sides), not of the nose tip between and below them: the frame
    # rests on the nose's bridge, lenses a centimetre in front of the eyes.
    foot = np.zeros(len(local), bool)
    for c in centres:
        u = (local[:, 0] - c[0]) / (half[0] + FRAME_RADIUS)
        w = (local[:, 2] - c[2]) / (half[1] + FRAME_RADIUS)
        foot |= np.abs(u) ** p + np.abs(w) ** p < 1.0
    foot &= headv & (local[:, 1] < 0)
    plane_y = float(local[foot, 1].min()) - LENS_GAP
    n = 28
    th = np.arange(n) / n * 2 * np.pi
    cx, sx_ = np.cos(th), np.sin(th)
    outline = np.stack([np.sign(cx) * np.abs(cx) ** (2 / p) * half[0],
                        np.sign(sx_) * np.abs(sx_) ** (2 / p) * half[1]], axis=1)
    frame_v, frame_f, lens_v, lens_f = [], [], [], []
    rims = []
    for c in centres:
        rim = np.stack([c[0] + outline[:, 0], np.full(n, plane_y), c[2] + outline[:, 1]], axis=1)
        rims.append(rim)
        _add(frame_v, frame_f, *_tube(np.concatenate([rim, rim[:1]]), FRAME_RADIUS))
        lens = np.concatenate([[[c[0], plane_y, c[2]]], rim + [0.0, 0.0005, 0.0]])
        fan = np.stack([np.zeros(n, int), 1 + np.arange(n), 1 + np.roll(np.arange(n), -1)], 1)
        _add(lens_v, lens_f, lens, fan)
    # Bridge: between the lenses' inner top points, arched a little.
    inner = [rim[np.argmin(np.abs(rim[:, 0]) - 0.3 * rim[:, 2])] for rim in rims]
    mid = 0.5 * (inner[0] + inner[1]) + [0.0, 0.0, 0.004]
    # Over the nose's bridge, clear of it where it stands out past the lenses.
    bridge = headv & (np.abs(local[:, 0] - mid[0]) < 0.008) & (np.abs(local[:, 2] - mid[2]) < 0.006)
    if bridge.any():
        mid[1] = min(mid[1], float(local[bridge, 1].min()) - FRAME_RADIUS - 0.001)
    _add(frame_v, frame_f, *_tube(np.array([inner[0], mid, inner[1]]), FRAME_RADIUS))
    # Temples: from each lens's outer top corner straight back to above the ear, clear of the
    # head's side along the way.
    ear_tpl = np.array([lm["ear_x"], lm["ear_y"], lm["ear_z"]])
    for k, sx in enumerate((1.0, -1.0)):
        rim = rims[k]
        hinge = rim[np.argmax(sx * rim[:, 0] + 0.4 * rim[:, 2])]
        ear = local[np.argmin(np.linalg.norm(r.pos - ear_tpl * [sx, 1, 1], axis=1))]
        end = np.array([0.0, ear[1] + 0.01, hinge[2] - 0.005])
        path = np.linspace(hinge, end, 8)
        near = headv & (np.abs(local[:, 2] - hinge[2]) < 0.012) & (local[:, 1] > plane_y) & (
            local[:, 1] < end[1]) & (sx * local[:, 0] > 0)
        width = float(np.max(sx * local[near, 0])) if near.any() else abs(hinge[0])
        x = sx * max(abs(hinge[0]), width + 0.004)
        path[1:, 0] = x
        path[0, 0] = hinge[0]
        path = np.concatenate([[hinge], [[x, plane_y + 0.006, hinge[2]]], path[1:]])
        _add(frame_v, frame_f, *_tube(path, FRAME_RADIUS * 1.1))
    fv, ff = _merge(frame_v, frame_f)
    lv, lf = _merge(lens_v, lens_f)
    name = params.glasses
    return [_part(name, head.world(fv), ff, params.frame_material),
            _part(f"{name}_lenses", head.world(lv), lf, params.lens_material)]


def _add(vs: list, fs: list, v: np.ndarray, f: np.ndarray) -> None:
    fs.append(f + sum(len(x) for x in vs))
    vs.append(v)


def _merge(vs: list, fs: list) -> tuple[np.ndarray, np.ndarray]:
    return np.concatenate(vs), np.concatenate(fs)


def _tube(points: np.ndarray, radius: float, sides: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """A tube mesh of ``radius`` along the polyline ``points`` (K, 3), open at the ends."""
    t = np.gradient(points, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-12)
    ref = np.where(np.abs(t[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.cross(t, ref)
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(t, e1)
    a = np.arange(sides) / sides * 2 * np.pi
    ring = points[:, None] + radius * (np.cos(a)[None, :, None] * e1[:, None]
                                       + np.sin(a)[None, :, None] * e2[:, None])
    return _grid(ring, closed=True)


def _part(name: str, verts: np.ndarray, faces: np.ndarray, material: Material) -> MeshPart:
    uv = np.zeros((len(faces), 3, 2), dtype=np.float32)
    uv[..., 0] = verts[faces][..., 0] - verts[:, 0].min()
    uv[..., 1] = verts[faces][..., 2] - verts[:, 2].min()
    return MeshPart(role="accessory", vertices=verts.astype(np.float32),
                    faces=faces.astype(np.int32), uv=uv, material=material, name=name)
