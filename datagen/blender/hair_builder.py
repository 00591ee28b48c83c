"""Blender objects for hair parts (:class:`~datagen.spec.MeshPart` with strands): the cap or core
mesh with a streaked hair shader, and the strands as a hair-curves object that Cycles renders
as curves (camera-facing ribbons by default) with the Principled Hair BSDF.

Strands are real geometry in the exact passes: a pixel is hair where its ray's first hit is a
strand, with no alpha to threshold (see :mod:`datagen.blender.annotations`).
"""

from __future__ import annotations

import bpy
import numpy as np

from datagen.blender import bpy_helpers as bh
from datagen.spec import Material, MeshPart


def strand_object(name: str, part: MeshPart, material: bpy.types.Material) -> bpy.types.Object:
    """The part's strands, (strand_count, curve_points, 3), as one hair-curves object (Cycles
    draws Catmull-Rom curves through the points, ``curve_radius`` from root to tip)."""
    strands = np.ascontiguousarray(part.strands(), dtype=np.float32)
    n, p = strands.shape[:2]
    curves = bpy.data.hair_curves.new(name)
    curves.add_curves([p] * n)
    curves.position_data.foreach_set("vector", strands.ravel())
    radius = curves.attributes.get("radius") or curves.attributes.new("radius", "FLOAT", "POINT")
    radius.data.foreach_set("value", np.tile(np.asarray(part.curve_radius, np.float32), n))
    curves.materials.append(material)
    return bpy.data.objects.new(name, curves)


# Hair parts whose mesh is a hair tie (an elastic band), not hair: ``datagen.people.hair``'s
# ponytail and braids parts.
TIE_PARTS = ("ponytail", "braids")
TIE_COLOUR = (0.02, 0.02, 0.025)
ROOT_SHADE = 0.6  # a strand's colour at its root over its tip's


def hair_objects(name: str, part: MeshPart) -> list[bpy.types.Object]:
    """The part's mesh (cap, bun core: the hair shader on a mesh; a tie: a plain dark one) and
    its strands (the strand shader), all in the part's hair colour."""
    spec = part.material or Material((0.03, 0.02, 0.012), (0.05, 0.03, 0.02), 0.004, 0.4)
    objects = []
    if len(part.faces):
        obj = bh.mesh_object(name, part.vertices[:part.surface_vertex_count()], part.faces,
                             corner_uv=part.uv)
        if part.name in TIE_PARTS:
            obj.data.materials.append(bh.principled_material(f"{name}_tie", TIE_COLOUR, 0.6))
        else:
            obj.data.materials.append(hair_mesh_material(f"{name}_hair", spec))
        objects.append(obj)
    if part.strand_count:
        objects.append(strand_object(f"{name}_strands", part,
                                     strand_material(f"{name}_strands", spec)))
    return objects


def strand_material(name: str, spec: Material) -> bpy.types.Material:
    """Principled Hair BSDF (Chiang model) coloured directly by ``spec.base_color``, with a
    random per-strand shift between it and ``noise_color`` so locks differ a little, darkening
    to :data:`ROOT_SHADE` of it at the root."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    tree.nodes.clear()
    hair = bh.node(tree, "ShaderNodeBsdfHairPrincipled", parametrization="COLOR")
    hair.inputs["Roughness"].default_value = max(0.25, spec.roughness * 0.8)
    hair.inputs["Radial Roughness"].default_value = 0.5
    hair.inputs["Coat"].default_value = 0.1
    info = bh.node(tree, "ShaderNodeHairInfo")
    mix = bh.node(tree, "ShaderNodeMix", data_type="RGBA")
    # Direct colouring reads lighter than the same albedo on a mesh (light scatters through
    # the strands), so the strand colour is darkened to match the cap's.
    mix.inputs["A"].default_value = (*(0.75 * c for c in spec.base_color), 1.0)
    mix.inputs["B"].default_value = (*(0.75 * c for c in spec.noise_color), 1.0)
    shrink = bh.node(tree, "ShaderNodeMath", operation="MULTIPLY")
    shrink.inputs[1].default_value = 0.35
    tree.links.new(info.outputs["Random"], shrink.inputs[0])
    tree.links.new(shrink.outputs[0], mix.inputs["Factor"])
    # Darker towards the root (the light inside a head of hair is less than on its surface and
    # the path tracer's few bounces miss some): a lock's tip stands out against the hair under
    # it, so curls show their texture and volume instead of one flat blob of colour.
    depth = bh.node(tree, "ShaderNodeMath", operation="MULTIPLY_ADD")
    depth.inputs[1].default_value = 1.0 - ROOT_SHADE
    depth.inputs[2].default_value = ROOT_SHADE
    tree.links.new(info.outputs["Intercept"], depth.inputs[0])
    shade = bh.node(tree, "ShaderNodeVectorMath", operation="SCALE")
    tree.links.new(mix.outputs["Result"], shade.inputs["Vector"])
    tree.links.new(depth.outputs[0], shade.inputs["Scale"])
    tree.links.new(shade.outputs["Vector"], hair.inputs["Color"])
    out = bh.node(tree, "ShaderNodeOutputMaterial")
    tree.links.new(hair.outputs[0], out.inputs["Surface"])
    return mat


def hair_mesh_material(name: str, spec: Material) -> bpy.types.Material:
    """Hair on a mesh (the cap under the strands, a bun's core): strands suggested by thin bands
    (a stretched wave texture in object space) mixing the base colour with its lighter
    ``noise_color``."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    # Rougher than the strands: a glossy cap shows through a parting as a bright bald patch.
    bsdf.inputs["Roughness"].default_value = max(0.7, spec.roughness)
    coords = bh.node(tree, "ShaderNodeTexCoord")
    wave = bh.node(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="X")
    wave.inputs["Scale"].default_value = 1.0 / max(spec.noise_scale_m, 1e-3) / 6.0
    wave.inputs["Distortion"].default_value = 6.0
    wave.inputs["Detail"].default_value = 4.0
    mix = bh.node(tree, "ShaderNodeMix", data_type="RGBA")
    # A little darker than the strands over it (see strand_material; a lit cap read lighter
    # than them), and little sheen: a parting or a thin patch should not shine through as a
    # light line.
    mix.inputs["A"].default_value = (*(0.55 * c for c in spec.base_color), 1.0)
    mix.inputs["B"].default_value = (*(0.55 * c for c in spec.noise_color), 1.0)
    power = bh.node(tree, "ShaderNodeMath", operation="POWER")
    power.inputs[1].default_value = 3.0
    tree.links.new(coords.outputs["Object"], wave.inputs["Vector"])
    tree.links.new(wave.outputs["Fac"], power.inputs[0])
    tree.links.new(power.outputs[0], mix.inputs["Factor"])
    tree.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
    # Almost no specular: on dark hair a dielectric's 4 % reflection of a bright room outshone
    # the base colour, and the cap seen through a parting read as a grey patch.
    bsdf.inputs["Specular IOR Level"].default_value = 0.1
    bsdf.inputs["Sheen Weight"].default_value = 0.0
    bsdf.inputs["Coat Weight"].default_value = 0.0
    return mat
