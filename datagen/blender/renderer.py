"""Translate a :class:`~datagen.spec.SceneSpec` into a Blender scene and render its views.

Per view: one Cycles beauty render (denoised PNG); then, for all views together (multi-view
render calls), one exact 1-sample render per view of the annotation view layer
(:mod:`datagen.blender.annotations`) giving depth, instance IDs, the body mask and the DensePose
maps at once.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import bpy
import mathutils
import numpy as np

from datagen.blender import annotations
from datagen.blender import bpy_helpers as bh
from datagen.blender.materials import build_material
from datagen.blender.person_builder import person_objects, pose_person_objects
from datagen.blender.world import build_world
from datagen.dataset.codecs import decode_png, read_exr_file
from datagen.dataset.shards import ViewData
from datagen.recipe import RenderRecipe
from datagen.render_presets import RenderPreset, preset
from datagen.spec import (
    CameraSpec,
    LightSpec,
    PersonSpec,
    RoomSpec,
    SceneSpec,
    StaticMesh,
)

CAMERA_BASE = "hamgen_camera"  # camera objects are CAMERA_BASE + _view_suffix(spec)
DATA_PASS_FILTER_WIDTH = 0.01  # px: the single sample sits on the pixel centre
SMOOTH_ANGLE_RAD = 0.6  # room meshes: edges sharper than ~34 deg are shaded flat


@dataclasses.dataclass
class RenderSettings:
    preset: RenderPreset = dataclasses.field(default_factory=lambda: preset("default"))
    rgb: bool = True  # False: only the exact data passes (geometry-only datasets)
    device: str = "auto"  # "auto", "cpu" or "gpu"
    rgb_format: str = "png8"
    # Annotation views per multi-view render call: Blender holds them all in memory (~13 MB
    # per view at 518x392), so long video rigs go in chunks.
    views_per_render: int = 16


def render_settings(render: RenderRecipe, rgb: bool = True) -> RenderSettings:
    """The renderer settings a recipe's ``render`` section asks for."""
    overrides: dict[str, object] = {"denoise": render.denoise}
    if render.samples > 0:
        overrides["samples"] = render.samples
    return RenderSettings(preset=preset(render.preset, **overrides), rgb=rgb,
                          device=render.device, rgb_format=render.rgb_format)


class DeviceError(RuntimeError):
    """``device: gpu`` was asked for but Cycles finds no GPU."""


GPU_BACKENDS = ("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL")


def select_device(choice: str) -> tuple[str, str]:
    """(Cycles device "CPU"/"GPU", backend name) for ``choice`` in auto/cpu/gpu."""
    if choice == "cpu":
        return "CPU", "CPU"
    prefs = bpy.context.preferences.addons["cycles"].preferences
    available = {t[0] for t in prefs.get_device_types(bpy.context)}
    for backend in GPU_BACKENDS:
        if backend not in available:
            continue
        prefs.compute_device_type = backend
        prefs.refresh_devices()
        gpus = [d for d in prefs.get_devices_for_type(backend) if d.type != "CPU"]
        if gpus:
            for d in prefs.get_devices_for_type(backend):
                d.use = d.type != "CPU"
            return "GPU", backend
    if choice == "gpu":
        raise DeviceError("render.device is 'gpu' but Cycles finds no OptiX/CUDA/HIP/oneAPI/"
                          "Metal device on this machine")
    prefs.compute_device_type = "NONE"
    return "CPU", "CPU"


@dataclasses.dataclass
class RenderTimings:
    """Wall seconds per stage, and the process CPU seconds (all threads) of the two renders,
    which a loaded machine inflates less than wall time."""

    build_s: float = 0.0
    rgb_s: float = 0.0
    data_s: float = 0.0
    read_s: float = 0.0
    rgb_cpu_s: float = 0.0
    data_cpu_s: float = 0.0
    read_cpu_s: float = 0.0


@dataclasses.dataclass
class BuiltScene:
    scene: bpy.types.Scene
    cameras: list[bpy.types.Object]
    # People who move over video frames, with their objects, and the frame they now show.
    moving: list[tuple[PersonSpec, list[bpy.types.Object]]] = dataclasses.field(
        default_factory=list)
    frame: int = 0

    def show_frame(self, frame: int) -> None:
        """Put every moving person where video frame ``frame`` has them (their mesh vertices
        and strand points change in place; nothing else is rebuilt)."""
        if frame == self.frame:
            return
        for person, objects in self.moving:
            pose_person_objects(objects, person.at_frame(frame))
        self.frame = frame

    @property
    def material_count(self) -> int:
        """Blender materials in the file (identical specs share one)."""
        return len(bpy.data.materials)


class BlenderRenderer:
    """One Blender session; :meth:`render` resets the file, so sessions can be reused."""

    def __init__(self, settings: RenderSettings) -> None:
        self.settings = settings
        self.timings = RenderTimings()
        self.backend = "CPU"

    def build(self, spec: SceneSpec) -> BuiltScene:
        """Reset Blender and translate ``spec`` into a ready-to-render scene."""
        t0 = time.perf_counter()
        scene = bh.reset_scene()
        self._configure(scene)
        # Only the beauty render's noise depends on it: the annotation layer's one sample sits on
        # the pixel centre whatever the seed.
        scene.cycles.seed = spec.render_seed
        _build_room(scene, spec.room)
        moving = []
        for person in spec.persons:
            objects = [bh.link(obj, scene) for obj in person_objects(person)]
            if person.frames:
                moving.append((person, objects))
        cameras = [bh.link(bh.camera_object(CAMERA_BASE + _view_suffix(c), c.K, c.cam2world,
                                            c.width, c.height), scene)
                   for c in spec.cameras]
        self.timings.build_s += time.perf_counter() - t0
        return BuiltScene(scene, cameras, moving)

    def render(self, spec: SceneSpec) -> list[ViewData]:
        """Every view's beauty render, then all views' annotation renders: switching between
        the two setups makes Cycles re-sync its scene, so it happens once per scene."""
        return self.render_built(self.build(spec), spec)

    def render_built(self, built: BuiltScene, spec: SceneSpec) -> list[ViewData]:
        """:meth:`render` of a scene that :meth:`build` made from ``spec``."""
        with tempfile.TemporaryDirectory(prefix="hamgen-render-") as tmp_name:
            tmp = Path(tmp_name)
            rgbs = []
            for c, cam in zip(spec.cameras, built.cameras):
                built.show_frame(c.frame)
                rgbs.append(self._render_rgb(built.scene, cam, c, tmp))
            t0, c0 = time.perf_counter(), time.process_time()
            data_files = self.render_annotation_files(built, spec.cameras, tmp)
            self.timings.data_s += time.perf_counter() - t0
            self.timings.data_cpu_s += time.process_time() - c0
            return [self._assemble(c.name, rgb, rgb_linear, data_files[c.name])
                    for c, (rgb, rgb_linear) in zip(spec.cameras, rgbs)]

    def render_annotation_files(self, built: BuiltScene, specs: list[CameraSpec], tmp: Path,
                                layer_name: str = annotations.LAYER) -> dict[str, Path]:
        """The annotation layer (or another 1-sample layer ``layer_name``) of every view into
        ``tmp``, in multi-view renders of up to ``views_per_render`` views of one image size;
        returns each view's multilayer EXR by camera name. Views of different video frames go in
        different render calls, each with the people of its frame."""
        scene = built.scene
        exact = {"samples": 1, "use_adaptive_sampling": False, "use_denoising": False,
                 "filter_width": DATA_PASS_FILTER_WIDTH, "max_bounces": 0,
                 "transparent_max_bounces": annotations.MAX_TRANSPARENT_LAYERS}
        layer = scene.view_layers[layer_name]
        others = [v for v in scene.view_layers if v != layer]
        files: dict[str, Path] = {}
        # Persistent data off: Cycles builds these renders' scene afresh whatever was rendered
        # before. Updated from the beauty renders' scene, its BVH is not the one a fresh build
        # (--no-rgb) makes, and where two surfaces coincide (a window frame in its wall's plane)
        # the two report different ones, whose hit points differ in the last bit. Costs no more.
        # A black opaque scene needs no sky: without it Cycles skips the world's importance map.
        with bh.overridden(scene.render, use_persistent_data=False), \
                bh.overridden(scene.cycles, **exact), bh.overridden(scene, world=None), \
                bh.only_layer(layer, others):
            self._data_format(scene)

            def batch(c: CameraSpec) -> tuple[int, int, int]:
                return c.width, c.height, c.frame if built.moving else built.frame

            for key in dict.fromkeys(batch(c) for c in specs):
                same_size = [(c, cam) for c, cam in zip(specs, built.cameras) if batch(c) == key]
                self._set_resolution(scene, same_size[0][0])
                built.show_frame(key[2])
                chunk = max(1, self.settings.views_per_render)
                for start in range(0, len(same_size), chunk):
                    group = same_size[start:start + chunk]
                    paths = bh.render_views_to_files(
                        scene, [cam for _, cam in group], [_view_suffix(c) for c, _ in group],
                        tmp / "data.exr")
                    files.update((c.name, path) for (c, _), path in zip(group, paths))
        return files

    @staticmethod
    def _set_resolution(scene: bpy.types.Scene, cam: CameraSpec) -> None:
        scene.render.resolution_x = cam.width
        scene.render.resolution_y = cam.height

    @staticmethod
    def _data_format(scene: bpy.types.Scene) -> None:
        img = scene.render.image_settings
        img.media_type = "MULTI_LAYER_IMAGE"
        img.file_format = "OPEN_EXR_MULTILAYER"
        img.color_depth = "32"
        img.exr_codec = "NONE"  # a temporary file read back at once: skip compression

    def _configure(self, scene: bpy.types.Scene) -> None:
        s, p = self.settings, self.settings.preset
        scene.render.engine = "CYCLES"
        scene.cycles.device, self.backend = select_device(s.device)
        scene.render.resolution_percentage = 100
        scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
        # The beauty renders (one render call per view) share Cycles' scene; the data passes
        # turn it off (render_annotation_files).
        scene.render.use_persistent_data = True
        scene.render.film_transparent = False
        c = scene.cycles
        c.samples = p.samples
        c.use_adaptive_sampling = True
        c.adaptive_threshold = p.adaptive_threshold
        c.adaptive_min_samples = p.adaptive_min_samples
        c.use_light_tree = True
        # A higher-quality BVH (Embree's spatial splits; Performance > Acceleration Structure
        # in the UI): ~5 % faster ray tracing here for a build cost paid once per scene.
        c.debug_use_spatial_splits = True
        c.max_bounces = p.max_bounces
        c.diffuse_bounces = p.diffuse_bounces
        c.glossy_bounces = p.glossy_bounces
        c.transmission_bounces = p.transmission_bounces
        c.transparent_max_bounces = p.transparent_max_bounces
        c.volume_bounces = 0
        c.sample_clamp_direct = 0.0
        c.sample_clamp_indirect = p.sample_clamp_indirect
        c.caustics_reflective = c.caustics_refractive = p.caustics
        c.use_denoising = p.denoise
        c.denoiser = "OPENIMAGEDENOISE"
        c.denoising_input_passes = "RGB_ALBEDO_NORMAL"
        c.denoising_prefilter = p.denoising_prefilter
        c.denoising_quality = p.denoising_quality
        c.denoising_use_gpu = scene.cycles.device == "GPU"
        scene.view_settings.view_transform = "Standard"
        scene.view_settings.look = "None"
        scene.display_settings.display_device = "sRGB"
        annotations.annotation_layer(scene)

    def _render_rgb(self, scene: bpy.types.Scene, cam: bpy.types.Object, spec: CameraSpec,
                    tmp: Path) -> tuple[np.ndarray, np.ndarray | None]:
        """(uint8 sRGB HxWx3, float32 linear HxWx3 or None) of one view's beauty render."""
        s = self.settings
        self._set_resolution(scene, spec)
        if not s.rgb:
            return np.zeros((spec.height, spec.width, 3), dtype=np.uint8), None
        img = scene.render.image_settings
        t0, c0 = time.perf_counter(), time.process_time()
        img.media_type = "IMAGE"
        img.file_format = "PNG"
        img.color_mode = "RGB"
        img.color_depth = "8"
        bh.render_to_file(scene, cam, str(tmp / f"{spec.name}-beauty.png"))
        self.timings.rgb_s += time.perf_counter() - t0
        self.timings.rgb_cpu_s += time.process_time() - c0
        rgb = decode_png((tmp / f"{spec.name}-beauty.png").read_bytes())
        if s.rgb_format != "exr":
            return rgb, None
        # The same render result, saved scene-linear (EXR ignores the view transform).
        img.file_format = "OPEN_EXR"
        img.color_depth = "32"
        img.exr_codec = "NONE"  # a temporary file read back at once: skip compression
        path = tmp / f"{spec.name}-beauty.exr"
        bpy.data.images["Render Result"].save_render(str(path), scene=scene)
        by_channel = {k.split(".")[-1]: v for k, v in read_exr_file(str(path)).items()}
        return rgb, np.stack([by_channel[c] for c in "RGB"], axis=-1)

    def maps_from_file(self, path: Path) -> dict[str, np.ndarray]:
        """The dataset maps (depth, inst, body, dp) of one view's annotation EXR."""
        t0, c0 = time.perf_counter(), time.process_time()
        maps = annotations.maps_from_passes(
            annotations.read_passes(read_exr_file(str(path)), path.name))
        self.timings.read_s += time.perf_counter() - t0
        self.timings.read_cpu_s += time.process_time() - c0
        return maps

    def _assemble(self, name: str, rgb: np.ndarray, rgb_linear: np.ndarray | None,
                  path: Path) -> ViewData:
        return ViewData(name=name, rgb=rgb, rgb_linear=rgb_linear, **self.maps_from_file(path))


def _view_suffix(cam: CameraSpec) -> str:
    return f"_{cam.name}"


def _build_room(scene: bpy.types.Scene, room: RoomSpec) -> None:
    build_world(scene, room)  # the sky seen through windows, or a flat colour
    glass = bh.scene_collection(scene, annotations.GLASS_COLLECTION)
    lights = bh.scene_collection(scene, annotations.LIGHTS_COLLECTION)
    prototypes: dict[str, bpy.types.Mesh] = {}
    for mesh in room.meshes:
        opaque, clear = _split_glass(mesh)
        if opaque is not None:
            bh.link(_static_object(opaque, prototypes), scene)
        if clear is not None:
            glass.objects.link(_static_object(clear, prototypes))
    for light in room.lights:
        lights.objects.link(_light_object(light))


def _split_glass(mesh: StaticMesh) -> tuple[StaticMesh | None, StaticMesh | None]:
    """(the faces that are not glass, the glass faces) of ``mesh``, either None when empty:
    glass gets its own object so the annotation layer can leave it out."""
    glass_slots = [k for k, m in enumerate(mesh.materials) if m.kind == "glass"]
    if not glass_slots:
        return mesh, None
    face_material = (np.zeros(len(mesh.faces), dtype=np.int32) if mesh.face_material is None
                     else np.asarray(mesh.face_material))
    is_glass = np.isin(face_material, glass_slots)
    if is_glass.all():
        return None, mesh

    def part(keep: np.ndarray, suffix: str) -> StaticMesh:
        # Each part of a prototype is a prototype of its own (the same split of the same faces).
        return dataclasses.replace(mesh, name=mesh.name + suffix, faces=mesh.faces[keep],
                                   face_material=face_material[keep],
                                   prototype=mesh.prototype + suffix if mesh.prototype else "")

    return part(~is_glass, ""), part(is_glass, "_glass")


def _local_vertices(mesh: StaticMesh) -> np.ndarray:
    """(V, 3) the vertices in the mesh's own frame: (vertices - t) @ R for local_to_world [R t]."""
    if mesh.local_to_world is None:
        raise ValueError(f"room mesh {mesh.name!r} has prototype {mesh.prototype!r} but no "
                         "local_to_world (StaticMesh needs both for a linked duplicate)")
    m = np.asarray(mesh.local_to_world, dtype=float)
    return (np.asarray(mesh.vertices, dtype=float) - m[:3, 3]) @ m[:3, :3]


def _mesh_data(name: str, vertices: np.ndarray, mesh: StaticMesh) -> bpy.types.Mesh:
    data = bh.mesh_data(name, vertices, mesh.faces, smooth=False)
    # Round parts (cylinders, cushions, leaves) shade smooth, box edges stay sharp.
    data.shade_smooth()
    data.set_sharp_from_angle(angle=SMOOTH_ANGLE_RAD)
    for k, material in enumerate(mesh.materials):
        # Rooms repeat materials across pieces: equal specs share one Blender material.
        data.materials.append(build_material(f"{mesh.name}_mat{k}", material, shared=True))
    if mesh.face_material is not None:
        data.polygons.foreach_set("material_index",
                                  np.ascontiguousarray(mesh.face_material, dtype=np.int32))
    return data


def _static_object(mesh: StaticMesh, prototypes: dict[str, bpy.types.Mesh]) -> bpy.types.Object:
    """The object of one room mesh. Meshes that name a ``prototype`` share one mesh datablock
    (built from the first one's local geometry) and place it by ``local_to_world``: linked
    duplicates, so Blender and Cycles hold each repeated object's geometry once."""
    if not mesh.prototype:
        obj = bpy.data.objects.new(mesh.name, _mesh_data(mesh.name, mesh.vertices, mesh))
    else:
        data = prototypes.get(mesh.prototype)
        if data is None:
            data = prototypes[mesh.prototype] = _mesh_data(f"proto_{mesh.prototype}",
                                                           _local_vertices(mesh), mesh)
        obj = bpy.data.objects.new(mesh.name, data)
        obj.matrix_world = mathutils.Matrix(np.asarray(mesh.local_to_world, dtype=float).tolist())
        own = [build_material(f"{mesh.name}_mat{k}", m, shared=True) for k, m in enumerate(mesh.materials)]
        if own != list(data.materials):
            # Same shape, other colours: the object's own material slots over the shared mesh.
            for slot, material in zip(obj.material_slots, own):
                slot.link = "OBJECT"
                slot.material = material
    obj.pass_index = 0
    return obj


def _light_object(light: LightSpec) -> bpy.types.Object:
    data = bpy.data.lights.new(light.name, light.kind)
    data.energy = light.energy
    data.color = light.color
    if light.kind == "AREA":
        data.shape = "RECTANGLE"
        data.size, data.size_y = light.size, light.size_y
    elif light.kind in ("POINT", "SPOT"):
        data.shadow_soft_size = light.size
        if light.kind == "SPOT":
            data.spot_size = np.deg2rad(light.spot_angle_deg)
    obj = bpy.data.objects.new(light.name, data)
    obj.location = light.location
    # Blender lights shine along their local -Z.
    obj.rotation_mode = "QUATERNION"
    obj.rotation_quaternion = mathutils.Vector(light.direction).to_track_quat("-Z", "Y")
    return obj


def blender_version() -> str:
    return bpy.app.version_string

