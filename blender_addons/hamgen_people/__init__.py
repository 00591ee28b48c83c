"""Blender add-on: Anny people exactly as ``hamgen generate`` makes them, in the GUI.

Install: zip this folder (``python -m blender_addons.build`` writes ``dist/hamgen_people.zip``),
then Edit > Preferences > Add-ons > Install from Disk, with the ``hamgen`` package importable
from Blender's Python (``pip install -e .`` with Blender's interpreter). The sidebar tab
"hamgen" (View3D > N) then has:

- Person: phenotype sliders (Anny's gender, age, height, weight, muscle, proportions), skin and
  look seed; outfit (top, bottom, dress, outer layer, shoes), hair style, hat, glasses,
  expression and finger pose ("From the look seed": as the pipeline draws them); pose: a
  built-in pose family or an
  AMASS .npz (SMPL-H or SMPL-X) and its frame; "Add Anny Person" at the 3D cursor and
  "Rebuild Active Person" (re-dress / re-pose the selected one).
- Annotation passes: "Set Up Passes" adds the pipeline's ``hamgen_annotations`` view layer
  (depth, person IDs, body mask and DensePose from one 1-sample render, see
  ``datagen.blender.annotations``); render that layer alone to get the dataset's maps.

Everything is built by the pipeline's own code (``datagen.people`` and
``datagen.blender.person_builder``), and the menus list the pipeline's catalogues
(``datagen.people.catalogue``, ``wardrobe``, ``hair``, ``headwear``, ``face``, ``hands``); this
module is only properties, operators and panels.
"""

import bpy
import numpy as np

try:
    from datagen.people.catalogue import GARMENT_KINDS, POSE_FAMILIES
    from datagen.people.face import EXPRESSIONS
    from datagen.people.hair import HAIR_STYLE_KINDS
    from datagen.people.hands import HAND_POSES
    from datagen.people.headwear import GLASSES, HATS
    from datagen.people.wardrobe import LOOSE_KINDS
except ImportError as exc:  # the add-on is a front end of the hamgen package, not a copy of it
    raise ImportError("hamgen people needs the hamgen package importable from Blender's Python "
                      "(pip install -e . with Blender's interpreter)") from exc

bl_info = {
    "name": "hamgen people",
    "author": "hamgen contributors",
    "version": (0, 2, 0),
    "blender": (5, 0, 0),
    "location": "View3D > Sidebar > hamgen; View3D > Add > Mesh > Anny Person",
    "description": "Anny people with garments, hair, AMASS or library poses and DensePose AOVs",
    "category": "Add Mesh",
}

_NONE = ("NONE", "None", "")
_AUTO = ("AUTO", "From the look seed", "Drawn as the pipeline draws it")
_KINDS = list(GARMENT_KINDS) + [k for k in LOOSE_KINDS if k.name not in
                                {g.name for g in GARMENT_KINDS}]
_TOPS = [_NONE] + [(g.name, g.label, "") for g in _KINDS if g.slot == "top"]
_BOTTOMS = [_NONE] + [(g.name, g.label, "") for g in _KINDS if g.slot == "bottom"]
_OUTERS = [_NONE] + [(g.name, g.label, "") for g in _KINDS if g.slot == "outer"]
_HAIR = [(h.name, h.label, "") for h in HAIR_STYLE_KINDS]
_HATS = [_AUTO, _NONE] + [(h, h.capitalize(), "") for h in HATS]
_GLASSES = [_AUTO, _NONE] + [(g, g.capitalize(), "") for g in GLASSES]
_EXPRESSIONS = [_AUTO] + [(e, e.replace("_", " ").capitalize(), "") for e in EXPRESSIONS]
_HANDS = [_AUTO, ("REST", "Rest (Anny's)", "")] + [(h, h.capitalize(), "") for h in HAND_POSES]
_FAMILIES = [(f.name, f.label, "") for f in POSE_FAMILIES]


class HamgenPersonSettings(bpy.types.PropertyGroup):
    gender: bpy.props.FloatProperty(name="Gender (0 male, 1 female)", default=0.5, min=0, max=1)
    age: bpy.props.FloatProperty(name="Age (0 baby, 2/3 = 25 y, 1 = 90 y)", default=0.7, min=0,
                                 max=1)
    height: bpy.props.FloatProperty(name="Height", default=0.4, min=0, max=1)
    weight: bpy.props.FloatProperty(name="Weight", default=0.5, min=0, max=1)
    muscle: bpy.props.FloatProperty(name="Muscle", default=0.5, min=0, max=1)
    proportions: bpy.props.FloatProperty(name="Proportions", default=0.5, min=0, max=1)
    seed: bpy.props.IntProperty(name="Look seed (skin, colours)", default=0, min=0)
    top: bpy.props.EnumProperty(name="Top", items=_TOPS, default="tshirt")
    bottom: bpy.props.EnumProperty(name="Bottom", items=_BOTTOMS, default="trousers")
    dress: bpy.props.BoolProperty(name="Dress", default=False)
    shoes: bpy.props.BoolProperty(name="Shoes", default=True)
    outer: bpy.props.EnumProperty(name="Outer layer", items=_OUTERS, default="NONE")
    hair: bpy.props.EnumProperty(name="Hair", items=_HAIR, default="short")
    hat: bpy.props.EnumProperty(name="Hat", items=_HATS, default="AUTO")
    glasses: bpy.props.EnumProperty(name="Glasses", items=_GLASSES, default="AUTO")
    expression: bpy.props.EnumProperty(name="Expression", items=_EXPRESSIONS, default="AUTO")
    hand_pose: bpy.props.EnumProperty(name="Fingers", items=_HANDS, default="AUTO")
    pose_source: bpy.props.EnumProperty(name="Pose", items=[
        ("LIBRARY", "Built-in pose", "A pose family of the built-in library"),
        ("AMASS", "AMASS file", "A frame of an AMASS .npz (SMPL-H or SMPL-X)")])
    family: bpy.props.EnumProperty(name="Family", items=_FAMILIES, default="standing")
    amass_path: bpy.props.StringProperty(name="AMASS .npz", subtype="FILE_PATH")
    amass_frame: bpy.props.IntProperty(name="Frame", default=0, min=0)
    yaw_deg: bpy.props.FloatProperty(name="Facing (deg, 0 = +X)", default=-90.0)


def _settings_dict(s: HamgenPersonSettings) -> dict:
    return {k: getattr(s, k) for k in s.__annotations__}


def build_person(settings: dict, person_id: int = 1, location=(0.0, 0.0, 0.0)):
    """The :class:`~datagen.spec.PersonSpec` for add-on ``settings`` (a plain dict, so tests and
    scripts can call it): same look, garments, hair and retargeting as the pipeline."""
    from datagen.humans import body_model
    from datagen.people import garments as gm
    from datagen.people.amass import load_amass
    from datagen.people.person import build_local_person, library_person, look_of
    from datagen.people.phenotypes import Phenotype, age_years
    from datagen.seeds import Seeds

    body = body_model()
    values = {k: float(settings[k]) for k in body.phenotype_labels}
    years = age_years(values["age"])
    group = "child" if years < 18 else ("elder" if years >= 70 else "adult")
    rest_height = float(np.ptp(body.rest(values).vertices[:, 2]))
    seeds = Seeds(int(settings["seed"]))
    dress = bool(settings["dress"])
    outer = settings.get("outer", "NONE")
    outfit = gm.Outfit(top=None if dress or settings["top"] == "NONE" else settings["top"],
                       bottom=None if dress or settings["bottom"] == "NONE" else settings["bottom"],
                       dress=dress, shoes=bool(settings["shoes"]),
                       outer=None if outer == "NONE" else outer)
    look = look_of(seeds, Phenotype(values, group, years, rest_height), outfit, settings["hair"])
    look = _chosen(look, settings, seeds, group)
    if settings["pose_source"] == "AMASS":
        motion = load_amass(bpy.path.abspath(settings["amass_path"]))
        frame = min(int(settings["amass_frame"]), motion.frames - 1)
        local = build_local_person(body, look, motion.frame(frame), loose_ok=True)
    else:
        local = library_person(body, look, settings["family"], seeds.rng("pose"))
    return local.placed(person_id, (float(location[0]), float(location[1])),
                        float(np.deg2rad(settings["yaw_deg"])), z=float(location[2]))


def _chosen(look, settings: dict, seeds, group: str):
    """``look`` with the headwear, expression and finger pose the settings pick ("AUTO": as the
    look seed drew them, the pipeline's draws)."""
    import dataclasses

    from datagen.people import face as fc
    from datagen.people import hands as hd
    from datagen.people import headwear as hw

    hat, glasses = settings.get("hat", "AUTO"), settings.get("glasses", "AUTO")
    if "AUTO" not in (hat, glasses):
        look = dataclasses.replace(look, headwear=hw.headwear_of(
            seeds.rng("headwear"), group, None if hat == "NONE" else hat,
            None if glasses == "NONE" else glasses))
    elif hat != "AUTO" or glasses != "AUTO":
        drawn = look.headwear
        pick_hat = drawn.hat if hat == "AUTO" else (None if hat == "NONE" else hat)
        pick_glasses = drawn.glasses if glasses == "AUTO" else (
            None if glasses == "NONE" else glasses)
        look = dataclasses.replace(look, headwear=hw.headwear_of(
            seeds.rng("headwear"), group, pick_hat, pick_glasses))
    if settings.get("expression", "AUTO") != "AUTO":
        look = dataclasses.replace(look, expression=fc.sample_expression(
            seeds.rng("expression"), settings["expression"]))
    hands = settings.get("hand_pose", "AUTO")
    if hands == "REST":
        look = dataclasses.replace(look, hands=None)
    elif hands != "AUTO":
        look = dataclasses.replace(look, hands=hd.sample_hand_pose(seeds.rng("hand_pose"), hands))
    return look


def add_person(context: bpy.types.Context, settings: dict) -> bpy.types.Collection:
    """Link a new person (a collection of body, garment and hair objects) at the 3D cursor."""
    from datagen.blender.person_builder import person_objects

    existing = [c for c in bpy.data.collections if "hamgen_person_id" in c]
    pid = 1 + max((int(c["hamgen_person_id"]) for c in existing), default=0)
    spec = build_person(settings, pid, tuple(context.scene.cursor.location))
    coll = bpy.data.collections.new(f"Anny Person {pid}")
    coll["hamgen_person_id"] = pid
    coll["hamgen_settings"] = {k: v for k, v in settings.items()}
    coll["hamgen_pose_source"] = spec.pose_source
    context.scene.collection.children.link(coll)
    for obj in person_objects(spec):
        coll.objects.link(obj)
        if obj["hamgen_role"] == "body":
            for key, value in spec.phenotype.items():
                obj[f"anny_{key}"] = value
    return coll


def _person_collection(obj):
    if obj is None:
        return None
    for coll in obj.users_collection:
        if "hamgen_person_id" in coll:
            return coll
    return None


def setup_annotation_passes(scene: bpy.types.Scene) -> None:
    """Cycles with the pipeline's annotation view layer (depth, person IDs, body mask and the
    DensePose AOVs from one 1-sample render; see datagen.blender.annotations). Render it alone
    by enabling only that view layer."""
    from datagen.blender.annotations import annotation_layer

    scene.render.engine = "CYCLES"
    annotation_layer(scene)


class HAMGEN_OT_add_person(bpy.types.Operator):
    """Add an Anny person with the panel's phenotype, outfit, hair and pose"""

    bl_idname = "hamgen.add_person"
    bl_label = "Add Anny Person"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (a set, as Blender expects)

    def execute(self, context):
        try:
            coll = add_person(context, _settings_dict(context.scene.hamgen_person))
        except (ValueError, OSError) as exc:  # e.g. a bad AMASS file: its message names it
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for obj in context.selected_objects:
            obj.select_set(False)
        body = next(o for o in coll.objects if o["hamgen_role"] == "body")
        body.select_set(True)
        context.view_layer.objects.active = body
        return {"FINISHED"}


class HAMGEN_OT_rebuild_person(bpy.types.Operator):
    """Re-dress and re-pose the active person with the panel's current settings"""

    bl_idname = "hamgen.rebuild_person"
    bl_label = "Rebuild Active Person"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (a set, as Blender expects)

    def execute(self, context):
        coll = _person_collection(context.view_layer.objects.active)
        if coll is None:
            self.report({"ERROR"}, "the active object is not an Anny person")
            return {"CANCELLED"}
        pid = int(coll["hamgen_person_id"])
        from datagen.blender.person_builder import person_objects

        try:
            spec = build_person(_settings_dict(context.scene.hamgen_person), pid,
                                tuple(context.scene.cursor.location))
        except (ValueError, OSError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for obj in list(coll.objects):
            bpy.data.objects.remove(obj, do_unlink=True)
        for obj in person_objects(spec):
            coll.objects.link(obj)
        coll["hamgen_settings"] = _settings_dict(context.scene.hamgen_person)
        coll["hamgen_pose_source"] = spec.pose_source
        return {"FINISHED"}


class HAMGEN_OT_setup_passes(bpy.types.Operator):
    """Enable the dataset's annotation passes (Z, Object Index, DensePose AOVs)"""

    bl_idname = "hamgen.setup_passes"
    bl_label = "Set Up Passes"

    def execute(self, context):
        setup_annotation_passes(context.scene)
        return {"FINISHED"}


class HAMGEN_OT_add_person_menu(bpy.types.Operator):
    """Add a standing Anny person (phenotype drawn from a seed) with DensePose attributes"""

    bl_idname = "mesh.hamgen_add_person"
    bl_label = "Anny Person"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (a set, as Blender expects)

    seed: bpy.props.IntProperty(name="Seed", default=0, min=0)

    def execute(self, context):
        from datagen.humans import body_model
        from datagen.people.person import height_table
        from datagen.people.phenotypes import sample_phenotype
        from datagen.seeds import Seeds

        body = body_model()
        settings = _settings_dict(context.scene.hamgen_person)
        phenotype = sample_phenotype(Seeds(self.seed).rng("phenotype"), height_table(body))
        settings.update(phenotype.values, seed=self.seed)
        coll = add_person(context, settings)
        body_obj = next(o for o in coll.objects if o["hamgen_role"] == "body")
        for obj in context.selected_objects:
            obj.select_set(False)
        body_obj.select_set(True)
        context.view_layer.objects.active = body_obj
        return {"FINISHED"}


class HAMGEN_PT_people(bpy.types.Panel):
    bl_label = "Anny People"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "hamgen"

    def draw(self, context):
        s = context.scene.hamgen_person
        col = self.layout.column()
        col.label(text="Phenotype")
        for key in ("gender", "age", "height", "weight", "muscle", "proportions", "seed"):
            col.prop(s, key)
        col.separator()
        col.label(text="Outfit")
        col.prop(s, "dress")
        if not s.dress:
            col.prop(s, "top")
            col.prop(s, "bottom")
        col.prop(s, "outer")
        col.prop(s, "shoes")
        col.prop(s, "hair")
        col.prop(s, "hat")
        col.prop(s, "glasses")
        col.prop(s, "expression")
        col.prop(s, "hand_pose")
        col.separator()
        col.prop(s, "pose_source")
        if s.pose_source == "AMASS":
            col.prop(s, "amass_path")
            col.prop(s, "amass_frame")
        else:
            col.prop(s, "family")
        col.prop(s, "yaw_deg")
        col.separator()
        col.operator(HAMGEN_OT_add_person.bl_idname, icon="OUTLINER_OB_ARMATURE")
        col.operator(HAMGEN_OT_rebuild_person.bl_idname, icon="FILE_REFRESH")
        col.operator(HAMGEN_OT_setup_passes.bl_idname, icon="RENDERLAYERS")


def _menu(self, context):
    self.layout.operator(HAMGEN_OT_add_person_menu.bl_idname, icon="OUTLINER_OB_ARMATURE")


_CLASSES = (HamgenPersonSettings, HAMGEN_OT_add_person, HAMGEN_OT_rebuild_person,
            HAMGEN_OT_setup_passes, HAMGEN_OT_add_person_menu, HAMGEN_PT_people)


def register() -> None:
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.hamgen_person = bpy.props.PointerProperty(type=HamgenPersonSettings)
    bpy.types.VIEW3D_MT_mesh_add.append(_menu)


def unregister() -> None:
    bpy.types.VIEW3D_MT_mesh_add.remove(_menu)
    del bpy.types.Scene.hamgen_person
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
