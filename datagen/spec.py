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


@dataclasses.dataclass
class Material:
    """A procedural surface: base colour, a second colour mixed in by noise of a given scale."""

    base_color: tuple[float, float, float]
    noise_color: tuple[float, float, float]
    noise_scale_m: float
    roughness: float


@dataclasses.dataclass
class RoomSpec:
    """An axis-aligned box room with its floor at z = 0, spanning [-sx/2, sx/2] x [-sy/2, sy/2]."""

    size: tuple[float, float, float]
    floor: Material
    walls: Material
    ceiling: Material
    light_power_w: float
    light_color: tuple[float, float, float]

    def to_json(self) -> dict[str, Any]:
        return {"type": "box", "size": list(self.size), "light_power_w": self.light_power_w}


@dataclasses.dataclass
class MeshPart:
    """One renderable mesh of a person (the body, later garments and hair).

    ``vertices`` are world coordinates (V, 3); ``faces`` (F, 3) int. Body meshes carry the
    DensePose attributes: ``template`` (V, 3) rest-pose template coordinate normalised to [0, 1],
    ``uv`` (F, 3, 2) per face corner, ``part`` (F,) DensePose part index 1..24.
    """

    role: str  # "body", "garment" or "hair"; only "body" is seen by the body pass
    vertices: np.ndarray
    faces: np.ndarray
    template: np.ndarray | None = None
    uv: np.ndarray | None = None
    part: np.ndarray | None = None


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

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "phenotype": {k: round(float(v), 6) for k, v in self.phenotype.items()},
            "pose_source": self.pose_source,
            "position": [float(self.position[0]), float(self.position[1])],
            "yaw": float(self.yaw),
            "joints3d": np.asarray(self.joints3d, dtype=float).round(6).tolist(),
        }


@dataclasses.dataclass
class CameraSpec:
    name: str  # "v00", "v01", ...
    width: int
    height: int
    K: np.ndarray  # (3, 3)
    cam2world: np.ndarray  # (4, 4), OpenCV axes
    frame: int = 0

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
        }


@dataclasses.dataclass
class SceneSpec:
    index: int  # global scene index
    seed: int  # the seed this scene's generator was derived from
    room: RoomSpec
    persons: list[PersonSpec]
    cameras: list[CameraSpec]

    def to_json(self) -> dict[str, Any]:
        """The scene record of ``scene-NNNNNNN.json``, without the render-time keypoints2d."""
        return {
            "scene": self.index,
            "seed": self.seed,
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
