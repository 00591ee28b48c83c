"""Lights of a furnished room: ceiling fixtures, lamp bulbs, and daylight (sun + sky) that
reaches the room through its windows. Energies are chosen so typical views keep under ~2 % of
pixels clipped with the Standard view transform (``bench/rooms_sheet.py`` reports it)."""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.rooms.palettes import kelvin_to_rgb
from datagen.spec import LightSpec


@dataclasses.dataclass
class Lighting:
    """The scene-wide lighting draw."""

    daylight: bool
    ceiling_w_per_m2: float  # total ceiling-fixture watts per m^2 of floor
    lamp_w: float  # watts of one lamp bulb
    color_temp_k: float
    lamp_temp_k: float
    sun_elevation_deg: float
    sun_azimuth_deg: float
    sun_strength: float  # W/m^2 (Blender sun strength)
    sky_strength: float
    lamps_on: bool
    window_w_per_m2: float = 0.0  # skylight fill through a room's windows, W per m^2 of floor

    @property
    def ceiling_color(self) -> tuple[float, float, float]:
        return kelvin_to_rgb(self.color_temp_k)

    @property
    def lamp_color(self) -> tuple[float, float, float]:
        return kelvin_to_rgb(self.lamp_temp_k)

    def sky(self) -> dict[str, float]:
        """Parameters of the sky seen through the windows (``RoomSpec.sky``)."""
        return {"daylight": float(self.daylight), "sun_elevation_deg": self.sun_elevation_deg,
                "sun_azimuth_deg": self.sun_azimuth_deg,
                "strength": self.sky_strength if self.daylight else 0.02,
                "air_density": 1.0, "aerosol_density": 1.0, "ozone_density": 1.0}

    def sun(self) -> LightSpec | None:
        if not self.daylight:
            return None
        el, az = np.deg2rad(self.sun_elevation_deg), np.deg2rad(self.sun_azimuth_deg)
        towards_sun = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        warm = 1.0 - min(self.sun_elevation_deg, 40.0) / 40.0
        colour = kelvin_to_rgb(5800 - 2300 * warm)
        return LightSpec(name="sun", kind="SUN", location=tuple(float(x) for x in towards_sun * 20),
                         direction=tuple(float(x) for x in -towards_sun), energy=self.sun_strength,
                         color=colour, size=0.01)


def sample_lighting(rng: np.random.Generator, daylight_prob: float,
                    intensity: tuple[float, float], color_temp_k: tuple[float, float],
                    sun_elevation_deg: tuple[float, float]) -> Lighting:
    daylight = bool(rng.random() < daylight_prob)
    scale = float(rng.uniform(*intensity))
    return Lighting(
        daylight=daylight,
        ceiling_w_per_m2=float(rng.uniform(6.0, 11.0)) * scale * (0.6 if daylight else 1.0),
        lamp_w=float(rng.uniform(15.0, 40.0)) * scale,
        color_temp_k=float(rng.uniform(*color_temp_k)),
        lamp_temp_k=float(rng.uniform(2400.0, 3200.0)),
        sun_elevation_deg=float(rng.uniform(*sun_elevation_deg)),
        sun_azimuth_deg=float(rng.uniform(0.0, 360.0)),
        sun_strength=float(rng.uniform(1.5, 3.5)),
        sky_strength=float(rng.uniform(0.04, 0.1)),
        lamps_on=bool(rng.random() < (0.4 if daylight else 0.95)),
        window_w_per_m2=float(rng.uniform(2.5, 6.0)) * scale,
    )


def fixture_light(name: str, location, kind: str, energy: float, colour, size: float) -> LightSpec:
    return LightSpec(name=name, kind=kind, location=tuple(float(x) for x in location),
                     direction=(0.0, 0.0, -1.0), energy=float(energy),
                     color=tuple(float(c) for c in colour), size=float(size), size_y=float(size))


def clipped_share(rgb: np.ndarray) -> float:
    """Share of pixels of an (H, W, 3+) image with any colour channel at full scale (255 for
    8-bit, 65535 for 16-bit, >= 1.0 for float images)."""
    img = np.asarray(rgb)[..., :3]
    if img.size == 0:
        return 0.0
    if img.dtype == np.uint8:
        full = img == 255
    elif img.dtype == np.uint16:
        full = img == 65535
    else:
        full = img >= 1.0
    return float(full.any(axis=-1).mean())


def luminance(rgb) -> float:
    return float(0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2])


def wall_radiance(lamp_w: float, sun_w: float, surface_m2: float, mean_albedo: float,
                  wall_albedo: float) -> float:
    """Rough wall radiance of a closed room lit with ``lamp_w`` + ``sun_w`` watts: the
    integrating-sphere irradiance P / (A (1 - rho)) seen on a Lambertian wall."""
    irradiance = (lamp_w + sun_w) / (surface_m2 * max(1.0 - mean_albedo, 0.05))
    return wall_albedo * irradiance / np.pi


def exposure_scale(rng: np.random.Generator, radiance: float, target: tuple[float, float] = (0.4, 0.8),
                   limits: tuple[float, float] = (0.25, 3.0)) -> float:
    """Factor for the room's lamp powers that brings the estimated wall radiance to a random
    target. Calibrated against renders (Standard view transform, bench/rooms_sheet.py):
    estimates near 1.9 clipped 10-40 % of pixels, 0.4-1.3 about 1 %."""
    goal = float(rng.uniform(*target))
    return float(np.clip(goal / max(radiance, 1e-6), *limits))
