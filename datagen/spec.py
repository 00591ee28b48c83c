"""The scene description: plain dataclasses and numpy arrays, no bpy.

A :class:`SceneSpec` holds everything a renderer needs and everything the annotations report. The
Blender backend translates it; tests build and inspect it without Blender.

Conventions: metres, world Z up; cameras OpenCV (x right, y down, z forward), ``K`` with the
top-left pixel centre at (0, 0), ``cam2world`` maps camera coordinates to world coordinates.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

# The shader families a Material can ask for: the one catalogue of material kinds. The Blender
# backend builds exactly these (datagen/blender/materials.py; tests/test_rooms_catalogue.py checks).
MATERIAL_KINDS = ("plaster", "wood", "tiles", "carpet", "fabric", "metal", "glass", "marble",
                  "plastic", "skin", "emission", "leather", "ceramic", "paper", "foliage")


@dataclasses.dataclass
class Material:
    """A procedural surface the renderer turns into a shader graph.

    ``kind`` picks the shader family (:data:`MATERIAL_KINDS`); ``base_color`` and ``noise_color``
    are the two colours it mixes, ``noise_scale_m`` the size of its texture features in metres
    (plank width, tile size, weave period...), ``pattern`` a family-specific variant (e.g.
    "stripes" for fabric, "herringbone" for wood) and ``params`` any further numbers it needs.
    """

    base_color: tuple[float, float, float]
    noise_color: tuple[float, float, float]
    noise_scale_m: float
    roughness: float
    kind: str = "plaster"
    metallic: float = 0.0
    transmission: float = 0.0
    emission_strength: float = 0.0
    pattern: str = ""
    params: dict[str, float] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.kind not in MATERIAL_KINDS:
            raise ValueError(f"Material kind {self.kind!r} is unknown; the kinds are "
                             f"{', '.join(MATERIAL_KINDS)} (datagen.spec.MATERIAL_KINDS)")

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "pattern": self.pattern,
                "base_color": [round(float(c), 4) for c in self.base_color]}


@dataclasses.dataclass
class StaticMesh:
    """One non-person mesh of the room: a shell piece (floor, wall, ceiling), furniture or decor.

    ``vertices`` (V, 3) world coordinates; ``faces`` (F, 3) int; ``materials`` the mesh's
    materials and ``face_material`` (F,) the index into them of each face (None = all 0).
    ``collides``: people and cameras must keep out of it (False for rugs, pictures, curtains).
    """

    name: str
    category: str  # "floor", "wall", "ceiling", "sofa", "chair", ...
    vertices: np.ndarray
    faces: np.ndarray
    materials: list[Material]
    face_material: np.ndarray | None = None
    collides: bool = True
    # Repeated objects (clutter): meshes with the same non-empty ``prototype`` have the same
    # local geometry, and ``vertices`` = local @ local_to_world[:3, :3].T + local_to_world[:3, 3];
    # the Blender backend builds one mesh datablock per prototype and links it (instances).
    prototype: str = ""
    local_to_world: np.ndarray | None = None  # (4, 4), set with ``prototype``

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        v = np.asarray(self.vertices, dtype=float)
        return v.min(axis=0), v.max(axis=0)


@dataclasses.dataclass
class LightSpec:
    """A light. ``direction`` is where it points (unit, world); ``energy`` is watts, or W/m^2
    irradiance for a SUN; ``size``/``size_y`` metres for AREA lights and soft shadows."""

    name: str
    kind: str  # "POINT", "AREA", "SPOT", "SUN"
    location: tuple[float, float, float]
    direction: tuple[float, float, float]
    energy: float
    color: tuple[float, float, float]
    size: float = 0.1
    size_y: float = 0.1
    spot_angle_deg: float = 60.0

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "energy": round(float(self.energy), 3),
                "color": [round(float(c), 4) for c in self.color]}


@dataclasses.dataclass
class Seat:
    """A surface a person can sit on. ``position`` is the centre of the seat's top surface
    (world; z = seat height); a sitter faces ``yaw`` (radians about +Z, 0 = facing +X)."""

    object: str  # name of the StaticMesh it belongs to
    category: str  # "chair", "sofa", "bed", "armchair", "bench", ...
    position: tuple[float, float, float]
    yaw: float
    width: float  # along the sitter's left-right axis, metres
    depth: float  # along the sitter's facing axis, metres

    def to_json(self) -> dict[str, Any]:
        return {"object": self.object, "category": self.category,
                "position": [round(float(x), 4) for x in self.position],
                "yaw": round(float(self.yaw), 5), "width": round(float(self.width), 4),
                "depth": round(float(self.depth), 4)}


@dataclasses.dataclass
class FloorGrid:
    """Where people may stand: ``free[j, i]`` is True when the cell whose lower corner is
    ``origin + (i, j) * cell`` is inside the rooms, clear of furniture and of door swings."""

    origin: tuple[float, float]
    cell: float
    free: np.ndarray  # (ny, nx) bool

    def free_at(self, xy: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each world point (N, 2) lies in a free cell."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        ij = np.floor((xy - np.asarray(self.origin)) / self.cell).astype(int)
        ny, nx = self.free.shape
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)
        out = np.zeros(len(xy), dtype=bool)
        out[ok] = self.free[ij[ok, 1], ij[ok, 0]]
        return out

    def free_area_m2(self) -> float:
        return float(self.free.sum()) * self.cell**2

    def to_json(self) -> dict[str, Any]:
        return {"origin": [float(self.origin[0]), float(self.origin[1])], "cell": self.cell,
                "shape": list(self.free.shape), "free_area_m2": round(self.free_area_m2(), 3)}


@dataclasses.dataclass
class RoomSpec:
    """A furnished room or apartment with its floor at z = 0.

    ``outline`` (N, 2) is the counter-clockwise polygon of the floor inside the walls (the union
    of an apartment's rooms); ``meshes`` every non-person surface (shell, furniture, decor);
    ``free_floor`` where people may stand; ``seats`` where they may sit.
    """

    room_type: str
    outline: np.ndarray
    height: float
    meshes: list[StaticMesh]
    lights: list[LightSpec]
    free_floor: FloorGrid
    seats: list[Seat] = dataclasses.field(default_factory=list)
    world_color: tuple[float, float, float] = (0.05, 0.05, 0.06)
    world_strength: float = 1.0
    sky: dict[str, float] | None = None  # sun/sky parameters seen through windows, if any
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    # One record per placed object (furniture, decor, clutter; not the shell):
    # {"category": str, "support": "floor" | "wall" | "ceiling" | <index into instances>,
    #  "size_m": [x, y, z]}
    instances: list[dict[str, Any]] = dataclasses.field(default_factory=list)

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(N,) bool: points (N, 2) inside the outline and at least ``margin`` from its edges."""
        return polygon_contains(self.outline, xy, margin)

    def obstacles(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """(name, min, max) world boxes of every mesh people and cameras must keep out of,
        except the shell's floor and ceiling."""
        return [(m.name, *m.bounds()) for m in self.meshes
                if m.collides and m.category not in ("floor", "ceiling")]

    def to_json(self) -> dict[str, Any]:
        counts: dict[str, int] = {}
        for m in self.meshes:
            counts[m.category] = counts.get(m.category, 0) + 1
        return {
            "type": self.room_type,
            "outline": np.asarray(self.outline, dtype=float).round(4).tolist(),
            "height": round(float(self.height), 4),
            "objects": counts,
            "lights": [light.to_json() for light in self.lights],
            "seats": [seat.to_json() for seat in self.seats],
            "free_floor": self.free_floor.to_json(),
            "instances": list(self.instances),
            **self.meta,
        }


def polygon_contains(polygon: np.ndarray, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Even-odd point-in-polygon test with an inward margin; polygon (N, 2), points (M, 2)."""
    poly = np.asarray(polygon, dtype=float)
    pts = np.atleast_2d(np.asarray(xy, dtype=float))
    a, b = poly, np.roll(poly, -1, axis=0)
    px, py = pts[:, None, 0], pts[:, None, 1]
    crosses = ((a[:, 1] > py) != (b[:, 1] > py))
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    inside = (crosses & (px < x_at)).sum(axis=1) % 2 == 1
    if margin > 0:
        ab = b - a
        t = np.clip(((pts[:, None] - a) * ab).sum(-1) / np.maximum((ab**2).sum(-1), 1e-12), 0, 1)
        dist = np.linalg.norm(pts[:, None] - (a + t[..., None] * ab), axis=-1).min(axis=1)
        inside &= dist >= margin
    return inside


@dataclasses.dataclass
class MeshPart:
    """One renderable mesh of a person (the body, later garments and hair).

    ``vertices`` are world coordinates (V, 3); ``faces`` (F, 3) int. Body meshes carry the
    DensePose attributes: ``template`` (V, 3) rest-pose template coordinate normalised to [0, 1],
    ``uv`` (F, 3, 2) per face corner, ``part`` (F,) DensePose part index 1..24.
    """

    # "body", "garment", "hair", "facial_hair" (brows), "accessory" (hats, glasses) or "prop"
    # (a thing held in the hands: not in the person's instance mask); only "body" is seen by
    # the body pass.
    role: str
    vertices: np.ndarray
    faces: np.ndarray
    template: np.ndarray | None = None
    uv: np.ndarray | None = None
    part: np.ndarray | None = None
    material: Material | None = None  # None: the person's skin (body) or a plain fabric
    name: str = ""  # e.g. "tshirt", "ponytail"
    # Body only: (V, 3) eye-shader coordinates, (x, y) across each eyeball's gaze in units of
    # its radius and z = 1 on the eyeballs, 0 elsewhere (datagen.humans.BodyModel.eye_coordinates).
    eye: np.ndarray | None = None
    # Hair strands: the last ``strand_count * curve_points`` vertices are ``strand_count``
    # strands of ``curve_points`` points each, root first, that no face uses; rendered as curves
    # whose radius runs along ``curve_radius`` (curve_points,) metres from root to tip.
    strand_count: int = 0
    curve_points: int = 0
    curve_radius: np.ndarray | None = None

    def strands(self) -> np.ndarray:
        """(strand_count, curve_points, 3) strand points, root first."""
        n = self.strand_count * self.curve_points
        return self.vertices[len(self.vertices) - n:].reshape(self.strand_count,
                                                              self.curve_points, 3)

    def surface_vertex_count(self) -> int:
        """How many vertices (the first ones) belong to the faces, not to strands."""
        return len(self.vertices) - self.strand_count * self.curve_points


@dataclasses.dataclass
class PersonFrame:
    """A moving person at one video frame (:attr:`CameraSpec.frame`): ``vertices`` one (V_k, 3)
    float32 world array per mesh of :attr:`PersonSpec.meshes` (same order, topology and strand
    layout), ``joints3d`` (23, 3) world COCO-23 keypoints, ``position`` the pelvis's floor XY."""

    vertices: list[np.ndarray]
    joints3d: np.ndarray
    position: tuple[float, float]


@dataclasses.dataclass
class PersonSpec:
    id: int  # >= 1, the value written to inst.png and body.png
    phenotype: dict[str, float]
    pose_source: str
    position: tuple[float, float]  # floor position of the pelvis, world XY
    yaw: float  # radians about +Z
    joints3d: np.ndarray  # (23, 3) world, Anny's COCO-23 keypoints
    meshes: list[MeshPart]
    skin_color: tuple[float, float, float]
    footprint_radius: float
    # The pose record: source ("library:<family>" / "amass:<file>"), family, frame, and the
    # SMPL-layout local joint rotations it was retargeted from (axis-angle, (22 or 52, 3)).
    pose: dict[str, Any] = dataclasses.field(default_factory=dict)
    # One entry per garment: {"type": name, "fit": "tight"|"regular"|"loose", "layer":
    # "base"|"outer", "open": bool (coats and jackets only)}.
    clothing: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    hair: str = ""  # hair style (datagen.people.hair.HAIR_STYLES)
    # The scene JSON's hair record besides the style: colour, length_m, volume_m, ...
    hair_look: dict[str, Any] = dataclasses.field(default_factory=dict)
    seat: dict[str, Any] | None = None  # the Seat.to_json() a sitting person sits on
    body: dict[str, Any] = dataclasses.field(default_factory=dict)  # age group, years, stature, skin
    accessories: list[str] = dataclasses.field(default_factory=list)  # "glasses", "hat", ...
    # Things held in the hands (meshes of role "prop"): {"kind": "phone" | "cup" | "book" |
    # "box", "hand": "left" | "right" | "both", "how", "grip", "size_m", "open" (books),
    # "centre": world [x, y, z]}.
    props: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    hand_pose: str = ""  # finger pose of both hands ("relaxed", "fist", ...), "" = Anny's rest
    expression: dict[str, Any] = dataclasses.field(default_factory=dict)  # face-unit weights
    activity: str = ""  # "standing", "walking", "sitting", "lying", "leaning", ...
    # Touches: {"with": person id (int) or object name (str), "part": body part}
    contacts: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    # Video rigs (datagen/people/animation.py): the person at frames 0..n-1, frames[0] being the
    # meshes and joints above; empty = the same in every frame. ``clip`` says what they do
    # ("kind": walk / gesture / head / amass / still, "moving_frames", "fps", "source", "held").
    frames: list[PersonFrame] = dataclasses.field(default_factory=list)
    clip: dict[str, Any] = dataclasses.field(default_factory=dict)

    def at_frame(self, frame: int) -> PersonSpec:
        """The person as video frame ``frame`` shows them (``self`` when they keep still;
        frames past the clip show its last one)."""
        if not self.frames:
            return self
        f = self.frames[min(max(int(frame), 0), len(self.frames) - 1)]
        meshes = [dataclasses.replace(m, vertices=v) for m, v in zip(self.meshes, f.vertices)]
        return dataclasses.replace(self, meshes=meshes, joints3d=f.joints3d, position=f.position,
                                   frames=[])

    def to_json(self) -> dict[str, Any]:
        out = {
            "id": self.id,
            "phenotype": {k: round(float(v), 6) for k, v in self.phenotype.items()},
            "pose_source": self.pose_source,
            "position": [float(self.position[0]), float(self.position[1])],
            "yaw": float(self.yaw),
            "joints3d": np.asarray(self.joints3d, dtype=float).round(6).tolist(),
        }
        if self.pose:
            out.update(pose=self.pose, clothing=list(self.clothing),
                       hair={"style": self.hair, **self.hair_look},
                       seat=self.seat, body=self.body, accessories=list(self.accessories),
                       props=[dict(p) for p in self.props],
                       hand_pose=self.hand_pose, expression=dict(self.expression),
                       activity=self.activity, contacts=list(self.contacts))
        if self.clip:
            out["clip"] = dict(self.clip)
        if self.frames:
            out["frames"] = [{"frame": k, "position": [float(f.position[0]), float(f.position[1])],
                              "joints3d": np.asarray(f.joints3d, dtype=float).round(6).tolist()}
                             for k, f in enumerate(self.frames)]
        return out


@dataclasses.dataclass
class CameraSpec:
    name: str  # "v00", "v01", ...
    width: int
    height: int
    K: np.ndarray  # (3, 3)
    cam2world: np.ndarray  # (4, 4), OpenCV axes
    frame: int = 0
    aim: str = ""  # what the view is aimed at: "group", "person:3", "face:3", "hand:3", ...
    rig: str = ""  # the rig that placed it ("arc", "ring", "free", "video")

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N, 2) and camera depth z (N,) of world points (N, 3)."""
        world2cam = np.linalg.inv(self.cam2world)
        pts = points_world @ world2cam[:3, :3].T + world2cam[:3, 3]
        z = pts[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = (pts @ self.K.T)[:, :2] / z[:, None]
        return uv, z

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "K": np.asarray(self.K, dtype=float).tolist(),
            "cam2world": np.asarray(self.cam2world, dtype=float).tolist(),
            "frame": self.frame,
            "aim": self.aim,
            "rig": self.rig,
        }


@dataclasses.dataclass
class SceneSpec:
    index: int  # global scene index
    seed: int  # the seed this scene's generator was derived from
    room: RoomSpec
    persons: list[PersonSpec]
    cameras: list[CameraSpec]
    rig: str = "arc"  # the camera rig that placed the views (datagen/cameras.py)
    attempt: int = 0  # which redraw of the scene's seed satisfied its constraints
    render_seed: int = 0  # Cycles' seed for the beauty renders (the "render" stream)

    def persons_at(self, frame: int) -> list[PersonSpec]:
        """The people as the views of video frame ``frame`` see them (:meth:`PersonSpec.at_frame`)."""
        return [p.at_frame(frame) for p in self.persons]

    def to_json(self) -> dict[str, Any]:
        """The scene record of ``scene-NNNNNNN.json``, without the render-time keypoints2d."""
        return {
            "scene": self.index,
            "seed": self.seed,
            "attempt": self.attempt,
            "render_seed": self.render_seed,
            "rig": self.rig,
            "room": self.room.to_json(),
            "views": [c.to_json() for c in self.cameras],
            "persons": [p.to_json() for p in self.persons],
        }


def look_at_cam2world(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """OpenCV cam2world of a camera at ``eye`` looking at ``target`` with world +Z up."""
    eye = np.asarray(eye, dtype=float)
    forward = np.asarray(target, dtype=float) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.array([0.0, 0.0, 1.0]))
    if np.linalg.norm(right) < 1e-8:
        raise ValueError("look_at: view direction is parallel to the up axis")
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = right, down, forward, eye
    return m


def intrinsics(width: int, height: int, hfov_deg: float, cx: float | None = None,
               cy: float | None = None) -> np.ndarray:
    """Square-pixel K; with the top-left pixel centre at (0, 0) the image centre is (W-1)/2."""
    f = 0.5 * width / np.tan(np.deg2rad(hfov_deg) / 2.0)
    cx = (width - 1) / 2.0 if cx is None else cx
    cy = (height - 1) / 2.0 if cy is None else cy
    return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])
