"""A :class:`~datagen.spec.SceneSpec` as a USD stage (usd-core / pxr): room meshes with
UsdPreviewSurface materials, lights, people and cameras, so a scene opens in usdview or
Blender.

Layout of the stage (Z up, metres)::

    /World
      /Room/Meshes/<mesh name>     Mesh (world-space points), GeomSubsets per material slot,
                                   hamgen:category, hamgen:collides
      /Room/Lights/<light name>    SphereLight / RectLight / DistantLight, hamgen:energy_w
      /Room/Materials/<key>        UsdPreviewSurface per distinct Material
      /People/person_NN/<part>     Mesh per body / garment / hair part (body: hamgen:part)
      /Cameras/<view name>         Camera; hamgen:K and hamgen:cam2world keep the exact
                                   OpenCV calibration

A USD camera looks down its local -Z with +Y up (like Blender), so its transform is
``cam2world @ diag(1, -1, -1, 1)``.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade, Vt

from datagen.spec import CameraSpec, LightSpec, Material, SceneSpec, StaticMesh

CV_TO_USD_CAMERA = np.diag([1.0, -1.0, -1.0, 1.0])
SENSOR_WIDTH_MM = 36.0


def _safe(name: str) -> str:
    out = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return out if out and not out[0].isdigit() else f"_{out}"


def _matrix(m: np.ndarray) -> Gf.Matrix4d:
    """USD matrices act on row vectors: pass the transpose of a column-vector 4x4."""
    return Gf.Matrix4d(np.asarray(m, dtype=float).T.tolist())


def _set_transform(prim: UsdGeom.Xformable, m: np.ndarray) -> None:
    prim.AddTransformOp().Set(_matrix(m))


def _material_key(spec: Material) -> str:
    data = json.dumps([spec.kind, spec.pattern, list(spec.base_color), spec.roughness,
                       spec.metallic, spec.transmission, spec.emission_strength], default=float)
    return f"{spec.kind}_{hashlib.sha1(data.encode()).hexdigest()[:10]}"


class _Materials:
    def __init__(self, stage: Usd.Stage, root: str) -> None:
        self.stage, self.root, self.made = stage, root, {}
        UsdGeom.Scope.Define(stage, root)

    def get(self, spec: Material) -> UsdShade.Material:
        key = _material_key(spec)
        if key in self.made:
            return self.made[key]
        path = f"{self.root}/{key}"
        mat = UsdShade.Material.Define(self.stage, path)
        shader = UsdShade.Shader.Define(self.stage, f"{path}/surface")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(*spec.base_color))
        shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(spec.roughness))
        shader.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(spec.metallic))
        if spec.kind == "glass":
            shader.CreateInput("opacity", Sdf.ValueTypeNames.Float).Set(0.15)
            shader.CreateInput("ior", Sdf.ValueTypeNames.Float).Set(1.5)
        if spec.emission_strength > 0:
            shader.CreateInput("emissiveColor", Sdf.ValueTypeNames.Color3f).Set(
                Gf.Vec3f(*(float(c) * spec.emission_strength for c in spec.base_color)))
        mat.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        mat.GetPrim().CreateAttribute("hamgen:kind", Sdf.ValueTypeNames.String).Set(spec.kind)
        mat.GetPrim().CreateAttribute("hamgen:pattern", Sdf.ValueTypeNames.String).Set(spec.pattern)
        mat.GetPrim().CreateAttribute("hamgen:texture_scale_m", Sdf.ValueTypeNames.Float).Set(
            float(spec.noise_scale_m))
        self.made[key] = mat
        return mat


def _mesh(stage: Usd.Stage, path: str, vertices: np.ndarray, faces: np.ndarray) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage, path)
    v = np.asarray(vertices, dtype=np.float32)
    f = np.asarray(faces, dtype=np.int32)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(v))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(f), 3, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(f.ravel()))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    mesh.CreateDoubleSidedAttr(True)
    lo, hi = v.min(axis=0), v.max(axis=0)
    mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*lo.tolist()), Gf.Vec3f(*hi.tolist())]))
    return mesh


def _static_mesh(stage: Usd.Stage, root: str, m: StaticMesh, mats: _Materials) -> None:
    mesh = _mesh(stage, f"{root}/{_safe(m.name)}", m.vertices, m.faces)
    prim = mesh.GetPrim()
    prim.CreateAttribute("hamgen:category", Sdf.ValueTypeNames.String).Set(m.category)
    prim.CreateAttribute("hamgen:collides", Sdf.ValueTypeNames.Bool).Set(bool(m.collides))
    if m.face_material is None or len(m.materials) == 1:
        UsdShade.MaterialBindingAPI.Apply(prim).Bind(mats.get(m.materials[0]))
        return
    slots = np.asarray(m.face_material)
    for k, spec in enumerate(m.materials):
        idx = np.nonzero(slots == k)[0].astype(np.int32)
        if len(idx) == 0:
            continue
        subset = UsdGeom.Subset.CreateGeomSubset(mesh, f"slot{k}", UsdGeom.Tokens.face,
                                                 Vt.IntArray.FromNumpy(idx),
                                                 UsdShade.Tokens.materialBind)
        UsdShade.MaterialBindingAPI.Apply(subset.GetPrim()).Bind(mats.get(spec))


def _light_frame(light: LightSpec) -> np.ndarray:
    """4x4 placing a light at its location with its local -Z along ``direction``."""
    z = -np.asarray(light.direction, dtype=float)
    z /= np.linalg.norm(z)
    helper = np.array([0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, y, z, light.location
    return m


def _light(stage: Usd.Stage, root: str, light: LightSpec) -> None:
    path = f"{root}/{_safe(light.name)}"
    if light.kind == "SUN":
        lux = UsdLux.DistantLight.Define(stage, path)
        lux.CreateAngleAttr(0.53)
    elif light.kind == "AREA":
        lux = UsdLux.RectLight.Define(stage, path)
        lux.CreateWidthAttr(float(light.size))
        lux.CreateHeightAttr(float(light.size_y))
    else:
        lux = UsdLux.SphereLight.Define(stage, path)
        lux.CreateRadiusAttr(float(light.size))
        if light.kind == "SPOT":
            shaping = UsdLux.ShapingAPI.Apply(lux.GetPrim())
            shaping.CreateShapingConeAngleAttr(float(light.spot_angle_deg) / 2)
    lux.CreateIntensityAttr(float(light.energy))
    lux.CreateColorAttr(Gf.Vec3f(*light.color))
    lux.GetPrim().CreateAttribute("hamgen:energy_w", Sdf.ValueTypeNames.Float).Set(float(light.energy))
    lux.GetPrim().CreateAttribute("hamgen:kind", Sdf.ValueTypeNames.String).Set(light.kind)
    _set_transform(UsdGeom.Xformable(lux.GetPrim()), _light_frame(light))


def usd_camera_matrix(cam: CameraSpec) -> np.ndarray:
    """The 4x4 (column-vector) transform of the USD camera for an OpenCV ``cam2world``."""
    return np.asarray(cam.cam2world, dtype=float) @ CV_TO_USD_CAMERA


def _camera(stage: Usd.Stage, root: str, cam: CameraSpec) -> None:
    c = UsdGeom.Camera.Define(stage, f"{root}/{_safe(cam.name)}")
    fx, cx, cy = float(cam.K[0, 0]), float(cam.K[0, 2]), float(cam.K[1, 2])
    mm_per_px = SENSOR_WIDTH_MM / cam.width
    c.CreateFocalLengthAttr(fx * mm_per_px)
    c.CreateHorizontalApertureAttr(SENSOR_WIDTH_MM)
    c.CreateVerticalApertureAttr(cam.height * mm_per_px)
    # The principal point's offset from the image centre (pixel-centre convention), in mm;
    # image y points down, USD's aperture y up.
    c.CreateHorizontalApertureOffsetAttr((cx - (cam.width - 1) / 2) * mm_per_px)
    c.CreateVerticalApertureOffsetAttr(-(cy - (cam.height - 1) / 2) * mm_per_px)
    c.CreateClippingRangeAttr(Gf.Vec2f(0.01, 1000.0))
    _set_transform(c, usd_camera_matrix(cam))
    prim = c.GetPrim()
    prim.CreateAttribute("hamgen:K", Sdf.ValueTypeNames.Matrix3d).Set(
        Gf.Matrix3d(np.asarray(cam.K, dtype=float).tolist()))
    prim.CreateAttribute("hamgen:cam2world", Sdf.ValueTypeNames.Matrix4d).Set(
        Gf.Matrix4d(np.asarray(cam.cam2world, dtype=float).tolist()))
    prim.CreateAttribute("hamgen:resolution", Sdf.ValueTypeNames.Int2).Set(Gf.Vec2i(cam.width, cam.height))


def build_stage(spec: SceneSpec, stage: Usd.Stage) -> None:
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, "/World")
    stage.SetDefaultPrim(world.GetPrim())
    world.GetPrim().SetCustomDataByKey("hamgen:scene", int(spec.index))
    world.GetPrim().SetCustomDataByKey("hamgen:seed", str(spec.seed))
    room = spec.room
    UsdGeom.Xform.Define(stage, "/World/Room")
    stage.GetPrimAtPath("/World/Room").CreateAttribute(
        "hamgen:room_type", Sdf.ValueTypeNames.String).Set(room.room_type)
    UsdGeom.Scope.Define(stage, "/World/Room/Meshes")
    UsdGeom.Scope.Define(stage, "/World/Room/Lights")
    mats = _Materials(stage, "/World/Room/Materials")
    for m in room.meshes:
        _static_mesh(stage, "/World/Room/Meshes", m, mats)
    for light in room.lights:
        _light(stage, "/World/Room/Lights", light)
    UsdGeom.Scope.Define(stage, "/World/People")
    skin = {}
    for person in spec.persons:
        root = f"/World/People/person_{person.id:02d}"
        UsdGeom.Xform.Define(stage, root).GetPrim().CreateAttribute(
            "hamgen:id", Sdf.ValueTypeNames.Int).Set(int(person.id))
        for k, part in enumerate(person.meshes):
            mesh = _mesh(stage, f"{root}/{_safe(part.name or part.role)}_{k}", part.vertices, part.faces)
            prim = mesh.GetPrim()
            prim.CreateAttribute("hamgen:role", Sdf.ValueTypeNames.String).Set(part.role)
            if part.part is not None:
                pv = UsdGeom.PrimvarsAPI(prim).CreatePrimvar(
                    "hamgen_part", Sdf.ValueTypeNames.IntArray, UsdGeom.Tokens.uniform)
                pv.Set(Vt.IntArray.FromNumpy(np.asarray(part.part, dtype=np.int32)))
            material = part.material
            if material is None:
                key = person.id
                if key not in skin:
                    skin[key] = Material(tuple(person.skin_color), tuple(person.skin_color), 0.01,
                                         0.5, kind="skin")
                material = skin[key] if part.role == "body" else \
                    Material((0.3, 0.3, 0.35), (0.3, 0.3, 0.35), 0.01, 0.8, kind="fabric")
            UsdShade.MaterialBindingAPI.Apply(prim).Bind(mats.get(material))
    UsdGeom.Scope.Define(stage, "/World/Cameras")
    for cam in spec.cameras:
        _camera(stage, "/World/Cameras", cam)


def export_usd(spec: SceneSpec, path: str | Path) -> Path:
    """Write ``spec`` as a USD file (.usd/.usdc binary, .usda text); atomic (temp + rename)."""
    path = Path(path)
    if path.suffix not in (".usd", ".usda", ".usdc"):
        raise ValueError(f"{path}: USD files end in .usd, .usda or .usdc")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    stage = Usd.Stage.CreateNew(str(tmp))
    try:
        build_stage(spec, stage)
        stage.GetRootLayer().Save()
        del stage
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def export_recipe(recipe, out: str | Path, scenes: range | None = None,
                  ascii_text: bool = False) -> list[Path]:
    """Rebuild scenes of ``recipe`` (a pure function of recipe and index) and write each as
    ``out/scene-NNNNNNN.usdc`` (``.usda`` with ``ascii_text``)."""
    from datagen.scene import build_scene

    scenes = range(recipe.scenes) if scenes is None else scenes
    if scenes.start < 0 or scenes.stop > recipe.scenes or len(scenes) == 0:
        raise ValueError(f"--scenes {scenes.start}:{scenes.stop} is outside the recipe's "
                         f"{recipe.scenes} scene(s)")
    ext = ".usda" if ascii_text else ".usdc"
    return [export_usd(build_scene(recipe, i), Path(out) / f"scene-{i:07d}{ext}") for i in scenes]
