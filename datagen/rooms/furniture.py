"""Parametric furniture and decor: each generator draws random dimensions, proportions and parts
and returns a :class:`Piece` in its local frame.

Local frame: x = width (left-right, centred), y = depth with the *front* at +y (the side a
user faces; back at -y, against a wall), z up from the floor (0). The placer rotates +y to the
direction the piece faces.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.rooms import palettes as pal
from datagen.rooms.geometry import MeshBuilder, rotation_x, rotation_z
from datagen.spec import Material


@dataclasses.dataclass
class LocalSeat:
    x: float
    y: float
    z: float
    yaw: float  # local facing angle; 0 = facing the piece's front (+y)
    width: float
    depth: float


@dataclasses.dataclass
class LocalLight:
    """A light carried by a piece (lamp bulb); energy in watts; colour filled in later."""

    x: float
    y: float
    z: float
    energy: float
    radius: float


@dataclasses.dataclass
class Piece:
    category: str
    mesh: MeshBuilder
    materials: list[Material]
    size: tuple[float, float, float]  # width, depth, height of the local bounding box
    seats: list[LocalSeat] = dataclasses.field(default_factory=list)
    lights: list[LocalLight] = dataclasses.field(default_factory=list)
    collides: bool = True
    top: float | None = None  # height of a surface things can stand on

    def __post_init__(self) -> None:
        # The footprint the placer uses is the mesh's true bounding box, centred in x and y
        # (generators may draw parts a little outside their nominal size).
        v, _, _ = self.mesh.arrays()
        lo, hi = v.min(axis=0), v.max(axis=0)
        # Pieces hanging from the ceiling are drawn below z = 0: lift them to start at 0.
        shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -min(lo[2], 0.0)])
        if np.abs(shift).max() > 0:
            self.mesh.translate(shift)
            for s in self.seats:
                s.x, s.y, s.z = s.x + shift[0], s.y + shift[1], s.z + shift[2]
            for light in self.lights:
                light.x, light.y, light.z = light.x + shift[0], light.y + shift[1], light.z + shift[2]
        self.size = (float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] + shift[2]))


@dataclasses.dataclass
class Style:
    """A room's shared materials, so its furniture matches."""

    wood: Material
    wood2: Material
    fabric: Material
    fabric2: Material
    metal: Material
    accent: Material

    @staticmethod
    def sample(rng: np.random.Generator) -> Style:
        return Style(wood=pal.wood(rng), wood2=pal.wood(rng), fabric=pal.fabric(rng),
                     fabric2=pal.fabric(rng), metal=pal.metal(rng, ("steel", "black", "brass",
                                                                    "chrome")),
                     accent=pal.plastic(rng))


def _u(rng, lo, hi) -> float:
    return float(rng.uniform(lo, hi))


def _legs(b: MeshBuilder, w: float, d: float, h: float, inset: float, r: float, slot: int,
          round_legs: bool = True) -> None:
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = sx * (w / 2 - inset), sy * (d / 2 - inset)
            if round_legs:
                b.frustum((x, y, 0), r * 0.8, r, h, slot, 10)
            else:
                b.box((x - r, y - r, 0), (x + r, y + r, h), slot)


def sofa(rng, style: Style, seats: int | None = None) -> Piece:
    n = int(rng.integers(2, 4)) if seats is None else seats
    cushion_w = _u(rng, 0.55, 0.7)
    arm = _u(rng, 0.1, 0.25)
    w = n * cushion_w + 2 * arm
    d = _u(rng, 0.82, 1.0)
    seat_h = _u(rng, 0.4, 0.47)
    back_h = _u(rng, 0.72, 0.92)
    arm_h = _u(rng, 0.52, 0.68)
    leg_h = _u(rng, 0.05, 0.16)
    back_t = _u(rng, 0.15, 0.25)
    ch = _u(rng, 0.02, 0.05)
    b = MeshBuilder()
    b.cushion((-w / 2, -d / 2, leg_h), (w / 2, d / 2, seat_h - 0.12), ch, 0)
    b.cushion((-w / 2 + arm, -d / 2, leg_h), (w / 2 - arm, -d / 2 + back_t, back_h), ch, 0)
    for sx in (-1, 1):
        x0 = sx * w / 2
        b.cushion((min(x0, x0 - sx * arm), -d / 2, leg_h), (max(x0, x0 - sx * arm), d / 2, arm_h), ch, 0)
    seats_out = []
    for i in range(n):
        x0 = -w / 2 + arm + i * cushion_w
        b.cushion((x0 + 0.005, -d / 2 + back_t, seat_h - 0.13), (x0 + cushion_w - 0.005, d / 2 - 0.01, seat_h),
                  0.04, 1)
        b.cushion((x0 + 0.01, -d / 2 + back_t - 0.02, seat_h), (x0 + cushion_w - 0.01, -d / 2 + back_t + 0.16,
                                                             back_h - 0.03), 0.05, 1)
        seats_out.append(LocalSeat(x0 + cushion_w / 2, (back_t + 0.16 + d / 2 - d / 2) / 2, seat_h, 0.0,
                                   cushion_w, d - back_t - 0.16))
    _legs(b, w, d, leg_h, 0.06, 0.025, 2, rng.random() < 0.5)
    for s in seats_out:
        s.y = (-d / 2 + back_t + 0.16 + d / 2) / 2
    if rng.random() < 0.6:  # throw pillows
        for sx in (-1, 1):
            x = sx * (w / 2 - arm - 0.2)
            b.cushion((x - 0.2, -d / 2 + back_t + 0.1, seat_h), (x + 0.2, -d / 2 + back_t + 0.22, seat_h + 0.38),
                      0.05, 3)
    fabric = style.fabric
    return Piece("sofa", b, [fabric, fabric, style.metal if rng.random() < 0.5 else style.wood,
                             pal.fabric(rng)], (w, d, back_h), seats_out)


def armchair(rng, style: Style) -> Piece:
    p = sofa(rng, style, seats=1)
    p.category = "armchair"
    p.materials[0] = p.materials[1] = style.fabric2 if rng.random() < 0.6 else style.fabric
    return p


def chair(rng, style: Style, dining: bool = True) -> Piece:
    sw, sd = _u(rng, 0.42, 0.5), _u(rng, 0.42, 0.5)
    sh = _u(rng, 0.43, 0.48)
    back = _u(rng, 0.35, 0.5)
    t = _u(rng, 0.025, 0.05)
    b = MeshBuilder()
    r = _u(rng, 0.015, 0.025)
    upholstered = rng.random() < 0.4
    _legs(b, sw, sd, sh - t, 0.03, r, 0, rng.random() < 0.5)
    if upholstered:
        b.cushion((-sw / 2, -sd / 2, sh - t - 0.02), (sw / 2, sd / 2, sh), 0.02, 1)
    else:
        b.box((-sw / 2, -sd / 2, sh - t), (sw / 2, sd / 2, sh), 0)
    # Back posts and either a panel or slats.
    for sx in (-1, 1):
        x = sx * (sw / 2 - 0.03)
        b.box((x - r, -sd / 2 + 0.01, sh), (x + r, -sd / 2 + 0.01 + 2 * r, sh + back), 0)
    if rng.random() < 0.5:
        b.box((-sw / 2 + 0.03, -sd / 2 + 0.005, sh + back * 0.45), (sw / 2 - 0.03, -sd / 2 + 0.03, sh + back),
              1 if upholstered else 0)
    else:
        for k in range(int(rng.integers(2, 5))):
            z = sh + back * (0.3 + 0.65 * k / 4)
            b.box((-sw / 2 + 0.03, -sd / 2 + 0.01, z), (sw / 2 - 0.03, -sd / 2 + 0.03, z + 0.04), 0)
    mat = style.wood if rng.random() < 0.7 else style.metal
    return Piece("chair", b, [mat, style.fabric2], (sw, sd, sh + back),
                 [LocalSeat(0.0, 0.02, sh, 0.0, sw, sd - 0.05)])


def office_chair(rng, style: Style) -> Piece:
    sh = _u(rng, 0.45, 0.52)
    sw, sd = _u(rng, 0.46, 0.52), _u(rng, 0.44, 0.5)
    back = _u(rng, 0.45, 0.65)
    b = MeshBuilder()
    for k in range(5):
        a = 2 * np.pi * k / 5
        tip = np.array([0.3 * np.cos(a), 0.3 * np.sin(a), 0.06])
        b.rod((0, 0, 0.08), tip, 0.018, 0, 6)
        b.ellipsoid((tip[0], tip[1], 0.03), (0.03, 0.03, 0.03), 0)
    b.cylinder((0, 0, 0.06), 0.025, sh - 0.14, 0, 10)
    b.cushion((-sw / 2, -sd / 2, sh - 0.09), (sw / 2, sd / 2, sh), 0.03, 1)
    b.box((-0.03, -sd / 2 - 0.02, sh - 0.08), (0.03, -sd / 2 + 0.02, sh + 0.15), 0)
    b.cushion((-sw / 2 + 0.02, -sd / 2 - 0.06, sh + 0.1), (sw / 2 - 0.02, -sd / 2, sh + back), 0.03, 1)
    if rng.random() < 0.6:
        for sx in (-1, 1):
            x = sx * (sw / 2 + 0.02)
            b.box((x - 0.015, -0.05, sh - 0.05), (x + 0.015, 0.0, sh + 0.18), 0)
            b.box((x - 0.03, -0.15, sh + 0.18), (x + 0.03, 0.12, sh + 0.21), 0)
    return Piece("chair", b, [pal.metal(rng, ("black", "steel")), style.fabric2 if rng.random() < 0.5
                              else pal.fabric(rng, "plain", ("black", "charcoal", "grey", "navy"))],
                 (0.6, 0.6, sh + back), [LocalSeat(0.0, 0.02, sh, 0.0, sw, sd - 0.05)])


def dining_table(rng, style: Style, length: float, width: float, round_top: bool = False) -> Piece:
    h = _u(rng, 0.73, 0.77)
    t = _u(rng, 0.025, 0.05)
    b = MeshBuilder()
    if round_top:
        b.cylinder((0, 0, h - t), length / 2, t, 0, 28)
        b.cylinder((0, 0, 0), 0.05, h - t, 1, 12)
        b.cylinder((0, 0, 0), length * 0.22, 0.03, 1, 20)
        width = length
    else:
        b.box((-length / 2, -width / 2, h - t), (length / 2, width / 2, h), 0)
        b.box((-length / 2 + 0.06, -width / 2 + 0.06, h - t - 0.08), (length / 2 - 0.06, width / 2 - 0.06, h - t), 1)
        _legs(b, length, width, h - t, 0.07, _u(rng, 0.025, 0.045), 1, rng.random() < 0.5)
    top = style.wood if rng.random() < 0.7 else pal.marble(rng)
    return Piece("dining_table", b, [top, style.wood if rng.random() < 0.6 else style.metal],
                 (length, width, h), top=h)


def coffee_table(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 0.8, 1.3), _u(rng, 0.45, 0.7), _u(rng, 0.32, 0.45)
    b = MeshBuilder()
    kind = rng.random()
    if kind < 0.3:  # round
        b.cylinder((0, 0, h - 0.03), d / 2, 0.03, 0, 24)
        b.cylinder((0, 0, 0), d * 0.3, h - 0.03, 1, 16)
        w = d
    else:
        b.box((-w / 2, -d / 2, h - 0.03), (w / 2, d / 2, h), 0)
        _legs(b, w, d, h - 0.03, 0.04, 0.02, 1, kind < 0.6)
        if rng.random() < 0.5:
            b.box((-w / 2 + 0.04, -d / 2 + 0.04, 0.1), (w / 2 - 0.04, d / 2 - 0.04, 0.12), 0)
    top = [style.wood, pal.glass(rng, 0.05), pal.marble(rng)][int(rng.integers(3))]
    return Piece("coffee_table", b, [top, style.metal if rng.random() < 0.5 else style.wood], (w, d, h), top=h)


def desk(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 1.1, 1.6), _u(rng, 0.6, 0.75), _u(rng, 0.72, 0.76)
    b = MeshBuilder()
    b.box((-w / 2, -d / 2, h - 0.03), (w / 2, d / 2, h), 0)
    if rng.random() < 0.5:  # side panels
        b.box((-w / 2, -d / 2 + 0.02, 0), (-w / 2 + 0.025, d / 2 - 0.02, h - 0.03), 0)
        b.box((w / 2 - 0.025, -d / 2 + 0.02, 0), (w / 2, d / 2 - 0.02, h - 0.03), 0)
    else:
        _legs(b, w, d, h - 0.03, 0.04, 0.02, 1, False)
    if rng.random() < 0.5:  # drawer unit
        x0 = w / 2 - 0.45
        b.box((x0, -d / 2 + 0.05, 0.05), (x0 + 0.4, d / 2 - 0.05, h - 0.05), 0)
        for k in range(3):
            z = 0.08 + k * (h - 0.15) / 3
            b.box((x0 + 0.02, d / 2 - 0.05, z), (x0 + 0.38, d / 2 - 0.035, z + (h - 0.15) / 3 - 0.02), 0)
    # Monitor, keyboard.
    mw = _u(rng, 0.5, 0.7)
    b.box((-0.1, -d / 2 + 0.1, h), (0.1, -d / 2 + 0.25, h + 0.015), 2)
    b.box((-0.02, -d / 2 + 0.12, h), (0.02, -d / 2 + 0.15, h + 0.2), 2)
    b.box((-mw / 2, -d / 2 + 0.1, h + 0.12), (mw / 2, -d / 2 + 0.125, h + 0.12 + mw * 0.58), 2)
    b.box((-mw / 2 + 0.01, -d / 2 + 0.125, h + 0.13), (mw / 2 - 0.01, -d / 2 + 0.128, h + 0.11 + mw * 0.58), 3)
    b.box((-0.22, 0.0, h), (0.22, 0.14, h + 0.02), 2)
    on = rng.random() < 0.5
    return Piece("desk", b, [style.wood, style.metal, pal.plastic(rng, (0.02, 0.02, 0.02)), pal.screen(rng, on)],
                 (w, d, h + 0.12 + mw * 0.58), top=h)


def bed(rng, style: Style, double: bool = True) -> Piece:
    w = _u(rng, 1.4, 1.8) if double else _u(rng, 0.9, 1.1)
    length = _u(rng, 2.0, 2.15)
    frame_h = _u(rng, 0.2, 0.35)
    mat_h = _u(rng, 0.18, 0.26)
    head_h = _u(rng, 0.85, 1.2)
    b = MeshBuilder()
    b.box((-w / 2, -length / 2, 0.0), (w / 2, length / 2, frame_h), 0)
    b.box((-w / 2, -length / 2, 0.0), (w / 2, -length / 2 + 0.06, head_h), 0 if rng.random() < 0.5 else 3)
    top = frame_h + mat_h
    b.cushion((-w / 2 + 0.03, -length / 2 + 0.06, frame_h), (w / 2 - 0.03, length / 2 - 0.03, top), 0.04, 1)
    # Duvet over most of the mattress, hanging over the sides.
    b.cushion((-w / 2 - 0.01, -length / 2 + 0.55, frame_h + mat_h * 0.5), (w / 2 + 0.01, length / 2 - 0.02, top + 0.07),
              0.035, 2)
    n_pillows = 2 if double else 1
    pw = (w - 0.15) / n_pillows
    for i in range(n_pillows):
        x0 = -w / 2 + 0.075 + i * pw
        b.cushion((x0 + 0.02, -length / 2 + 0.1, top), (x0 + pw - 0.02, -length / 2 + 0.45, top + 0.15), 0.06, 1)
    seat_depth = 0.45
    seats = [LocalSeat(sx * (w / 2 - seat_depth / 2), 0.25, top, sx * np.pi / 2, 0.8, seat_depth)
             for sx in (-1, 1)]
    # A sitter on the bed's edge faces outwards: local yaw +-90 deg from the bed's front.
    for s in seats:
        s.yaw = -np.pi / 2 if s.x > 0 else np.pi / 2
    return Piece("bed", b, [style.wood, pal.fabric(rng, "plain", ("white", "cream", "grey")),
                            pal.fabric(rng), style.fabric], (w, length, head_h), seats)


def nightstand(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 0.4, 0.55), _u(rng, 0.35, 0.45), _u(rng, 0.45, 0.6)
    b = MeshBuilder()
    b.box((-w / 2, -d / 2, 0.05), (w / 2, d / 2, h), 0)
    _legs(b, w, d, 0.05, 0.03, 0.015, 1, True)
    for k in range(int(rng.integers(1, 3))):
        z0 = 0.08 + k * (h - 0.12) / 2
        b.box((-w / 2 + 0.02, d / 2, z0), (w / 2 - 0.02, d / 2 + 0.015, z0 + (h - 0.12) / 2 - 0.03), 0)
        b.box((-0.04, d / 2 + 0.015, z0 + 0.08), (0.04, d / 2 + 0.03, z0 + 0.1), 1)
    return Piece("nightstand", b, [style.wood, style.metal], (w, d + 0.03, h), top=h)


def _doors(b: MeshBuilder, w: float, d: float, z0: float, z1: float, n: int, slot: int,
           handle_slot: int, drawers: bool = False) -> None:
    gap = 0.004
    for i in range(n):
        x0 = -w / 2 + i * w / n + gap
        x1 = -w / 2 + (i + 1) * w / n - gap
        if drawers:
            b.box((x0, d / 2, z0 + gap), (x1, d / 2 + 0.018, z1 - gap), slot)
            xc = (x0 + x1) / 2
            b.box((xc - 0.06, d / 2 + 0.018, (z0 + z1) / 2 - 0.008), (xc + 0.06, d / 2 + 0.035, (z0 + z1) / 2 + 0.008),
                  handle_slot)
        else:
            b.box((x0, d / 2, z0 + gap), (x1, d / 2 + 0.018, z1 - gap), slot)
            hx = x1 - 0.04 if i % 2 == 0 else x0 + 0.04
            zc = z0 + 0.55 * (z1 - z0) if z1 - z0 > 1.2 else (z1 - 0.08)
            b.box((hx - 0.008, d / 2 + 0.018, zc - 0.1), (hx + 0.008, d / 2 + 0.035, zc + 0.1), handle_slot)


def wardrobe(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 0.9, 2.0), _u(rng, 0.55, 0.62), _u(rng, 1.9, 2.25)
    b = MeshBuilder()
    b.box((-w / 2, -d / 2, 0.0), (w / 2, d / 2, h), 0)
    n = max(2, round(w / 0.5))
    _doors(b, w, d, 0.08, h - 0.02, n, 1, 2)
    doors = style.wood if rng.random() < 0.5 else pal.paint(rng)
    return Piece("wardrobe", b, [style.wood, doors, style.metal], (w, d + 0.035, h))


def bookshelf(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 0.6, 1.6), _u(rng, 0.28, 0.38), _u(rng, 1.2, 2.1)
    t = 0.02
    b = MeshBuilder()
    b.box((-w / 2, -d / 2, 0), (-w / 2 + t, d / 2, h), 0)
    b.box((w / 2 - t, -d / 2, 0), (w / 2, d / 2, h), 0)
    b.box((-w / 2, -d / 2, 0), (w / 2, -d / 2 + 0.01, h), 0)
    shelves = max(3, int(h / 0.36))
    gap = h / shelves
    n_colours = 5
    for k in range(shelves + 1):
        z = min(k * gap, h - t)
        b.box((-w / 2 + t, -d / 2, z), (w / 2 - t, d / 2, z + t), 0)
        if k == shelves:
            break
        x = -w / 2 + t + 0.01
        end = w / 2 - t - 0.01
        while x < end - 0.03:
            if rng.random() < 0.12:  # a gap on the shelf
                x += _u(rng, 0.05, 0.2)
                continue
            bw = _u(rng, 0.018, 0.05)
            if x + bw > end:
                break
            bh = min(_u(rng, 0.6, 0.92) * (gap - t), gap - t - 0.01)
            bd = _u(rng, 0.6, 0.9) * (d - 0.02)
            b.box((x, d / 2 - 0.005 - bd, z + t), (x + bw, d / 2 - 0.005, z + t + bh), 1 + int(rng.integers(n_colours)))
            x += bw + 0.001
    books = [pal.fabric(rng, "plain") if rng.random() < 0.5 else pal.plastic(rng, glossy=False)
             for _ in range(n_colours)]
    return Piece("bookshelf", b, [style.wood, *books], (w, d, h))


def cabinet(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 0.8, 1.8), _u(rng, 0.4, 0.5), _u(rng, 0.65, 0.9)
    leg = _u(rng, 0.0, 0.15)
    b = MeshBuilder()
    b.box((-w / 2, -d / 2, leg + 0.0), (w / 2, d / 2, h), 0)
    if leg > 0.03:
        _legs(b, w, d, leg, 0.05, 0.015, 2, True)
    n = max(2, round(w / 0.45))
    _doors(b, w, d, leg, h - 0.02, n, 1, 2, drawers=rng.random() < 0.4)
    return Piece("cabinet", b, [style.wood, style.wood2 if rng.random() < 0.5 else style.wood, style.metal],
                 (w, d + 0.035, h), top=h)


def kitchen_counter(rng, style: Style, length: float, sink: bool, cooktop: bool, uppers: bool,
                    counter: Material) -> Piece:
    d, h = _u(rng, 0.6, 0.65), _u(rng, 0.88, 0.92)
    b = MeshBuilder()
    plinth = 0.1
    b.box((-length / 2, -d / 2, 0), (length / 2, d / 2 - 0.06, plinth), 0)
    b.box((-length / 2, -d / 2, plinth), (length / 2, d / 2 - 0.02, h - 0.04), 0)
    b.box((-length / 2, -d / 2, h - 0.04), (length / 2, d / 2, h), 3)
    units = max(1, round(length / 0.6))
    uw = length / units
    oven_unit = int(rng.integers(units)) if cooktop else -1
    sink_unit = (oven_unit + 1 + int(rng.integers(max(units - 1, 1)))) % units if sink and units > 1 else -1
    for i in range(units):
        x0 = -length / 2 + i * uw
        sub = MeshBuilder()
        if i == oven_unit:
            sub.box((x0 + 0.01, d / 2 - 0.02, plinth + 0.12), (x0 + uw - 0.01, d / 2, h - 0.2), 4)
            sub.box((x0 + 0.06, d / 2, plinth + 0.2), (x0 + uw - 0.06, d / 2 + 0.005, h - 0.3), 5)
            sub.box((x0 + 0.08, d / 2 + 0.005, h - 0.27), (x0 + uw - 0.08, d / 2 + 0.03, h - 0.25), 2)
            # Cooktop: black glass with four burner rings.
            sub.box((x0 + 0.04, -d / 2 + 0.06, h), (x0 + uw - 0.04, d / 2 - 0.06, h + 0.006), 5)
            for bx in (0.3, 0.7):
                for by in (0.3, 0.7):
                    sub.cylinder((x0 + bx * uw, -d / 2 + by * d, h + 0.006), 0.08 if bx < 0.5 else 0.06,
                                 0.002, 2, 16)
        else:
            drawers = rng.random() < 0.35
            if drawers:
                for k in range(3):
                    z0 = plinth + k * (h - 0.04 - plinth) / 3
                    _doors(sub, uw, d - 0.02, z0, z0 + (h - 0.04 - plinth) / 3, 1, 1, 2, drawers=True)
            else:
                _doors(sub, uw, d - 0.02, plinth, h - 0.04, 1 if uw < 0.5 else 2, 1, 2)
            v, f, s = sub.arrays()
            sub = MeshBuilder()
            sub.add(v + [x0 + uw / 2, -0.01, 0], f, s)
        if i == sink_unit:
            sx0 = x0 + 0.08
            sx1 = x0 + uw - 0.08
            y0, y1 = -d / 2 + 0.1, d / 2 - 0.08
            # A basin rim standing proud of the worktop and a tap.
            sub.box((sx0, y0, h), (sx1, y0 + 0.02, h + 0.01), 2)
            sub.box((sx0, y1 - 0.02, h), (sx1, y1, h + 0.01), 2)
            sub.box((sx0, y0, h), (sx0 + 0.02, y1, h + 0.01), 2)
            sub.box((sx1 - 0.02, y0, h), (sx1, y1, h + 0.01), 2)
            sub.box((sx0 + 0.02, y0 + 0.02, h + 0.001), (sx1 - 0.02, y1 - 0.02, h + 0.004), 6)
            xc = (sx0 + sx1) / 2
            sub.cylinder((xc, -d / 2 + 0.05, h), 0.02, 0.28, 2, 10)
            sub.rod((xc, -d / 2 + 0.05, h + 0.28), (xc, -d / 2 + 0.25, h + 0.24), 0.012, 2, 8)
        b.extend(sub)
    # Small appliances on the worktop, on units without sink or hob.
    free_units = [i for i in range(units) if i not in (oven_unit, sink_unit)]
    rng.shuffle(free_units)
    for i in free_units[:int(rng.integers(0, 3))]:
        x0 = -length / 2 + i * uw + uw / 2
        if rng.random() < 0.5 and uw >= 0.5:  # microwave
            mw, md, mh = min(0.48, uw - 0.04), 0.36, 0.28
            b.box((x0 - mw / 2, -d / 2 + 0.04, h), (x0 + mw / 2, -d / 2 + 0.04 + md, h + mh), 5)
            b.box((x0 - mw / 2 + 0.03, -d / 2 + 0.04 + md, h + 0.04),
                  (x0 + mw / 2 - 0.12, -d / 2 + 0.045 + md, h + mh - 0.04), 2)
        else:  # kettle
            b.frustum((x0, -d / 2 + 0.2, h), 0.09, 0.065, 0.2, 2, 16)
            b.rod((x0 + 0.07, -d / 2 + 0.2, h + 0.05), (x0 + 0.11, -d / 2 + 0.2, h + 0.17), 0.012, 5, 6)
    top_h = h
    height = h
    if uppers:
        z0, z1 = h + _u(rng, 0.5, 0.6), min(h + 1.3, 2.3)
        ud = _u(rng, 0.32, 0.36)
        b.box((-length / 2, -d / 2, z0), (length / 2, -d / 2 + ud, z1), 0)
        n = max(1, round(length / 0.5))
        sub = MeshBuilder()
        _doors(sub, length, ud, z0, z1, n, 1, 2)
        v, f, s_ = sub.arrays()
        # _doors puts the fronts on a body centred at y = 0; move them to the uppers' front.
        b.add(v + [0.0, -d / 2 + ud / 2, 0.0], f, s_)
        height = z1
    front = pal.paint(rng, accent=True) if rng.random() < 0.5 else style.wood
    mats = [pal.paint(rng), front, pal.metal(rng, ("steel", "chrome", "black", "brass")), counter,
            pal.metal(rng, ("steel", "black")), pal.plastic(rng, (0.01, 0.01, 0.012)),
            pal.metal(rng, ("steel", "chrome"))]
    return Piece("kitchen_counter", b, mats, (length, d + 0.035, height), top=top_h)


def fridge(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 0.6, 0.75), _u(rng, 0.62, 0.7), _u(rng, 1.75, 2.0)
    b = MeshBuilder()
    b.cushion((-w / 2, -d / 2, 0.01), (w / 2, d / 2, h), 0.015, 0)
    split = h * _u(rng, 0.55, 0.68)
    b.box((-w / 2 + 0.005, d / 2, 0.05), (w / 2 - 0.005, d / 2 + 0.03, split - 0.005), 0)
    b.box((-w / 2 + 0.005, d / 2, split + 0.005), (w / 2 - 0.005, d / 2 + 0.03, h - 0.01), 0)
    hx = w / 2 - 0.06
    b.box((hx - 0.012, d / 2 + 0.03, split - 0.45), (hx + 0.012, d / 2 + 0.06, split - 0.1), 1)
    b.box((hx - 0.012, d / 2 + 0.03, split + 0.1), (hx + 0.012, d / 2 + 0.06, split + 0.4), 1)
    body = pal.metal(rng, ("steel", "white", "black")) if rng.random() < 0.6 else pal.plastic(rng, (0.8, 0.8, 0.8))
    return Piece("fridge", b, [body, pal.metal(rng, ("steel", "chrome"))], (w, d + 0.06, h))


def tv_stand(rng, style: Style) -> Piece:
    w, d, h = _u(rng, 1.2, 2.0), _u(rng, 0.35, 0.45), _u(rng, 0.4, 0.55)
    b = MeshBuilder()
    b.box((-w / 2, -d / 2, 0.06), (w / 2, d / 2, h), 0)
    _legs(b, w, d, 0.06, 0.05, 0.015, 2, True)
    _doors(b, w, d, 0.06, h - 0.02, max(2, round(w / 0.5)), 1, 2, drawers=rng.random() < 0.5)
    return Piece("tv_stand", b, [style.wood, style.wood2, style.metal], (w, d + 0.035, h), top=h)


def tv(rng, max_width: float) -> Piece:
    sw = min(_u(rng, 0.9, 1.45), max_width)
    sh = sw * 9 / 16
    b = MeshBuilder()
    b.box((-sw / 2, -0.03, 0.08), (sw / 2, 0.0, 0.08 + sh), 0)
    b.box((-sw / 2 + 0.01, 0.0, 0.09), (sw / 2 - 0.01, 0.003, 0.07 + sh), 1)
    b.box((-0.04, -0.04, 0.0), (0.04, -0.02, 0.1), 0)
    b.box((-0.18, -0.1, 0.0), (0.18, 0.06, 0.012), 0)
    return Piece("tv", b, [pal.plastic(rng, (0.015, 0.015, 0.015)), pal.screen(rng, rng.random() < 0.4)],
                 (sw, 0.16, 0.08 + sh))


def floor_lamp(rng, style: Style, lamp_power: float) -> Piece:
    h = _u(rng, 1.4, 1.75)
    r0, r1, sh = _u(rng, 0.16, 0.24), _u(rng, 0.1, 0.18), _u(rng, 0.22, 0.32)
    b = MeshBuilder()
    b.cylinder((0, 0, 0), _u(rng, 0.13, 0.18), 0.025, 0, 20)
    b.cylinder((0, 0, 0.025), 0.012, h - sh * 0.6, 0, 8)
    b.frustum((0, 0, h - sh), r0, r1, sh, 1, 20)
    colour = pal.kelvin_to_rgb(2700)
    return Piece("lamp", b, [style.metal, pal.emission(np.array(colour) * 0.9, _u(rng, 0.8, 2.0))],
                 (2 * r0, 2 * r0, h), lights=[LocalLight(0, 0, h - sh * 0.5, lamp_power, 0.05)])


def table_lamp(rng, style: Style, lamp_power: float) -> Piece:
    h = _u(rng, 0.35, 0.55)
    r0, r1, sh = _u(rng, 0.1, 0.16), _u(rng, 0.07, 0.12), _u(rng, 0.14, 0.2)
    b = MeshBuilder()
    if rng.random() < 0.5:
        b.ellipsoid((0, 0, (h - sh) * 0.45), (0.07, 0.07, (h - sh) * 0.45), 0)
    else:
        b.cylinder((0, 0, 0), 0.06, 0.02, 0, 16)
    b.cylinder((0, 0, 0.02), 0.01, h - sh * 0.6, 0, 8)
    b.frustum((0, 0, h - sh), r0, r1, sh, 1, 20)
    colour = pal.kelvin_to_rgb(2700)
    return Piece("lamp", b, [pal.ceramic(rng) if rng.random() < 0.5 else style.metal,
                             pal.emission(np.array(colour) * 0.9, _u(rng, 0.8, 2.0))],
                 (2 * r0, 2 * r0, h), lights=[LocalLight(0, 0, h - sh * 0.5, lamp_power * 0.5, 0.03)])


def plant(rng, max_height: float = 1.6) -> Piece:
    big = rng.random() < 0.6
    pr = _u(rng, 0.14, 0.24) if big else _u(rng, 0.08, 0.13)
    ph = pr * _u(rng, 1.0, 1.8)
    b = MeshBuilder()
    b.frustum((0, 0, 0), pr * 0.75, pr, ph, 0, 18)
    b.cylinder((0, 0, ph - 0.03), pr * 0.95, 0.025, 1, 18)
    leaf_len = _u(rng, 0.25, 0.5) if big else _u(rng, 0.1, 0.2)
    stem_h = min(_u(rng, 0.2, 0.8) if big else _u(rng, 0.02, 0.1), max_height - ph - leaf_len)
    if big:
        b.cylinder((0, 0, ph), 0.012, max(stem_h, 0.02), 3, 6)
    n = int(rng.integers(7, 14))
    for k in range(n):
        a = 2 * np.pi * k / n + rng.uniform(-0.3, 0.3)
        tilt = rng.uniform(0.4, 1.1)
        z = ph + max(stem_h, 0.0) * rng.uniform(0.5, 1.0)
        rot = rotation_z(a) @ rotation_x(-tilt)
        centre = np.array([0, 0, z]) + rot @ np.array([0, leaf_len / 2, 0])
        b.ellipsoid(centre, (leaf_len * 0.18, leaf_len / 2, 0.008), 2, rot, subdivisions=1)
    radius = max(pr, leaf_len * 0.95)
    return Piece("plant", b, [pal.ceramic(rng), pal.soil(rng), pal.foliage(rng), pal.wood(rng)],
                 (2 * radius, 2 * radius, ph + max(stem_h, 0) + leaf_len))


def rug(rng, w: float, d: float) -> Piece:
    b = MeshBuilder()
    b.cushion((-w / 2, -d / 2, 0.0), (w / 2, d / 2, 0.012), 0.004, 0)
    mat = pal.carpet(rng) if rng.random() < 0.4 else pal.fabric(rng, str(rng.choice(["stripes", "checks", "noise",
                                                                                     "herringbone"])))
    return Piece("rug", b, [mat], (w, d, 0.012), collides=False)


def picture(rng, max_w: float) -> Piece:
    w = min(_u(rng, 0.35, 1.1), max_w)
    hgt = w * _u(rng, 0.6, 1.4)
    f = _u(rng, 0.02, 0.05)
    b = MeshBuilder()
    b.box((-w / 2, -0.015, 0), (w / 2, 0.0, hgt), 0)
    b.box((-w / 2 + f, 0.0, f), (w / 2 - f, 0.002, hgt - f), 1)
    frame = pal.wood(rng) if rng.random() < 0.5 else pal.metal(rng, ("black", "brass", "white"))
    return Piece("picture", b, [frame, pal.artwork(rng)], (w, 0.017, hgt), collides=False)


def mirror(rng, max_w: float) -> Piece:
    w = min(_u(rng, 0.8, 2.0), max_w)
    hgt = _u(rng, 1.4, 1.9)
    b = MeshBuilder()
    b.box((-w / 2, -0.01, 0), (w / 2, 0.0, hgt), 0)
    b.box((-w / 2 + 0.01, 0.0, 0.01), (w / 2 - 0.01, 0.003, hgt - 0.01), 1)
    chrome = dataclasses.replace(pal.metal(rng, ("chrome",)), roughness=0.02)
    return Piece("mirror", b, [pal.metal(rng, ("black", "steel")), chrome], (w, 0.013, hgt), collides=False)


def curtain(rng, width: float, height: float, fabric: Material) -> Piece:
    """A pleated panel: a sine-profiled sheet with thickness, hanging from a rod."""
    folds = max(3, int(width / 0.12))
    n = folds * 6
    amp = _u(rng, 0.025, 0.045)
    x = np.linspace(-width / 2, width / 2, n + 1)
    y = amp * np.sin(np.linspace(0, 2 * np.pi * folds, n + 1))
    t = 0.006
    prof = np.concatenate([np.stack([x, y + t], 1), np.stack([x[::-1], y[::-1] - t], 1)])
    m = len(prof)
    z0, z1 = 0.01, height
    v = np.concatenate([np.c_[prof, np.full(m, z0)], np.c_[prof, np.full(m, z1)]])
    i = np.arange(m)
    j = (i + 1) % m
    side = np.concatenate([np.stack([i, j, j + m], 1), np.stack([i, j + m, i + m], 1)])
    # Caps: the profile is a thin band, fan-free triangulation pairs front and back points.
    k = np.arange(n)
    front_a, front_b = k, k + 1
    back_a, back_b = 2 * n + 1 - k, 2 * n - k
    cap = np.concatenate([np.stack([front_a, back_a, front_b], 1), np.stack([front_b, back_a, back_b], 1)])
    faces = np.concatenate([side[:, ::-1], cap, cap[:, ::-1] + m])
    b = MeshBuilder()
    b.add(v + [0, amp + t, 0], faces, 0)
    return Piece("curtain", b, [fabric], (width, 2 * (amp + t), height), collides=False)


def ceiling_light(rng, room_height: float, pendant: bool, power: float) -> Piece:
    b = MeshBuilder()
    colour = pal.kelvin_to_rgb(3000)
    if pendant:
        drop = _u(rng, 0.35, 0.7)
        r = _u(rng, 0.15, 0.3)
        b.cylinder((0, 0, -0.03), 0.06, 0.03, 0, 12)
        b.cylinder((0, 0, -drop), 0.005, drop, 0, 6)
        sh = _u(rng, 0.12, 0.25)
        b.frustum((0, 0, -drop - sh * 0.6), r, r * _u(rng, 0.2, 0.5), sh, 1, 24)
        light = LocalLight(0, 0, -drop - sh * 0.5, power, 0.06)
        size = (2 * r, 2 * r, drop + sh * 0.6)
    else:
        r = _u(rng, 0.15, 0.3)
        b.cylinder((0, 0, -0.06), r, 0.06, 1, 28)
        light = LocalLight(0, 0, -0.08, power, r * 0.8)
        size = (2 * r, 2 * r, 0.06)
    return Piece("ceiling_light", b, [pal.metal(rng, ("white", "black", "brass")),
                                      pal.emission(np.array(colour) * 0.95, _u(rng, 1.5, 4.0))],
                 size, lights=[light], collides=False)


def weight_bench(rng, style: Style) -> Piece:
    w, length, h = _u(rng, 0.28, 0.34), _u(rng, 1.1, 1.3), _u(rng, 0.42, 0.48)
    b = MeshBuilder()
    b.cushion((-w / 2, -length / 2, h - 0.07), (w / 2, length / 2, h), 0.02, 1)
    b.box((-0.03, -length / 2 + 0.1, 0.05), (0.03, length / 2 - 0.1, h - 0.07), 0)
    for sy in (-1, 1):
        y = sy * (length / 2 - 0.12)
        b.box((-0.25, y - 0.03, 0), (0.25, y + 0.03, 0.05), 0)
        b.box((-0.03, y - 0.03, 0.05), (0.03, y + 0.03, h - 0.07), 0)
    mat = pal.leather(rng)
    return Piece("bench", b, [pal.metal(rng, ("black", "steel")), mat], (0.5, length, h),
                 [LocalSeat(0.0, 0.0, h, 0.0, 0.5, w)])


def dumbbell_rack(rng) -> Piece:
    w, d, h = _u(rng, 1.0, 1.6), 0.45, _u(rng, 0.7, 0.85)
    b = MeshBuilder()
    for sx in (-1, 1):
        b.box((sx * w / 2 - 0.03, -d / 2, 0), (sx * w / 2 + 0.03, d / 2, h), 0)
    tiers = (0.35 * h, 0.75 * h)
    for k, z in enumerate(tiers):
        y = -0.08 + 0.16 * k
        b.box((-w / 2, y - 0.08, z - 0.03), (w / 2, y + 0.08, z), 0)
        n = int(w / 0.2)
        for i in range(n):
            x = -w / 2 + 0.1 + i * (w - 0.2) / max(n - 1, 1)
            r = 0.04 + 0.012 * (i % 3) + 0.02 * (1 - k)
            b.rod((x - 0.005, y - 0.12, z + r), (x - 0.005, y + 0.12, z + r), 0.015, 1, 8)
            for sy in (-1, 1):
                b.rod((x - 0.005, y + sy * 0.12, z + r), (x - 0.005, y + sy * 0.07, z + r), r, 2, 10)
    return Piece("dumbbell_rack", b, [pal.metal(rng, ("black", "steel")), pal.metal(rng, ("chrome",)),
                                      pal.plastic(rng, (0.02, 0.02, 0.02), glossy=False)], (w, d, h + 0.12))


def treadmill(rng) -> Piece:
    w, length = _u(rng, 0.75, 0.9), _u(rng, 1.7, 2.0)
    b = MeshBuilder()
    b.box((-w / 2, -length / 2, 0), (w / 2, length / 2, 0.18), 0)
    b.box((-w / 2 + 0.08, -length / 2 + 0.1, 0.18), (w / 2 - 0.08, length / 2 - 0.2, 0.19), 1)
    # Uprights and console at the back end (local -y is the wall side; the user faces -y).
    for sx in (-1, 1):
        b.rod((sx * (w / 2 - 0.04), -length / 2 + 0.3, 0.18), (sx * (w / 2 - 0.04), -length / 2 + 0.15, 1.25),
              0.025, 0, 8)
    b.box((-w / 2 + 0.02, -length / 2 + 0.05, 1.2), (w / 2 - 0.02, -length / 2 + 0.35, 1.32), 0)
    return Piece("treadmill", b, [pal.plastic(rng, (0.03, 0.03, 0.035)), pal.fabric(rng, "noise", ("black",))],
                 (w, length, 1.32))


def yoga_mat(rng) -> Piece:
    b = MeshBuilder()
    w, length = _u(rng, 0.6, 0.7), _u(rng, 1.75, 1.9)
    b.cushion((-w / 2, -length / 2, 0), (w / 2, length / 2, 0.006), 0.002, 0)
    return Piece("rug", b, [pal.plastic(rng, glossy=False)], (w, length, 0.006), collides=False)


def tabletop_item(rng, style: Style) -> Piece:
    """Small clutter for tables and cabinets: a vase, bowl, book stack, cup, candle or box."""
    kind = int(rng.integers(6))
    b = MeshBuilder()
    if kind == 0:  # vase, sometimes with flowers
        r, h = _u(rng, 0.04, 0.09), _u(rng, 0.15, 0.35)
        b.frustum((0, 0, 0), r * 0.7, r, h * 0.6, 0, 16)
        b.frustum((0, 0, h * 0.6), r, r * 0.45, h * 0.4, 0, 16)
        if rng.random() < 0.5:
            for k in range(int(rng.integers(3, 7))):
                a = rng.uniform(0, 2 * np.pi)
                tip = np.array([0.08 * np.cos(a), 0.08 * np.sin(a), h + _u(rng, 0.1, 0.25)])
                b.rod((0, 0, h * 0.8), tip, 0.003, 2, 5)
                b.ellipsoid(tip, (0.025, 0.025, 0.02), 1, subdivisions=1)
        mats = [pal.ceramic(rng), pal.plastic(rng, glossy=False), pal.foliage(rng)]
    elif kind == 1:  # bowl
        r = _u(rng, 0.08, 0.16)
        b.frustum((0, 0, 0), r * 0.45, r, r * 0.5, 0, 20)
        if rng.random() < 0.6:  # fruit
            for k in range(int(rng.integers(2, 5))):
                a = 2 * np.pi * k / 4 + rng.uniform(-0.3, 0.3)
                b.ellipsoid((r * 0.4 * np.cos(a), r * 0.4 * np.sin(a), r * 0.5 + 0.03), (0.035,) * 3, 1)
        mats = [pal.ceramic(rng), pal.plastic(rng, rng.choice([(0.5, 0.05, 0.02), (0.6, 0.4, 0.02),
                                                               (0.1, 0.35, 0.03)]))]
    elif kind == 2:  # a stack of books
        z = 0.0
        for k in range(int(rng.integers(2, 5))):
            w, d, t = _u(rng, 0.15, 0.24), _u(rng, 0.11, 0.17), _u(rng, 0.02, 0.045)
            rot = rotation_z(rng.uniform(-0.25, 0.25))
            b.oriented_box((0, 0, z + t / 2), (w, d, t), rot, k % 3)
            z += t
        mats = [pal.fabric(rng, "plain"), pal.plastic(rng, glossy=False), pal.fabric(rng, "plain")]
    elif kind == 3:  # cup or mug
        r, h = _u(rng, 0.035, 0.045), _u(rng, 0.08, 0.11)
        b.frustum((0, 0, 0), r * 0.85, r, h, 0, 16)
        b.rod((r, 0, h * 0.3), (r + 0.025, 0, h * 0.5), 0.007, 0, 6)
        b.rod((r + 0.025, 0, h * 0.5), (r, 0, h * 0.75), 0.007, 0, 6)
        mats = [pal.ceramic(rng)]
    elif kind == 4:  # candles
        for k in range(int(rng.integers(1, 4))):
            x = (k - 1) * 0.06
            b.cylinder((x, 0, 0), 0.025, _u(rng, 0.06, 0.2), 0, 12)
        mats = [pal.plastic(rng, (0.8, 0.78, 0.7), glossy=False)]
    else:  # a lidded box
        w, d, h = _u(rng, 0.1, 0.25), _u(rng, 0.08, 0.18), _u(rng, 0.05, 0.12)
        b.box((-w / 2, -d / 2, 0), (w / 2, d / 2, h), 0)
        b.box((-w / 2 - 0.005, -d / 2 - 0.005, h - 0.015), (w / 2 + 0.005, d / 2 + 0.005, h + 0.005), 1)
        mats = [style.wood, style.wood2 if rng.random() < 0.5 else pal.metal(rng, ("brass", "black"))]
    return Piece("decor", b, mats, (0.0, 0.0, 0.0))
