"""Hair as strands, in two steps like garments: :func:`sample_hair` draws a style's colour and cut
into :class:`HairParams`, :func:`build_hair` turns them and one posed body into meshes and
strands without drawing anything (its own generator is seeded by ``HairParams.strand_seed``,
which the "hair" stream drew).

Every style but ``bald`` is a thin cap over the scalp (a shell like a garment's, in the hair
colour, its edge a centimetre behind the hairline so the strands hide it) plus strands: roots
sampled uniformly on the head's faces inside a smooth hairline (a level set of the template
position, so the hairline is a curve, not the mesh's staircase, feathered over a few mm), grown
step by step (comb direction, gravity, curl), each point kept the style's volume off the posed
body (along the nearest vertex's normal) and above the floor. Gathered styles run
their scalp strands to a tie point and add a tail (ponytail), a wound bun or braids as a part
of its own. :func:`build_brows` adds brows (role ``facial_hair``), for bald people too, and
:func:`build_lashes` eyelashes rooted on the lid margins (:func:`lid_margins`).

Shapes: a strand part's ``vertices`` are its cap's or core's (V, 3) followed by
(strand_count * curve_points, 3) strand points, see :class:`~datagen.spec.MeshPart`.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy.spatial import cKDTree

from datagen.people.catalogue import (
    HAIR_CATALOGUE,
    HAIR_STYLE_KINDS,
    HAIR_STYLES,
    HairCut,
    hair_cut,
)
from datagen.people.kernels import NearestGrid, frozen, push_off_nearest
from datagen.people.regions import BodyRegions, BodySurface
from datagen.people.shells import shell
from datagen.spec import Material, MeshPart

__all__ = ["HAIR_CATALOGUE", "HAIR_COLOURS", "HAIR_STYLES", "HAIR_STYLE_KINDS", "HairCut",
           "HairParams", "HeadFrame", "build_brows", "build_hair", "build_lashes",
           "build_shell_hair", "child_scale", "hair_cut", "hair_material", "head_frame",
           "lash_material", "lid_margins", "nape_mask", "sample_hair", "sample_style",
           "scalp_mask"]


# Linear-RGB hair colours: black, dark/medium brown, natural red (copper-brown: 0.18, 0.06,
# 0.02 read as saturated orange), blonde, light blonde, grey, white.
HAIR_COLOURS = np.array([[0.01, 0.008, 0.006], [0.03, 0.017, 0.01], [0.07, 0.038, 0.02],
                         [0.11, 0.048, 0.024], [0.3, 0.21, 0.11], [0.46, 0.37, 0.22],
                         [0.35, 0.34, 0.33], [0.7, 0.7, 0.68]])
# A drawn colour's brightness varies this much (one factor), its hue far less (red and blue
# against green): 15 % per channel turned blondes green or orange and browns red.
HAIR_BRIGHTNESS = (0.8, 1.2)
HAIR_HUE_JITTER = 0.04
THICKNESS = (0.008, 0.016)  # metres, a scalp shell as thick as a cut without strands
NAPE_DROP = (0.05, 0.15)  # metres below the shoulder line long hair reaches down the back
NAPE_HALF_WIDTH = (0.09, 0.13)  # metres either side of the spine
PONYTAIL_RADIUS = (0.012, 0.018)  # metres, the tie
BUN_RADIUS = 0.035  # metres, times the style's ``length`` draw
CAP_INSET = 0.012  # metres the cap's edge stays behind the strands' hairline
FEATHER = 0.006  # metres over which root density fades out at the hairline
# An afro's hairline comes this far down (metres) at the temples, beside the brows' outer ends
# (framing the face, no bare temples).
AFRO_TEMPLE_DROP = 0.03
# How far below the head's centre (in head heights) the point an afro's strands leave is: its
# front rises off the forehead instead of lying flat on the face zone's top edge.
AFRO_RISE = 0.7
STRAND_CLEARANCE = 0.003  # metres strand points keep off the body's surface
SHORT_LENGTH = 0.1  # metres: hair up to this long leaves the scalp lying nearly flat
TAPER = 0.4  # tip radius / root radius
LOCK_RADIUS = 0.003  # metres, a lock's strands round its guide (styles with ``clump``)
FACE_POWER = 6  # the face's clearance zone: a superellipse this flat-sided (a rounded box)
FACE_MARGIN = 1.08  # the zone's size over the face's (brow to chin, cheekbone to cheekbone)
FACE_DEPTH = 0.12  # metres in front of the nose tip the zone reaches
SWERVE_HEIGHT = 0.03  # metres above the zone over which falling strands turn aside
BODY_SEARCH = 0.06  # metres: body vertices further from a strand point do not push it
# A parting runs back to this far behind the head's centre (over its y radius); hair behind
# it falls straight down.
PARTING_END = 0.35
# Short hair's crown whorl in head coordinates (x left, y back, z up, over the head's radii):
# behind and above the centre, a little off the midline, where real hair turns round a point.
WHORL = np.array([0.08, 0.55, 0.82])
WHORL_SWIRL_M = 0.03  # metres round the whorl over which strands turn round it, not away
# A short cut's length over its drawn length at a root's height z over the head's z radius:
# clip((z + a) / b, c, 1) (a nape tapered to a third, not a fringe down the neck).
NAPE_TAPER = (0.6, 0.8, 0.35)


@dataclasses.dataclass(frozen=True)
class HairParams:
    """Everything drawn about one person's hair; :func:`build_hair` makes its meshes. Plain
    numbers only, so two draws compare with ``==``."""

    style: str  # catalogue name
    material: Material | None = None  # None: bald (brows get a default brown)
    hairline: float = 0.0  # metres above the eyes
    length: float = 0.0  # metres (bun: scale of the bun)
    volume: float = 0.0  # metres
    curl: tuple[float, float] | None = None  # (radius, period) metres
    parting: float = 0.0  # metres left (+) or right (-) of the midline
    tie: tuple[float, float] = (0.0, 0.0)  # gathered styles: (tie radius m, height -1..1)
    strand_seed: int = 0  # seeds build_hair's own generator (roots, jitter)

    def to_json(self) -> dict:
        """The scene JSON's record besides the style: colour (linear RGB), length_m, volume_m,
        curl_radius_m (0 straight)."""
        if self.material is None:
            return {}
        return {"colour": [round(c, 4) for c in self.material.base_color],
                "length_m": round(self.length, 3), "volume_m": round(self.volume, 3),
                "curl_radius_m": round(self.curl[0], 4) if self.curl else 0.0}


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


def hair_material(rng: np.random.Generator, group: str, dark: bool = False) -> Material:
    """Colour by age ``group`` (greys for most elders); ``dark``: black to auburn only."""
    if group == "elder" and rng.random() < 0.7:
        base = HAIR_COLOURS[6 + rng.integers(2)]
    elif dark:
        base = HAIR_COLOURS[rng.choice(4, p=[0.6, 0.25, 0.1, 0.05])]
    elif group == "child":
        base = HAIR_COLOURS[rng.integers(6)]
    else:
        base = HAIR_COLOURS[rng.choice(6, p=[0.3, 0.25, 0.2, 0.07, 0.1, 0.08])]
    # Three draws, as many as the old per-channel jitter took: the streams after it stay put.
    u = rng.random(3)
    lo, hi = HAIR_BRIGHTNESS
    hue = 1.0 + HAIR_HUE_JITTER * (2.0 * np.array([u[1], 0.5, u[2]]) - 1.0)
    base = np.clip(base * (lo + (hi - lo) * u[0]) * hue, 0.004, 0.9)
    return Material(base_color=tuple(float(c) for c in base),
                    noise_color=tuple(float(c) for c in np.clip(base * 1.6, 0.005, 0.95)),
                    noise_scale_m=float(rng.uniform(0.002, 0.006)),
                    roughness=float(rng.uniform(0.3, 0.5)), kind="fabric", pattern="hair")


def child_scale(group: str, years: float | None = None) -> float:
    """What a child's hair length and volume are of an adult's: 0.55 at 3 years to 1 at 15
    (a small head under adult volume is all hair); 1 for adults and elders. ``years`` None:
    a 10-year-old's."""
    if group != "child":
        return 1.0
    return float(np.clip(0.55 + 0.45 * ((10.0 if years is None else years) - 3.0) / 12.0,
                         0.55, 1.0))


def sample_hair(rng: np.random.Generator, style: str, group: str,
                years: float | None = None) -> HairParams:
    """Step one: colour (by age ``group``) and cut of one person's hair in ``style``; a child's
    length and volume scaled by :func:`child_scale` of ``years``."""
    kind = hair_cut(style)
    scale = child_scale(group, years)
    material = hair_material(rng, group, dark=style == "afro")
    strand_seed = int(rng.integers(2**31))
    if not kind.strands:
        return HairParams(style, material, strand_seed=strand_seed)
    curl = None
    if kind.curl is not None:
        curl = (float(rng.uniform(*kind.curl)), float(rng.uniform(*kind.curl_period)))
    parting = float(rng.choice([0.0, 0.025, -0.025]) + rng.normal(0.0, 0.005))
    tie = (float(rng.uniform(*PONYTAIL_RADIUS)), float(rng.uniform(-0.4, 0.6)))
    return HairParams(style, material, float(rng.uniform(*kind.hairline)),
                      scale * float(rng.uniform(*kind.length)),
                      scale * float(rng.uniform(*kind.volume)), curl, parting, tie, strand_seed)


def scalp_mask(regions: BodyRegions, hairline: float, temple_drop: float = 0.0) -> np.ndarray:
    """(V,) bool: the head vertices of the scalp, ``hairline`` m above the eyes at the front
    (``temple_drop``: see :func:`_scalp_margin`)."""
    return _scalp_margin(regions.pos, regions.landmarks, hairline, temple_drop) > 0.0


def _scalp_margin(pos: np.ndarray, lm: dict[str, float], hairline: float,
                  temple_drop: float = 0.0) -> np.ndarray:
    """(N,) signed distance-like margin (metres, > 0 inside) of template points ``pos`` (N, 3)
    from the scalp's edge: above the hairline (rising 1.5 cm towards the temples, then coming
    ``temple_drop`` m down beside the brows' outer ends) or behind the ears down to the nape,
    never on the ears or inside the mouth. Continuous in the position, so its zero level is a
    smooth hairline wherever the roots are sampled."""
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    front = z - (lm["eye_z"] + hairline + 0.015 * np.minimum((x / 0.05) ** 2, 1.5)
                 - temple_drop * np.clip((np.abs(x) - 0.055) / 0.012, 0.0, 1.0))
    # Behind the ears, out at the sides or well back: the mouth's inside is at this depth too.
    outer = np.maximum(np.abs(x) - 0.045, y - (lm["ear_y"] + 0.03))
    back = np.minimum(np.minimum(y - (lm["ear_y"] - 0.01), z - (lm["ear_z"] - 0.05)), outer)
    # The ears stay out: their folds would poke through a cap, and most hair shows them.
    ears = np.minimum(*(_norm(pos - [sx * lm["ear_x"], lm["ear_y"], lm["ear_z"]])
                        for sx in (1.0, -1.0))) - 0.035
    return np.minimum(np.maximum(front, back), ears)


def nape_mask(regions: BodyRegions, drop: float, half_width: float) -> np.ndarray:
    """The nape and upper back that a long-hair shell covers besides the scalp: down to ``drop``
    m below the shoulder line, ``half_width`` m either side of the spine."""
    r, lm = regions, regions.landmarks
    return (r.pos[:, 1] > 0.0) & (r.pos[:, 2] > lm["shoulder_z"] - drop) \
        & (np.abs(r.pos[:, 0]) < half_width) & ~np.isin(r.segment, ["head"]) \
        & np.isnan(r.arm_s)


@dataclasses.dataclass(frozen=True)
class HeadFrame:
    """The posed head as the strands see it: an ellipsoid enclosing the scalp (centre (3,),
    axes (3, 3) world columns x left, y back, z up, radii (3,)), the body's points and normals
    (V, 3), the floor height, and the face that hair keeps clear of (:meth:`clear_of_face`).
    The nearest-vertex grid :meth:`nearest` searches is built on its first call (headwear never
    needs it)."""

    centre: np.ndarray
    axes: np.ndarray
    radii: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    floor: float
    face: np.ndarray  # (5,) head coordinates: cheekbone half width, chin z, brow top z, ear y,
    # nose tip y

    def local(self, p: np.ndarray) -> np.ndarray:
        return (p - self.centre) @ self.axes

    def world(self, q: np.ndarray) -> np.ndarray:
        return q @ self.axes.T + self.centre

    @functools.cached_property
    def _grid(self) -> NearestGrid:
        """The nearest-vertex grid of the whole body (:attr:`points`)."""
        return NearestGrid(self.points, per_cell=1.0)

    def nearest(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The body vertex nearest each point of ``p`` (N, 3) within :data:`BODY_SEARCH`:
        distances (N,) (inf beyond) and vertex indices (N,) (``len(points)`` beyond). The grid
        searches only the cells within reach of each point, so one over the whole body is as
        quick as one over the head's surroundings."""
        return self._grid.query(p, distance_upper_bound=BODY_SEARCH)

    def off_body(self, p: np.ndarray, clearance: np.ndarray | float = STRAND_CLEARANCE,
                 snap: bool = False) -> np.ndarray:
        """``p`` (N, 3) pushed out along the nearest body vertex's normal to ``clearance`` (N, 1)
        or scalar metres where it is closer or inside (``snap``: moved onto that offset surface
        either way); and above the floor."""
        _, idx = self.nearest(p)
        want = np.broadcast_to(np.asarray(clearance, float).reshape(-1), (len(p),))
        return push_off_nearest(frozen(p), frozen(idx, np.int64), frozen(want),
                                frozen(self.points), frozen(self.normals), bool(snap),
                                float(self.floor + STRAND_CLEARANCE))

    def clear_of_face(self, p: np.ndarray) -> np.ndarray:
        """``p`` (N, 3) moved out of the face's clearance zone, so hair frames the face and never
        lies on it: in head coordinates the points between the ears and :data:`FACE_DEPTH` in
        front of the nose (hair hanging further out, from a bowed head, hangs) whose (x, z) is in
        a rounded box (a superellipse of power :data:`FACE_POWER`) over the face, from just
        above the brows to below the chin and out to the cheekbones (:attr:`face`, inflated by
        :data:`FACE_MARGIN`), pushed radially in (x, z) from the box's centre onto its edge: a
        fringe ends above the brows, side hair passes beside the cheekbones."""
        q = self.local(p)
        half_w, low, high, ear_y, nose_y = self.face
        mid, half_h = 0.5 * (low + high), 0.5 * (high - low) * FACE_MARGIN
        u = q[:, 0] / (half_w * FACE_MARGIN)
        v = (q[:, 2] - mid) / half_h
        level = u ** FACE_POWER + v ** FACE_POWER
        inside = (q[:, 1] < ear_y) & (q[:, 1] > nose_y - FACE_DEPTH) & (level < 1.0)
        if not inside.any():
            return p
        scale = np.maximum(level[inside], 1e-12) ** (-1.0 / FACE_POWER)
        q[inside, 0] *= scale
        q[inside, 2] = mid + (q[inside, 2] - mid) * scale
        p = p.copy()
        p[inside] = self.world(q[inside])
        return p


    def swerve(self, p: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Unit directions ``d`` (N, 3) of strands at ``p`` (N, 3) turned sideways (away from the
        midline) over the last :data:`SWERVE_HEIGHT` above the face's clearance zone, so hair
        falling towards the brows is combed aside before it reaches them instead of running
        along the zone's top."""
        q = self.local(p)
        half_w, low, high, ear_y, nose_y = self.face
        top = 0.5 * (low + high) + 0.5 * (high - low) * FACE_MARGIN
        near = np.clip(1.0 - (q[:, 2] - top) / SWERVE_HEIGHT, 0.0, 1.0) * (q[:, 2] > top - 0.01) \
            * (np.abs(q[:, 0]) < half_w * FACE_MARGIN) * (q[:, 1] < ear_y) \
            * (q[:, 1] > nose_y - FACE_DEPTH)
        if not near.any():
            return d
        side = np.where(q[:, 0] >= 0.0, 1.0, -1.0)
        return _unit(d + (2.0 * near * side)[:, None] * self.axes[:, 0])


def _face_box(regions: BodyRegions, rest: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """The face in the rest head's coordinates about ``centre`` (3,) (posed head coordinates,
    the head moving rigidly): (cheekbone half width, chin height, brow top height, ear depth,
    nose tip depth), each measured on this person's rest vertices ``rest`` (V, 3) picked by template position,
    so a child's face gets a child's box."""
    pos, lm = regions.pos, regions.landmarks
    eye_x = 0.45 * lm["ear_x"]
    head = regions.segment == "head"
    front = head & (pos[:, 1] < lm["ear_y"] - 0.06)
    cheek = front & (np.abs(pos[:, 2] - lm["eye_z"]) < 0.01)
    chin = front & (np.abs(pos[:, 0]) < 0.015) & (pos[:, 2] < lm["eye_z"] - 0.05)
    brow = front & (np.abs(pos[:, 0]) < 1.65 * eye_x) & (np.abs(pos[:, 0]) > 0.3 * eye_x) & (
        np.abs(pos[:, 2] - lm["eye_z"] - 0.021) < 0.006)
    ear = head & (_norm(pos - [lm["ear_x"], lm["ear_y"], lm["ear_z"]]) < 0.02)
    q = rest - centre
    return np.array([np.abs(q[cheek, 0]).max(), q[chin, 2].min(), q[brow, 2].max(),
                     q[ear, 1].mean(), q[front, 1].min()])


def head_frame(surface: BodySurface) -> HeadFrame:
    """The posed head as hair and headwear are built round it (see :class:`HeadFrame`)."""
    r, lm = surface.regions, surface.regions.landmarks
    rest = surface.rest_vertices
    skull = (r.segment == "head") & (r.pos[:, 2] > lm["ear_z"] - 0.03) & (
        _scalp_margin(r.pos, lm, 0.0) > -0.03)
    pts = rest[skull]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] + 0.3 * (hi[2] - lo[2])])
    radii = np.array([(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, 0.7 * (hi[2] - lo[2])])
    radii *= _norm((pts - centre) / radii).max()  # enclose every scalp vertex
    h = surface.head_transform
    axes = h[:3, :3] / np.linalg.norm(h[:3, :3], axis=0)
    verts = np.asarray(surface.vertices, float)
    return HeadFrame(h[:3, :3] @ centre + h[:3, 3], axes, radii + 0.002, verts,
                     np.asarray(surface.normals, float), float(verts[:, 2].min()),
                     _face_box(r, rest, centre))


def _sample_on_faces(rng: np.random.Generator, surface: BodySurface, faces: np.ndarray,
                     count: int, keep=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` points uniform by area on ``faces`` (F, 3) of the posed body: posed positions,
    posed unit normals and template positions, each (count, 3). ``keep``: a function of the
    template positions (count, 3) returning the indices (K,) of the samples wanted; then only
    those are interpolated on the posed body, each (K, 3) (the draws are the same either way)."""
    tri = surface.vertices[faces].astype(float)
    area = _norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    pick = rng.choice(len(faces), size=count, p=area / area.sum())
    a, b = rng.random((2, count))
    flip = a + b > 1.0
    a[flip], b[flip] = 1.0 - a[flip], 1.0 - b[flip]
    w = np.stack([1.0 - a - b, a, b], axis=1)[:, :, None]
    f = faces[pick]
    tpl = (surface.regions.pos[f] * w).sum(axis=1)
    if keep is not None:
        # Most samples fall outside a hairline or brow: interpolate the posed body at the rest.
        kept = keep(tpl)
        f, w, tpl = f[kept], w[kept], tpl[kept]
    pos = (surface.vertices[f] * w).sum(axis=1)
    nrm = (surface.normals[f] * w).sum(axis=1)
    nrm /= _norm(nrm)[:, None]
    return pos, nrm, tpl


def _head_faces(regions: BodyRegions) -> np.ndarray:
    head = (regions.segment == "head") & (regions.head_weight > 0.5)
    return regions.faces[regions.faces_within(head)]


def _roots(rng: np.random.Generator, surface: BodySurface, hairline: float,
           count: int, temple_drop: float = 0.0
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``count`` strand roots inside the feathered hairline: posed positions, normals and
    template positions (count, 3)."""
    def inside(tpl: np.ndarray) -> np.ndarray:
        margin = _scalp_margin(tpl, surface.regions.landmarks, hairline, temple_drop)
        return np.flatnonzero(margin > FEATHER * (rng.random(len(margin)) - 0.25))[:count]

    return _sample_on_faces(rng, surface, _head_faces(surface.regions), 4 * count, inside)


def _tangent(d: np.ndarray, n: np.ndarray) -> np.ndarray:
    t = d - np.einsum("ij,ij->i", d, n)[:, None] * n
    return t / np.maximum(_norm(t)[:, None], 1e-9)


def _norm(v: np.ndarray) -> np.ndarray:
    """(...,) lengths of vectors ``v`` (..., 3): ``np.linalg.norm(v, axis=-1)`` bit for bit (the
    squares summed in the same order) at half its cost, which hair pays thousands of times."""
    v = np.asarray(v)
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.sqrt(x * x + y * y + z * z)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(_norm(v)[..., None], 1e-12)


def _grow(head: HeadFrame, roots: np.ndarray, start: np.ndarray, length: np.ndarray, points: int,
          gravity: float, volume: float, lift: float = 0.4, hug: bool = False) -> np.ndarray:
    """Strands (N, points, 3) from ``roots`` (N, 3), first heading along ``start`` (N, 3) unit,
    ``length`` (N,) metres: each step bends towards -Z by ``gravity`` per metre, keeps clear
    of the face (:meth:`HeadFrame.clear_of_face`) and ``volume`` m off the body (reached over
    the first 3 cm of strand) and above the floor; ``hug``: exactly that far off (a short cut
    following the scalp's curve; a straight strand leaving it along a tangent stood off the
    crown like a bristle)."""
    n = len(roots)
    out = np.empty((n, points, 3))
    out[:, 0] = roots
    step = (length / (points - 1))[:, None]
    d = _unit(start + lift * _unit(roots - head.centre))
    down = np.array([0.0, 0.0, -1.0])
    for k in range(1, points):
        s = step * k
        d = head.swerve(out[:, k - 1], _unit(d + gravity * step * down))
        p = head.clear_of_face(out[:, k - 1] + step * d)
        p = head.off_body(p, np.maximum(STRAND_CLEARANCE, volume * np.minimum(1.0, s / 0.03)),
                          snap=hug)
        d = _unit(p - out[:, k - 1])
        out[:, k] = p
    return out


def _frames(strands: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit normals (N, P, 3) per point, parallel-transported along each strand."""
    t = np.gradient(strands, axis=1)
    t = _unit(t)
    ref = np.where(np.abs(t[:, :1, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    e1 = np.empty_like(strands)
    e1[:, 0] = _unit(np.cross(t[:, 0], ref[:, 0]))
    for k in range(1, strands.shape[1]):
        prev = e1[:, k - 1]
        e1[:, k] = _unit(prev - np.einsum("ij,ij->i", prev, t[:, k])[:, None] * t[:, k])
    return e1, np.cross(t, e1)


def _curl(rng: np.random.Generator, strands: np.ndarray, radius: float, period: float
          ) -> np.ndarray:
    """Strands wound round their centreline: ``radius`` m (from nothing over the first 2 cm),
    a turn every ``period`` m of strand, random phase and handedness per strand."""
    e1, e2 = _frames(strands)
    seg = _norm(np.diff(strands, axis=1))
    s = np.concatenate([np.zeros((len(strands), 1)), np.cumsum(seg, axis=1)], axis=1)
    hand = rng.choice([-1.0, 1.0], size=(len(strands), 1))
    theta = hand * 2 * np.pi * s / (period * rng.uniform(0.85, 1.15, (len(strands), 1))) \
        + rng.uniform(0, 2 * np.pi, (len(strands), 1))
    r = radius * rng.uniform(0.7, 1.2, (len(strands), 1)) * np.minimum(1.0, s / 0.02)
    return strands + r[..., None] * (np.cos(theta)[..., None] * e1 + np.sin(theta)[..., None] * e2)


def _wander(rng: np.random.Generator, strands: np.ndarray, amount: float) -> np.ndarray:
    """Strands (N, P, 3) bent smoothly off their path: a random offset at three points along
    each, ``amount`` m per metre of strand there, interpolated between (locks that kink and
    lean on each other instead of standing straight out)."""
    n, p = strands.shape[:2]
    seg = _norm(np.diff(strands, axis=1))
    s = np.concatenate([np.zeros((n, 1)), np.cumsum(seg, axis=1)], axis=1)
    knots = np.concatenate([np.zeros((n, 1, 3)), rng.normal(0.0, 1.0, (n, 3, 3))], axis=1)
    at = np.linspace(0.0, 3.0, p)
    lo = np.minimum(at.astype(int), 2)
    frac = (at - lo)[None, :, None]
    smooth = knots[:, lo] * (1.0 - frac) + knots[:, lo + 1] * frac
    return strands + smooth * (amount * s)[..., None]


def _frizz(rng: np.random.Generator, strands: np.ndarray, amount: float) -> np.ndarray:
    seg = _norm(np.diff(strands, axis=1))
    s = np.concatenate([np.zeros((len(strands), 1)), np.cumsum(seg, axis=1)], axis=1)
    return strands + rng.normal(0.0, 1.0, strands.shape) * (amount * s)[..., None] * 0.3


def _radius(root: float, points: int) -> np.ndarray:
    return (root * (1.0 - (1.0 - TAPER) * np.linspace(0.0, 1.0, points) ** 2)).astype(np.float32)


def _with_strands(part: MeshPart, strands: np.ndarray, radius: float) -> MeshPart:
    n, p = strands.shape[:2]
    return dataclasses.replace(
        part, role="hair", vertices=np.concatenate([part.vertices, strands.reshape(-1, 3)]).astype(
            np.float32), strand_count=n, curve_points=p, curve_radius=_radius(radius, p))


def _torus(centre: np.ndarray, axis: np.ndarray, major: float, minor: float,
           rings: int = 16, sides: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """A torus mesh (V, 3), (F, 3) round ``axis`` (the hair tie)."""
    axis = _unit(axis)
    e1 = _unit(np.cross(axis, [0.0, 0.0, 1.0] if abs(axis[2]) < 0.9 else [1.0, 0.0, 0.0]))
    e2 = np.cross(axis, e1)
    u = np.arange(rings) / rings * 2 * np.pi
    v = np.arange(sides) / sides * 2 * np.pi
    ring = np.cos(u)[:, None] * e1 + np.sin(u)[:, None] * e2  # (R, 3)
    verts = (centre + (major + minor * np.cos(v))[None, :, None] * ring[:, None, :]
             + minor * np.sin(v)[None, :, None] * axis)
    vid = np.arange(rings * sides).reshape(rings, sides)
    a, b = vid, np.roll(vid, -1, axis=0)
    c, d = np.roll(vid, -1, axis=1), np.roll(np.roll(vid, -1, axis=0), -1, axis=1)
    faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                            np.stack([a, d, c], -1).reshape(-1, 3)])
    return verts.reshape(-1, 3), faces


def _ellipsoid(centre: np.ndarray, radii: np.ndarray, axes: np.ndarray, n: int = 10
               ) -> tuple[np.ndarray, np.ndarray]:
    phi = np.linspace(0, np.pi, n)[1:-1]
    theta = np.arange(2 * n) / (2 * n) * 2 * np.pi
    ring = np.stack([np.sin(phi)[:, None] * np.cos(theta), np.sin(phi)[:, None] * np.sin(theta),
                     np.cos(phi)[:, None] * np.ones_like(theta)], -1).reshape(-1, 3)
    unit = np.concatenate([[[0, 0, 1.0]], ring, [[0, 0, -1.0]]])
    verts = (unit * radii) @ axes.T + centre
    m = 2 * n
    vid = 1 + np.arange(len(phi) * m).reshape(len(phi), m)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    faces = [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3),
             np.stack([np.zeros(m, int), vid[0], np.roll(vid[0], -1)], -1)[:, [0, 2, 1]],
             np.stack([np.full(m, len(verts) - 1), np.roll(vid[-1], -1), vid[-1]], -1)[:, [0, 2, 1]]]
    return verts, np.concatenate(faces)


def _mesh(name: str, verts: np.ndarray, faces: np.ndarray, material: Material) -> MeshPart:
    uv = np.zeros((len(faces), 3, 2), dtype=np.float32)
    uv[..., 0] = verts[faces][..., 0] - verts[:, 0].min()
    uv[..., 1] = verts[faces][..., 2] - verts[:, 2].min()
    return MeshPart(role="hair", vertices=verts.astype(np.float32), faces=faces.astype(np.int32),
                    uv=uv, material=material, name=name)


def _to_tie(head: HeadFrame, roots: np.ndarray, ties: np.ndarray, points: int,
            volume: float) -> np.ndarray:
    """Scalp strands combed tight from ``roots`` (N, 3) to their tie points ``ties`` (N, 3):
    great-circle paths on the head's ellipsoid inflated by ``volume``."""
    q0 = _unit(head.local(roots) / head.radii)
    q1 = _unit(head.local(ties) / head.radii)
    cos = np.clip(np.einsum("ij,ij->i", q0, q1), -0.999, 0.999)
    omega = np.arccos(cos)[:, None]
    t = np.linspace(0.0, 1.0, points)[None, :, None]
    q = (np.sin((1 - t) * omega[:, None]) * q0[:, None] + np.sin(t * omega[:, None]) * q1[:, None]
         ) / np.sin(omega[:, None])
    on_shell = head.world(_unit(q) * (head.radii + volume))
    # The roots stay put: only the points past them are snapped and kept off the body.
    past = (len(roots), points - 1, 3)
    snapped = head.off_body(on_shell[:, 1:].reshape(-1, 3), volume, snap=True).reshape(past)
    w = np.clip((t[:, 1:] - 0.7) / 0.3, 0.0, 1.0).reshape(1, -1, 1)
    out = np.empty_like(on_shell)
    # Near a tie low behind the ear the ellipsoid passes inside the neck or, with the head
    # turned, a shoulder: the strands stay outside.
    out[:, 1:] = head.off_body(((1 - w) * snapped + w * on_shell[:, 1:]).reshape(-1, 3)
                               ).reshape(past)
    out[:, 0] = roots
    return out


def _tie_point(head: HeadFrame, direction: np.ndarray) -> np.ndarray:
    return head.world(_unit(direction) * head.radii)


def build_hair(params: HairParams, surface: BodySurface, simple: bool = False
               ) -> list[MeshPart]:
    """Step two: the hair on one posed body (none when bald): the cap with its scalp strands,
    then the gathered style's tail, bun or braids. ``simple`` (recipe ``persons.simple_look``,
    the cost baseline): :func:`build_shell_hair` instead."""
    kind = hair_cut(params.style)
    if not kind.strands:
        return []
    if simple:
        return build_shell_hair(params, surface)
    rng = np.random.default_rng(params.strand_seed)
    s, mat = surface, params.material
    head = head_frame(s)
    drop = AFRO_TEMPLE_DROP if kind.flow == "radial" else 0.0
    # Short hair swept aside and gathered styles cover the hairline's first centimetre only
    # thinly: their cap comes closer.
    close = kind.gather is not None or kind.flow == "whorl"
    cap_mask = scalp_mask(s.regions, params.hairline + (0.5 if close else 1.0) * CAP_INSET, drop)
    cap = shell("hair_" + params.style, s.vertices, s.normals, s.regions, s.face_uv, cap_mask,
                kind.cap, mat)
    roots, normals, tpl = _roots(rng, s, params.hairline, kind.strands, drop)
    side = np.where(tpl[:, 0] > params.parting, 1.0, -1.0)[:, None]
    x, y, z = head.axes.T
    if kind.gather is not None:
        return _gathered(rng, kind, params, head, cap, roots, normals, tpl)
    length = params.length * rng.uniform(0.75, 1.0, len(roots))
    jitter = rng.normal(0.0, 0.15, (len(roots), 3))
    if kind.flow == "back":
        start = _tangent(0.9 * y - 0.6 * z + jitter, normals)
    elif kind.flow == "part":
        # Away from the parting in front of the crown; behind it down, not split left and
        # right (the parting showed down the back of the head to the nape).
        ahead = np.clip((PARTING_END - head.local(roots)[:, 1:2] / head.radii[1]) / 0.7, 0.0, 1.0)
        start = _tangent(ahead * side * x + 0.3 * y - (0.1 + 0.9 * (1.0 - ahead)) * z + jitter,
                         normals)
    elif kind.flow == "whorl":
        start = _whorl_comb(head, roots, normals, tpl, params.parting, jitter)
        # Tapered towards the nape and over the ears: full length down to the temples only.
        low = head.local(roots)[:, 2] / head.radii[2]
        length = length * np.clip((low + NAPE_TAPER[0]) / NAPE_TAPER[1], NAPE_TAPER[2], 1.0)
    elif kind.flow == "radial":
        # Out of the scalp and away from a point below the head's centre: the sides stand out too.
        start = _unit(_unit(roots - head.centre + AFRO_RISE * head.radii[2] * z) + normals)
        # A round afro: strands end near one sphere round the head, whatever their root.
        reach = _norm(head.local(roots) / head.radii)
        length = np.maximum(params.length + head.radii.mean() * (1.0 - reach), 0.02) * \
            rng.uniform(0.9, 1.0, len(roots))
    else:
        start = normals
    # Out of the scalp at the root, less for short hair (its lift stood the crown up in spikes).
    lift = 0.0 if kind.flow in ("radial", "out", "whorl") else \
        0.4 if params.length > SHORT_LENGTH else 0.15
    if kind.clump:
        # Locks: one guide strand per lock is grown and curled, the lock's strands follow it.
        guides, owner = _locks(rng, roots, kind.clump)
        lead = _grow(head, roots[guides], start[guides], length[guides], kind.points,
                     kind.gravity, params.volume, lift)
        lead = _wander(rng, lead, kind.wander)
        if params.curl is not None:
            lead = _curl(rng, lead, *params.curl)
        strands = _lock_strands(rng, lead, owner, roots, roots[guides], LOCK_RADIUS)
    else:
        strands = _grow(head, roots, start, length, kind.points, kind.gravity, params.volume,
                        lift, hug=kind.flow == "whorl")
        if params.curl is not None:
            strands = _curl(rng, strands, *params.curl)
    if kind.frizz:
        strands = _frizz(rng, strands, kind.frizz)
    # The roots stay put: only the points past them are cleared of the face and the body.
    flat = head.clear_of_face(strands[:, 1:].reshape(-1, 3))
    # The moved points once more: a point pushed out along one vertex's normal can land nearer
    # another (the ear's folds, a shoulder), whose normal puts it inside again.
    out = head.off_body(flat)
    moved = np.flatnonzero((out != flat).any(axis=1))
    out[moved] = head.off_body(out[moved])
    strands[:, 1:] = out.reshape(len(strands), -1, 3)
    strands[:, 0] = roots
    return [_with_strands(cap, strands, kind.radius)]


def _whorl_comb(head: HeadFrame, roots: np.ndarray, normals: np.ndarray, tpl: np.ndarray,
                parting: float, jitter: np.ndarray) -> np.ndarray:
    """Unit root directions (N, 3) of a short cut, tangent to the scalp: away from the crown's
    whorl (:data:`WHORL`, turning round it within :data:`WHORL_SWIRL_M`), so the top is combed
    forward, the sides and back down; the front swept aside towards the side away from the
    parting (``parting`` metres, template x), a fringe lying across the forehead instead of
    down onto the face."""
    sweep = -1.0 if parting > 0 else 1.0
    x = head.axes[:, 0]
    away = roots - head.world(WHORL * head.radii)
    dist = _norm(away)[:, None]
    swirl = np.cross(normals, away / np.maximum(dist, 1e-9))
    q = head.local(roots) / head.radii
    front = np.clip(-q[:, 1:2] - 0.1, 0.0, 1.0) * (q[:, 2:3] > -0.2)
    d = _unit(away) + np.exp(-dist / WHORL_SWIRL_M) * swirl + front * (1.2 * sweep) * x
    return _tangent(d + 0.5 * jitter, normals)


def _locks(rng: np.random.Generator, roots: np.ndarray, per_lock: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Roots (N, 3) gathered into locks of about ``per_lock``: the guide roots' indices (G,)
    and each root's lock (N,) in 0..G-1 (its nearest guide root)."""
    guides = rng.choice(len(roots), size=max(1, len(roots) // per_lock), replace=False)
    _, owner = cKDTree(roots[guides]).query(roots)
    return guides, owner


def _lock_strands(rng: np.random.Generator, lead: np.ndarray, owner: np.ndarray,
                  roots: np.ndarray, lead_roots: np.ndarray, radius: float) -> np.ndarray:
    """Strands (N, P, 3) of locks: strand ``i`` leaves its own root (N, 3) and closes in over
    the first 3 cm on its guide ``lead[owner[i]]`` (G, P, 3, rooted at ``lead_roots``),
    staying within ``radius`` of it (half that at the tip) and ending 0-18 % short of its
    tip, so a lock is one coherent curl or twist that reads at a pixel's size."""
    n, p = len(roots), lead.shape[1]
    e1, e2 = _frames(lead)
    t = np.arange(p)[None, :] * rng.uniform(0.82, 1.0, (n, 1))
    lo = np.minimum(t.astype(int), p - 2)
    frac = (t - lo)[..., None]
    rows = owner[:, None]
    path = lead[rows, lo] * (1.0 - frac) + lead[rows, lo + 1] * frac
    seg = _norm(np.diff(path, axis=1))
    s = np.concatenate([np.zeros((n, 1)), np.cumsum(seg, axis=1)], axis=1)
    near = np.minimum(1.0, s / 0.03)[..., None]
    ang = rng.uniform(0.0, 2 * np.pi, (n, 1))
    rad = radius * np.sqrt(rng.random((n, 1))) * (1.0 - 0.5 * t / (p - 1))
    lateral = (rad * np.cos(ang))[..., None] * e1[rows, lo] + (rad * np.sin(ang))[..., None] \
        * e2[rows, lo]
    return path + (1.0 - near) * (roots - lead_roots[owner])[:, None] + near * lateral


def _gathered(rng: np.random.Generator, kind: HairCut, params: HairParams, head: HeadFrame,
              cap: MeshPart, roots: np.ndarray, normals: np.ndarray, tpl: np.ndarray
              ) -> list[MeshPart]:
    tie_r, height = params.tie
    mat = params.material
    if kind.gather == "braids":
        ties = np.stack([_tie_point(head, [sx * 0.75, 0.65, -0.45]) for sx in (1.0, -1.0)])
        owner = (tpl[:, 0] < 0).astype(int)
    elif kind.gather == "bun":
        ties = _tie_point(head, [0.0, 0.55, 0.8])[None]
        owner = np.zeros(len(roots), int)
    else:
        ties = _tie_point(head, [0.0, 1.0, height])[None]
        owner = np.zeros(len(roots), int)
    # Each strand ends in the tie's disc (radius ``tie_r``) round the direction out of the head.
    outward = _unit(ties - head.centre)
    e1 = _unit(np.cross(outward, head.axes[:, 2]))
    e2 = np.cross(outward, e1)
    ang = rng.uniform(0, 2 * np.pi, len(roots))
    rad = tie_r * np.sqrt(rng.random(len(roots)))
    ends = ties[owner] + rad[:, None] * (np.cos(ang)[:, None] * e1[owner]
                                        + np.sin(ang)[:, None] * e2[owner])
    scalp = _to_tie(head, roots, ends, kind.points, params.volume)
    main = _with_strands(cap, scalp, kind.radius)
    if kind.gather == "bun":
        return [main, _bun(rng, head, ties[0], outward[0], params, mat, kind.radius)]
    if kind.gather == "ponytail":
        return [main, _tail(rng, head, ties[0], outward[0], tie_r, params, mat, kind)]
    return [main, _braids(rng, head, ties, outward, tie_r, params, mat, kind)]


def _tail(rng: np.random.Generator, head: HeadFrame, tie: np.ndarray, outward: np.ndarray,
          tie_r: float, params: HairParams, mat: Material, kind: HairCut) -> MeshPart:
    n, points = 900, 14
    e1 = _unit(np.cross(outward, head.axes[:, 2]))
    e2 = np.cross(outward, e1)
    ang = rng.uniform(0, 2 * np.pi, n)
    rad = tie_r * 0.8 * np.sqrt(rng.random(n))
    disc = np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
    roots = tie + outward * 0.012 + rad[:, None] * disc
    start = _unit(outward + 0.6 * disc * (rad / tie_r)[:, None] + 0.3 * head.axes[:, 2]
                  + rng.normal(0.0, 0.12, (n, 3)))
    length = params.length * rng.uniform(0.8, 1.0, n)
    strands = _grow(head, roots, start, length, points, kind.gravity, 0.01, lift=0.0)
    strands = _frizz(rng, strands, 2 * kind.frizz)
    strands[:, 1:] = head.off_body(strands[:, 1:].reshape(-1, 3)).reshape(n, points - 1, 3)
    strands[:, 0] = roots
    verts, faces = _torus(tie + outward * 0.008, outward, tie_r + 0.002, 0.004)
    tie_mesh = _mesh("ponytail", verts, faces, mat)
    return _with_strands(tie_mesh, strands, kind.radius)


def _bun(rng: np.random.Generator, head: HeadFrame, tie: np.ndarray, outward: np.ndarray,
         params: HairParams, mat: Material, root_radius: float) -> MeshPart:
    """A core ellipsoid with strands wound round it from its base."""
    r = BUN_RADIUS * params.length
    centre = tie + outward * r * 0.85
    core_v, core_f = _ellipsoid(centre, np.array([r, r, 0.85 * r]) * 0.92, head.axes)
    n, points = 700, 14
    # Each strand: a great-circle arc round the bun from its base, through a random azimuth.
    axis = _unit(rng.normal(size=(n, 3)))
    axis -= np.einsum("ij,j->i", axis, outward)[:, None] * outward
    axis = _unit(axis)
    t = np.linspace(0.0, 1.0, points)[None, :] * rng.uniform(1.2, 1.9, (n, 1)) * np.pi
    base = -outward[None, :]
    perp = np.cross(axis, base)
    rad = r * rng.uniform(0.95, 1.08, n)[:, None, None]
    strands = centre + rad * (np.cos(t)[..., None] * base[:, None] + np.sin(t)[..., None]
                              * perp[:, None])
    strands = head.off_body(_frizz(rng, strands, 0.01).reshape(-1, 3)).reshape(strands.shape)
    return _with_strands(_mesh("bun", core_v, core_f, mat), strands, root_radius)


def _braids(rng: np.random.Generator, head: HeadFrame, ties: np.ndarray, outward: np.ndarray,
            tie_r: float, params: HairParams, mat: Material, kind: HairCut) -> MeshPart:
    """Three-strand braids hanging from ``ties`` (B, 3): each braid's centreline grows like one
    strand; its hair follows three interleaved sub-bundles round it, tied near the end."""
    per, points, period = 450, 44, 0.045
    width = 0.75 * tie_r
    spine = _grow(head, ties + outward * 0.01, _unit(outward + 0.2 * head.axes[:, 2]),
                  np.full(len(ties), params.length), points, kind.gravity, 0.012, lift=0.0)
    spine = head.off_body(spine.reshape(-1, 3), 0.012).reshape(spine.shape)
    e1, e2 = _frames(spine)
    seg = _norm(np.diff(spine, axis=1))
    s = np.concatenate([np.zeros((len(spine), 1)), np.cumsum(seg, axis=1)], axis=1)
    taper = np.clip(1.0 - 0.55 * s / params.length, 0.35, 1.0)
    taper[s > 0.88 * params.length] *= 1.6  # the loose end below the tie
    strands, tie_verts, tie_faces = [], [], []
    for b in range(len(ties)):
        j = np.arange(per) % 3
        phase = 2 * np.pi * j / 3
        theta = 2 * np.pi * s[b][None, :] / period + phase[:, None]  # (per, P)
        jitter = rng.normal(0.0, 0.35 * width, (per, 2))
        a = (width * np.sin(theta) + jitter[:, :1]) * taper[b]
        c = (0.5 * width * np.sin(2 * theta) + jitter[:, 1:]) * taper[b]
        strands.append(spine[b] + a[..., None] * e1[b] + c[..., None] * e2[b])
        k = int(np.searchsorted(s[b], 0.88 * params.length))
        tv, tf = _torus(spine[b, k], spine[b, min(k + 1, points - 1)] - spine[b, k],
                        0.45 * width + 0.002, 0.003, 12, 5)
        tie_faces.append(tf + sum(len(v) for v in tie_verts))
        tie_verts.append(tv)
    ties_mesh = _mesh("braids", np.concatenate(tie_verts), np.concatenate(tie_faces), mat)
    strands = np.concatenate(strands)
    strands = head.off_body(strands.reshape(-1, 3)).reshape(strands.shape)
    return _with_strands(ties_mesh, strands, kind.radius)


BROW_STRANDS = 300  # per brow
BROW_RADIUS = 0.0002  # metres at the root
BROW_COLOUR = (0.02, 0.012, 0.008)  # linear RGB, the brows of a bald person without a colour


def brow_material(hair: Material | None) -> Material:
    """Brows: the hair colour, darker for light hair (brows are darker than the scalp's)."""
    base = np.asarray(hair.base_color if hair is not None else BROW_COLOUR)
    # Much darker for light hair: blonde people's brows are light brown, and brows are what
    # a face reads by at a few metres.
    base = np.minimum(base, 0.35 * base + 0.012)
    return Material(tuple(float(c) for c in base), tuple(float(c) for c in base * 1.3), 0.003,
                    0.45, kind="fabric", pattern="hair")


def build_brows(params: HairParams, surface: BodySurface) -> list[MeshPart]:
    """Two brows (role ``facial_hair``): short strands lying on the brow ridge, combed outwards
    and a little up, over a thin patch of the brow's core (the part's faces)."""
    rng = np.random.default_rng(params.strand_seed + 1)
    r, lm = surface.regions, surface.regions.landmarks
    eye_x = 0.45 * lm["ear_x"]
    faces = _head_faces(r)
    centre = r.pos[faces].mean(axis=1)
    near = (np.abs(centre[:, 2] - lm["eye_z"] - 0.018) < 0.015) & (
        np.abs(centre[:, 0]) < 1.9 * eye_x) & (centre[:, 1] < lm["ear_y"] - 0.04)

    def arch(t: np.ndarray) -> np.ndarray:  # brow centre height over |x| (template metres)
        u = (np.abs(t[:, 0]) - eye_x) / (0.55 * eye_x)
        return lm["eye_z"] + 0.017 + 0.004 * (1.0 - u ** 2) - 0.004 * (u > 0) * u

    def inside(t: np.ndarray, half: float) -> np.ndarray:
        ax = np.abs(t[:, 0])
        return (ax > 0.3 * eye_x) & (ax < 1.65 * eye_x) & (np.abs(t[:, 2] - arch(t)) < half) & (
            t[:, 1] < lm["ear_y"] - 0.05)

    def on_brow(t: np.ndarray) -> np.ndarray:
        half = 0.005 * (1.0 - np.clip((np.abs(t[:, 0]) - eye_x) / eye_x, 0, 1) * 0.5)
        return np.flatnonzero(inside(t, half))[:2 * BROW_STRANDS]

    roots, normals, tpl = _sample_on_faces(rng, surface, faces[near], 12 * BROW_STRANDS, on_brow)
    if len(roots) < 20:
        return []
    h = surface.head_transform[:3, :3]
    axes = h / np.linalg.norm(h, axis=0)  # the posed head's x left, y back, z up
    side = np.where(tpl[:, 0] > 0, 1.0, -1.0)[:, None]
    x, z = axes[:, 0], axes[:, 2]
    start = _tangent(side * x + 0.35 * z + rng.normal(0, 0.2, (len(roots), 3)), normals)
    length = rng.uniform(0.006, 0.01, len(roots))
    t = np.linspace(0.0, 1.0, 4)[None, :, None]
    strands = roots[:, None] + start[:, None] * length[:, None, None] * t + normals[:, None] * (
        0.0006 + 0.0008 * t)
    mat = brow_material(params.material)
    core = inside(r.pos, 0.003)
    if not len(r.faces_within(core)):
        return []
    patch = shell("brows", surface.vertices, surface.normals, r, surface.face_uv, core, 0.0004,
                  mat)
    # A strand stands for a few hairs (0.4 mm wide): brows read as brows at a pixel per mm.
    part = _with_strands(patch, strands, BROW_RADIUS)
    return [dataclasses.replace(part, role="facial_hair")]


LASH_STRANDS = (70, 30)  # per eye: upper lid, lower lid
LASH_LENGTH = ((0.007, 0.010), (0.004, 0.006))  # metres: upper, lower
LASH_SPAN = ((0.08, 0.97), (0.3, 0.95))  # the lid's stretch with lashes, nasal 0 -> temporal 1
LASH_POINTS = 5
LASH_RADIUS = 0.0001  # metres at the root
LASH_CLEARANCE = 0.0005  # metres the lash points past the root keep off the eyeball


def lid_margins(pos: np.ndarray, eye: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per eye (person's left, then right): the upper and the lower lid margin as vertex index
    chains (K,), nasal corner first. ``pos`` (V, 3) is the neutral template, ``eye`` (V, 3)
    :attr:`~datagen.humans.BodyModel.eye_coordinates`. Anny's lids fold back over the eyeball,
    so the margin is the front lip of the opening: seen along the gaze, the skin vertices just
    in front of the eyeball's surface nearest the gaze axis at each angle round it."""
    on_eye = eye[:, 2] > 0
    out = []
    for side in (1.0, -1.0):
        ball = on_eye & (np.sign(pos[:, 0]) == side)
        centre = pos[ball].mean(axis=0)
        radius = float(np.linalg.norm(pos[ball] - centre, axis=1).mean())
        unit = _unit(pos[ball] - centre)
        gaze = _unit(unit[np.argsort(unit[:, 1])[:8]].mean(axis=0))
        across = _unit(np.cross([0.0, 0.0, 1.0], gaze))  # the person's left
        up = np.cross(gaze, across)
        q = pos - centre
        lip = np.linalg.norm(q, axis=1) - radius
        near = np.flatnonzero(~on_eye & (q @ gaze > 0) & (lip > 0.0003) & (lip < 0.0012))
        a, w = q[near] @ across, q[near] @ up
        ang, rad = np.arctan2(w, a), np.hypot(a, w)
        gap = np.abs((ang[:, None] - ang[None, :] + np.pi) % (2 * np.pi) - np.pi)
        aperture = np.where(gap < np.radians(10), rad[None, :], np.inf).min(axis=1)
        ring = rad <= aperture + 0.0008
        idx, a, w, ang = near[ring], a[ring], w[ring], ang[ring]
        corners = [int(np.argmin(a * side)), int(np.argmax(a * side))]  # nasal, temporal
        lids = []
        for sign in (1.0, -1.0):
            member = np.flatnonzero(w * sign > 0)
            member = np.union1d(member, corners)
            along = (a[member] - a[corners[0]]) * side  # nasal -> temporal
            lids.append(idx[member[np.argsort(along)]])
        out.append((lids[0], lids[1]))
    return out


def lash_material(hair: Material | None) -> Material:
    """Lashes: the brows' colour, darker still (lashes look near black on most people)."""
    brow = brow_material(hair)
    base = np.asarray(brow.base_color) * 0.35
    return dataclasses.replace(brow, base_color=tuple(float(c) for c in base),
                               noise_color=tuple(float(c) for c in base * 1.3))


def build_lashes(params: HairParams, surface: BodySurface, eye: np.ndarray) -> list[MeshPart]:
    """Eyelashes of both eyes as one strand part (role ``facial_hair``, no faces): upper lashes
    along each upper lid margin curving out and up, shorter sparse lower ones curving down.
    Roots sit on the posed lid margins (:func:`lid_margins`), so they follow the head and the
    expression (a blink closes them with the lid); every point past the root stays off the
    eyeball. ``eye`` (V, 3) are the body's eye coordinates."""
    rng = np.random.default_rng(params.strand_seed + 2)
    verts = np.asarray(surface.vertices, float)
    on_eye = eye[:, 2] > 0
    h = surface.head_transform[:3, :3]
    axes = h / np.linalg.norm(h, axis=0)  # the posed head's x left, y back, z up
    forward, up_axis = -axes[:, 1], axes[:, 2]
    strands = []
    for side, lids in zip((1.0, -1.0), lid_margins(surface.regions.pos, eye)):
        ball = verts[on_eye & (np.sign(surface.regions.pos[:, 0]) == side)]
        centre = ball.mean(axis=0)
        radius = float(np.linalg.norm(ball - centre, axis=1).mean())
        for lid, chain, count, (short, long), (s0, s1) in zip(
                (0, 1), lids, LASH_STRANDS, LASH_LENGTH, LASH_SPAN):
            line = verts[chain]
            arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
            s = s0 + (s1 - s0) * (np.arange(count) + rng.random(count)) / count
            roots = np.stack([np.interp(s * arc[-1], arc, line[:, k]) for k in range(3)], axis=1)
            radial = _unit(roots - centre)
            curl = radial - (radial @ forward)[:, None] * forward  # up (upper) / down (lower)
            bend = up_axis if lid == 0 else -up_axis
            curl = _unit(curl + 0.5 * bend)
            temporal = side * axes[:, 0] * ((s - 0.5) * 0.8)[:, None]
            start = _unit(0.6 * radial + forward + temporal + rng.normal(0, 0.08, roots.shape))
            # Longest a little past the middle of the lid, shorter towards both corners.
            length = short + (long - short) * (1 - ((s - 0.6) / 0.6) ** 2).clip(0, 1) \
                * rng.uniform(0.75, 1.0, count)
            t = np.linspace(0.0, 1.0, LASH_POINTS)[None, :, None]
            lash = roots[:, None] + length[:, None, None] * (
                start[:, None] * t * (1 - 0.3 * t) + curl[:, None] * 0.45 * t ** 2)
            off = lash - centre
            dist = np.linalg.norm(off, axis=-1, keepdims=True)
            inside = dist < radius + LASH_CLEARANCE
            inside[:, 0] = False
            lash = np.where(inside, centre + off / dist * (radius + LASH_CLEARANCE), lash)
            strands.append(lash)
    lashes = np.concatenate(strands)
    n, p = lashes.shape[:2]
    return [MeshPart(role="facial_hair", vertices=lashes.reshape(-1, 3).astype(np.float32),
                     faces=np.zeros((0, 3), np.int32), material=lash_material(params.material),
                     name="lashes", strand_count=n, curve_points=p,
                     curve_radius=_radius(LASH_RADIUS, p))]


SIMPLE_THICKNESS = 0.012  # metres, the baseline's scalp shell (8-16 mm before strands)


def build_shell_hair(params: HairParams, surface: BodySurface) -> list[MeshPart]:
    """The baseline hair without strands: a scalp shell 12 mm thick (long styles: with the nape
    and upper back), a ponytail's tapered tube or a bun's ellipsoid riding on the head."""
    kind = hair_cut(params.style)
    s, mat = surface, params.material
    mask = scalp_mask(s.regions, params.hairline)
    covered = mask
    if params.length > 0.2 and kind.gather is None:
        covered = mask | nape_mask(s.regions, float(np.mean(NAPE_DROP)),
                                   float(np.mean(NAPE_HALF_WIDTH)))
    thickness = SIMPLE_THICKNESS + (0.008 if kind.volume[1] > 0.02 or kind.flow == "radial" else 0.0)
    parts = [dataclasses.replace(shell("hair_" + params.style, s.vertices, s.normals, s.regions,
                                       s.face_uv, covered, thickness, mat), role="hair")]
    if kind.gather is None:
        return parts
    head = head_frame(s)
    if kind.gather == "bun":
        tie = _tie_point(head, [0.0, 0.55, 0.8])
        out = _unit(tie - head.centre)
        r = BUN_RADIUS * params.length
        v, f = _ellipsoid(tie + out * r * 0.85, np.array([r, r, 0.85 * r]), head.axes)
        return parts + [_mesh("bun", v, f, mat)]
    tie = _tie_point(head, [0.0, 1.0, params.tie[1]])
    out = _unit(tie - head.centre)
    v, f = _tube(tie, _unit(out * 0.35 - head.axes[:, 2]), params.length, params.tie[0] * 1.8,
                 0.008)
    return parts + [_mesh("ponytail" if kind.gather == "ponytail" else "braids", v, f, mat)]


def _tube(anchor: np.ndarray, direction: np.ndarray, length: float, r0: float, r1: float,
          rings: int = 8, bins: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A tapered closed tube (V, 3), (F, 3) from ``anchor`` along unit ``direction``."""
    side = _unit(np.cross(direction, [1.0, 0.0, 0.0]))
    up = np.cross(side, direction)
    t = np.linspace(0.0, 1.0, rings)
    theta = np.arange(bins) / bins * 2 * np.pi
    rad = r0 + (r1 - r0) * t
    verts = (anchor + length * t[:, None, None] * direction
             + rad[:, None, None] * (np.cos(theta)[None, :, None] * side
                                     + np.sin(theta)[None, :, None] * up))
    vid = np.arange(rings * bins).reshape(rings, bins)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, e = vid[1:], np.roll(vid[1:], -1, axis=1)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                            np.stack([b, e, c], -1).reshape(-1, 3)])
    tip = rings * bins
    cap = np.stack([vid[-1], np.roll(vid[-1], -1), np.full(bins, tip)], -1)
    verts = np.concatenate([verts.reshape(-1, 3), [anchor + length * 1.05 * direction]])
    return verts, np.concatenate([faces, cap])
