"""Electronics: an open laptop, a monitor on its stand, a pair of speakers, a phone, a remote
control and an articulated desk lamp. Screens face +y (the item's front)."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from datagen.rooms.clutter import materials as mat
from datagen.rooms.clutter.base import ClutterParams, chance, choose
from datagen.rooms.furniture import Style
from datagen.rooms.geometry import rotation_x
from datagen.rooms.shapes import rounded_rectangle
from datagen.spec import Material


def _slab(s, centre, size, rotation, slot, radius: float = 0.006) -> None:
    """A rounded-corner slab: ``size`` (x, y, thickness z) about ``centre``, rotated."""
    w, d, t = size
    s.prism(rounded_rectangle(w / 2, d / 2, radius, 3), -t / 2, t / 2, slot, offset=centre, rotation=rotation)


@dataclasses.dataclass(frozen=True)
class LaptopParams(ClutterParams):
    """An open laptop: base with keyboard and trackpad, the lid at ``angle`` past vertical."""

    category: ClassVar[str] = "laptop"
    width: float
    depth: float
    angle: float
    shell: Material
    screen: Material

    def parts(self, s) -> None:
        w, d, t = self.width, self.depth, 0.012
        _slab(s, (0, 0, t / 2), (w, d, t), None, 0)
        s.box((-w * 0.42, -d * 0.38, t), (w * 0.42, d * 0.1, t + 0.0008), 2)  # keyboard
        s.box((-w * 0.12, d * 0.16, t), (w * 0.12, d * 0.44, t + 0.0005), 3)  # trackpad
        rot = rotation_x(self.angle)  # lid hinged at the back edge, leaning back
        hinge = np.array([0.0, -d / 2, t])
        lid_t = 0.006
        centre = hinge + rot @ np.array([0.0, -lid_t / 2, d / 2])
        lid = rot @ rotation_x(np.pi / 2)
        _slab(s, centre, (w, d, lid_t), lid, 0)
        s.oriented_box(hinge + rot @ np.array([0.0, 0.0004, d / 2 + 0.004]),
                       (w * 0.92, 0.0008, d * 0.86), rot, 1)

    def materials(self):
        return [self.shell, self.screen, mat.matte((0.02, 0.02, 0.02)), mat.matte((0.3, 0.3, 0.32))]


def sample_laptop(rng: np.random.Generator, style: Style) -> LaptopParams:
    w = choose(rng, (0.31, 0.33, 0.36))
    return LaptopParams(width=w, depth=w * 0.69, angle=choose(rng, (0.2, 0.3, 0.4)),
                        shell=mat.metal(rng, ((0.62, 0.62, 0.64), (0.2, 0.2, 0.21), (0.05, 0.05, 0.05))),
                        screen=mat.screen_on(rng) if chance(rng, 0.5) else mat.screen_off())


@dataclasses.dataclass(frozen=True)
class MonitorParams(ClutterParams):
    """A flat monitor: thin panel with a bezel, a neck and a foot plate."""

    category: ClassVar[str] = "monitor"
    width: float
    height: float
    lift: float
    body: Material
    screen: Material

    def parts(self, s) -> None:
        w, h, z0 = self.width, self.height, self.lift
        s.cushion((-0.11, -0.11, 0.0), (0.11, 0.09, 0.012), 0.004, 0)
        s.box((-0.025, -0.07, 0.01), (0.025, -0.055, z0 + h * 0.5), 0)
        s.cushion((-w / 2, -0.055, z0), (w / 2, -0.03, z0 + h), 0.006, 0)
        s.box((-w / 2 + 0.008, -0.03, z0 + 0.012), (w / 2 - 0.008, -0.029, z0 + h - 0.008), 1)

    def materials(self):
        return [self.body, self.screen]


def sample_monitor(rng: np.random.Generator, style: Style) -> MonitorParams:
    w = choose(rng, (0.48, 0.54, 0.62))
    return MonitorParams(width=w, height=w * 0.58, lift=choose(rng, (0.08, 0.11)),
                         body=mat.matte(choose(rng, ((0.03, 0.03, 0.03), (0.7, 0.7, 0.7), (0.3, 0.3, 0.31)))),
                         screen=mat.screen_on(rng) if chance(rng, 0.6) else mat.screen_off())


@dataclasses.dataclass(frozen=True)
class SpeakersParams(ClutterParams):
    """A pair of bookshelf speakers ``gap`` apart: cabinets with a woofer and a tweeter."""

    category: ClassVar[str] = "speakers"
    width: float
    height: float
    depth: float
    gap: float
    pair: bool
    cabinet: Material
    cone: Material

    def parts(self, s) -> None:
        w, h, d = self.width, self.height, self.depth
        xs = (-(self.gap + w) / 2, (self.gap + w) / 2) if self.pair else (0.0,)
        for x in xs:
            s.cushion((x - w / 2, -d / 2, 0.0), (x + w / 2, d / 2, h), 0.006, 0)
            rw = w * 0.36
            for z, r in ((h * 0.36, rw), (h * 0.78, rw * 0.4)):
                s.lathe([(0.0, -0.004), (r, -0.004), (r, 0.0), (r * 0.85, 0.002), (r * 0.3, -0.002),
                         (0.0, -0.001)], 1, 20, offset=(x, d / 2, z), rotation=rotation_x(-np.pi / 2))

    def materials(self):
        return [self.cabinet, self.cone]


def sample_speakers(rng: np.random.Generator, style: Style) -> SpeakersParams:
    w = choose(rng, (0.14, 0.17, 0.2))
    return SpeakersParams(width=w, height=w * choose(rng, (1.5, 1.7)), depth=w * 1.1, gap=choose(rng, (0.25, 0.5)),
                          pair=chance(rng, 0.6), cabinet=style.wood if chance(rng, 0.4) else mat.matte((0.03, 0.03, 0.03)),
                          cone=mat.matte((0.02, 0.02, 0.02)))


@dataclasses.dataclass(frozen=True)
class PhoneParams(ClutterParams):
    """A smartphone lying face up (screen on top) or a tablet."""

    category: ClassVar[str] = "phone"
    width: float
    length: float
    thickness: float
    case: Material
    screen: Material

    def parts(self, s) -> None:
        w, L, t = self.width, self.length, self.thickness
        s.prism(rounded_rectangle(w / 2, L / 2, 0.008, 4), 0.0, t, 0)
        s.prism(rounded_rectangle(w / 2 - 0.003, L / 2 - 0.004, 0.006, 4), t, t + 0.0004, 1)

    def materials(self):
        return [self.case, self.screen]


def sample_phone(rng: np.random.Generator, style: Style) -> PhoneParams:
    tablet = chance(rng, 0.2)
    w, L = (0.17, 0.245) if tablet else (choose(rng, (0.071, 0.075)), choose(rng, (0.147, 0.16)))
    return PhoneParams(width=w, length=L, thickness=0.0075, case=mat.plastic(rng),
                       screen=mat.screen_on(rng) if chance(rng, 0.3) else mat.screen_off())


@dataclasses.dataclass(frozen=True)
class RemoteParams(ClutterParams):
    """A TV remote: a long rounded bar with rows of buttons."""

    category: ClassVar[str] = "remote"
    length: float
    width: float
    body: Material

    def parts(self, s) -> None:
        L, w, t = self.length, self.width, 0.018
        s.superellipsoid((0, 0, t / 2), (w / 2, L / 2, t / 2), 0, 0.35, 0.3, 6, 16)
        for i in range(6):
            for j in (-1, 0, 1):
                y = L * (0.3 - 0.08 * i)
                s.box((j * w * 0.25 - 0.004, y - 0.003, t * 0.88), (j * w * 0.25 + 0.004, y + 0.003, t + 0.0015),
                      1 if (i + j) % 4 else 2)

    def materials(self):
        return [self.body, mat.matte((0.25, 0.25, 0.26)), mat.glossy((0.5, 0.04, 0.03))]


def sample_remote(rng: np.random.Generator, style: Style) -> RemoteParams:
    return RemoteParams(length=choose(rng, (0.17, 0.2)), width=choose(rng, (0.045, 0.05)),
                        body=mat.matte(choose(rng, ((0.03, 0.03, 0.03), (0.15, 0.15, 0.16), (0.6, 0.6, 0.6)))))


@dataclasses.dataclass(frozen=True)
class DeskLampParams(ClutterParams):
    """An articulated desk lamp: round foot, two arms and a cone shade pointing down-front."""

    category: ClassVar[str] = "desk_lamp"
    lower: float
    upper: float
    tilt: float  # lower arm's lean back from vertical
    body: Material
    inside: Material

    def parts(self, s) -> None:
        s.lathe([(0.0, 0.0), (0.075, 0.0), (0.075, 0.012), (0.06, 0.022), (0.0, 0.024)], 0, 24)
        elbow = np.array([0.0, -np.sin(self.tilt) * self.lower, 0.02 + np.cos(self.tilt) * self.lower])
        head = elbow + np.array([0.0, self.upper * 0.95, self.upper * 0.3])
        s.rod((0, 0, 0.02), elbow, 0.007, 0, 8)
        s.rod(elbow, head, 0.007, 0, 8)
        s.ellipsoid(elbow, (0.012, 0.012, 0.012), 0, subdivisions=0)
        shade = rotation_x(-np.pi * 0.8)  # the cone's axis points down and forward
        s.lathe([(0.0, 0.0), (0.02, 0.0), (0.028, 0.03), (0.065, 0.11), (0.061, 0.11), (0.024, 0.034),
                 (0.0, 0.034)], 0, 24, offset=head, rotation=shade)
        s.lathe([(0.0, 0.03), (0.02, 0.036), (0.0, 0.06)], 1, 12, offset=head, rotation=shade)

    def materials(self):
        return [self.body, mat.glossy((0.85, 0.83, 0.75))]


def sample_desk_lamp(rng: np.random.Generator, style: Style) -> DeskLampParams:
    return DeskLampParams(lower=choose(rng, (0.3, 0.35)), upper=choose(rng, (0.3, 0.35)), tilt=choose(rng, (0.2, 0.35)),
                          body=mat.metal(rng) if chance(rng, 0.4) else mat.plastic(rng),
                          inside=mat.glossy((0.9, 0.9, 0.85)))
