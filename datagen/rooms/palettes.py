"""Random material palettes: each function draws one :class:`~datagen.spec.Material` of a kind.

Colours are linear RGB (what Blender's shader inputs take). ``noise_scale_m`` is the size of the
texture's features in metres (plank width, tile size, stripe period, mottling), so surfaces carry
texture at a believable scale for stereo matching.
"""

from __future__ import annotations

import numpy as np

from datagen.spec import Material

# Base tones (linear RGB) that random jitter varies around.
WOOD_TONES = {
    "oak": (0.45, 0.28, 0.13), "walnut": (0.16, 0.08, 0.04), "cherry": (0.38, 0.13, 0.06),
    "ash": (0.62, 0.50, 0.34), "whitewash": (0.70, 0.64, 0.55), "ebony": (0.05, 0.04, 0.035),
    "pine": (0.60, 0.40, 0.18),
}
PAINT_TONES = {
    "white": (0.74, 0.73, 0.70), "warm_white": (0.72, 0.67, 0.56), "grey": (0.45, 0.45, 0.45),
    "greige": (0.55, 0.50, 0.42), "sage": (0.38, 0.46, 0.34), "sky": (0.42, 0.55, 0.68),
    "blush": (0.70, 0.48, 0.42), "ochre": (0.65, 0.45, 0.15), "navy": (0.06, 0.09, 0.18),
    "terracotta": (0.50, 0.18, 0.09), "mint": (0.50, 0.68, 0.58),
}
FABRIC_TONES = {
    "charcoal": (0.06, 0.06, 0.065), "grey": (0.28, 0.28, 0.29), "beige": (0.55, 0.45, 0.32),
    "cream": (0.75, 0.70, 0.60), "navy": (0.03, 0.05, 0.14), "teal": (0.03, 0.22, 0.24),
    "green": (0.10, 0.22, 0.08), "mustard": (0.60, 0.38, 0.04), "rust": (0.40, 0.10, 0.03),
    "burgundy": (0.22, 0.02, 0.04), "blue": (0.10, 0.20, 0.50), "pink": (0.70, 0.30, 0.35),
    "black": (0.02, 0.02, 0.02), "white": (0.74, 0.74, 0.72),
}
TILE_TONES = {
    "white": (0.70, 0.70, 0.68), "grey": (0.35, 0.35, 0.36), "black": (0.03, 0.03, 0.03),
    "beige": (0.60, 0.52, 0.40), "terracotta": (0.45, 0.16, 0.07), "blue": (0.10, 0.25, 0.45),
    "green": (0.15, 0.35, 0.22), "sand": (0.65, 0.55, 0.38),
}
METAL_TONES = {
    "steel": (0.60, 0.60, 0.62), "black": (0.03, 0.03, 0.03), "brass": (0.70, 0.50, 0.20),
    "copper": (0.70, 0.35, 0.20), "chrome": (0.85, 0.85, 0.86), "white": (0.80, 0.80, 0.80),
}
FABRIC_PATTERNS = ("plain", "plain", "stripes", "checks", "noise", "herringbone", "floral", "geometric")
# Book cloth and card colours: a shelf of spines mixes these.
BOOK_TONES = {
    "red": (0.35, 0.04, 0.03), "navy": (0.03, 0.06, 0.18), "green": (0.05, 0.16, 0.07),
    "cream": (0.68, 0.62, 0.48), "black": (0.02, 0.02, 0.02), "ochre": (0.55, 0.35, 0.06),
    "teal": (0.03, 0.20, 0.22), "grey": (0.30, 0.30, 0.30), "white": (0.72, 0.72, 0.70),
    "orange": (0.70, 0.22, 0.03), "brown": (0.16, 0.08, 0.04),
}


def _jitter(rng: np.random.Generator, rgb, amount: float = 0.08) -> tuple[float, float, float]:
    scale = rng.uniform(1 - amount * 2, 1 + amount * 2)
    c = np.asarray(rgb) * scale * (1 + rng.uniform(-amount, amount, 3))
    return tuple(float(x) for x in np.clip(c, 0.005, 0.92))


def _pick(rng: np.random.Generator, table: dict[str, tuple], names=None):
    keys = list(table) if names is None else list(names)
    key = keys[int(rng.integers(len(keys)))]
    return key, table[key]


def _shade(rgb, factor: float) -> tuple[float, float, float]:
    return tuple(float(x) for x in np.clip(np.asarray(rgb) * factor, 0.003, 0.95))


def wood(rng: np.random.Generator, use: str = "furniture", tones=None) -> Material:
    """Wood: ``use="floor"`` gives planks (``noise_scale_m`` = plank width) or herringbone,
    furniture gives grain (``noise_scale_m`` = grain feature size)."""
    _, tone = _pick(rng, WOOD_TONES, tones)
    base = _jitter(rng, tone, 0.1)
    if use == "floor":
        pattern = "herringbone" if rng.random() < 0.2 else "planks"
        width = float(rng.uniform(0.08, 0.24)) if pattern == "planks" else float(rng.uniform(0.06, 0.1))
        return Material(base, _shade(base, rng.uniform(0.55, 0.8)), width,
                        float(rng.uniform(0.25, 0.55)), kind="wood", pattern=pattern,
                        params={"plank_length": float(rng.uniform(0.8, 2.2)) if pattern == "planks"
                                else width * 5.0})
    return Material(base, _shade(base, rng.uniform(0.6, 0.85)), float(rng.uniform(0.02, 0.08)),
                    float(rng.uniform(0.3, 0.65)), kind="wood", pattern="grain")


def paint(rng: np.random.Generator, accent: bool = False) -> Material:
    """Plaster / paint walls and ceilings: fine mottling of ``noise_scale_m`` metres."""
    names = None if accent else ("white", "warm_white", "grey", "greige", "sage", "sky", "blush",
                                 "mint", "white", "warm_white")
    _, tone = _pick(rng, PAINT_TONES, names)
    base = _jitter(rng, tone, 0.06)
    return Material(base, _shade(base, rng.uniform(0.8, 0.93)), float(rng.uniform(0.03, 0.3)),
                    float(rng.uniform(0.6, 0.95)), kind="plaster")


def ceiling_paint(rng: np.random.Generator) -> Material:
    base = _jitter(rng, (0.78, 0.77, 0.74), 0.04)
    return Material(base, _shade(base, 0.9), float(rng.uniform(0.05, 0.3)), 0.9, kind="plaster")


def tiles(rng: np.random.Generator, use: str = "floor") -> Material:
    """Ceramic tiles; ``noise_scale_m`` = tile size, ``params["grout"]`` grout grey level."""
    _, tone = _pick(rng, TILE_TONES)
    base = _jitter(rng, tone, 0.06)
    size = float(rng.uniform(0.2, 0.6) if use == "floor" else rng.uniform(0.08, 0.2))
    pattern = "brick" if rng.random() < (0.2 if use == "floor" else 0.5) else "square"
    grout = float(rng.uniform(0.1, 0.7))
    return Material(base, _shade(base, rng.uniform(0.85, 1.1)), size,
                    float(rng.uniform(0.08, 0.35)), kind="tiles", pattern=pattern,
                    params={"grout": grout, "grout_width": float(rng.uniform(0.002, 0.006)),
                            "aspect": 2.0 if pattern == "brick" else 1.0})


def carpet(rng: np.random.Generator) -> Material:
    _, tone = _pick(rng, FABRIC_TONES)
    base = _jitter(rng, tone, 0.08)
    return Material(base, _shade(base, rng.uniform(0.55, 0.8)), float(rng.uniform(0.004, 0.02)),
                    1.0, kind="carpet")


def fabric(rng: np.random.Generator, pattern: str | None = None, tones=None) -> Material:
    """Upholstery / garment fabric: ``pattern`` plain, stripes, checks, noise, herringbone, or
    the prints floral (flowers of ``noise_color`` with a third-colour centre on ``base_color``)
    and geometric (diamonds with outlines); ``noise_scale_m`` the pattern period (the weave
    size for plain). Every pattern carries a woven bump."""
    _, tone = _pick(rng, FABRIC_TONES, tones)
    base = _jitter(rng, tone, 0.08)
    pattern = FABRIC_PATTERNS[int(rng.integers(len(FABRIC_PATTERNS)))] if pattern is None else pattern
    if pattern in ("stripes", "checks", "floral", "geometric"):
        _, tone2 = _pick(rng, FABRIC_TONES)
        second = _jitter(rng, tone2, 0.08)
        period = float(rng.uniform(0.01, 0.12))
    else:
        second = _shade(base, rng.uniform(0.55, 0.8))
        period = float(rng.uniform(0.002, 0.01) if pattern == "plain" else rng.uniform(0.02, 0.1))
    params = {"duty": float(rng.uniform(0.3, 0.6)), "angle_deg": float(rng.choice([0.0, 90.0])),
              "weave_m": float(rng.uniform(0.0015, 0.004))}
    if pattern in ("floral", "geometric"):
        period = float(rng.uniform(0.04, 0.12))
        third = _jitter(rng, _pick(rng, FABRIC_TONES)[1], 0.1)
        params.update(third_r=third[0], third_g=third[1], third_b=third[2],
                      seed=float(rng.integers(1000)))
    return Material(base, second, period, float(rng.uniform(0.75, 1.0)), kind="fabric",
                    pattern=pattern, params=params)


def leather(rng: np.random.Generator) -> Material:
    """Hide: ``noise_scale_m`` the pebble-grain cell size, ``noise_color`` the worn tone."""
    _, tone = _pick(rng, FABRIC_TONES, ("black", "charcoal", "rust", "beige", "burgundy"))
    base = _jitter(rng, tone, 0.08)
    return Material(base, _shade(base, 1.25), float(rng.uniform(0.003, 0.007)),
                    float(rng.uniform(0.35, 0.55)), kind="leather")


def metal(rng: np.random.Generator, names=None) -> Material:
    _, tone = _pick(rng, METAL_TONES, names)
    base = _jitter(rng, tone, 0.04)
    return Material(base, _shade(base, 0.85), float(rng.uniform(0.01, 0.05)),
                    float(rng.uniform(0.15, 0.45)), kind="metal", metallic=1.0)


def glass(rng: np.random.Generator, tint: float = 0.0) -> Material:
    base = _jitter(rng, (0.9, 0.93, 0.92), 0.02 + tint)
    return Material(base, base, 1.0, 0.02, kind="glass", transmission=1.0)


def marble(rng: np.random.Generator) -> Material:
    dark = rng.random() < 0.25
    base = _jitter(rng, (0.04, 0.04, 0.045) if dark else (0.68, 0.67, 0.64), 0.04)
    vein = _jitter(rng, (0.6, 0.6, 0.58) if dark else (0.25, 0.25, 0.26), 0.1)
    return Material(base, vein, float(rng.uniform(0.1, 0.4)), float(rng.uniform(0.12, 0.3)),
                    kind="marble")


def plastic(rng: np.random.Generator, rgb=None, glossy: bool = True) -> Material:
    if rgb is None:
        _, rgb = _pick(rng, {**FABRIC_TONES, **TILE_TONES})
    base = _jitter(rng, rgb, 0.05)
    return Material(base, _shade(base, 0.9), float(rng.uniform(0.02, 0.1)),
                    float(rng.uniform(0.1, 0.3) if glossy else rng.uniform(0.5, 0.8)),
                    kind="plastic")


def foliage(rng: np.random.Generator) -> Material:
    """Leaves: ``noise_color`` the lighter veins, ``noise_scale_m`` their spacing."""
    base = _jitter(rng, (0.04, 0.16, 0.03) if rng.random() < 0.7 else (0.10, 0.20, 0.05), 0.15)
    return Material(base, _shade(base, 1.8), float(rng.uniform(0.01, 0.03)),
                    float(rng.uniform(0.4, 0.7)), kind="foliage",
                    params={"translucency": float(rng.uniform(0.2, 0.4))})


def soil(rng: np.random.Generator) -> Material:
    base = _jitter(rng, (0.06, 0.035, 0.02), 0.1)
    return Material(base, _shade(base, 0.6), 0.01, 1.0, kind="plaster")


def ceramic(rng: np.random.Generator, tones=None) -> Material:
    """Glazed ceramic (cups, plates, vases): a glossy clear coat over a faintly mottled glaze."""
    _, tone = _pick(rng, TILE_TONES, tones)
    base = _jitter(rng, tone, 0.05)
    return Material(base, _shade(base, 0.92), float(rng.uniform(0.02, 0.08)),
                    float(rng.uniform(0.2, 0.4)), kind="ceramic",
                    params={"glaze": float(rng.uniform(0.5, 0.9))})


def book_spines(rng: np.random.Generator, tones=None) -> Material:
    """A row of book spines (one mesh for the row): ``noise_scale_m`` the mean spine width,
    each spine a colour of its own pulled toward ``base_color`` by ``params["uniformity"]``,
    with a light label band (``noise_color``) ``params["label_height_m"]`` high."""
    _, tone = _pick(rng, BOOK_TONES, tones)
    base = _jitter(rng, tone, 0.1)
    label = _jitter(rng, (0.75, 0.72, 0.62) if rng.random() < 0.7 else (0.60, 0.48, 0.18), 0.06)
    return Material(base, label, float(rng.uniform(0.018, 0.04)), float(rng.uniform(0.45, 0.75)),
                    kind="paper", pattern="spines",
                    params={"uniformity": float(rng.uniform(0.0, 0.5)),
                            "label_height_m": float(rng.uniform(0.02, 0.05)),
                            "seed": float(rng.integers(1000))})


def paper(rng: np.random.Generator, pattern: str = "") -> Material:
    """Paper and card: plain (``pattern`` "") or "print" (a label or cover: a coloured block
    of ``noise_color`` and lines of text-like marks on ``base_color``; ``noise_scale_m`` the
    printed area's size)."""
    if pattern == "print":
        base = _jitter(rng, (0.75, 0.74, 0.70), 0.05)
        _, accent = _pick(rng, {**BOOK_TONES, **FABRIC_TONES})
        return Material(base, _jitter(rng, accent, 0.1), float(rng.uniform(0.06, 0.2)),
                        float(rng.uniform(0.4, 0.8)), kind="paper", pattern="print")
    base = _jitter(rng, (0.72, 0.70, 0.64), 0.06)
    return Material(base, _shade(base, 0.94), 0.002, float(rng.uniform(0.6, 0.9)), kind="paper")


def emission(rgb, strength: float) -> Material:
    """A light-emitting surface (lamp shade, lit screen); ``strength`` as Blender's emission."""
    c = tuple(float(x) for x in rgb)
    return Material(c, c, 1.0, 0.5, kind="emission", emission_strength=float(strength))


def screen(rng: np.random.Generator, on: bool) -> Material:
    if on:
        base = _jitter(rng, rng.choice([(0.2, 0.3, 0.5), (0.4, 0.3, 0.2), (0.2, 0.4, 0.3)]), 0.2)
        return Material(base, _shade(base, 0.3), float(rng.uniform(0.05, 0.2)), 0.1,
                        kind="emission", emission_strength=float(rng.uniform(0.5, 1.1)),
                        pattern="noise")
    return Material((0.01, 0.01, 0.012), (0.01, 0.01, 0.012), 1.0, 0.08, kind="plastic")


def artwork(rng: np.random.Generator) -> Material:
    """A picture's canvas: a colourful pattern (the fabric shader's noise/stripes variants)."""
    _, a = _pick(rng, {**FABRIC_TONES, **PAINT_TONES})
    _, b = _pick(rng, {**FABRIC_TONES, **PAINT_TONES})
    pattern = str(rng.choice(["noise", "stripes", "checks", "waves"]))
    return Material(_jitter(rng, a, 0.15), _jitter(rng, b, 0.15), float(rng.uniform(0.03, 0.2)),
                    0.6, kind="fabric", pattern=pattern,
                    params={"duty": 0.5, "angle_deg": float(rng.uniform(0, 90))})


def ground(rng: np.random.Generator) -> Material:
    """What lies outside the windows: lawn or paving."""
    if rng.random() < 0.6:
        base = _jitter(rng, (0.05, 0.12, 0.03), 0.15)
        return Material(base, _shade(base, 0.6), float(rng.uniform(0.01, 0.03)), 1.0, kind="carpet")
    base = _jitter(rng, (0.25, 0.24, 0.22), 0.1)
    return Material(base, _shade(base, 0.9), float(rng.uniform(0.3, 0.6)), 0.8, kind="tiles",
                    pattern="square", params={"grout": 0.12, "grout_width": 0.01, "aspect": 1.0})


def kelvin_to_rgb(kelvin: float) -> tuple[float, float, float]:
    """Approximate linear RGB of a black body at ``kelvin`` (1000-12000 K), max channel 1."""
    t = kelvin / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else \
        288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    srgb = np.clip(np.array([r, g, b]) / 255.0, 0, 1)
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return tuple(float(x) for x in lin / lin.max())
