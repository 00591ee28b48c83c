"""Typed wrappers over the bpy calls the renderer needs, and context managers that undo
temporary scene edits. This package and ``blender_addons/`` are the only places importing bpy."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import bpy
import mathutils
import numpy as np

# OpenCV camera axes (x right, y down, z forward) -> Blender camera axes (x right, y up, -z forward).
CV_TO_BLENDER_CAMERA = np.diag([1.0, -1.0, -1.0, 1.0])


def reset_scene() -> bpy.types.Scene:
    """An empty factory-default file, with its data blocks purged."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def link(obj: bpy.types.Object, scene: bpy.types.Scene) -> bpy.types.Object:
    scene.collection.objects.link(obj)
    return obj


def scene_collection(scene: bpy.types.Scene, name: str) -> bpy.types.Collection:
    """The scene's child collection ``name`` (created on first use)."""
    coll = bpy.data.collections.get(name)
    if coll is None:
        coll = bpy.data.collections.new(name)
    if coll.name not in scene.collection.children:
        scene.collection.children.link(coll)
    return coll


def mesh_object(name: str, vertices: np.ndarray, faces: np.ndarray, *,
                corner_uv: np.ndarray | None = None,
                point_vectors: dict[str, np.ndarray] | None = None,
                corner_vectors: dict[str, np.ndarray] | None = None,
                smooth: bool = True) -> bpy.types.Object:
    """A triangle mesh object built with ``foreach_set`` (fast for 10^4-10^5 faces).

    vertices (V, 3) float; faces (F, 3) int; corner_uv (F, 3, 2); point_vectors name -> (V, 3);
    corner_vectors name -> (F, 3, 3).
    """
    mesh = mesh_data(name, vertices, faces, corner_uv=corner_uv, point_vectors=point_vectors,
                     corner_vectors=corner_vectors, smooth=smooth)
    return bpy.data.objects.new(name, mesh)


def mesh_data(name: str, vertices: np.ndarray, faces: np.ndarray, *,
              corner_uv: np.ndarray | None = None,
              point_vectors: dict[str, np.ndarray] | None = None,
              corner_vectors: dict[str, np.ndarray] | None = None,
              smooth: bool = True) -> bpy.types.Mesh:
    """The mesh datablock of :func:`mesh_object` alone (several objects may link one)."""
    vertices = np.ascontiguousarray(vertices, dtype=np.float32)
    faces = np.ascontiguousarray(faces, dtype=np.int32)
    n_faces = len(faces)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(3 * n_faces)
    mesh.loops.foreach_set("vertex_index", faces.ravel())
    mesh.polygons.add(n_faces)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * n_faces, 3, dtype=np.int32))
    mesh.polygons.foreach_set("use_smooth", np.full(n_faces, smooth, dtype=bool))
    if corner_uv is not None:
        uv = mesh.uv_layers.new(name="UVMap")
        uv.data.foreach_set("uv", np.ascontiguousarray(corner_uv, dtype=np.float32).ravel())
    for attr_name, values in (point_vectors or {}).items():
        attr = mesh.attributes.new(attr_name, "FLOAT_VECTOR", "POINT")
        attr.data.foreach_set("vector", np.ascontiguousarray(values, dtype=np.float32).ravel())
    for attr_name, values in (corner_vectors or {}).items():
        attr = mesh.attributes.new(attr_name, "FLOAT_VECTOR", "CORNER")
        attr.data.foreach_set("vector", np.ascontiguousarray(values, dtype=np.float32).ravel())
    mesh.update()
    mesh.validate(clean_customdata=False)
    return mesh


def camera_object(name: str, K: np.ndarray, cam2world: np.ndarray, width: int,
                  height: int) -> bpy.types.Object:
    """A Blender camera reproducing an OpenCV pinhole camera exactly (square pixels).

    Blender's shift moves the view plane in units of the fitted (horizontal) sensor size, so
    the principal point (pixel-centre convention) maps to shift = ((W-1)/2 - cx) / W and
    (cy - (H-1)/2) / W.
    """
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    if abs(fx - fy) > 1e-6 * fx:
        raise ValueError(f"camera {name}: non-square pixels (fx={fx}, fy={fy}) are not supported")
    cam = bpy.data.cameras.new(name)
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = 36.0
    cam.lens_unit = "MILLIMETERS"
    cam.lens = float(fx * cam.sensor_width / width)
    cam.shift_x = float(((width - 1) / 2.0 - cx) / width)
    cam.shift_y = float((cy - (height - 1) / 2.0) / width)
    cam.clip_start = 0.01
    cam.clip_end = 1000.0
    obj = bpy.data.objects.new(name, cam)
    # A plain nested list would be read column-major; mathutils.Matrix takes rows.
    obj.matrix_world = mathutils.Matrix((cam2world @ CV_TO_BLENDER_CAMERA).tolist())
    return obj


def node(tree: bpy.types.NodeTree, kind: str, **props: Any) -> bpy.types.Node:
    n = tree.nodes.new(kind)
    for key, value in props.items():
        setattr(n, key, value)
    return n


def principled_material(name: str, base_color: Sequence[float], roughness: float, *,
                        noise_color: Sequence[float] | None = None,
                        noise_scale_m: float = 0.2) -> bpy.types.Material:
    """Principled BSDF; with ``noise_color``, base colour is mixed by object-space noise whose
    feature size is ``noise_scale_m`` metres (texture that stereo matching can lock onto)."""
    mat = bpy.data.materials.new(name)
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*base_color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    if noise_color is not None:
        coords = node(tree, "ShaderNodeTexCoord")
        noise = node(tree, "ShaderNodeTexNoise")
        noise.inputs["Scale"].default_value = 1.0 / max(noise_scale_m, 1e-3)
        noise.inputs["Detail"].default_value = 6.0
        mix = node(tree, "ShaderNodeMix", data_type="RGBA")
        mix.inputs["A"].default_value = (*base_color, 1.0)
        mix.inputs["B"].default_value = (*noise_color, 1.0)
        tree.links.new(coords.outputs["Object"], noise.inputs["Vector"])
        tree.links.new(noise.outputs["Fac"], mix.inputs["Factor"])
        tree.links.new(mix.outputs["Result"], bsdf.inputs["Base Color"])
    return mat


@contextlib.contextmanager
def only_layer(layer: bpy.types.ViewLayer, others: Sequence[bpy.types.ViewLayer]) -> Iterator[None]:
    """Render ``layer`` and none of ``others`` for the duration of the block."""
    previous = [(v, v.use) for v in (layer, *others)]
    try:
        layer.use = True
        for v in others:
            v.use = False
        yield
    finally:
        for v, was in previous:
            v.use = was


@contextlib.contextmanager
def overridden(target: Any, **values: Any) -> Iterator[None]:
    """Set attributes of an RNA struct for the duration of the block, then restore them."""
    previous = {k: getattr(target, k) for k in values}
    try:
        for k, v in values.items():
            setattr(target, k, v)
        yield
    finally:
        for k, v in previous.items():
            setattr(target, k, v)


def render_to_file(scene: bpy.types.Scene, camera: bpy.types.Object, path: str) -> None:
    """Render one still; in background mode the result is only reachable through a file."""
    if scene.camera != camera:  # even re-assigning the same camera makes Cycles re-sync
        scene.camera = camera
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def render_views_to_files(scene: bpy.types.Scene, cameras: Sequence[bpy.types.Object],
                          suffixes: Sequence[str], path: Path) -> list[Path]:
    """Render several cameras of one resolution in a single render call, with Blender's
    multi-view: Cycles keeps its scene between views and the per-render setup is paid once.

    Camera ``k``'s object name must be a common base name followed by ``suffixes[k]``. Returns
    each view's file: ``path`` with the view's suffix before the extension.
    """
    bases = {cam.name[: len(cam.name) - len(sfx)] for cam, sfx in zip(cameras, suffixes)}
    if len(bases) != 1 or not all(c.name.endswith(s) for c, s in zip(cameras, suffixes)):
        raise ValueError(f"camera names {[c.name for c in cameras]} are not one base name "
                         f"followed by the view suffixes {list(suffixes)}")
    rd = scene.render
    views = rd.views
    previous_use = [(v, v.use) for v in views]
    added = []
    with overridden(rd, use_multiview=True, views_format="MULTIVIEW"), \
            overridden(rd.image_settings, views_format="INDIVIDUAL"):
        try:
            for v in views:
                v.use = False
            for sfx in suffixes:
                view = views.new(f"hamgen{sfx}")
                view.camera_suffix = sfx
                view.use = True
                added.append(view)
            render_to_file(scene, cameras[0], str(path))
        finally:
            for view in added:
                views.remove(view)
            for v, was in previous_use:
                v.use = was
    files = [path.with_name(path.stem + sfx + path.suffix) for sfx in suffixes]
    missing = [str(f) for f in files if not f.exists()]
    if missing:
        raise RuntimeError(f"multi-view render wrote no {missing}")
    return files


def mesh_datablock_count() -> int:
    """How many mesh datablocks the current file holds (linked duplicates share one)."""
    return len(bpy.data.meshes)


def material_node_count(object_name: str) -> int:
    """Nodes in the shader graph of an object's active material (0 without one)."""
    material = bpy.data.objects[object_name].active_material
    return len(material.node_tree.nodes) if material is not None and material.node_tree else 0
