"""Translate a :class:`~datagen.spec.SceneSpec` into a Blender scene and render its views.

Per view: one Cycles beauty render (denoised PNG), then exact 1-sample data passes written as
multilayer EXR: depth + object index (+ AOVs) with everything visible, and, when the scene has
garments or hair, a second pass with those hidden for the body mask and DensePose maps.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

import bpy
import numpy as np

from datagen.blender import bpy_helpers as bh
from datagen.codecs import decode_png, read_exr_file
from datagen.shards import ViewData
from datagen.spec import RoomSpec, SceneSpec

AOV_TEMPLATE = "hg_template"
AOV_UV = "hg_uv"
AOV_PART = "hg_part"
NO_HIT_DEPTH = 1e9  # Cycles writes 1e10 where a ray escapes
DATA_PASS_FILTER_WIDTH = 0.01  # px: the single sample sits on the pixel centre


@dataclasses.dataclass
class RenderSettings:
    samples: int = 16
    denoise: bool = True
    rgb: bool = True
    device: str = "CPU"


@dataclasses.dataclass
class RenderTimings:
    build_s: float = 0.0
    rgb_s: float = 0.0
    data_s: float = 0.0
    read_s: float = 0.0


class BlenderRenderer:
    """One Blender session; :meth:`render` resets the file, so sessions can be reused."""

    def __init__(self, settings: RenderSettings) -> None:
        self.settings = settings
        self.timings = RenderTimings()

    def render(self, spec: SceneSpec) -> list[ViewData]:
        t0 = time.perf_counter()
        scene = bh.reset_scene()
        self._configure(scene)
        _build_room(scene, spec.room)
        hidden_in_body_pass = []
        for person in spec.persons:
            for k, part in enumerate(person.meshes):
                obj = _person_mesh(person.id, k, part, person.skin_color)
                bh.link(obj, scene)
                if part.role != "body":
                    hidden_in_body_pass.append(obj)
        cameras = [bh.link(bh.camera_object(c.name, c.K, c.cam2world, c.width, c.height), scene)
                   for c in spec.cameras]
        self.timings.build_s += time.perf_counter() - t0

        views = []
        with tempfile.TemporaryDirectory(prefix="hamgen-render-") as tmp:
            for cam_spec, cam in zip(spec.cameras, cameras):
                scene.render.resolution_x = cam_spec.width
                scene.render.resolution_y = cam_spec.height
                views.append(self._render_view(scene, cam, cam_spec.name, hidden_in_body_pass,
                                               Path(tmp)))
        return views

    def _configure(self, scene: bpy.types.Scene) -> None:
        s = self.settings
        scene.render.engine = "CYCLES"
        scene.cycles.device = s.device
        scene.render.resolution_percentage = 100
        scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
        scene.render.use_persistent_data = True
        scene.render.film_transparent = False
        scene.cycles.use_adaptive_sampling = True
        scene.cycles.use_light_tree = True
        scene.cycles.max_bounces = 4
        scene.cycles.diffuse_bounces = 2
        scene.cycles.glossy_bounces = 2
        scene.cycles.transmission_bounces = 4
        scene.cycles.transparent_max_bounces = 8
        scene.cycles.sample_clamp_indirect = 10.0
        scene.cycles.seed = 0
        scene.view_settings.view_transform = "Standard"
        scene.view_settings.look = "None"
        scene.display_settings.display_device = "sRGB"
        layer = scene.view_layers[0]
        layer.use_pass_z = True
        layer.use_pass_object_index = True
        for name, kind in ((AOV_TEMPLATE, "COLOR"), (AOV_UV, "COLOR"), (AOV_PART, "VALUE")):
            aov = layer.aovs.add()
            aov.name = name
            aov.type = kind
        world = bpy.data.worlds.new("world")
        world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.05, 0.05, 0.06, 1)
        scene.world = world

    def _render_view(self, scene: bpy.types.Scene, cam: bpy.types.Object, name: str,
                     hidden: list[bpy.types.Object], tmp: Path) -> ViewData:
        s = self.settings
        img = scene.render.image_settings
        h, w = scene.render.resolution_y, scene.render.resolution_x
        if s.rgb:
            t0 = time.perf_counter()
            img.media_type = "IMAGE"
            img.file_format = "PNG"
            img.color_mode = "RGB"
            img.color_depth = "8"
            with bh.overridden(scene.cycles, samples=s.samples, use_denoising=s.denoise,
                               denoiser="OPENIMAGEDENOISE",
                               denoising_input_passes="RGB_ALBEDO_NORMAL"):
                bh.render_to_file(scene, cam, str(tmp / f"{name}.rgb.png"))
            self.timings.rgb_s += time.perf_counter() - t0
            rgb = decode_png((tmp / f"{name}.rgb.png").read_bytes())
        else:
            rgb = np.zeros((h, w, 3), dtype=np.uint8)

        t0 = time.perf_counter()
        img.media_type = "MULTI_LAYER_IMAGE"
        img.file_format = "OPEN_EXR_MULTILAYER"
        img.color_depth = "32"
        img.exr_codec = "ZIP"
        exact = dict(samples=1, use_adaptive_sampling=False, use_denoising=False,
                     filter_width=DATA_PASS_FILTER_WIDTH, max_bounces=0)
        with bh.overridden(scene.cycles, **exact):
            bh.render_to_file(scene, cam, str(tmp / f"{name}.data.exr"))
            if hidden:
                with bh.hidden_for_render(hidden):
                    bh.render_to_file(scene, cam, str(tmp / f"{name}.body.exr"))
        self.timings.data_s += time.perf_counter() - t0

        t0 = time.perf_counter()
        data = _read_passes(tmp / f"{name}.data.exr")
        body = _read_passes(tmp / f"{name}.body.exr") if hidden else data
        self.timings.read_s += time.perf_counter() - t0
        depth = np.where(data["depth"] < NO_HIT_DEPTH, data["depth"], 0.0).astype(np.float32)
        inst = np.rint(data["index"]).astype(np.uint16)
        body_ids = np.rint(body["index"]).astype(np.uint16)
        # Only body meshes carry AOVs, so a non-zero part marks a bare-body hit.
        on_body = (body_ids > 0) & (body["part"] > 0.5)
        body_ids = np.where(on_body, body_ids, 0).astype(np.uint16)
        dp = np.concatenate([body["template"], body["uv"][..., :2],
                             np.rint(body["part"])[..., None]], axis=-1)
        dp = np.where(on_body[..., None], dp, 0.0).astype(np.float32)
        return ViewData(name=name, rgb=rgb, depth=depth, inst=inst, body=body_ids, dp=dp)


def _read_passes(path: Path) -> dict[str, np.ndarray]:
    """The passes of a Blender multilayer EXR, keyed by what they mean."""
    channels = read_exr_file(str(path))

    def find(pass_name: str, channel: str) -> np.ndarray:
        for name, arr in channels.items():
            if name.split(".")[-2:] == [pass_name, channel]:
                return arr
        raise KeyError(f"{path.name}: no {pass_name}.{channel} channel (have {sorted(channels)})")

    def rgb(aov: str) -> np.ndarray:
        return np.stack([find(aov, "R"), find(aov, "G"), find(aov, "B")], axis=-1)

    return {
        "depth": find("Depth", "Z"),
        "index": find("Object Index", "X"),
        "template": rgb(AOV_TEMPLATE),
        "uv": rgb(AOV_UV),
        "part": find(AOV_PART, "X"),
    }


def _build_room(scene: bpy.types.Scene, room: RoomSpec) -> None:
    hx, hy = room.size[0] / 2.0, room.size[1] / 2.0
    h = room.size[2]
    # Quads as two triangles each, wound so normals face into the room.
    surfaces = {
        "floor": ([(-hx, -hy, 0), (hx, -hy, 0), (hx, hy, 0), (-hx, hy, 0)], room.floor),
        "ceiling": ([(-hx, -hy, h), (-hx, hy, h), (hx, hy, h), (hx, -hy, h)], room.ceiling),
        "wall_south": ([(-hx, -hy, 0), (-hx, -hy, h), (hx, -hy, h), (hx, -hy, 0)], room.walls),
        "wall_north": ([(-hx, hy, 0), (hx, hy, 0), (hx, hy, h), (-hx, hy, h)], room.walls),
        "wall_west": ([(-hx, -hy, 0), (-hx, hy, 0), (-hx, hy, h), (-hx, -hy, h)], room.walls),
        "wall_east": ([(hx, -hy, 0), (hx, -hy, h), (hx, hy, h), (hx, hy, 0)], room.walls),
    }
    for name, (corners, material) in surfaces.items():
        obj = bh.mesh_object(name, np.array(corners, dtype=float),
                             np.array([[0, 1, 2], [0, 2, 3]]), smooth=False)
        obj.data.materials.append(bh.principled_material(
            f"{name}_mat", material.base_color, material.roughness,
            noise_color=material.noise_color, noise_scale_m=material.noise_scale_m))
        obj.pass_index = 0
        bh.link(obj, scene)
    light_data = bpy.data.lights.new("ceiling_light", "AREA")
    light_data.shape = "RECTANGLE"
    light_data.size = room.size[0] / 3.0
    light_data.size_y = room.size[1] / 3.0
    light_data.energy = room.light_power_w
    light_data.color = room.light_color
    light = bpy.data.objects.new("ceiling_light", light_data)
    light.location = (0.0, 0.0, h - 0.02)
    bh.link(light, scene)


def _person_mesh(pid: int, k: int, part, skin_color) -> bpy.types.Object:
    name = f"person{pid:02d}_{part.role}{k}"
    if part.role == "body":
        obj = bh.mesh_object(name, part.vertices, part.faces, corner_uv=part.uv,
                             point_vectors={AOV_TEMPLATE: part.template},
                             face_floats={AOV_PART: part.part.astype(np.float32)})
        mat = bh.principled_material(f"{name}_skin", skin_color, 0.5)
        bh.add_aov_outputs(mat, {AOV_TEMPLATE: AOV_TEMPLATE}, {AOV_PART: AOV_PART}, uv_aov=AOV_UV)
    else:
        obj = bh.mesh_object(name, part.vertices, part.faces)
        mat = bh.principled_material(f"{name}_fabric", (0.3, 0.3, 0.35), 0.8)
    obj.data.materials.append(mat)
    obj.pass_index = pid
    return obj


def blender_version() -> str:
    return bpy.app.version_string

