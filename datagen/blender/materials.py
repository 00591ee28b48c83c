"""Procedural shader graphs for :class:`~datagen.spec.Material` specs."""

from __future__ import annotations

import bpy

from datagen.blender import bpy_helpers as bh
from datagen.spec import Material


def build_material(name: str, spec: Material) -> bpy.types.Material:
    """A Blender material for ``spec``; texture feature size follows ``spec.noise_scale_m``."""
    mat = bh.principled_material(name, spec.base_color, spec.roughness,
                                 noise_color=spec.noise_color, noise_scale_m=spec.noise_scale_m)
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Metallic"].default_value = spec.metallic
    bsdf.inputs["Transmission Weight"].default_value = spec.transmission
    if spec.emission_strength > 0:
        bsdf.inputs["Emission Color"].default_value = (*spec.base_color, 1.0)
        bsdf.inputs["Emission Strength"].default_value = spec.emission_strength
    return mat
