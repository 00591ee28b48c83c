"""The exact annotation passes: one 1-sample Cycles render per view gives depth, instance IDs
(garments and hair included) and the body pass (garments and hair removed) at once.

How one render gives both "with garments" and "without garments":

* The ``hamgen_annotations`` view layer overrides every material with one small shader
  (:func:`annotation_material`): room and body surfaces are black and opaque, garment,
  accessory and hair surfaces (objects with ``hg_see_through``: meshes, and hair strands,
  which are curves objects) fully transparent, so a camera ray passes through garments and
  hair and ends at the first body or room surface.
* The surface a ray meets first (transparent depth 0, garments included) writes its planar
  depth and person ID; the opaque surface it ends on writes its person ID if it is a body,
  and the body's DensePose attributes (template coordinate, UV, part). Hair strands are
  geometry, not alpha-cut cards: a pixel is hair exactly when its ray's first hit is a strand
  (Cycles intersects the curve itself), so there is no alpha to threshold.

The values come from mesh attributes and object properties that only person objects carry
(absent ones read as 0). Everything goes to three colour AOVs (AOVs add up along a ray, so
each value is written by the one surface that owns it) and nothing else, because every pass
costs time per pixel:
``hg_first`` = (depth, person ID of the first hit, body ID of the last hit), ``hg_template``,
``hg_uv_part`` = (U, V, part). Cycles writes AOVs from the first sample only when it renders
one sample, and the pixel filter is shrunk so that sample sits on the pixel centre, so every
value is exact, never a blend. Glass (the ``hamgen_glass`` collection) and lights
(``hamgen_lights``) are excluded from this view layer: the passes look through glass, and a black
scene needs no light.
"""

from __future__ import annotations

import bpy
import numpy as np

from datagen.blender import bpy_helpers as bh

LAYER = "hamgen_annotations"
MATERIAL = "hamgen_annotation_override"
GLASS_COLLECTION = "hamgen_glass"
LIGHTS_COLLECTION = "hamgen_lights"

# What the person builder writes on person objects; absent attributes read as 0, so the room
# needs none. Mesh attributes of body meshes:
ATTR_TEMPLATE = "hg_template"  # point FLOAT_VECTOR: rest-pose template coordinate in [0,1]^3
ATTR_UV_PART = "hg_uv_part"  # corner FLOAT_VECTOR: (U, V, DensePose part 1..24 of the face)
# Object custom properties:
PROP_BODY_ID = "hg_body_id"  # float person ID, on body objects
PROP_SEE_THROUGH = "hg_see_through"  # 1.0 on garments and hair

AOV_FIRST = "hg_first"  # (planar depth, person ID of the first hit, body ID of the last hit)
AOV_TEMPLATE = "hg_template"  # template xyz on bodies
AOV_UV_PART = "hg_uv_part"  # (U, V, part) on bodies
AOVS = (AOV_FIRST, AOV_TEMPLATE, AOV_UV_PART)
# Garments, accessories and hair strands a camera ray may pass before reaching the body: a ray
# through an afro or long hair crosses dozens of strands (each a transparent hit here).
MAX_TRANSPARENT_LAYERS = 64


def annotation_layer(scene: bpy.types.Scene) -> bpy.types.ViewLayer:
    """The annotation view layer of ``scene`` (created and configured on first use; safe to call
    again). It is off for beauty renders: render it alone with
    :func:`datagen.blender.bpy_helpers.only_layer`."""
    layer = _one_sample_layer(scene, LAYER, annotation_material())
    layer.use_pass_combined = True  # Blender writes it anyway; the image itself is black
    layer.use_pass_z = False
    layer.use_pass_object_index = False
    have = {a.name for a in layer.aovs}
    for name in AOVS:
        if name not in have:
            aov = layer.aovs.add()
            aov.name, aov.type = name, "COLOR"
    return layer


FLOOR_LAYER = "hamgen_floor"
FLOOR_MATERIAL = "hamgen_floor_black"


def floor_layer(scene: bpy.types.Scene) -> bpy.types.ViewLayer:
    """A reference layer for measuring the annotation render (``bench/render.py``): the least
    any 1-sample render of ``scene`` can cost, with a black Diffuse override, the Combined
    pass only, and glass and lights excluded as in :func:`annotation_layer`. Off for beauty
    renders; safe to call again."""
    mat = bpy.data.materials.get(FLOOR_MATERIAL)
    if mat is None:
        mat = bpy.data.materials.new(FLOOR_MATERIAL)
        tree = mat.node_tree
        tree.nodes.clear()
        black = bh.node(tree, "ShaderNodeBsdfDiffuse")
        black.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
        tree.links.new(black.outputs[0], bh.node(tree, "ShaderNodeOutputMaterial").inputs[0])
    return _one_sample_layer(scene, FLOOR_LAYER, mat)


def _one_sample_layer(scene: bpy.types.Scene, name: str,
                      override: bpy.types.Material) -> bpy.types.ViewLayer:
    """View layer ``name`` of ``scene`` (made on first use): off for beauty renders, 1 sample,
    every material overridden by ``override``, glass and lights excluded."""
    layer = scene.view_layers.get(name) or scene.view_layers.new(name)
    layer.use = False
    layer.samples = 1
    layer.material_override = override
    for collection in (GLASS_COLLECTION, LIGHTS_COLLECTION):
        bh.scene_collection(scene, collection)
        layer.layer_collection.children[collection].exclude = True
    return layer


def annotation_material() -> bpy.types.Material:
    """The override shader of the annotation layer (one per file)."""
    mat = bpy.data.materials.get(MATERIAL)
    if mat is not None:
        return mat
    mat = bpy.data.materials.new(MATERIAL)
    tree = mat.node_tree
    tree.nodes.clear()
    n = bh.node

    def math(op: str, a, b=None):
        node = n(tree, "ShaderNodeMath", operation=op)
        for k, value in enumerate((a, b)):
            if value is None:
                continue
            if isinstance(value, float):
                node.inputs[k].default_value = value
            else:
                tree.links.new(value, node.inputs[k])
        return node.outputs[0]

    def aov(name: str, *values) -> None:
        xyz = n(tree, "ShaderNodeCombineXYZ")
        for k, value in enumerate(values):
            tree.links.new(value, xyz.inputs[k])
        out = n(tree, "ShaderNodeOutputAOV", aov_name=name)
        tree.links.new(xyz.outputs[0], out.inputs["Color"])

    def attribute(name: str, kind: str, output: str):
        return n(tree, "ShaderNodeAttribute", attribute_name=name,
                 attribute_type=kind).outputs[output]

    # Few nodes on purpose: every room pixel runs this whole graph.
    person_id = n(tree, "ShaderNodeObjectInfo").outputs["Object Index"]
    see_through = attribute(PROP_SEE_THROUGH, "OBJECT", "Fac")
    transparent_depth = n(tree, "ShaderNodeLightPath").outputs["Transparent Depth"]
    planar_depth = n(tree, "ShaderNodeCameraData").outputs["View Z Depth"]
    # Garments are the only transparent surfaces here, so transparent depth 0 = first hit.
    first = math("LESS_THAN", transparent_depth, 0.5)
    aov(AOV_FIRST, math("MULTIPLY", first, planar_depth), math("MULTIPLY", first, person_id),
        attribute(PROP_BODY_ID, "OBJECT", "Fac"))
    for aov_name, attr_name in ((AOV_TEMPLATE, ATTR_TEMPLATE), (AOV_UV_PART, ATTR_UV_PART)):
        out = n(tree, "ShaderNodeOutputAOV", aov_name=aov_name)
        tree.links.new(attribute(attr_name, "GEOMETRY", "Vector"), out.inputs["Color"])

    # One Transparent BSDF whose colour is 1 on garments and 0 elsewhere: a zero-weight closure
    # is dropped, so the surface is opaque there. Linked, not an empty surface output, because
    # a material without a BSDF writes its AOVs twice.
    clear = n(tree, "ShaderNodeBsdfTransparent")
    gray = n(tree, "ShaderNodeCombineColor")
    for k in range(3):
        tree.links.new(see_through, gray.inputs[k])
    tree.links.new(gray.outputs[0], clear.inputs["Color"])
    out = n(tree, "ShaderNodeOutputMaterial")
    tree.links.new(clear.outputs[0], out.inputs["Surface"])
    return mat


def maps_from_passes(passes: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Dataset maps from one annotation render: ``passes`` maps ``"<AOV>.<R|G|B>"`` to its
    (H, W) float32 channel (see :func:`read_passes`).

    Returns depth (H, W) float32 planar z, 0 where nothing was hit; inst (H, W) uint16 person
    IDs with garments and hair; body (H, W) uint16 person IDs of bare-body pixels; dp (H, W, 6)
    float32 template xyz, UV, part (0 off the body).
    """
    def ids(channel: np.ndarray) -> np.ndarray:
        # Sums of exact small integers: rounding only guards the conversion.
        return np.rint(channel).astype(np.uint16)

    first = f"{AOV_FIRST}."
    body = ids(passes[first + "B"])
    part = passes[f"{AOV_UV_PART}.B"]
    on_body = (body > 0) & (part > 0.5)
    body[~on_body] = 0
    sources = [passes[f"{AOV_TEMPLATE}.{c}"] for c in "RGB"]
    sources += [passes[f"{AOV_UV_PART}.R"], passes[f"{AOV_UV_PART}.G"], np.rint(part)]
    dp = np.zeros((*body.shape, 6), dtype=np.float32)
    for k, source in enumerate(sources):
        dp[..., k][on_body] = source[on_body]
    return {"depth": np.ascontiguousarray(passes[first + "R"], dtype=np.float32),
            "inst": ids(passes[first + "G"]), "body": body, "dp": dp}


def read_passes(channels: dict[str, np.ndarray], source: str) -> dict[str, np.ndarray]:
    """The annotation AOVs' channels of a multilayer EXR (``channels`` as read by
    :func:`datagen.dataset.codecs.read_exr_file`), keyed ``"<AOV>.<R|G|B>"``; ``source`` names the
    file in errors."""
    by_tail = {".".join(name.split(".")[-2:]): arr for name, arr in channels.items()}
    wanted = [f"{a}.{c}" for a in AOVS for c in "RGB"]
    missing = [w for w in wanted if w not in by_tail]
    if missing:
        raise KeyError(f"{source}: no {missing} channels (have {sorted(channels)})")
    return {w: by_tail[w] for w in wanted}
