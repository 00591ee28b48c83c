"""Blender objects for a :class:`~datagen.spec.PersonSpec`: the body carrying the DensePose
attributes (the annotation layer routes them to AOVs) with a skin shader, its garments (fabric
shader of :mod:`datagen.blender.materials`) and hair (a streaked hair shader)."""

from __future__ import annotations

import bpy
import numpy as np

from datagen.blender import annotations
from datagen.blender import bpy_helpers as bh
from datagen.blender.materials import build_material
from datagen.spec import Material, MeshPart, PersonSpec


def person_objects(person: PersonSpec) -> list[bpy.types.Object]:
    """One object per mesh part, each with ``pass_index`` = person ID (unlinked)."""
    return [_part_object(person, k, part) for k, part in enumerate(person.meshes)]


def body_object(name: str, part: MeshPart, skin: Material | None,
                skin_color: tuple[float, float, float] = (0.6, 0.42, 0.33)) -> bpy.types.Object:
    """The body mesh carrying the DensePose attributes (template coordinate per vertex; UV and
    part per face corner)."""
    # The DensePose UV and part per face corner, so the annotation shader reads one attribute.
    uv_part = np.concatenate([part.uv, np.broadcast_to(
        part.part.astype(np.float32)[:, None, None], (*part.uv.shape[:2], 1))], axis=-1)
    obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv,
                         point_vectors={annotations.ATTR_TEMPLATE: part.template},
                         corner_vectors={annotations.ATTR_UV_PART: uv_part})
    if skin is not None:
        mat = skin_material(f"{name}_skin", skin)
    else:
        mat = bh.principled_material(f"{name}_skin", skin_color, 0.5)
    obj.data.materials.append(mat)
    obj["hamgen_role"] = "body"
    return obj


def _part_object(person: PersonSpec, k: int, part: MeshPart) -> bpy.types.Object:
    name = f"person{person.id:02d}_{part.role}{k}"
    if part.role == "body":
        obj = body_object(name, part, part.material, person.skin_color)
    else:
        obj = accessory_object(name, part)
    obj.pass_index = person.id
    if part.role == "body":
        obj[annotations.PROP_BODY_ID] = float(person.id)
    else:
        obj[annotations.PROP_SEE_THROUGH] = 1.0
    return obj


def accessory_object(name: str, part: MeshPart) -> bpy.types.Object:
    """A garment or hair mesh with its material."""
    obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv)
    if part.role == "hair" and part.material is not None:
        mat = hair_material(f"{name}_hair", part.material)
    elif part.material is not None:
        mat = build_material(f"{name}_mat", part.material)
    else:
        mat = bh.principled_material(f"{name}_fabric", (0.3, 0.3, 0.35), 0.8)
    obj.data.materials.append(mat)
    obj["hamgen_role"] = part.role
    return obj


def skin_material(name: str, spec: Material) -> bpy.types.Material:
    """Skin: base tone blotched with ``noise_color`` by a noise on Anny's UV map (features of
    ``noise_scale_m`` ~ UV units of a 1.7 m body), subsurface scattering whose weight and radius
    scale come from ``spec.params`` (``subsurface``, ``subsurface_scale`` metres), red-first
    scattering radii as in real skin."""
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


def hair_material(name: str, spec: Material) -> bpy.types.Material:
    """Hair on a mesh: strands suggested by thin bands (a stretched wave texture in object
    space) mixing the base colour with its lighter ``noise_color``, fairly glossy, with a sheen."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Roughness"].default_value = spec.roughness
    coords = bh.node(tree, "ShaderNodeTexCoord")
    wave = bh.node(tree, "ShaderNodeTexWave", wave_type="BANDS", bands_direction="X")
    wave.inputs["Scale"].default_value = 1.0 / max(spec.noise_scale_m, 1e-3) / 6.0
    wave.inputs["Distortion"].default_value = 6.0
    wave.inputs["Detail"].default_value = 4.0
    mix = bh.node(tree, "ShaderNodeMix", data_type="RGBA")
    mix.inputs["A"].default_value = (*spec.base_color, 1.0)
    mix.inputs["B"].default_value = (*spec.noise_color, 1.0)
    power = bh.node(tree, "ShaderNodeMath", operation="POWER")
    power.inputs[1].default_value = 3.0
    tree.links.new(coords.outputs["Object"], wave.inputs["Vector"])
    tree.links.new(wave.outputs["Fac"], power.inputs[0])
    tree.links.new(power.outputs[0], mix.inputs["Factor"])
    tree.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
    bsdf.inputs["Sheen Weight"].default_value = 0.4
    bsdf.inputs["Coat Weight"].default_value = 0.15
    return mat
