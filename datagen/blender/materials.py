"""Procedural shader graphs for :class:`~datagen.spec.Material` specs, one family per kind.

Texture coordinates are object coordinates, which are metres for the renderer's meshes (world
coordinates, or a linked duplicate's own frame, which is rigid: the pattern moves with the
object), so ``spec.noise_scale_m`` is a feature size in metres on every surface. Flat patterns (planks,
tiles, stripes, checks) use a planar projection: (x, y) on horizontal faces, (x + y, z) on
vertical ones.

Kinds: plaster (paint), wood (pattern "planks", "herringbone" or "grain"), tiles ("square",
"brick"), carpet, fabric ("plain", "stripes", "checks", "noise", "herringbone", "waves", and
the prints "floral" and "geometric"), metal, glass (transparent for shadow rays, so daylight
passes windows), marble, plastic, skin, emission (lamp shades, lit screens; pattern "noise" for
a screen image), leather, ceramic, paper ("" plain, "print" a label or cover, "spines" a row of
books) and foliage (part translucent leaves). Surface relief is bump mapping (grain, seams,
weave, grout, hide), never geometry.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

import bpy

from datagen.blender import bpy_helpers as bh
from datagen.spec import Material


def build_material(name: str, spec: Material, shared: bool = False) -> bpy.types.Material:
    """A Blender material for ``spec``. With ``shared``, equal specs reuse one material in the
    current file (rooms repeat materials across pieces); callers that edit the returned
    material afterwards (e.g. adding AOV outputs) must leave ``shared`` False."""
    builder = _BUILDERS.get(spec.kind)
    if builder is None:
        raise ValueError(f"build_material({name!r}): no shader family for material kind {spec.kind!r} "
                         f"(known: {', '.join(_BUILDERS)})")
    if shared:
        key = _content_key(spec)
        existing = bpy.data.materials.get(key)
        if existing is not None:
            return existing
        name = key
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    builder(tree, bsdf, spec)
    if spec.kind not in ("emission", "glass"):
        bsdf.inputs["Transmission Weight"].default_value = spec.transmission
        if spec.emission_strength > 0:
            bsdf.inputs["Emission Color"].default_value = _rgba(spec.base_color)
            bsdf.inputs["Emission Strength"].default_value = spec.emission_strength
    return mat


def _content_key(spec: Material) -> str:
    data = json.dumps([spec.kind, spec.pattern, list(spec.base_color), list(spec.noise_color),
                       spec.noise_scale_m, spec.roughness, spec.metallic, spec.transmission,
                       spec.emission_strength, sorted(spec.params.items())], default=float)
    return "hg_" + hashlib.sha1(data.encode()).hexdigest()[:16]


# -- node helpers ---------------------------------------------------------------------------

def _n(tree, kind: str, **props: Any):
    return bh.node(tree, kind, **props)


def _link(tree, a, b) -> None:
    tree.links.new(a, b)


def _rgba(c) -> tuple[float, float, float, float]:
    return (float(c[0]), float(c[1]), float(c[2]), 1.0)


def _object_coords(tree):
    return _n(tree, "ShaderNodeTexCoord").outputs["Object"]


PLANAR_GROUP = "hg_planar_coords"


def _planar_coords(tree):
    """(u, v, 0): (x, y) on faces whose normal is mostly vertical, (x + y, z) elsewhere. One
    node group per file that every material links: ten nodes built once, not per material
    (building nodes is most of a room's Blender build time)."""
    group = bpy.data.node_groups.get(PLANAR_GROUP)
    if group is None:
        group = _planar_group()
    node = _n(tree, "ShaderNodeGroup")
    node.node_tree = group
    return node.outputs["Vector"]


def _planar_group() -> bpy.types.NodeTree:
    group = bpy.data.node_groups.new(PLANAR_GROUP, "ShaderNodeTree")
    group.interface.new_socket(name="Vector", in_out="OUTPUT", socket_type="NodeSocketVector")
    xyz = _n(group, "ShaderNodeSeparateXYZ")
    _link(group, _object_coords(group), xyz.inputs[0])
    xy_sum = _n(group, "ShaderNodeMath", operation="ADD")
    _link(group, xyz.outputs["X"], xy_sum.inputs[0])
    _link(group, xyz.outputs["Y"], xy_sum.inputs[1])
    wall = _n(group, "ShaderNodeCombineXYZ")
    _link(group, xy_sum.outputs[0], wall.inputs["X"])
    _link(group, xyz.outputs["Z"], wall.inputs["Y"])
    flat = _n(group, "ShaderNodeCombineXYZ")
    _link(group, xyz.outputs["X"], flat.inputs["X"])
    _link(group, xyz.outputs["Y"], flat.inputs["Y"])
    normal = _n(group, "ShaderNodeSeparateXYZ")
    _link(group, _n(group, "ShaderNodeNewGeometry").outputs["Normal"], normal.inputs[0])
    absz = _n(group, "ShaderNodeMath", operation="ABSOLUTE")
    _link(group, normal.outputs["Z"], absz.inputs[0])
    horizontal = _n(group, "ShaderNodeMath", operation="GREATER_THAN")
    _link(group, absz.outputs[0], horizontal.inputs[0])
    horizontal.inputs[1].default_value = 0.7
    mix = _n(group, "ShaderNodeMix", data_type="VECTOR")
    _link(group, horizontal.outputs[0], mix.inputs["Factor"])
    _link(group, wall.outputs[0], mix.inputs[4])
    _link(group, flat.outputs[0], mix.inputs[5])
    out = _n(group, "NodeGroupOutput")
    _link(group, mix.outputs[1], out.inputs["Vector"])
    return group


def _rotated(tree, coords, angle_deg: float):
    if abs(angle_deg) < 1e-6:
        return coords
    mapping = _n(tree, "ShaderNodeMapping")
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, angle_deg * 3.14159265 / 180.0)
    _link(tree, coords, mapping.inputs["Vector"])
    return mapping.outputs["Vector"]


def _noise(tree, coords, scale_m: float, detail: float = 4.0, roughness: float = 0.55):
    tex = _n(tree, "ShaderNodeTexNoise")
    tex.inputs["Scale"].default_value = 1.0 / max(scale_m, 1e-4)
    tex.inputs["Detail"].default_value = detail
    tex.inputs["Roughness"].default_value = roughness
    _link(tree, coords, tex.inputs["Vector"])
    return tex


def _mix_color(tree, fac, a, b):
    mix = _n(tree, "ShaderNodeMix", data_type="RGBA")
    if isinstance(fac, (int, float)):
        mix.inputs["Factor"].default_value = float(fac)
    else:
        _link(tree, fac, mix.inputs["Factor"])
    for socket, c in ((mix.inputs["A"], a), (mix.inputs["B"], b)):
        if isinstance(c, (tuple, list)):
            socket.default_value = _rgba(c)
        else:
            _link(tree, c, socket)
    return mix.outputs["Result"]


def _bump(tree, bsdf, height, strength: float, distance: float = 0.002, invert: bool = False) -> None:
    """A bump map of ``height`` on ``bsdf``; ``invert`` makes high values recesses (grout,
    seams)."""
    bump = _n(tree, "ShaderNodeBump", invert=invert)
    bump.inputs["Strength"].default_value = strength
    bump.inputs["Distance"].default_value = distance
    _link(tree, height, bump.inputs["Height"])
    _link(tree, bump.outputs["Normal"], bsdf.inputs["Normal"])


def _math(tree, operation: str, *values):
    """A Math node of ``values`` (sockets or numbers, in input order); returns its output."""
    node = _n(tree, "ShaderNodeMath", operation=operation)
    for socket, value in zip(node.inputs, values):
        if isinstance(value, (int, float)):
            socket.default_value = float(value)
        else:
            _link(tree, value, socket)
    return node.outputs[0]


def _scaled(tree, coords, scale_m: float):
    """``coords`` / ``scale_m``: feature units for textures driven at Scale 1."""
    node = _n(tree, "ShaderNodeVectorMath", operation="SCALE")
    _link(tree, coords, node.inputs[0])
    node.inputs["Scale"].default_value = 1.0 / max(scale_m, 1e-5)
    return node.outputs["Vector"]


def _weave(tree, coords, period: float):
    """Height (0..1) of a plain weave of ``period`` metres: warp and weft bands crossing."""
    warp = _n(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="X", wave_profile="SIN")
    weft = _n(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="Y", wave_profile="SIN")
    for wave in (warp, weft):
        wave.inputs["Scale"].default_value = 1.0 / max(period, 1e-5)
        wave.inputs["Distortion"].default_value = 0.0
        _link(tree, coords, wave.inputs["Vector"])
    return _math(tree, "MULTIPLY", warp.outputs["Fac"], weft.outputs["Fac"])


def _ramp(tree, fac, stops: list[tuple[float, float]]):
    """Map ``fac`` through a greyscale ramp given as (position, value) stops."""
    ramp = _n(tree, "ShaderNodeValToRGB")
    els = ramp.color_ramp.elements
    els[0].position, els[0].color = stops[0][0], (stops[0][1],) * 3 + (1.0,)
    els[1].position, els[1].color = stops[-1][0], (stops[-1][1],) * 3 + (1.0,)
    for pos, val in stops[1:-1]:
        e = els.new(pos)
        e.color = (val,) * 3 + (1.0,)
    _link(tree, fac, ramp.inputs["Fac"])
    return ramp.outputs["Color"]


def _base(bsdf, spec: Material) -> None:
    bsdf.inputs["Base Color"].default_value = _rgba(spec.base_color)
    bsdf.inputs["Roughness"].default_value = spec.roughness
    bsdf.inputs["Metallic"].default_value = spec.metallic


# -- families -------------------------------------------------------------------------------

def _plaster(tree, bsdf, spec: Material) -> None:
    """Painted plaster: mottling of ``noise_scale_m``, a roller's orange-peel bump and a sheen
    that varies with it (roughness +-0.1)."""
    _base(bsdf, spec)
    coords = _object_coords(tree)
    tex = _noise(tree, coords, spec.noise_scale_m, 6.0, 0.6)
    _link(tree, _mix_color(tree, tex.outputs["Fac"], spec.base_color, spec.noise_color),
          bsdf.inputs["Base Color"])
    fine = _noise(tree, coords, 0.004, 2.0)
    rough = _n(tree, "ShaderNodeMapRange")
    _link(tree, fine.outputs["Fac"], rough.inputs["Value"])
    rough.inputs["To Min"].default_value = max(spec.roughness - 0.1, 0.0)
    rough.inputs["To Max"].default_value = min(spec.roughness + 0.1, 1.0)
    _link(tree, rough.outputs["Result"], bsdf.inputs["Roughness"])
    _bump(tree, bsdf, fine.outputs["Fac"], 0.12)


def _wood(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    if spec.pattern in ("planks", "herringbone"):
        coords = _planar_coords(tree)
        if spec.pattern == "herringbone":
            coords = _rotated(tree, coords, 45.0)
        bricks = _n(tree, "ShaderNodeTexBrick", offset=0.5 if spec.pattern == "planks" else 0.0,
                    offset_frequency=2, squash=1.0, squash_frequency=2)
        bricks.inputs["Scale"].default_value = 1.0
        bricks.inputs["Brick Width"].default_value = spec.params.get("plank_length", 1.2)
        bricks.inputs["Row Height"].default_value = spec.noise_scale_m
        bricks.inputs["Mortar Size"].default_value = 0.0015
        bricks.inputs["Mortar Smooth"].default_value = 0.3
        bricks.inputs["Bias"].default_value = 0.0
        bricks.inputs["Color1"].default_value = _rgba(spec.base_color)
        bricks.inputs["Color2"].default_value = _rgba(spec.noise_color)
        bricks.inputs["Mortar"].default_value = _rgba([c * 0.35 for c in spec.noise_color])
        _link(tree, coords, bricks.inputs["Vector"])
        grain_scale = spec.noise_scale_m * 0.25
        plank_colour = bricks.outputs["Color"]
        gap = bricks.outputs["Factor"]
    else:
        coords = _object_coords(tree)
        grain_scale = spec.noise_scale_m
        plank_colour = None
        gap = None
    wave = _n(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="X")
    wave.inputs["Scale"].default_value = 1.0 / max(grain_scale, 1e-3)
    wave.inputs["Distortion"].default_value = 6.0
    wave.inputs["Detail"].default_value = 3.0
    wave.inputs["Detail Scale"].default_value = 1.5
    _link(tree, coords, wave.inputs["Vector"])
    grain = _ramp(tree, wave.outputs["Fac"], [(0.0, 0.0), (0.6, 0.25), (1.0, 1.0)])
    darker = [c * 0.7 for c in spec.base_color]
    base = plank_colour if plank_colour is not None else spec.base_color
    colour = _mix_color(tree, grain, base, darker)
    if plank_colour is None:
        colour = _mix_color(tree, _noise(tree, coords, spec.noise_scale_m * 4).outputs["Fac"],
                            colour, spec.noise_color)
    _link(tree, colour, bsdf.inputs["Base Color"])
    # Grain ridges everywhere; plank seams as grooves (the brick texture's mortar is 1).
    height = _math(tree, "MULTIPLY", wave.outputs["Fac"], 0.15)
    if gap is not None:
        height = _math(tree, "SUBTRACT", height, gap)
    _bump(tree, bsdf, height, 0.35, 0.001)


def _tiles(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    coords = _planar_coords(tree)
    bricks = _n(tree, "ShaderNodeTexBrick", offset=0.5 if spec.pattern == "brick" else 0.0,
                offset_frequency=2, squash=1.0, squash_frequency=2)
    size = spec.noise_scale_m
    bricks.inputs["Scale"].default_value = 1.0
    bricks.inputs["Brick Width"].default_value = size * spec.params.get("aspect", 1.0)
    bricks.inputs["Row Height"].default_value = size
    bricks.inputs["Mortar Size"].default_value = spec.params.get("grout_width", 0.003)
    bricks.inputs["Mortar Smooth"].default_value = 0.2
    bricks.inputs["Bias"].default_value = -0.3
    bricks.inputs["Color1"].default_value = _rgba(spec.base_color)
    bricks.inputs["Color2"].default_value = _rgba(spec.noise_color)
    g = spec.params.get("grout", 0.5)
    bricks.inputs["Mortar"].default_value = (g, g, g * 0.97, 1.0)
    _link(tree, coords, bricks.inputs["Vector"])
    mottle = _noise(tree, coords, size * 0.3, 3.0)
    colour = _mix_color(tree, mottle.outputs["Fac"], bricks.outputs["Color"],
                        [c * 0.92 for c in spec.base_color])
    _link(tree, colour, bsdf.inputs["Base Color"])
    rough = _n(tree, "ShaderNodeMapRange")
    _link(tree, bricks.outputs["Factor"], rough.inputs["Value"])
    rough.inputs["To Min"].default_value = spec.roughness
    rough.inputs["To Max"].default_value = 0.9
    _link(tree, rough.outputs["Result"], bsdf.inputs["Roughness"])
    _bump(tree, bsdf, bricks.outputs["Factor"], 0.6, 0.002, invert=True)  # grout sits lower


def _carpet(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    coords = _object_coords(tree)
    coarse = _noise(tree, coords, spec.noise_scale_m * 8, 4.0)
    fine = _noise(tree, coords, spec.noise_scale_m * 0.3, 2.0)
    colour = _mix_color(tree, coarse.outputs["Fac"], spec.base_color, spec.noise_color)
    colour = _mix_color(tree, fine.outputs["Fac"], colour, [c * 0.8 for c in spec.base_color])
    _link(tree, colour, bsdf.inputs["Base Color"])
    bsdf.inputs["Sheen Weight"].default_value = 0.4
    _bump(tree, bsdf, fine.outputs["Fac"], 0.5)


def _stripes(tree, coords, period: float, duty: float, angle_deg: float):
    """0/1 bands of ``period`` metres with ``duty`` share of 1, along the planar u axis."""
    coords = _rotated(tree, coords, angle_deg)
    xyz = _n(tree, "ShaderNodeSeparateXYZ")
    _link(tree, coords, xyz.inputs[0])
    div = _n(tree, "ShaderNodeMath", operation="DIVIDE")
    _link(tree, xyz.outputs["X"], div.inputs[0])
    div.inputs[1].default_value = max(period, 1e-4)
    frac = _n(tree, "ShaderNodeMath", operation="FRACT")
    _link(tree, div.outputs[0], frac.inputs[0])
    band = _n(tree, "ShaderNodeMath", operation="LESS_THAN")
    _link(tree, frac.outputs[0], band.inputs[0])
    band.inputs[1].default_value = duty
    return band.outputs[0]


def _floral(tree, planar, spec: Material):
    """A printed floral: one flower per Voronoi cell of ``noise_scale_m`` (five petals of
    ``noise_color``, turned at random, a centre of the third colour) on ``base_color``."""
    cells = _n(tree, "ShaderNodeTexVoronoi", feature="F1")
    cells.inputs["Scale"].default_value = 1.0
    cells.inputs["Randomness"].default_value = 0.8
    seed = _n(tree, "ShaderNodeVectorMath", operation="ADD")
    _link(tree, _scaled(tree, planar, spec.noise_scale_m), seed.inputs[0])
    seed.inputs[1].default_value = (spec.params.get("seed", 0.0) * 7.31, 0.0, 0.0)
    _link(tree, seed.outputs["Vector"], cells.inputs["Vector"])
    offset = _n(tree, "ShaderNodeVectorMath", operation="SUBTRACT")
    _link(tree, seed.outputs["Vector"], offset.inputs[0])
    _link(tree, cells.outputs["Position"], offset.inputs[1])
    xy = _n(tree, "ShaderNodeSeparateXYZ")
    _link(tree, offset.outputs["Vector"], xy.inputs[0])
    turn = _n(tree, "ShaderNodeSeparateColor")
    _link(tree, cells.outputs["Color"], turn.inputs["Color"])
    angle = _math(tree, "ADD", _math(tree, "ARCTAN2", xy.outputs["Y"], xy.outputs["X"]),
                  _math(tree, "MULTIPLY", turn.outputs["Red"], 6.2832))
    # Petal outline r(angle) = R (0.55 + 0.45 |cos(2.5 angle)|), R 0.3..0.45 cells per flower.
    size = _math(tree, "MULTIPLY_ADD", turn.outputs["Green"], 0.15, 0.3)
    lobe = _math(tree, "ABSOLUTE", _math(tree, "COSINE", _math(tree, "MULTIPLY", angle, 2.5)))
    edge = _math(tree, "MULTIPLY", size, _math(tree, "MULTIPLY_ADD", lobe, 0.45, 0.55))
    r = cells.outputs["Distance"]
    petals = _math(tree, "LESS_THAN", r, edge)
    centre = _math(tree, "LESS_THAN", r, _math(tree, "MULTIPLY", size, 0.25))
    third = (spec.params.get("third_r", 0.8), spec.params.get("third_g", 0.7), spec.params.get("third_b", 0.2))
    colour = _mix_color(tree, petals, spec.base_color, spec.noise_color)
    return _mix_color(tree, centre, colour, third)


def _geometric(tree, planar, spec: Material):
    """A printed geometric: diamonds of ``base_color`` and ``noise_color`` (a checker turned
    45 degrees, ``noise_scale_m`` across) outlined in the third colour."""
    turned = _rotated(tree, planar, 45.0)
    checker = _n(tree, "ShaderNodeTexChecker")
    checker.inputs["Scale"].default_value = 1.0 / max(spec.noise_scale_m, 1e-4)
    checker.inputs["Color1"].default_value = _rgba(spec.base_color)
    checker.inputs["Color2"].default_value = _rgba(spec.noise_color)
    _link(tree, turned, checker.inputs["Vector"])
    period = spec.noise_scale_m / 2.0  # the checker's squares are half its scale's period
    lines = _math(tree, "MAXIMUM", _stripes(tree, turned, period, 0.12, 0.0),
                  _stripes(tree, turned, period, 0.12, 90.0))
    third = (spec.params.get("third_r", 0.8), spec.params.get("third_g", 0.7), spec.params.get("third_b", 0.2))
    return _mix_color(tree, lines, checker.outputs["Color"], third)


def _fabric(tree, bsdf, spec: Material) -> None:
    """Woven cloth: the pattern's colours over a plain weave (``params["weave_m"]`` thread
    period) that darkens the crevices and bumps the surface; plain cloth adds slow mottling."""
    _base(bsdf, spec)
    pattern = spec.pattern or "plain"
    planar = _planar_coords(tree)
    angle = spec.params.get("angle_deg", 0.0)
    duty = spec.params.get("duty", 0.5)
    period = spec.noise_scale_m
    if pattern == "stripes":
        colour = _mix_color(tree, _stripes(tree, planar, period, duty, angle),
                            spec.base_color, spec.noise_color)
    elif pattern == "checks":
        checker = _n(tree, "ShaderNodeTexChecker")
        checker.inputs["Scale"].default_value = 1.0 / max(period, 1e-4)
        checker.inputs["Color1"].default_value = _rgba(spec.base_color)
        checker.inputs["Color2"].default_value = _rgba(spec.noise_color)
        _link(tree, _rotated(tree, planar, angle), checker.inputs["Vector"])
        # Tartan-like: overlay thin stripes of the second colour.
        lines = _stripes(tree, planar, period * 0.5, 0.15, angle + 90.0)
        colour = _mix_color(tree, lines, checker.outputs["Color"], spec.noise_color)
    elif pattern == "herringbone":
        a = _stripes(tree, planar, period, 0.5, 45.0)
        b = _stripes(tree, planar, period * 2.0, 0.5, angle)
        x = _n(tree, "ShaderNodeMath", operation="COMPARE")
        _link(tree, a, x.inputs[0])
        _link(tree, b, x.inputs[1])
        x.inputs[2].default_value = 0.5
        colour = _mix_color(tree, x.outputs[0], spec.base_color, spec.noise_color)
    elif pattern == "waves":
        wave = _n(tree, "ShaderNodeTexWave", wave_type="RINGS")
        wave.inputs["Scale"].default_value = 1.0 / max(period, 1e-4)
        wave.inputs["Distortion"].default_value = 4.0
        _link(tree, planar, wave.inputs["Vector"])
        colour = _mix_color(tree, wave.outputs["Fac"], spec.base_color, spec.noise_color)
    elif pattern == "noise":
        tex = _noise(tree, _object_coords(tree), period, 5.0, 0.6)
        colour = _mix_color(tree, _ramp(tree, tex.outputs["Fac"], [(0.35, 0.0), (0.65, 1.0)]),
                            spec.base_color, spec.noise_color)
    elif pattern == "floral":
        colour = _floral(tree, planar, spec)
    elif pattern == "geometric":
        colour = _geometric(tree, planar, spec)
    else:
        # Plain: slow mottling between the two tones.
        colour = _mix_color(tree, _noise(tree, _object_coords(tree), 0.08).outputs["Fac"],
                            spec.base_color, spec.noise_color)
    weave = _weave(tree, planar, spec.params.get("weave_m", min(period, 0.003) if pattern != "plain" else period))
    crevice = _math(tree, "MULTIPLY", _math(tree, "SUBTRACT", 1.0, weave), 0.35)
    colour = _mix_color(tree, crevice, colour, (0.0, 0.0, 0.0))
    _link(tree, colour, bsdf.inputs["Base Color"])
    bsdf.inputs["Sheen Weight"].default_value = 0.3
    _bump(tree, bsdf, weave, 0.25, 0.0008)


def _metal(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    bsdf.inputs["Metallic"].default_value = max(spec.metallic, 0.9)
    coords = _object_coords(tree)
    tex = _noise(tree, coords, spec.noise_scale_m, 3.0)
    rough = _n(tree, "ShaderNodeMapRange")
    _link(tree, tex.outputs["Fac"], rough.inputs["Value"])
    rough.inputs["To Min"].default_value = max(spec.roughness - 0.08, 0.0)
    rough.inputs["To Max"].default_value = spec.roughness + 0.08
    _link(tree, rough.outputs["Result"], bsdf.inputs["Roughness"])
    _link(tree, _mix_color(tree, tex.outputs["Fac"], spec.base_color, spec.noise_color),
          bsdf.inputs["Base Color"])


def _glass(tree, bsdf, spec: Material) -> None:
    """A thin pane: mostly a Transparent BSDF (shadow rays pass, so sunlight enters) mixed
    with a glossy reflection by a Fresnel factor."""
    out = tree.nodes["Material Output"]
    transparent = _n(tree, "ShaderNodeBsdfTransparent")
    transparent.inputs["Color"].default_value = _rgba(spec.base_color)
    _base(bsdf, spec)
    bsdf.inputs["Roughness"].default_value = min(spec.roughness, 0.05)
    fresnel = _n(tree, "ShaderNodeFresnel")
    fresnel.inputs["IOR"].default_value = 1.5
    mix = _n(tree, "ShaderNodeMixShader")
    _link(tree, fresnel.outputs["Fac"], mix.inputs["Fac"])
    _link(tree, transparent.outputs[0], mix.inputs[1])
    _link(tree, bsdf.outputs[0], mix.inputs[2])
    _link(tree, mix.outputs[0], out.inputs["Surface"])


def _marble(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    coords = _object_coords(tree)
    wave = _n(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="DIAGONAL")
    wave.inputs["Scale"].default_value = 1.0 / max(spec.noise_scale_m, 1e-3)
    wave.inputs["Distortion"].default_value = 12.0
    wave.inputs["Detail"].default_value = 6.0
    wave.inputs["Detail Roughness"].default_value = 0.6
    _link(tree, coords, wave.inputs["Vector"])
    veins = _ramp(tree, wave.outputs["Fac"], [(0.0, 1.0), (0.06, 0.0), (0.94, 0.0), (1.0, 1.0)])
    cloud = _noise(tree, coords, spec.noise_scale_m * 0.5, 5.0)
    base = _mix_color(tree, cloud.outputs["Fac"], spec.base_color, [c * 0.93 for c in spec.base_color])
    _link(tree, _mix_color(tree, veins, base, spec.noise_color), bsdf.inputs["Base Color"])
    bsdf.inputs["Coat Weight"].default_value = 0.3


def _plastic(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    coords = _object_coords(tree)
    tex = _noise(tree, coords, spec.noise_scale_m, 3.0)
    _link(tree, _mix_color(tree, tex.outputs["Fac"], spec.base_color, spec.noise_color),
          bsdf.inputs["Base Color"])
    sss = spec.params.get("subsurface", 0.0)
    if sss > 0:
        bsdf.inputs["Subsurface Weight"].default_value = sss
        bsdf.inputs["Subsurface Radius"].default_value = (0.02, 0.05, 0.01)


def _skin(tree, bsdf, spec: Material) -> None:
    _base(bsdf, spec)
    bsdf.inputs["Subsurface Weight"].default_value = spec.params.get("subsurface", 0.15)
    bsdf.inputs["Subsurface Radius"].default_value = (0.01, 0.004, 0.002)
    tex = _noise(tree, _object_coords(tree), max(spec.noise_scale_m, 0.005), 3.0)
    _link(tree, _mix_color(tree, tex.outputs["Fac"], spec.base_color, spec.noise_color),
          bsdf.inputs["Base Color"])


def _emission(tree, bsdf, spec: Material) -> None:
    """A glowing surface: emission added to a diffuse base (a lamp shade lit from inside, a
    screen); pattern "noise" modulates it like an image."""
    _base(bsdf, spec)
    bsdf.inputs["Emission Strength"].default_value = spec.emission_strength
    if spec.pattern == "noise":
        tex = _noise(tree, _object_coords(tree), spec.noise_scale_m, 4.0)
        colour = _mix_color(tree, tex.outputs["Fac"], spec.base_color, spec.noise_color)
        _link(tree, colour, bsdf.inputs["Emission Color"])
    else:
        bsdf.inputs["Emission Color"].default_value = _rgba(spec.base_color)


def _leather(tree, bsdf, spec: Material) -> None:
    """Pebbled hide: Voronoi cells of ``noise_scale_m`` as a bump, darker creases, a faint coat."""
    _base(bsdf, spec)
    coords = _object_coords(tree)
    cells = _n(tree, "ShaderNodeTexVoronoi", feature="DISTANCE_TO_EDGE")
    cells.inputs["Scale"].default_value = 1.0 / max(spec.noise_scale_m, 1e-4)
    _link(tree, coords, cells.inputs["Vector"])
    crease = _ramp(tree, cells.outputs["Distance"], [(0.0, 1.0), (0.12, 0.0), (1.0, 0.0)])
    wear = _noise(tree, coords, spec.noise_scale_m * 40, 3.0)
    colour = _mix_color(tree, wear.outputs["Fac"], spec.base_color, spec.noise_color)
    colour = _mix_color(tree, crease, colour, [c * 0.6 for c in spec.base_color])
    _link(tree, colour, bsdf.inputs["Base Color"])
    bsdf.inputs["Coat Weight"].default_value = 0.15
    _bump(tree, bsdf, cells.outputs["Distance"], 0.6, 0.001)


def _ceramic(tree, bsdf, spec: Material) -> None:
    """Glazed earthenware: a clear coat over a faintly mottled glaze."""
    _base(bsdf, spec)
    tex = _noise(tree, _object_coords(tree), spec.noise_scale_m, 3.0)
    _link(tree, _mix_color(tree, tex.outputs["Fac"], spec.base_color, spec.noise_color),
          bsdf.inputs["Base Color"])
    bsdf.inputs["Coat Weight"].default_value = spec.params.get("glaze", 0.7)
    bsdf.inputs["Coat Roughness"].default_value = 0.05


def _band(tree, coord, lo: float, hi: float, period: float):
    """1 where frac(coord / period) is in [lo, hi), else 0."""
    div = _n(tree, "ShaderNodeMath", operation="DIVIDE")
    _link(tree, coord, div.inputs[0])
    div.inputs[1].default_value = max(period, 1e-4)
    frac = _n(tree, "ShaderNodeMath", operation="FRACT")
    _link(tree, div.outputs[0], frac.inputs[0])
    above = _n(tree, "ShaderNodeMath", operation="GREATER_THAN")
    _link(tree, frac.outputs[0], above.inputs[0])
    above.inputs[1].default_value = lo
    below = _n(tree, "ShaderNodeMath", operation="LESS_THAN")
    _link(tree, frac.outputs[0], below.inputs[0])
    below.inputs[1].default_value = hi
    both = _n(tree, "ShaderNodeMath", operation="MULTIPLY")
    _link(tree, above.outputs[0], both.inputs[0])
    _link(tree, below.outputs[0], both.inputs[1])
    return both.outputs[0]


def _spines(tree, uv, spec: Material):
    """(colour, gap) of a row of book spines along the planar u axis: spines of random widths
    (1D Voronoi cells, ``noise_scale_m`` on average), each a muted colour of random hue pulled
    toward ``base_color`` by ``params["uniformity"]``, with a label band of ``noise_color``
    ``params["label_height_m"]`` high at a random height; ``gap`` is 1 between spines."""
    along = _math(tree, "ADD", _math(tree, "DIVIDE", uv.outputs["X"], max(spec.noise_scale_m, 1e-4)),
                  spec.params.get("seed", 0.0) * 3.7)
    cells = _n(tree, "ShaderNodeTexVoronoi", voronoi_dimensions="1D", feature="F1")
    edges = _n(tree, "ShaderNodeTexVoronoi", voronoi_dimensions="1D", feature="DISTANCE_TO_EDGE")
    for node in (cells, edges):
        node.inputs["Scale"].default_value = 1.0
        _link(tree, along, node.inputs["W"])
    rnd = _n(tree, "ShaderNodeSeparateColor")
    _link(tree, cells.outputs["Color"], rnd.inputs["Color"])
    hsv = _n(tree, "ShaderNodeCombineColor", mode="HSV")
    _link(tree, rnd.outputs["Red"], hsv.inputs[0])
    _link(tree, _math(tree, "MULTIPLY_ADD", rnd.outputs["Green"], 0.45, 0.3), hsv.inputs[1])
    _link(tree, _math(tree, "MULTIPLY_ADD", rnd.outputs["Blue"], 0.45, 0.08), hsv.inputs[2])
    colour = _mix_color(tree, spec.params.get("uniformity", 0.3), hsv.outputs["Color"], spec.base_color)
    # One label every 0.4 m up the spine at a random height: a book shows one or none.
    period = 0.4
    label_h = spec.params.get("label_height_m", 0.04)
    height = _math(tree, "MULTIPLY_ADD", rnd.outputs["Green"], period, uv.outputs["Y"])
    label = _band(tree, height, 0.0, min(label_h / period, 0.9), period)
    label = _math(tree, "MULTIPLY", label, _math(tree, "GREATER_THAN", rnd.outputs["Blue"], 0.3))
    colour = _mix_color(tree, label, colour, spec.noise_color)
    gap = _math(tree, "LESS_THAN", edges.outputs["Distance"], 0.04)
    colour = _mix_color(tree, gap, colour, [c * 0.2 for c in spec.base_color])
    return colour, gap


def _paper(tree, bsdf, spec: Material) -> None:
    """Paper and card. Pattern "spines": a row of book spines ``noise_scale_m`` wide along the
    planar u axis, each a random colour pulled toward ``base_color``, with a light label band
    (``noise_color``) across each at ``params["label_height_m"]``; "print": a printed label
    (a coloured block and lines of text-like marks on ``base_color`` paper); else plain paper."""
    _base(bsdf, spec)
    planar = _planar_coords(tree)
    uv = _n(tree, "ShaderNodeSeparateXYZ")
    _link(tree, planar, uv.inputs[0])
    fibre = _noise(tree, _object_coords(tree), 0.002, 2.0)
    if spec.pattern == "spines":
        colour, gap = _spines(tree, uv, spec)
        _bump(tree, bsdf, gap, 0.4, 0.002, invert=True)
    elif spec.pattern == "print":
        size = spec.noise_scale_m
        text = _band(tree, uv.outputs["Y"], 0.0, 0.45, size * 0.08)
        words = _noise(tree, planar, size * 0.05, 1.0)
        marks = _n(tree, "ShaderNodeMath", operation="MULTIPLY")
        _link(tree, text, marks.inputs[0])
        gt = _n(tree, "ShaderNodeMath", operation="GREATER_THAN")
        _link(tree, words.outputs["Fac"], gt.inputs[0])
        gt.inputs[1].default_value = 0.48
        _link(tree, gt.outputs[0], marks.inputs[1])
        block = _band(tree, uv.outputs["Y"], 0.0, 0.4, size)
        colour = _mix_color(tree, block, spec.base_color, spec.noise_color)
        colour = _mix_color(tree, marks.outputs[0], colour, [c * 0.15 for c in spec.base_color])
    else:
        colour = _mix_color(tree, fibre.outputs["Fac"], spec.base_color, spec.noise_color)
    _link(tree, colour, bsdf.inputs["Base Color"])


def _foliage(tree, bsdf, spec: Material) -> None:
    """Leaves: green with lighter veins every ``noise_scale_m``, a little waxy sheen, and part
    Translucent BSDF so back-lit leaves glow."""
    _base(bsdf, spec)
    coords = _object_coords(tree)
    veins = _n(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="DIAGONAL")
    veins.inputs["Scale"].default_value = 1.0 / max(spec.noise_scale_m, 1e-3)
    veins.inputs["Distortion"].default_value = 2.0
    _link(tree, coords, veins.inputs["Vector"])
    vein = _ramp(tree, veins.outputs["Fac"], [(0.0, 1.0), (0.18, 0.0), (1.0, 0.0)])
    mottle = _noise(tree, coords, spec.noise_scale_m * 2, 3.0)
    colour = _mix_color(tree, mottle.outputs["Fac"], spec.base_color, [c * 0.75 for c in spec.base_color])
    colour = _mix_color(tree, vein, colour, spec.noise_color)
    _link(tree, colour, bsdf.inputs["Base Color"])
    bsdf.inputs["Coat Weight"].default_value = 0.2
    translucent = _n(tree, "ShaderNodeBsdfTranslucent")
    _link(tree, colour, translucent.inputs["Color"])
    mix = _n(tree, "ShaderNodeMixShader")
    mix.inputs["Fac"].default_value = spec.params.get("translucency", 0.3)
    _link(tree, bsdf.outputs[0], mix.inputs[1])
    _link(tree, translucent.outputs[0], mix.inputs[2])
    _link(tree, mix.outputs[0], tree.nodes["Material Output"].inputs["Surface"])


_BUILDERS = {"plaster": _plaster, "wood": _wood, "tiles": _tiles, "carpet": _carpet,
             "fabric": _fabric, "metal": _metal, "glass": _glass, "marble": _marble,
             "plastic": _plastic, "skin": _skin, "emission": _emission, "leather": _leather,
             "ceramic": _ceramic, "paper": _paper, "foliage": _foliage}
