"""Blender objects for a :class:`~datagen.spec.PersonSpec`: the body carrying the DensePose
attributes (the annotation layer routes them to AOVs) with a skin shader, its garments (fabric
shader of :mod:`datagen.blender.materials`), accessories (hats, glasses: the same shaders), held
things (role "prop": phone, cup, book, box; the same shaders, instance ID 0) and hair
(:mod:`datagen.blender.hair_builder`: caps and strands)."""

from __future__ import annotations

import bpy
import numpy as np

from datagen.blender import annotations
from datagen.blender import bpy_helpers as bh
from datagen.blender.hair_builder import hair_objects
from datagen.blender.materials import build_material
from datagen.blender.skin import ATTR_EYE, skin_material
from datagen.spec import Material, MeshPart, PersonSpec

PROP_PART = "hamgen_part"  # object property: the index of the MeshPart it was built from


def person_objects(person: PersonSpec) -> list[bpy.types.Object]:
    """One object per mesh part (two for a hair part with a cap and strands), each with
    ``pass_index`` = person ID (unlinked)."""
    return [obj for k, part in enumerate(person.meshes) for obj in _part_objects(person, k, part)]


def pose_person_objects(objects: list[bpy.types.Object], person: PersonSpec) -> None:
    """Move ``objects`` (:func:`person_objects` of this person) to the vertices of ``person``
    (the same person at another video frame, :meth:`~datagen.spec.PersonSpec.at_frame`): mesh
    vertices and strand points change in place, topology, attributes and materials stay."""
    for obj in objects:
        part = person.meshes[int(obj[PROP_PART])]
        if obj.type == "CURVES":
            points = np.ascontiguousarray(part.strands(), dtype=np.float32)
            obj.data.position_data.foreach_set("vector", points.ravel())
            obj.data.update_tag()
        else:
            points = np.ascontiguousarray(part.vertices[:part.surface_vertex_count()],
                                          dtype=np.float32)
            obj.data.vertices.foreach_set("co", points.ravel())
            obj.data.update()


def body_object(name: str, part: MeshPart, skin: Material | None,
                skin_color: tuple[float, float, float] = (0.6, 0.42, 0.33)) -> bpy.types.Object:
    """The body mesh carrying the DensePose attributes (template coordinate per vertex; UV and
    part per face corner)."""
    # The DensePose UV and part per face corner, so the annotation shader reads one attribute.
    uv_part = np.concatenate([part.uv, np.broadcast_to(
        part.part.astype(np.float32)[:, None, None], (*part.uv.shape[:2], 1))], axis=-1)
    obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv,
                         point_vectors={annotations.ATTR_TEMPLATE: part.template,
                                        **({} if part.eye is None else {ATTR_EYE: part.eye})},
                         corner_vectors={annotations.ATTR_UV_PART: uv_part})
    if skin is not None:
        mat = skin_material(f"{name}_skin", skin)
    else:
        mat = bh.principled_material(f"{name}_skin", skin_color, 0.5)
    obj.data.materials.append(mat)
    obj["hamgen_role"] = "body"
    return obj


def _part_objects(person: PersonSpec, k: int, part: MeshPart) -> list[bpy.types.Object]:
    name = f"person{person.id:02d}_{part.role}{k}"
    if part.role == "body":
        objects = [body_object(name, part, part.material, person.skin_color)]
    elif part.role in ("hair", "facial_hair"):
        objects = hair_objects(name, part)
    else:
        objects = [accessory_object(name, part)]
    for obj in objects:
        # A held thing is not the person (instance 0, as COCO masks leave it out) and is opaque
        # in the annotation pass like the room: depth is its own, and the body it hides is out
        # of the body mask and DensePose.
        obj.pass_index = 0 if part.role == "prop" else person.id
        obj[PROP_PART] = k  # which of person.meshes it shows (pose_person_objects)
        if part.role == "body":
            obj[annotations.PROP_BODY_ID] = float(person.id)
        elif part.role != "prop":
            obj[annotations.PROP_SEE_THROUGH] = 1.0
        obj["hamgen_role"] = part.role
    return objects


def accessory_object(name: str, part: MeshPart) -> bpy.types.Object:
    """A garment or accessory mesh with its material."""
    obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv)
    if part.material is not None:
        mat = build_material(f"{name}_mat", part.material)
    else:
        mat = bh.principled_material(f"{name}_fabric", (0.3, 0.3, 0.35), 0.8)
    obj.data.materials.append(mat)
    obj["hamgen_role"] = part.role
    return obj
