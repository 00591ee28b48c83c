"""Things people hold: a phone, a cup, a book or a cardboard box, in the hands the pose holds
them with.

The pose prior (:mod:`datagen.people.prior`) draws holds and gestures that imply a thing in the
hands (:func:`held`, from the motion's ``meta``): a box, an open book or a phone held out in both
hands (the holds "box", "book", "photo"), a phone in one hand looked at ("texting") or at the ear
(the gesture "phone"), a cup in one hand (the gesture "cup"). Two steps like bags:
:func:`sample_props` draws one of each kind (size, look, materials) from the person's "props"
stream, whether or not the pose uses it, so a retried pose changes no draw;
:func:`build_props` draws nothing and puts the pose's things in its hands.

Placement starts from the posed hand (:func:`palm_frame`: the wrist and knuckle bone heads give
the palm's centre, its normal and the fingers' direction; the palm's skin is measured on the
posed mesh), fingers take a grip (:func:`grip_hands`) and the thing is slid off the holder
until no point of the holder (body, garments, hair) is more than :data:`HOLDER_DEPTH_M` inside it;
one that cannot be held so, or floats more than :data:`MAX_GAP_M` off the palm, is left out. A
two-hand thing sits between both palms and takes its width from their distance (a box fits
between them). Its meshes have role "prop": the renderer gives them instance ID 0 (a held thing
is not part of the person's mask, as in COCO) and they hide the body behind them from the body
mask and DensePose like any room object does. Placement keeps them out of furniture, walls and
other people with the rest of the person's meshes.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from datagen.people import skeleton as sk
from datagen.people.hands import pose_angles
from datagen.spec import Material, MeshPart

__all__ = [
    "EAR_AHEAD_M",
    "EAR_BESIDE_M",
    "HOLDER_DEPTH_M",
    "MAX_GAP_M",
    "PROP_KINDS",
    "Hold",
    "PalmFrame",
    "PropParams",
    "at_ear",
    "build_props",
    "grip_hands",
    "held",
    "palm_frame",
    "sample_props",
]

PROP_KINDS = ("phone", "cup", "book", "box")
HOLDER_DEPTH_M = 0.01  # the deepest any holder point may be inside the thing it holds
MAX_GAP_M = 0.02  # the farthest a one-hand thing may be from the palm's skin
MIN_BOX_M = 0.1  # the narrowest box held between the palms
MIN_HAND_POINTS = 30  # a hand beside a box has at least this many vertices beside its sides
MAX_CUP_TILT_DEG = 30.0  # a held mug leans at most this far from upright
# The finger pose each thing is held with (hands.HAND_POSES) and how far its curl goes (1 = the
# pose's): round a phone's sides and a mug (a fuller curl would close inside them), flat against
# a box's sides and under a book's covers.
GRIP = {"phone": ("holding", 0.8), "cup": ("holding", 0.6), "book": ("open", 1.0),
        "box": ("open", 1.0)}
# The two-hand holds of the prior and the thing each holds (texting: a phone in one hand).
TWO_HAND_HOLDS = {"box": "box", "book": "book", "photo": "phone"}
# Gestures of one arm that hold a thing, and how ("ear": a phone held to the ear).
ONE_HAND_GESTURES = {"phone": "phone", "cup": "cup"}
ONE_HAND_HOW = {"phone": "ear", "cup": "palm"}
# A phone held to the ear is beside the head: its centre at least EAR_BESIDE_M to the side of
# the eyes' midpoint and at most EAR_AHEAD_M ahead of it (the face's way); a "phone" gesture's
# hand in front of the face holds none (a phone there reads as a flat thing before the eyes).
EAR_BESIDE_M = 0.06
EAR_AHEAD_M = -0.01


@dataclasses.dataclass(frozen=True)
class PropParams:
    """One thing as drawn: ``size`` metres (phone: width, length, thickness; cup: outer
    diameter, height, wall; book: page width, page height, block thickness; box: width, depth,
    height, the width replaced by the palms' distance), ``materials`` by piece name, ``open``
    (a book: held open), ``angle`` (a cup's handle turn about its axis, or a book's half-opening,
    radians), ``hand`` the hand a phone looked at in both hands' hold ("texting") is in."""

    kind: str  # one of PROP_KINDS
    size: tuple[float, float, float]
    materials: dict[str, Material]
    open: bool = False
    angle: float = 0.0
    hand: str = "right"


@dataclasses.dataclass(frozen=True)
class Hold:
    """What a pose holds: a thing of ``kind`` in the ``hand`` ("left", "right" or "both") and
    how ("palm": resting on the palm, screen or top away from it; "ear": a phone so held to
    the ear, beside the head (:func:`at_ear`); "between": between both palms; "out": a phone
    held out in both hands, on the palm that faces the eyes)."""

    kind: str
    hand: str
    how: str


def sample_props(rng: np.random.Generator) -> dict[str, PropParams]:
    """One thing of every kind (:data:`PROP_KINDS`) from the "props" stream, always the same
    draws in the same order."""
    u = rng.uniform
    dark = float(u(0.01, 0.05))
    frame_colour = [(dark, dark, dark * 1.1), (0.55, 0.56, 0.58), (0.62, 0.5, 0.42),
                    (0.1, 0.14, 0.25)][int(rng.integers(4))]
    phone = PropParams("phone", (u(0.068, 0.076), u(0.145, 0.16), u(0.0075, 0.009)), {
        "frame": Material(frame_colour, tuple(c * 0.9 for c in frame_colour), 0.01,
                          float(u(0.25, 0.45)), kind="plastic",
                          metallic=0.6 if frame_colour[0] > 0.3 else 0.0),
        "screen": Material((0.005, 0.005, 0.007), (0.008, 0.008, 0.01), 0.01, 0.04,
                           kind="plastic")}, hand="left" if rng.random() < 0.35 else "right")
    glaze = [(0.85, 0.84, 0.8), (0.08, 0.09, 0.1), (0.6, 0.12, 0.1), (0.2, 0.35, 0.55),
             (0.75, 0.6, 0.3), (0.45, 0.6, 0.45)][int(rng.integers(6))]
    cup = PropParams("cup", (u(0.078, 0.09), u(0.088, 0.105), 0.004), {
        "body": Material(glaze, tuple(c * 0.92 for c in glaze), 0.02, 0.3, kind="ceramic",
                         params={"glaze": float(u(0.5, 0.9))}),
        "drink": Material((0.06, 0.03, 0.015), (0.08, 0.04, 0.02), 0.02, 0.1, kind="plastic")},
        angle=float(u(-0.6, 0.6)))
    cover = tuple(float(c) for c in rng.uniform(0.05, 0.7, 3))
    book = PropParams("book", (u(0.125, 0.16), u(0.19, 0.235), u(0.012, 0.035)), {
        "cover": Material(cover, tuple(c * 0.8 for c in cover), 0.05, 0.6, kind="paper",
                          pattern="print" if rng.random() < 0.5 else ""),
        "pages": Material((0.88, 0.86, 0.8), (0.8, 0.78, 0.72), 0.003, 0.8, kind="paper")},
        open=bool(rng.random() < 0.75), angle=float(u(0.08, 0.3)))
    card = (float(u(0.3, 0.42)), float(u(0.17, 0.23)), float(u(0.08, 0.11)))
    size = [(0.3, 0.22, 0.2), (0.35, 0.3, 0.25), (0.4, 0.3, 0.3), (0.3, 0.25, 0.12)][
        int(rng.integers(4))]
    box = PropParams("box", tuple(float(s * u(0.9, 1.1)) for s in size), {
        "card": Material(card, tuple(c * 0.95 for c in card), 0.03, 0.85, kind="paper"),
        "tape": Material((0.55, 0.42, 0.25), (0.5, 0.38, 0.22), 0.01, 0.3, kind="plastic")})
    return {"phone": phone, "cup": cup, "book": book, "box": box}


def held(meta: dict, body_axis_angle: np.ndarray, phone_hand: str = "right") -> list[Hold]:
    """The things a pose holds, from its ``meta`` (the prior's "arms" hold, "left_arm" and
    "right_arm" gestures; a walker's "accent"): at most one of each kind. ``body_axis_angle``
    (21, 3) the pose's body joints 1..21: a walker's busy arm is the one with the more bent
    elbow. ``phone_hand``: the hand a phone looked at in both hands is in. A hand bent to reach
    someone (meta "reach", :mod:`datagen.people.interactions`) holds nothing, nor do both
    hands' holds then."""
    holds = _held(meta, body_axis_angle, phone_hand)
    reach = meta.get("reach")
    return [h for h in holds if not reach or h.hand not in (reach, "both")]


def _held(meta: dict, body_axis_angle: np.ndarray, phone_hand: str) -> list[Hold]:
    # Read from the meta's choices alone, so a family that records its arms' gestures (the
    # sitting library's do not yet) holds its cups and phones too.
    hold = meta.get("arms", "")
    if meta.get("activity") == "walking":
        busy = meta.get("accent", "")
        if busy in ("box", "texting"):
            hold = busy
        elif busy in ONE_HAND_GESTURES:
            bend = [float(np.linalg.norm(body_axis_angle[sk.BODY_JOINTS.index(f"{s}_elbow") - 1]))
                    for s in ("left", "right")]
            side = "left" if bend[0] > bend[1] else "right"
            return [Hold(ONE_HAND_GESTURES[busy], side, ONE_HAND_HOW[busy])]
    if hold in TWO_HAND_HOLDS:
        kind = TWO_HAND_HOLDS[hold]
        return [Hold(kind, "both", "out" if kind == "phone" else "between")]
    if hold == "texting":
        return [Hold("phone", phone_hand, "palm")]
    out: list[Hold] = []
    for side in ("left", "right"):
        gesture = meta.get(f"{side}_arm", "")
        kind = ONE_HAND_GESTURES.get(gesture)
        if kind is not None and all(h.kind != kind for h in out):
            out.append(Hold(kind, side, ONE_HAND_HOW[gesture]))
    return out


def grip_hands(hands: np.ndarray | None, holds: list[Hold]) -> np.ndarray | None:
    """(30, 3) SMPL-H hand rotations: ``hands`` (None: Anny's rest fingers) with each holding
    hand in its thing's grip (:data:`GRIP`); ``hands`` itself when nothing is held."""
    if not holds:
        return hands
    out = np.zeros((sk.NUM_HAND, 3)) if hands is None else np.array(hands, dtype=float)
    for h in holds:
        for side in ("left", "right") if h.hand == "both" else (h.hand,):
            name, curl = GRIP[h.kind]
            for joint, xyz in pose_angles(name).items():
                euler = xyz * curl * (1.0 if side == "left" else np.array([1.0, -1.0, -1.0]))
                out[sk.HAND_JOINTS.index(f"{side}_{joint}")] = Rotation.from_euler(
                    "xyz", euler, degrees=True).as_rotvec()
    return out


@dataclasses.dataclass(frozen=True)
class PalmFrame:
    """One posed palm: ``centre`` (3,) the point of the palm's skin over the middle of the
    metacarpals, ``normal`` (3,) out of the palm, ``fingers`` (3,) from the wrist to the
    knuckles, ``thumb`` (3,) across the palm to the thumb's side (the three orthonormal)."""

    centre: np.ndarray
    normal: np.ndarray
    fingers: np.ndarray
    thumb: np.ndarray


def palm_frame(heads: dict[str, np.ndarray], vertices: np.ndarray, hand: np.ndarray,
               side: str) -> PalmFrame:
    """The palm of ``side`` ("left" or "right") from the posed bone heads ``heads`` (Anny bone
    label -> (3,)) and the posed ``vertices`` (V, 3) of that hand (``hand`` (V,) bool)."""
    s = "L" if side == "left" else "R"
    wrist = heads[f"wrist.{s}"]
    index, middle, pinky = (heads[f"finger{k}-1.{s}"] for k in (2, 3, 5))
    fingers = _unit(middle - wrist)
    thumb = index - pinky
    thumb = _unit(thumb - fingers * (thumb @ fingers))
    # The palm faces down in Anny's rest pose (arms out, thumbs forward): fingers x thumb is
    # -Z for the left hand and +Z for the right one.
    normal = np.cross(fingers, thumb) * (1.0 if side == "left" else -1.0)
    centre = wrist + 0.55 * (middle - wrist)
    rel = vertices[hand] - centre
    height = rel @ normal
    lateral = np.linalg.norm(rel - height[:, None] * normal, axis=1)
    # Skin under the metacarpals' middle, not the curled fingers coming back over the palm.
    skin = height[(lateral < 0.02) & (height < 0.03)]
    lift = float(skin.max()) if len(skin) else 0.012
    return PalmFrame(centre + lift * normal, normal, fingers, thumb)


# --- the things' meshes -------------------------------------------------------------------
#
# Each thing is built in its own frame (x, y, z axes of ``axes`` (3, 3) as rows) around its
# centre, then handed over as world meshes; its solid is a list of convex pieces (oriented boxes
# and upright cylinders) that the holder is tested against.


@dataclasses.dataclass
class _Solid:
    """A union of oriented boxes (centre (3,), axes (3, 3) rows, half sizes (3,)) and
    cylinders (centre (3,), axis (3,), radius, half height)."""

    boxes: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = dataclasses.field(default_factory=list)
    cylinders: list[tuple[np.ndarray, np.ndarray, float, float]] = dataclasses.field(
        default_factory=list)

    def depth(self, points: np.ndarray) -> np.ndarray:
        """(N,) how deep each of ``points`` (N, 3) is inside the solid (<= 0 outside)."""
        out = np.full(len(points), -np.inf)
        for centre, axes, half in self.boxes:
            local = np.abs((points - centre) @ axes.T)
            out = np.maximum(out, (half - local).min(axis=1))
        for centre, axis, radius, half in self.cylinders:
            rel = points - centre
            along = rel @ axis
            radial = np.linalg.norm(rel - along[:, None] * axis, axis=1)
            out = np.maximum(out, np.minimum(radius - radial, half - np.abs(along)))
        return out

    def moved(self, shift: np.ndarray) -> _Solid:
        return _Solid([(c + shift, a, h) for c, a, h in self.boxes],
                      [(c + shift, a, r, h) for c, a, r, h in self.cylinders])


@dataclasses.dataclass
class _Thing:
    """A built thing: named (vertices, faces, material) pieces and its solid."""

    pieces: list[tuple[str, np.ndarray, np.ndarray, Material]]
    solid: _Solid

    def moved(self, shift: np.ndarray) -> _Thing:
        return _Thing([(n, v + shift, f, m) for n, v, f, m in self.pieces],
                      self.solid.moved(shift))


def _box_mesh(centre: np.ndarray, axes: np.ndarray, half: np.ndarray, bevel: float = 0.0
              ) -> tuple[np.ndarray, np.ndarray]:
    """A closed box (V, 3), (F, 3) with outward faces; ``bevel`` > 0 rounds its edges (a
    superellipsoid of that exponent)."""
    if bevel > 0:
        rows, cols = 8, 16
        lat = np.linspace(-np.pi / 2, np.pi / 2, rows + 1)[1:-1]
        lon = np.linspace(-np.pi, np.pi, cols, endpoint=False) + np.pi / cols

        def spow(a):
            return np.sign(a) * np.abs(a) ** bevel

        cl, sl = np.cos(lat)[:, None], np.sin(lat)[:, None]
        ring = np.stack([spow(cl) * spow(np.cos(lon))[None], spow(cl) * spow(np.sin(lon))[None],
                         np.broadcast_to(spow(sl), (rows - 1, cols))], -1).reshape(-1, 3)
        unit = np.vstack([ring, [[0, 0, -1]], [[0, 0, 1]]])
        vid = np.arange(len(ring)).reshape(rows - 1, cols)
        a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
        c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
        lo, hi = len(ring), len(ring) + 1
        faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                                np.stack([b, d, c], -1).reshape(-1, 3),
                                np.stack([np.full(cols, lo), np.roll(vid[0], -1), vid[0]], -1),
                                np.stack([np.full(cols, hi), vid[-1], np.roll(vid[-1], -1)], -1)])
    else:
        unit = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float)
        faces = np.array([[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
                          [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]])
    return centre + (unit * half) @ axes, faces


def _lathe(profile: np.ndarray, centre: np.ndarray, axes: np.ndarray, sides: int = 24
           ) -> tuple[np.ndarray, np.ndarray]:
    """A surface of revolution about ``axes[2]`` through ``centre``: ``profile`` (P, 2) rows of
    (radius, height) in order along the surface (faces outward when it runs up the outside)."""
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang)], -1)
    local = np.concatenate([np.c_[r * ring, np.full(sides, z)] for r, z in profile])
    vid = np.arange(len(local)).reshape(len(profile), sides)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    faces = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                            np.stack([a, d, c], -1).reshape(-1, 3)])
    return centre + local @ axes, faces


def _torus_arc(centre: np.ndarray, u: np.ndarray, w: np.ndarray, radius: float, tube: float,
               start: float, stop: float, steps: int = 10, sides: int = 8
               ) -> tuple[np.ndarray, np.ndarray]:
    """A tube of radius ``tube`` along the arc centre + radius (cos t u + sin t w), t from
    ``start`` to ``stop``."""
    t = np.linspace(start, stop, steps)
    path = centre + radius * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * w)
    out = np.cos(t)[:, None] * u + np.sin(t)[:, None] * w
    side = np.cross(u, w)
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    v = (path[:, None] + tube * (np.cos(ang)[None, :, None] * out[:, None]
                                 + np.sin(ang)[None, :, None] * side)).reshape(-1, 3)
    vid = np.arange(len(v)).reshape(steps, sides)
    a, b = vid[:-1], np.roll(vid[:-1], -1, axis=1)
    c, d = vid[1:], np.roll(vid[1:], -1, axis=1)
    return v, np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3),
                              np.stack([b, c, d], -1).reshape(-1, 3)])


def _phone(p: PropParams, centre: np.ndarray, axes: np.ndarray) -> _Thing:
    """A phone: ``axes`` rows are across, along and out of the screen."""
    w, length, t = p.size
    half = np.array([w / 2, length / 2, t / 2])
    frame = _box_mesh(centre, axes, half, bevel=0.12)
    # The screen: a thin black glass plate just over the front, inset from the rounded rim.
    screen = _box_mesh(centre + axes[2] * (t / 2 - 0.0004), axes,
                       np.array([w / 2 - 0.003, length / 2 - 0.004, 0.0006]), bevel=0.06)
    return _Thing([("phone", *frame, p.materials["frame"]),
                   ("phone_screen", *screen, p.materials["screen"])],
                  _Solid(boxes=[(centre, axes, half)]))


def _cup(p: PropParams, centre: np.ndarray, axes: np.ndarray) -> _Thing:
    """A mug standing along ``axes[2]`` (``centre`` its middle), its handle turned towards
    ``axes[0]``."""
    diameter, height, wall = p.size
    r, h = diameter / 2, height / 2
    profile = np.array([[0.0, -h], [r - 0.006, -h], [r - 0.001, -h + 0.002], [r, -h + 0.008],
                        [r, h - 0.002], [r - wall / 2, h], [r - wall, h - 0.002],
                        [r - wall, -h + 0.012], [0.0, -h + 0.01]])
    body = _lathe(profile, centre, axes)
    drink = _lathe(np.array([[r - wall, h - 0.02], [0.0, h - 0.02]]), centre, axes)
    grip = _torus_arc(centre + axes[0] * (r + 0.004) + axes[2] * 0.004, axes[0], axes[2],
                      0.022, 0.0055, -1.35, 1.35)
    return _Thing([("cup", *body, p.materials["body"]),
                   ("cup_handle", *grip, p.materials["body"]),
                   ("cup_drink", *drink, p.materials["drink"])],
                  _Solid(cylinders=[(centre, axes[2], r, h)],
                         boxes=[(centre + axes[0] * (r + 0.02), axes,
                                 np.array([0.015, 0.006, 0.027]))]))


def _book(p: PropParams, centre: np.ndarray, axes: np.ndarray, width: float) -> _Thing:
    """A book whose back rests on ``centre`` in the plane of ``axes[0]`` (across, spine to the
    fore edge's direction) and ``axes[1]`` (up the page), the pages facing ``axes[2]``; open,
    its two halves of ``width`` each, in a shallow V opening towards ``axes[2]``."""
    _, height, thick = p.size
    cover_t = 0.0018
    pieces, boxes = [], []
    halves = ((-1.0, 1.0) if p.open else (1.0,))
    for sign in halves:
        if p.open:
            across = sign * np.cos(p.angle) * axes[0] + np.sin(p.angle) * axes[2]
            block_t = thick / 2
            middle = centre + across * (width / 2)
        else:
            across = axes[0]
            block_t = thick
            middle = centre
        out = _unit(np.cross(across, axes[1]) * sign) if p.open else axes[2]
        if out @ axes[2] < 0:
            out = -out
        frame = np.stack([across, axes[1], out])
        cover = _box_mesh(middle + out * cover_t / 2, frame,
                          np.array([width / 2, height / 2, cover_t / 2]))
        block_c = middle + out * (cover_t + block_t / 2) - across * 0.002
        block = _box_mesh(block_c, frame, np.array([width / 2 - 0.004, height / 2 - 0.004,
                                                    block_t / 2]))
        tag = f"_{'left' if sign < 0 else 'right'}" if p.open else ""
        pieces += [(f"book_cover{tag}", *cover, p.materials["cover"]),
                   (f"book_pages{tag}", *block, p.materials["pages"])]
        boxes.append((middle + out * (cover_t + block_t) / 2, frame,
                      np.array([width / 2, height / 2, (cover_t + block_t) / 2])))
        if not p.open:  # the front cover over the block and the spine
            front = _box_mesh(middle + out * (cover_t * 1.5 + block_t), frame,
                              np.array([width / 2, height / 2, cover_t / 2]))
            spine = _box_mesh(middle - across * (width / 2 - cover_t / 2)
                              + out * (cover_t + block_t / 2), frame,
                              np.array([cover_t / 2, height / 2, block_t / 2 + cover_t]))
            pieces += [("book_front", *front, p.materials["cover"]),
                       ("book_spine", *spine, p.materials["cover"])]
            boxes[-1] = (middle + out * (cover_t + block_t / 2), frame,
                         np.array([width / 2, height / 2, cover_t + block_t / 2]))
    return _Thing(pieces, _Solid(boxes=boxes))


def _box(p: PropParams, centre: np.ndarray, axes: np.ndarray, width: float,
         scale: float = 1.0) -> _Thing:
    """A cardboard box ``width`` across ``axes[0]``, its depth along ``axes[1]``, its height
    along ``axes[2]`` (both ``scale`` times the drawn ones), with a strip of tape over the
    top's seam."""
    depth, height = p.size[1] * scale, p.size[2] * scale
    half = np.array([width / 2, depth / 2, height / 2])
    card = _box_mesh(centre, axes, half, bevel=0.05)
    tape = _box_mesh(centre + axes[2] * (height / 2 + 0.0004), axes,
                     np.array([0.025, depth / 2 + 0.001, 0.0006]))
    return _Thing([("box", *card, p.materials["card"]), ("box_tape", *tape, p.materials["tape"])],
                  _Solid(boxes=[(centre, axes, half)]))


# --- placing them ---------------------------------------------------------------------------


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-9)


def _frame(z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(3, 3) rows x, y, z: ``z`` and the part of ``y`` orthogonal to it, right-handed."""
    z = _unit(z)
    y = _unit(y - z * (y @ z))
    return np.stack([np.cross(y, z), y, z])


class _Holder:
    """The holder's points (body, garments, hair) near the hands, for depth tests."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = points
        self.tree = cKDTree(points)

    def depth(self, solid: _Solid, reach: float) -> float:
        """The deepest holder point inside ``solid``, looking ``reach`` metres around it."""
        centres = [c for c, *_ in solid.boxes] + [c for c, *_ in solid.cylinders]
        idx = sorted({i for c in centres for i in self.tree.query_ball_point(c, reach)})
        if not idx:
            return 0.0
        return max(0.0, float(solid.depth(self.points[idx]).max()))


def _slide(thing: _Thing, holder: _Holder, direction: np.ndarray, reach: float,
           limit: float, step: float = 0.002) -> tuple[_Thing, float] | None:
    """``thing`` moved along ``direction`` by the least multiple of ``step`` (up to ``limit``)
    that leaves no holder point deeper than :data:`HOLDER_DEPTH_M` inside it, and that
    distance; None when none does."""
    for k in range(round(limit / step) + 1):
        moved = thing.moved(direction * (k * step)) if k else thing
        if holder.depth(moved.solid, reach) <= HOLDER_DEPTH_M:
            return moved, k * step
    return None


def _one_hand(hold: Hold, p: PropParams, palm: PalmFrame, holder: _Holder) -> _Thing | None:
    n = palm.normal
    if hold.kind == "phone":
        # On the palm along the fingers, the screen away from it (looked at, or at the ear).
        axes = _frame(n, palm.fingers)
        t = p.size[2]
        thing = _phone(p, palm.centre + n * (t / 2 + 0.001) + palm.fingers * 0.02, axes)
        reach = 0.12
    else:
        # Upright but for the tilt that puts the fingers round it (at most MAX_CUP_TILT_DEG),
        # its side in the palm; on the palm when it faces up, held by the rim when down.
        up = np.array([0.0, 0.0, 1.0])
        axis = _unit(up - palm.fingers * (up @ palm.fingers))
        if axis @ up < np.cos(np.radians(MAX_CUP_TILT_DEG)):
            return None
        r, h = p.size[0] / 2, p.size[1] / 2
        facing = float(n @ axis)
        if abs(facing) > 0.6:
            n = axis * np.sign(facing)
            centre = palm.centre + n * (h + 0.001)
            handle = palm.thumb
        else:
            n = _unit(n - axis * facing)
            centre = palm.centre + n * (r + 0.001) - axis * 0.01
            handle = n  # across the mug from the palm, where the fingers do not reach
        handle = Rotation.from_rotvec(axis * p.angle).apply(_unit(handle - axis * (handle @ axis)))
        frame = np.stack([handle, np.cross(axis, handle), axis])
        # Higher or lower in the hand, the first height where the fingers and thumb clear it.
        for drop in ((0.0, -0.015, 0.01, -0.03) if abs(facing) <= 0.6 else (0.0,)):
            found = _slide(_cup(p, centre + axis * drop, frame), holder, n, 0.15, MAX_GAP_M)
            if found is not None:
                return found[0]
        return None
    found = _slide(thing, holder, n, reach, MAX_GAP_M)
    return None if found is None else found[0]


def _two_hands(hold: Hold, p: PropParams, left: PalmFrame, right: PalmFrame,
               hands: dict[str, np.ndarray], holder: _Holder, eyes: np.ndarray,
               torso: np.ndarray) -> _Thing | None:
    mid = 0.5 * (left.centre + right.centre)
    across = left.centre - right.centre
    gap = float(np.linalg.norm(across))
    across = _unit(across)
    up = np.array([0.0, 0.0, 1.0])
    if hold.kind == "box":
        if not 0.15 < gap < 0.6:
            return None
        # Carried level: its sides upright, whatever the hands' heights.
        across = _unit(across - up * (across @ up))
        lift = up
        forward = np.cross(lift, across)
        if forward @ (mid - torso) < 0:  # away from the chest (the box is symmetric)
            lift, forward = -lift, -forward
        axes = np.stack([across, forward, lift])
        # Slid ahead of the chest as far as the palms stay on its sides; as wide as the hands'
        # innermost points beside it are apart (each may press HOLDER_DEPTH_M / 2 into it); a
        # smaller box (its depth and height) where fingers turned in leave less room.
        for scale in (1.0, 0.75, 0.55):
            depth, height = p.size[1] * scale, p.size[2] * scale
            for ahead in np.arange(0.0, depth / 2 - 0.03 + 1e-9, 0.01):
                centre = mid + forward * ahead
                sides = []
                for points, sign in ((hands["left"], 1.0), (hands["right"], -1.0)):
                    rel = points - centre
                    beside = (np.abs(rel @ forward) < depth / 2) & (
                        np.abs(rel @ lift) < height / 2)
                    x = rel[beside] @ across
                    if len(x) < MIN_HAND_POINTS:  # that hand is not at the box's side
                        break
                    sides.append(x.min() if sign > 0 else x.max())
                if len(sides) < 2:
                    continue
                width = sides[0] - sides[1] + HOLDER_DEPTH_M
                if width < max(MIN_BOX_M, 0.5 * depth):  # a box, not a slab
                    continue
                thing = _box(p, centre + across * (0.5 * (sides[0] + sides[1])), axes, width,
                             scale)
                if holder.depth(thing.solid, 0.6) <= HOLDER_DEPTH_M:
                    return thing
        return None
    look = _unit(eyes - mid)
    if hold.kind == "book":
        # Resting on both palms, the pages to the eyes, the spine between the hands.
        face = _unit(left.normal + right.normal)
        if face @ look < 0.2:
            face = look
        axes = _frame(face, up)
        axes = np.stack([across - face * (across @ face), axes[1], face])
        axes[0] = _unit(axes[0])
        axes[1] = np.cross(axes[2], axes[0])
        width = float(np.clip(gap / 2 + 0.04, p.size[0], 0.2)) if p.open else p.size[0]
        # The spine behind the palms, so the halves rising to the fore edges rest on them.
        spine = mid - face * (np.tan(p.angle) * gap / 2 if p.open else 0.0)
        thing = _book(p, spine + face * 0.001, axes, width)
        found = _slide(thing, holder, face, 0.4, 0.04)
        return None if found is None else found[0]
    # A phone held out to take a photo or read: on the palm that faces the eyes most, the
    # screen to them, the other hand beside it.
    for palm in sorted((left, right), key=lambda palm: -float(palm.normal @ look)):
        side = "left" if palm is left else "right"
        thing = _one_hand(Hold("phone", side, "palm"), p, palm, holder)
        if thing is not None:
            return thing
    return None


def build_props(props: dict[str, PropParams], holds: list[Hold], heads: dict[str, np.ndarray],
                vertices: np.ndarray, hand_masks: dict[str, np.ndarray],
                holder_points: np.ndarray, eyes: np.ndarray, torso: np.ndarray,
                ) -> tuple[list[MeshPart], list[dict]]:
    """Step two: the meshes (role "prop") of the things ``holds`` names on one posed body, and
    their scene-JSON records (:func:`prop_record`); draws nothing. ``heads``: posed bone heads
    by Anny label; ``vertices`` (V, 3) the posed body; ``hand_masks`` "left"/"right" -> (V,)
    bool; ``holder_points`` (N, 3) the body's, garments' and hair's points; ``eyes`` (3,) between
    the eyes; ``torso`` (3,) the chest. A thing that cannot be held (see the module doc) is left
    out."""
    holder = _Holder(np.asarray(holder_points, dtype=float))
    palms = {side: palm_frame(heads, vertices, hand_masks[side], side) for side in ("left", "right")
             if any(h.hand in (side, "both") for h in holds)}
    hands = {side: np.asarray(vertices[mask], dtype=float) for side, mask in hand_masks.items()}
    parts: list[MeshPart] = []
    records: list[dict] = []
    for hold in holds:
        p = props[hold.kind]
        if hold.hand == "both":
            thing = _two_hands(hold, p, palms["left"], palms["right"], hands, holder, eyes,
                               torso)
        else:
            thing = _one_hand(hold, p, palms[hold.hand], holder)
            if thing is not None and hold.how == "ear" and not at_ear(
                    thing.solid.boxes[0][0], heads, hold.hand):
                thing = None
        if thing is None:
            continue
        for name, v, f, material in thing.pieces:
            parts.append(MeshPart(role="prop", vertices=v.astype(np.float32),
                                  faces=f.astype(np.int32), uv=_planar_uv(v, f),
                                  material=material, name=name))
        records.append(prop_record(hold, p))
    return parts, records


def at_ear(centre: np.ndarray, heads: dict[str, np.ndarray], hand: str) -> bool:
    """Whether a phone centred at ``centre`` (3,) in the ``hand`` ("left" or "right") is beside
    the head, as at that hand's ear: at least :data:`EAR_BESIDE_M` to that side of the eyes'
    midpoint (a hand across the face holds it at the other cheek) and at most
    :data:`EAR_AHEAD_M` ahead of it, across the floor. The sides are along the eyes' line (the posed bone heads
    ``heads`` "eye.L", "eye.R"), ahead is across it towards the face (away from the head
    bone's head, at the top of the neck)."""
    eyes = 0.5 * (heads["eye.L"] + heads["eye.R"])
    side = np.r_[(heads["eye.L"] - heads["eye.R"])[:2], 0.0]
    side = _unit(side)
    forward = np.cross(side, np.array([0.0, 0.0, 1.0]))
    if forward @ (eyes - heads["head"]) < 0:
        forward = -forward
    rel = np.asarray(centre, float) - eyes
    beside = (rel @ side) * (1.0 if hand == "left" else -1.0)
    return bool(beside >= EAR_BESIDE_M and rel @ forward <= EAR_AHEAD_M)


def prop_record(hold: Hold, p: PropParams) -> dict:
    """A held thing's scene-JSON record: kind, hand ("left", "right", "both"), how it is held,
    the fingers' grip, its drawn size (m) and whether a book is open (the world centre is added
    when the person is placed)."""
    out = {"kind": hold.kind, "hand": hold.hand, "grip": GRIP[hold.kind][0], "how": hold.how,
           "size_m": [round(float(s), 4) for s in p.size]}
    if hold.kind == "book":
        out["open"] = bool(p.open)
    return out


def _planar_uv(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    return np.stack([v[f][..., 0] + v[f][..., 1], v[f][..., 2]], -1).astype(np.float32)
