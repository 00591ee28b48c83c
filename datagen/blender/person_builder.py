"""Blender objects for a :class:`~datagen.spec.PersonSpec`: the body carrying the DensePose
attributes (routed to AOVs), and its garments and hair."""

from __future__ import annotations

import bpy
import numpy as np

from datagen.blender import bpy_helpers as bh
from datagen.blender.materials import build_material
from datagen.spec import MeshPart, PersonSpec

AOV_TEMPLATE = "hg_template"
AOV_UV = "hg_uv"
AOV_PART = "hg_part"


def person_objects(person: PersonSpec) -> list[bpy.types.Object]:
    """One object per mesh part, each with ``pass_index`` = person ID (unlinked)."""
    return [_part_object(person, k, part) for k, part in enumerate(person.meshes)]


def _part_object(person: PersonSpec, k: int, part: MeshPart) -> bpy.types.Object:
    name = f"person{person.id:02d}_{part.role}{k}"
    if part.role == "body":
        obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv,
                             point_vectors={AOV_TEMPLATE: part.template},
                             face_floats={AOV_PART: part.part.astype(np.float32)})
        if part.material is not None:
            mat = build_material(f"{name}_skin", part.material)
        else:
            mat = bh.principled_material(f"{name}_skin", person.skin_color, 0.5)
        bh.add_aov_outputs(mat, {AOV_TEMPLATE: AOV_TEMPLATE}, {AOV_PART: AOV_PART}, uv_aov=AOV_UV)
    else:
        obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv)
        if part.material is not None:
            mat = build_material(f"{name}_mat", part.material)
        else:
            mat = bh.principled_material(f"{name}_fabric", (0.3, 0.3, 0.35), 0.8)
    obj.data.materials.append(mat)
    obj.pass_index = person.id
    obj["hamgen_role"] = part.role
    return obj
