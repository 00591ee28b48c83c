"""The body's shader: skin with per-region tone from Anny's CC0 MakeHuman region masks (lips,
finger- and toenails, ears and eyelids, the inside of the mouth), subsurface scattering, and
the eyes (iris, pupil, sclera, a wet cornea) painted on Anny's eyeballs from the body's
``hg_eye`` point attribute (:attr:`datagen.spec.MeshPart.eye`).

The masks ship with the ``anny`` package (``anny/data/mpfb2/textures``, 2048 x 2048 greyscale in
Anny's UV layout); they are packed once per process into one 1024 x 1024 RGBA image, so the
shader makes one texture lookup: R lips, G nails, B flush (ears, eyelids, a little of the face,
and where MakeHuman's SSS map marks thin skin), A inside of the mouth.
"""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import bpy
import numpy as np

from datagen.blender import bpy_helpers as bh
from datagen.spec import Material

ATTR_EYE = "hg_eye"  # point FLOAT_VECTOR on bodies: (x, y) across the gaze / radius, 1 on eyes
REGION_IMAGE = "hamgen_skin_regions"
REGION_SIZE = 1024

# Region tints relative to the skin colour (linear RGB multipliers) and fixed colours.
LIP_TINT = (0.68, 0.36, 0.38)
# The look's lip strength (0..1) spans this much of the tint: lips are always clearly redder
# and darker than the skin round them (a half-strength tint read as pale lips).
LIP_STRENGTH = (0.7, 1.0)
FLUSH_TINT = (1.0, 0.8, 0.78)
NAIL_COLOUR = (0.78, 0.62, 0.58)
MOUTH_COLOUR = (0.22, 0.035, 0.035)
# Sclera darker than paper white: a brighter one reads as blank white eyes at tile size.
SCLERA_COLOUR = (0.42, 0.39, 0.35)
CORNEA_COAT = 0.35  # coat weight on the eyes
CORNEA_IOR = 1.376
# Eye radii in units of the eyeball radius (projected): iris edge, pupil edge.
IRIS_RADIUS = 0.46
PUPIL_RADIUS = 0.15


def _texture_dir() -> Path:
    spec = importlib.util.find_spec("anny")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("the anny package is not installed: its skin region masks are needed")
    return Path(next(iter(spec.submodule_search_locations))) / "data" / "mpfb2" / "textures"


@functools.lru_cache(maxsize=1)
def region_pixels() -> np.ndarray:
    """(REGION_SIZE, REGION_SIZE, 4) float32 region masks in [0, 1], Blender's row order
    (bottom row first): R lips, G nails, B flush, A inside of the mouth."""
    from PIL import Image

    folder = _texture_dir()

    def mask(name: str) -> np.ndarray:
        with Image.open(folder / f"mpfb_{name}.jpg") as img:
            small = img.convert("L").resize((REGION_SIZE, REGION_SIZE), Image.Resampling.BOX)
        return np.asarray(small, dtype=np.float32)[::-1] / 255.0

    nails = np.maximum(mask("fingernails"), mask("toenails"))
    # MakeHuman's SSS map is ~0.3 on most skin and up to ~0.5 where skin is thin and redder
    # (nose, lips, ears, eyelids, finger tips): its excess is the flush, with the region masks.
    with Image.open(folder / "sss.png") as img:
        thin = np.asarray(img.convert("L").resize((REGION_SIZE, REGION_SIZE),
                                                  Image.Resampling.BOX), dtype=np.float32)
    thin = np.clip((thin[::-1] - 80.0) / 40.0, 0.0, 1.0)
    flush = np.clip(0.5 * mask("ears") + 0.7 * mask("eyelids") + 0.15 * mask("face") + thin,
                    0.0, 1.0)
    return np.ascontiguousarray(np.stack([mask("lips"), nails, flush, mask("inside-mouth")],
                                         axis=-1))


def region_image() -> bpy.types.Image:
    """The packed region-mask image (one per Blender file, made on first use)."""
    image = bpy.data.images.get(REGION_IMAGE)
    if image is None:
        image = bpy.data.images.new(REGION_IMAGE, REGION_SIZE, REGION_SIZE, alpha=True,
                                    float_buffer=False, is_data=True)
        image.alpha_mode = "CHANNEL_PACKED"
        # Held in memory for the session (packing it into the file would cost ~0.4 s a scene).
        image.pixels.foreach_set(region_pixels().ravel())
        image.update()
    return image


def skin_material(name: str, spec: Material) -> bpy.types.Material:
    """Skin and eyes of one body (see module doc). ``spec``: the skin's base tone blotched with
    ``noise_color`` by a noise on Anny's UV map (features of ``noise_scale_m``), roughness;
    ``params``: subsurface weight and scale (m), lip strength ``lips`` (0..1), iris colour
    ``iris_r/g/b``. Red-first scattering radii as in real skin. Without an iris colour (the
    baseline look, ``persons.simple_look``) it is the plain skin: blotches and subsurface only."""
    if "iris_r" not in spec.params:
        return plain_skin_material(name, spec)
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    n, link = bh.node, tree.links.new
    bsdf = tree.nodes["Principled BSDF"]
    params = spec.params

    def mix(a, b, fac, data_type: str = "RGBA"):
        node = n(tree, "ShaderNodeMix", data_type=data_type)
        for socket, value in zip(("A", "B"), (a, b)):
            if isinstance(value, tuple):
                node.inputs[socket].default_value = (*value, 1.0)
            elif isinstance(value, float):
                node.inputs[socket].default_value = value
            else:
                link(value, node.inputs[socket])
        if isinstance(fac, float):
            node.inputs["Factor"].default_value = fac
        else:
            link(fac, node.inputs["Factor"])
        return node.outputs["Result"]

    def math(op: str, a, b=None, c=None):
        node = n(tree, "ShaderNodeMath", operation=op)
        for k, value in enumerate((a, b, c)):
            if value is None:
                continue
            if isinstance(value, float):
                node.inputs[k].default_value = value
            else:
                link(value, node.inputs[k])
        return node.outputs[0]

    def tint(colour_socket, multiplier: tuple[float, float, float]):
        node = n(tree, "ShaderNodeMix", data_type="RGBA", blend_type="MULTIPLY")
        node.inputs["Factor"].default_value = 1.0
        link(colour_socket, node.inputs["A"])
        node.inputs["B"].default_value = (*multiplier, 1.0)
        return node.outputs["Result"]

    def smooth_step(lo: float, hi: float, value):
        node = n(tree, "ShaderNodeMapRange", interpolation_type="SMOOTHSTEP")
        node.inputs["From Min"].default_value = lo
        node.inputs["From Max"].default_value = hi
        link(value, node.inputs["Value"])
        return node.outputs["Result"]

    # Skin: the blotched base, then flush, lips, nails and mouth from the region masks.
    uv = n(tree, "ShaderNodeUVMap", uv_map="UVMap").outputs["UV"]
    noise = n(tree, "ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 1.7 / max(spec.noise_scale_m, 1e-3)
    noise.inputs["Detail"].default_value = 4.0
    link(uv, noise.inputs["Vector"])
    colour = mix(spec.base_color, spec.noise_color, smooth_step(0.35, 0.75, noise.outputs["Fac"]))
    regions = n(tree, "ShaderNodeTexImage", interpolation="Linear")
    regions.image = region_image()
    link(uv, regions.inputs["Vector"])
    masks = n(tree, "ShaderNodeSeparateColor")
    link(regions.outputs["Color"], masks.inputs["Color"])
    lips, nails, flush = masks.outputs[0], masks.outputs[1], masks.outputs[2]
    colour = mix(colour, tint(colour, FLUSH_TINT), math("MULTIPLY", flush, 0.6))
    strength = LIP_STRENGTH[0] + (LIP_STRENGTH[1] - LIP_STRENGTH[0]) * params.get("lips", 0.8)
    colour = mix(colour, tint(colour, LIP_TINT), math("MULTIPLY", lips, strength))
    colour = mix(colour, mix(colour, NAIL_COLOUR, 0.6), nails)
    colour = mix(colour, MOUTH_COLOUR, regions.outputs["Alpha"])
    roughness = mix(spec.roughness, 0.3, math("MAXIMUM", lips, nails), "FLOAT")

    # Eyes: sclera, iris with fibres and a darker limbal ring, pupil; wet (low roughness, coat).
    eye = n(tree, "ShaderNodeAttribute", attribute_name=ATTR_EYE, attribute_type="GEOMETRY")
    eye_xyz = n(tree, "ShaderNodeSeparateXYZ")
    link(eye.outputs["Vector"], eye_xyz.inputs["Vector"])
    on_eye = eye_xyz.outputs["Z"]
    flat = n(tree, "ShaderNodeVectorMath", operation="MULTIPLY")
    link(eye.outputs["Vector"], flat.inputs[0])
    flat.inputs[1].default_value = (1.0, 1.0, 0.0)
    length = n(tree, "ShaderNodeVectorMath", operation="LENGTH")
    link(flat.outputs["Vector"], length.inputs[0])
    radius = length.outputs["Value"]
    fibres = n(tree, "ShaderNodeTexNoise", noise_dimensions="2D")
    fibres.inputs["Scale"].default_value = 14.0
    fibres.inputs["Detail"].default_value = 2.0
    link(eye.outputs["Vector"], fibres.inputs["Vector"])
    iris = (params.get("iris_r", 0.09), params.get("iris_g", 0.045), params.get("iris_b", 0.018))
    lighter = tuple(min(1.0, c * k) for c, k in zip(iris, (1.9, 1.7, 1.4)))
    iris_colour = mix(iris, lighter, smooth_step(0.35, 0.7, fibres.outputs["Fac"]))
    iris_colour = mix(iris_colour, (0.01, 0.008, 0.006),
                      math("MULTIPLY", smooth_step(IRIS_RADIUS - 0.08, IRIS_RADIUS, radius), 0.7))
    eye_colour = mix(SCLERA_COLOUR, iris_colour,
                     math("SUBTRACT", 1.0, smooth_step(IRIS_RADIUS, IRIS_RADIUS + 0.03, radius)))
    eye_colour = mix(eye_colour, (0.004, 0.004, 0.004),
                     math("SUBTRACT", 1.0, smooth_step(PUPIL_RADIUS - 0.02, PUPIL_RADIUS, radius)))
    link(mix(colour, eye_colour, on_eye), bsdf.inputs["Base Color"])
    # The eye's own surface is fairly matte (a mirror-like base and coat would wash a dark iris
    # out with the room's reflection); the coat is the wet cornea's highlight, at the cornea's
    # index and a third of the weight: a full coat's Fresnel grew towards the edge of an eye looking
    # aside or down (seen obliquely), and its reflection of a bright room read as grey eyes.
    link(mix(roughness, 0.3, on_eye, "FLOAT"), bsdf.inputs["Roughness"])
    link(math("MULTIPLY", on_eye, CORNEA_COAT), bsdf.inputs["Coat Weight"])
    bsdf.inputs["Coat Roughness"].default_value = 0.02
    bsdf.inputs["Coat IOR"].default_value = CORNEA_IOR
    # More scattering where the skin is thin (the flush), none in the eyes.
    scatter = math("MULTIPLY", math("MULTIPLY_ADD", flush, 0.8, 1.0),
                   params.get("subsurface", 0.15))
    link(math("MULTIPLY", math("SUBTRACT", 1.0, on_eye), scatter),
         bsdf.inputs["Subsurface Weight"])
    bsdf.inputs["Subsurface Radius"].default_value = (1.0, 0.35, 0.2)
    bsdf.inputs["Subsurface Scale"].default_value = params.get("subsurface_scale", 0.006)
    bsdf.inputs["Specular IOR Level"].default_value = 0.45
    return mat


def plain_skin_material(name: str, spec: Material) -> bpy.types.Material:
    """The baseline skin: the base tone blotched with ``noise_color`` by a noise on Anny's UV
    map, subsurface weight and scale from ``spec.params``; no regions, eyes painted as skin."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = spec.roughness
    bsdf.inputs["Subsurface Weight"].default_value = spec.params.get("subsurface", 0.15)
    bsdf.inputs["Subsurface Radius"].default_value = (1.0, 0.35, 0.2)
    bsdf.inputs["Subsurface Scale"].default_value = spec.params.get("subsurface_scale", 0.006)
    uv = bh.node(tree, "ShaderNodeUVMap", uv_map="UVMap")
    noise = bh.node(tree, "ShaderNodeTexNoise")
    noise.inputs["Scale"].default_value = 1.7 / max(spec.noise_scale_m, 1e-3)
    noise.inputs["Detail"].default_value = 4.0
    ramp = bh.node(tree, "ShaderNodeMapRange")
    ramp.inputs["From Min"].default_value = 0.35
    ramp.inputs["From Max"].default_value = 0.75
    mix = bh.node(tree, "ShaderNodeMix", data_type="RGBA")
    mix.inputs["A"].default_value = (*spec.base_color, 1.0)
    mix.inputs["B"].default_value = (*spec.noise_color, 1.0)
    tree.links.new(uv.outputs["UV"], noise.inputs["Vector"])
    tree.links.new(noise.outputs["Fac"], ramp.inputs["Value"])
    tree.links.new(ramp.outputs["Result"], mix.inputs["Factor"])
    tree.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
    bsdf.inputs["Specular IOR Level"].default_value = 0.45
    return mat
