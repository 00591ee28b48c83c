"""Blender add-on: add Anny people carrying the dataset's DensePose attributes, in the GUI.

Install: Edit > Preferences > Add-ons > Install from disk, pick this folder zipped, with the
``hamgen`` package (``pip install -e .``) importable from Blender's Python. The people are the
same meshes ``hamgen generate`` renders: template coordinates (``hg_template``, per vertex),
DensePose part (``hg_part``, per face) and Anny's UVs, wired to the same AOVs.
"""

from __future__ import annotations

import bpy
import numpy as np

bl_info = {
    "name": "hamgen people",
    "author": "hamgen contributors",
    "version": (0, 1, 0),
    "blender": (5, 0, 0),
    "location": "View3D > Add > Mesh > Anny Person",
    "description": "Add a standing Anny person with DensePose attributes and AOV outputs",
    "category": "Add Mesh",
}


def add_person(context: bpy.types.Context, seed: int, arm_down_deg: float,
               elbow_deg: float) -> bpy.types.Object:
    """Link a new person mesh at the 3D cursor; phenotype drawn from ``seed``."""
    from datagen.blender import bpy_helpers as bh
    from datagen.blender.person_builder import AOV_PART, AOV_TEMPLATE, AOV_UV
    from datagen.humans import body_model, sample_phenotype

    body = body_model()
    phenotype = sample_phenotype(np.random.default_rng(seed), body.phenotype_labels)
    verts, _joints = body.standing(phenotype, arm_down_deg, elbow_deg)
    obj = bh.mesh_object(f"anny_{seed}", verts, body.faces, corner_uv=body.face_uv,
                         point_vectors={AOV_TEMPLATE: body.template},
                         face_floats={AOV_PART: body.face_part.astype(np.float32)})
    mat = bh.principled_material(f"anny_{seed}_skin", (0.8, 0.6, 0.5), 0.5)
    bh.add_aov_outputs(mat, {AOV_TEMPLATE: AOV_TEMPLATE}, {AOV_PART: AOV_PART}, uv_aov=AOV_UV)
    obj.data.materials.append(mat)
    obj.location = context.scene.cursor.location
    for key, value in phenotype.items():
        obj[f"anny_{key}"] = value
    context.collection.objects.link(obj)
    return obj


class HAMGEN_OT_add_person(bpy.types.Operator):
    """Add a standing Anny person with the dataset's DensePose attributes"""

    bl_idname = "mesh.hamgen_add_person"
    bl_label = "Anny Person"
    bl_options = {"REGISTER", "UNDO"}

    seed: bpy.props.IntProperty(name="Seed", default=0, min=0)
    arm_down_deg: bpy.props.FloatProperty(name="Arms down", default=35.0, min=0.0, max=80.0)
    elbow_deg: bpy.props.FloatProperty(name="Elbow bend", default=15.0, min=0.0, max=120.0)

    def execute(self, context):
        obj = add_person(context, self.seed, self.arm_down_deg, self.elbow_deg)
        for other in context.selected_objects:
            other.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {"FINISHED"}


def _menu(self, context):
    self.layout.operator(HAMGEN_OT_add_person.bl_idname, icon="OUTLINER_OB_ARMATURE")


def register() -> None:
    bpy.utils.register_class(HAMGEN_OT_add_person)
    bpy.types.VIEW3D_MT_mesh_add.append(_menu)


def unregister() -> None:
    bpy.types.VIEW3D_MT_mesh_add.remove(_menu)
    bpy.utils.unregister_class(HAMGEN_OT_add_person)
