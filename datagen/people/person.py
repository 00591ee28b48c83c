"""One dressed, posed person in its own frame, then placed in the world.

:func:`build_local_person` draws a phenotype and skin, poses Anny (library family or an AMASS
frame), grows garments and hair, and normalises the frame: the pelvis (root bone head) above the
origin, facing -Y, with the lowest point of any mesh at z = 0. :meth:`LocalPerson.placed` turns it
into a :class:`~datagen.spec.PersonSpec` at a floor position, yaw and height.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from datagen.humans import BodyModel
from datagen.people import garments as gm
from datagen.people import hair as hr
from datagen.people.phenotypes import (
    HeightTable,
    Phenotype,
    sample_phenotype,
    sample_skin,
)
from datagen.people.poses import library_pose
from datagen.people.regions import body_regions, vertex_normals
from datagen.people.retarget import Motion, anny_world_rotations
from datagen.spec import Material, MeshPart, PersonSpec


@functools.lru_cache(maxsize=2)
def height_table(body: BodyModel) -> HeightTable:
    return HeightTable(lambda ph: float(np.ptp(body.rest(
        {**{k: 0.5 for k in body.phenotype_labels}, **ph}).vertices[:, 2])))


@dataclasses.dataclass
class Look:
    """Everything drawn about a person except the pose: kept when a pose is retried."""

    phenotype: Phenotype
    skin: Material
    outfit: gm.Outfit
    hair: str
    seed: int  # for the garment/hair cut and colour draws


@dataclasses.dataclass
class LocalPerson:
    look: Look
    motion: Motion
    meshes: list[MeshPart]  # local frame, see module doc
    joints: np.ndarray  # (23, 3) local
    pelvis: np.ndarray  # (3,) root bone head, local
    seat_contact: tuple[float, float]  # (z of the lowest buttock/thigh point, y of the backmost)

    def all_vertices(self) -> np.ndarray:
        return np.concatenate([m.vertices for m in self.meshes])

    def placed(self, pid: int, xy: tuple[float, float], yaw: float, z: float = 0.0,
               seat: dict | None = None) -> PersonSpec:
        """World person: local frame rotated by ``yaw`` + pi/2 about +Z (so ``yaw`` is the facing
        direction, 0 = +X, like :class:`~datagen.spec.Seat`) and moved to (x, y, z)."""
        theta = yaw + np.pi / 2
        c, s = np.cos(theta), np.sin(theta)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        shift = np.array([xy[0], xy[1], z])

        def move(v: np.ndarray) -> np.ndarray:
            return (np.asarray(v, dtype=float) @ rot.T + shift).astype(np.float32)

        meshes = [dataclasses.replace(m, vertices=move(m.vertices)) for m in self.meshes]
        allv = np.concatenate([m.vertices for m in meshes])
        radius = float(np.linalg.norm(allv[:, :2] - shift[:2], axis=1).max())
        pose: dict[str, Any] = {
            "source": self.motion.source,
            "family": self.motion.meta.get("family", "amass"),
            "frame": int(self.motion.meta.get("frame", 0)),
            "smpl_axis_angle": np.round(self.motion.smpl_axis_angle()[0], 5).tolist(),
        }
        ph = self.look.phenotype
        return PersonSpec(
            id=pid, phenotype=dict(ph.values), pose_source=f"{self.motion.source}#{pose['frame']}",
            position=(float(xy[0]), float(xy[1])), yaw=float(yaw),
            joints3d=np.asarray(self.joints, float) @ rot.T + shift, meshes=meshes,
            skin_color=self.look.skin.base_color, footprint_radius=radius,
            pose=pose, clothing=self.look.outfit.names(), hair=self.look.hair, seat=seat,
            body={**ph.to_json(), "skin": {"tone": round(self.look.skin.params["tone"], 3),
                                            "roughness": round(self.look.skin.roughness, 3),
                                            "subsurface": round(self.look.skin.params["subsurface"], 3)}},
        )


def sample_look(rng: np.random.Generator, body: BodyModel, cfg) -> Look:
    """``cfg``: a :class:`~datagen.recipe.PersonsRecipe` (age_mix, garments, hair weights)."""
    ph = sample_phenotype(rng, height_table(body), dict(cfg.age_mix))
    skin = sample_skin(rng)
    outfit = gm.sample_outfit(rng, ph.values["gender"], dict(cfg.garments))
    style = hr.sample_style(rng, ph.values["gender"], ph.group, dict(cfg.hair))
    return Look(ph, skin, outfit, style, int(rng.integers(2**63)))


def build_local_person(body: BodyModel, look: Look, motion: Motion,
                       loose_ok: bool = True) -> LocalPerson:
    """Pose, dress and normalise one person (one frame of ``motion``)."""
    rest = body.rest(look.phenotype.values)
    rotations = anny_world_rotations(motion, body.bone_labels, body.bone_parents, rest.bone_poses)
    offset = motion.trans[:1] - motion.trans[:1]  # one frame: the root stays at its rest head
    posed = body.pose(rest, rotations, offset)
    verts = posed.vertices[0]
    normals = vertex_normals(verts, body.faces)
    regions = body_regions(body)
    rng = np.random.default_rng(look.seed)
    skin_part = MeshPart(role="body", vertices=verts.astype(np.float32), faces=body.faces,
                         template=body.template, uv=body.face_uv, part=body.face_part,
                         material=look.skin, name="body")
    parts = [skin_part]
    parts += gm.dress_person(rng, look.outfit, verts, normals, regions, body.face_uv, loose_ok)
    head = body.bone_labels.index("head")
    head_transform = posed.bone_poses[0, head] @ np.linalg.inv(rest.bone_poses[head])
    parts += hr.hair_parts(rng, look.hair, look.phenotype.group, verts, normals, rest.vertices,
                           regions, body.face_uv, head_transform)
    pelvis = posed.bone_poses[0, 0, :3, 3]
    lowest = min(float(p.vertices[:, 2].min()) for p in parts)
    shift = np.array([-pelvis[0], -pelvis[1], -lowest])
    for p in parts:
        p.vertices = (p.vertices + shift).astype(np.float32)
    seat_region = (regions.segment == "torso") & (regions.pos[:, 2] < regions.landmarks["hip_z"])
    seat_region |= ~np.isnan(regions.leg_s) & (regions.leg_s < 0.3)
    sv = parts[0].vertices[seat_region]
    return LocalPerson(look, motion, parts, posed.joints[0] + shift, pelvis + shift,
                       (float(sv[:, 2].min()), float(sv[:, 1].max())))


def library_person(rng: np.random.Generator, body: BodyModel, look: Look, family: str,
                   loose_ok: bool | None = None) -> LocalPerson:
    motion = library_pose(family, rng)
    if loose_ok is None:
        loose_ok = family in ("standing", "walking", "reaching", "waving", "leaning")
    return build_local_person(body, look, motion, loose_ok)
