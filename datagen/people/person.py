"""One dressed, posed person in its own frame, then placed in the world.

:func:`sample_look` draws everything about a person but the pose, each stage from its own stream
of the person's :class:`~datagen.seeds.Seeds` node: "phenotype", "skin", "outfit" (which
garments), ("garment", name) per garment (fabric, cuts, thickness), "hair_style" and "hair"
(colour, cut); so an extra draw in one stage changes nothing in the others.
:func:`build_local_person` draws nothing: it poses Anny (library family or an AMASS frame),
builds the look's garments and hair on that pose, and normalises the frame: the pelvis (root
bone head) above the origin, facing -Y, with the lowest point of any mesh at z = 0. It is two
steps, :func:`pose_body` (the bare posed body, cheap) then :func:`dress_body` (garments, hair:
most of the cost), so placement can try spots with the bare body and dress only one that fits.
:meth:`LocalPerson.placed` turns it into a :class:`~datagen.spec.PersonSpec` at a floor
position, yaw and height.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from datagen.humans import BodyModel, PosedBody, RestBody
from datagen.people import bags as bg
from datagen.people import face as fc
from datagen.people import garments as gm
from datagen.people import hair as hr
from datagen.people import hands as hd
from datagen.people import headwear as hw
from datagen.people import props as pr
from datagen.people.catalogue import pose_family
from datagen.people.drape import BodyFrames
from datagen.people.kernels import farthest_xy2, turned_about_z
from datagen.people.phenotypes import (
    HeightTable,
    Phenotype,
    sample_phenotype,
    sample_skin,
)
from datagen.people.poses import library_pose
from datagen.people.regions import BodySurface, body_regions, vertex_normals
from datagen.people.retarget import Motion, anny_world_rotations
from datagen.seeds import Seeds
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
    garments: tuple[gm.GarmentParams, ...]  # one per ``outfit.names()``, in that order
    hair: hr.HairParams
    expression: fc.Expression = fc.NEUTRAL
    hands: hd.HandPose | None = None  # None: Anny's rest fingers
    watch: hd.WatchParams | None = None
    eyes: tuple[str, tuple[float, float, float]] = ("brown", fc.IRIS_COLOURS["brown"])
    bag: bg.BagParams | None = None
    headwear: hw.HeadwearParams = dataclasses.field(default_factory=hw.HeadwearParams)
    # One thing of each kind a pose may hold (props.sample_props); None: hands stay empty.
    props: dict[str, pr.PropParams] | None = None
    simple: bool = False  # recipe persons.simple_look: the baseline garments (and hair)


@dataclasses.dataclass
class LocalPerson:
    look: Look
    motion: Motion
    meshes: list[MeshPart]  # local frame, see module doc
    joints: np.ndarray  # (23, 3) local
    pelvis: np.ndarray  # (3,) root bone head, local
    seat_contact: tuple[float, float]  # (z of the lowest buttock/thigh point, y of the backmost)
    # The finger pose: the look's hand pose name, "motion" (the clip's own hands) or "" (rest).
    hand_pose: str = ""
    # Scene-JSON clothing entries, one per garment (garments.dress: type, fit, layer, ...).
    clothing: list[dict] = dataclasses.field(default_factory=list)
    # Scene-JSON records of the held things (props.prop_record), their meshes role "prop".
    props: list[dict] = dataclasses.field(default_factory=list)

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

        # The meshes' float32 vertices turned and moved in one compiled pass (a placement search
        # places a dressed person's ~60k vertices at every spot it tries).
        meshes = [dataclasses.replace(m, vertices=turned_about_z(np.ascontiguousarray(m.vertices),
                                                                 c, s, shift))
                  for m in self.meshes]
        # The farthest vertex from the position: the root of the largest squared distance
        # (the square root is monotonic, so the norm's maximum to the bit, without its
        # reduction over two columns per vertex, in one compiled pass).
        radius = 0.0
        for m in meshes:
            if not len(m.vertices):
                continue
            radius = max(radius, float(np.sqrt(farthest_xy2(m.vertices, float(shift[0]),
                                                            float(shift[1])))))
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
            pose=pose, clothing=[dict(c) for c in self.clothing], hair=self.look.hair.style,
            hair_look=self.look.hair.to_json(), seat=seat,
            body={**ph.to_json(), "skin": {"tone": round(self.look.skin.params["tone"], 3),
                                            "roughness": round(self.look.skin.roughness, 3),
                                            "subsurface": round(self.look.skin.params["subsurface"], 3)},
                  "eyes": self.look.eyes[0]},
            hand_pose=self.hand_pose, expression=self.look.expression.to_json(),
            # Accessory meshes are named "<accessory>" or "<accessory>_<piece>" (watch_band).
            accessories=sorted({m.name.split("_")[0] for m in self.meshes
                                if m.role == "accessory"}),
            props=[_placed_prop(record, meshes) for record in self.props],
        )


def sample_look(seeds: Seeds, body: BodyModel, cfg) -> Look:
    """A person's look from its node ``seeds``; ``cfg``: a :class:`~datagen.recipe.PersonsRecipe`
    (age_mix, garments, hair weights)."""
    ph = sample_phenotype(seeds.rng("phenotype"), height_table(body), dict(cfg.age_mix))
    gender = ph.values["gender"]
    simple = bool(getattr(cfg, "simple_look", False))
    outfit = gm.sample_outfit(seeds.rng("outfit"), gender, dict(cfg.garments), ph.group, simple)
    style = hr.sample_style(seeds.rng("hair_style"), gender, ph.group, dict(cfg.hair))
    return look_of(seeds, ph, outfit, style, simple)


def look_of(seeds: Seeds, phenotype: Phenotype, outfit: gm.Outfit, hair_style: str,
            simple: bool = False) -> Look:
    """The look of a person whose phenotype, outfit and hair style are given: skin, each
    garment's fabric and cut, and the hair's colour and cut drawn from ``seeds``' streams (the
    same draws :func:`sample_look` makes)."""
    garments = tuple(gm.sample_garment(seeds.rng("garment", name), name, simple)
                     for name in outfit.names())
    hair = hr.sample_hair(seeds.rng("hair"), hair_style, phenotype.group, phenotype.years)
    skin = sample_skin(seeds.rng("skin"))
    return Look(phenotype, skin, outfit, garments, hair,
                # The baseline (simple) look: a still face, rest fingers, no watch, plain skin.
                expression=fc.NEUTRAL if simple else fc.sample_expression(seeds.rng("expression")),
                hands=None if simple else hd.sample_hand_pose(seeds.rng("hand_pose")),
                watch=None if simple else hd.sample_watch(seeds.rng("watch"), phenotype.group),
                eyes=fc.sample_eyes(seeds.rng("eyes"), skin.params["tone"]),
                bag=None if simple else bg.sample_bag(seeds.rng("bag"),
                                                      phenotype.values["gender"], phenotype.group),
                headwear=hw.HeadwearParams() if simple else hw.sample_headwear(
                    seeds.rng("headwear"), phenotype.group, hair_style),
                props=None if simple else pr.sample_props(seeds.rng("props")),
                simple=simple)


@dataclasses.dataclass
class BareBody:
    """One look's bare body posed in one motion frame, before garments and hair: what placement
    probes candidate spots with (posing costs ~15 ms, dressing ~0.6 s). ``local`` is that body
    alone as a :class:`LocalPerson` (its lowest vertex at z = 0, no clothing): its body
    vertices are the dressed person's up to a z shift (the shoe soles), and its
    ``seat_contact`` and ``pelvis`` are measured on the body, so a sitter's lift and place
    computed from either agree."""

    look: Look
    motion: Motion  # the look's finger pose filled in
    loose_ok: bool
    rest: RestBody  # with the look's expression
    posed: PosedBody  # one frame
    local: LocalPerson
    # What dressing builds first on the posed body, kept (by :func:`body_surface`,
    # :func:`body_frames`, :func:`bare_hair`, :func:`bare_shoes`) where placement builds it
    # before dressing, to test it alone (:func:`undraped`).
    built: dict = dataclasses.field(default_factory=dict, repr=False, compare=False)


def pose_body(body: BodyModel, look: Look, motion: Motion, loose_ok: bool = True) -> BareBody:
    """Pose the bare body of ``look`` (one frame of ``motion``) and normalise it like
    :func:`build_local_person` does with only the body mesh; draws nothing."""
    rest = body.with_expression(body.rest(look.phenotype.values), look.expression.weights)
    hand_pose = "" if motion.hands is None else "motion"
    if motion.hands is None and look.hands is not None:
        hand_pose = look.hands.name
        motion = dataclasses.replace(motion, hands=np.broadcast_to(
            look.hands.axis_angle, (motion.frames, *look.hands.axis_angle.shape)).copy())
    holds = held_props(look, motion) if hand_pose != "motion" else []
    if holds:  # the holding hands close on the thing
        grip = pr.grip_hands(None if motion.hands is None else motion.hands[0], holds)
        motion = dataclasses.replace(motion, hands=np.broadcast_to(
            grip, (motion.frames, *grip.shape)).copy())
    rotations = anny_world_rotations(motion, body.bone_labels, body.bone_parents, rest.bone_poses)
    offset = motion.trans[:1] - motion.trans[:1]  # one frame: the root stays at its rest head
    posed = body.pose(rest, rotations, offset)
    parts = [_body_part(body, look, posed.vertices[0])]
    return BareBody(look, motion, loose_ok, rest, posed,
                     _normalised(body, look, motion, posed, parts, hand_pose, []))


def dress_body(body: BodyModel, bare: BareBody) -> LocalPerson:
    """The posed body ``bare`` dressed: garments (draped), hair, headwear, face details, watch
    and bag built on it, and the whole normalised (lowest point of any mesh at z = 0); draws
    nothing."""
    look, motion, posed = bare.look, bare.motion, bare.posed
    verts = posed.vertices[0]
    regions = body_regions(body)
    surface = body_surface(body, bare)
    parts = [_body_part(body, look, verts)]
    # Copies of what was built before (normalising moves each part's vertices).
    clothes, clothing = gm.dress(look.garments, surface, bare.loose_ok, garment_support(
        surface, motion.meta.get("family") == "sitting"), body_frames(body, bare),
        {i: [dataclasses.replace(m) for m in parts] for i, parts in bare_shoes(body, bare).items()})
    parts += clothes
    hair, headwear = hw.build_headwear(look.headwear, surface, [
        dataclasses.replace(m) for m in bare_hair(body, bare)])
    parts += hair
    if not look.simple:
        parts += hr.build_brows(look.hair, surface)
        parts += hr.build_lashes(look.hair, surface, body.eye_coordinates)
    parts += headwear
    if look.watch is not None:
        parts += hd.build_watch(look.watch, surface)
    if look.bag is not None:
        parts += bg.build_bag(look.bag, surface)
    props: list[dict] = []
    holds = held_props(look, motion) if bare.local.hand_pose != "motion" else []
    if holds:
        held, props = pr.build_props(
            look.props, holds, dict(zip(body.bone_labels, posed.bone_poses[0, :, :3, 3])), verts,
            {"left": regions.is_("hand.L"), "right": regions.is_("hand.R")},
            np.concatenate([p.vertices[:p.surface_vertex_count()] for p in parts]),
            posed.joints[0, 1:3].mean(axis=0), posed.joints[0, 5:7].mean(axis=0))
        parts += held
    return _normalised(body, look, motion, posed, parts, bare.local.hand_pose, clothing, props)


def body_surface(body: BodyModel, bare: BareBody) -> BodySurface:
    """The posed body of ``bare`` as garments and hair are built on it (built once per bare
    body)."""
    if "surface" not in bare.built:
        rest, posed = bare.rest, bare.posed
        verts = posed.vertices[0]
        head = body.bone_labels.index("head")
        head_transform = posed.bone_poses[0, head] @ np.linalg.inv(rest.bone_poses[head])
        bare.built["surface"] = BodySurface(verts, vertex_normals(verts, body.faces),
                                            body_regions(body), body.face_uv, rest.vertices,
                                            head_transform)
    return bare.built["surface"]


def bare_hair(body: BodyModel, bare: BareBody) -> list[MeshPart]:
    """The hair :func:`dress_body` puts on ``bare`` before any hat presses it, in the posed
    body's frame (built once per bare body; read-only: copy a part before moving it)."""
    if "hair" not in bare.built:
        bare.built["hair"] = hr.build_hair(bare.look.hair, body_surface(body, bare),
                                           simple=bare.look.simple)
    return bare.built["hair"]


def body_frames(body: BodyModel, bare: BareBody) -> BodyFrames:
    """The :class:`~datagen.people.drape.BodyFrames` garments are built with on ``bare``
    (built once per bare body)."""
    if "frames" not in bare.built:
        bare.built["frames"] = BodyFrames(body_surface(body, bare))
    return bare.built["frames"]


def bare_shoes(body: BodyModel, bare: BareBody) -> dict[int, list[MeshPart]]:
    """The meshes of the look's garments that :func:`~datagen.people.garments.dress` builds
    alone (shoes, :func:`~datagen.people.garments.stands_alone`), by index in
    ``look.garments``, in the posed body's frame (built once per bare body; read-only: copy a
    part before moving it)."""
    if "shoes" not in bare.built:
        surface, frames = body_surface(body, bare), body_frames(body, bare)
        bare.built["shoes"] = {i: gm.build_garment(g, surface, bare.loose_ok, frames)
                               for i, g in enumerate(bare.look.garments) if gm.stands_alone(g)}
    return bare.built["shoes"]


def undraped(body: BodyModel, bare: BareBody) -> LocalPerson:
    """The bare body with what :func:`dress_body` builds before draping any garment: the
    hair (:func:`bare_hair`; none under a hat, which presses it) and the shoes
    (:func:`bare_shoes`), normalised as the dressed person is (lowest point at z = 0). Every
    mesh of it is the dressed person's up to a z shift (the dressed person may go lower), so
    a sitter (placed by its buttocks) has them at the same place: what this cannot fit, the
    dressed person cannot either."""
    look = bare.look
    hair = [] if look.headwear.hat is not None else bare_hair(body, bare)
    shoes = [m for parts in bare_shoes(body, bare).values() for m in parts]
    parts = [_body_part(body, look, bare.posed.vertices[0]),
             *(dataclasses.replace(m) for m in [*hair, *shoes])]
    return _normalised(body, look, bare.motion, bare.posed, parts, bare.local.hand_pose, [])


def held_props(look: Look, motion: Motion) -> list[pr.Hold]:
    """What the pose ``motion`` holds in its hands (:func:`~datagen.people.props.held`), none
    for a look without things (the simple look)."""
    if look.props is None:
        return []
    return pr.held(motion.meta, motion.body[0], look.props["phone"].hand)


def _placed_prop(record: dict, meshes: list[MeshPart]) -> dict:
    """A held thing's record with its world centre (the middle of its meshes' bounds)."""
    v = np.concatenate([m.vertices for m in meshes if m.role == "prop"
                        and m.name.split("_")[0] == record["kind"]])
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    return {**record, "centre": [round(float(c), 4) for c in centre]}


def build_local_person(body: BodyModel, look: Look, motion: Motion,
                       loose_ok: bool = True) -> LocalPerson:
    """Pose, dress and normalise one person (one frame of ``motion``); draws nothing.
    ``loose_ok``: skirts may hang (upright poses)."""
    return dress_body(body, pose_body(body, look, motion, loose_ok))


def _body_part(body: BodyModel, look: Look, verts: np.ndarray) -> MeshPart:
    return MeshPart(role="body", vertices=verts.astype(np.float32), faces=body.faces,
                    template=body.template, uv=body.face_uv, part=body.face_part,
                    material=look.skin if look.simple else skin_with_eyes(look),
                    name="body", eye=None if look.simple else body.eye_coordinates)


def _normalised(body: BodyModel, look: Look, motion: Motion, posed, parts: list[MeshPart],
                hand_pose: str, clothing: list[dict], props: list[dict] | None = None
                ) -> LocalPerson:
    """``parts`` (the body first) moved so the pelvis is above the origin and the lowest point
    of any part at z = 0, as a :class:`LocalPerson`."""
    regions = body_regions(body)
    pelvis = posed.bone_poses[0, 0, :3, 3]
    lowest = min(float(p.vertices[:, 2].min()) for p in parts)
    shift = np.array([-pelvis[0], -pelvis[1], -lowest])
    for p in parts:
        p.vertices = (p.vertices + shift).astype(np.float32)
    seat_region = (regions.segment == "torso") & (regions.pos[:, 2] < regions.landmarks["hip_z"])
    seat_region |= ~np.isnan(regions.leg_s) & (regions.leg_s < 0.3)
    sv = parts[0].vertices[seat_region]
    return LocalPerson(look, motion, parts, posed.joints[0] + shift, pelvis + shift,
                       (float(sv[:, 2].min()), float(sv[:, 1].max())), hand_pose, clothing,
                       props or [])


# A sitter's bare buttocks rest this far over the seat (placement lifts them so): the trousers'
# or skirt's cloth under them (a few mm, more where it creases) stays within the 1 cm
# furniture tolerance, and hanging garments rest on the seat there.
SEAT_GAP_M = 0.012


def garment_support(surface: BodySurface, sitting: bool) -> gm.Support:
    """What hanging garments rest on, in the posed body's frame: the floor under the lowest body
    point, and for a sitter the seat (:data:`SEAT_GAP_M` under the lowest buttock/thigh point,
    where placement puts it) under everything behind the calves."""
    v, r = surface.vertices, surface.regions
    floor = float(v[:, 2].min())
    if not sitting:
        return gm.Support(floor)
    seat = ((r.segment == "torso") & (r.pos[:, 2] < r.landmarks["hip_z"])) | (
        ~np.isnan(r.leg_s) & (r.leg_s < 0.3))
    # The seat's front edge is behind the calves hanging in front of it.
    shins = ~np.isnan(r.leg_s) & (r.leg_s > 0.6) & (r.leg_s < 0.95)
    front = float(v[shins, 1].max()) + 0.01
    # Thighs sloping down to the knees may reach below the buttocks: the seat is under both.
    thighs = ~np.isnan(r.leg_s) & (r.leg_s < 0.5) & (v[:, 1] >= front)
    low = min(float(v[seat, 2].min()), float(v[thighs, 2].min()))
    return gm.Support(floor, low - SEAT_GAP_M, front)


def skin_with_eyes(look: Look) -> Material:
    """The body's material: the look's skin with its iris colour (params iris_r/g/b) added."""
    iris = look.eyes[1]
    return dataclasses.replace(look.skin, params={
        **look.skin.params, "iris_r": iris[0], "iris_g": iris[1], "iris_b": iris[2]})


def library_person(body: BodyModel, look: Look, family: str, rng: np.random.Generator,
                   offsets: dict[str, tuple[float, float, float]] | None = None) -> LocalPerson:
    """``look`` in a pose of the library ``family`` drawn from ``rng`` (the pose's own stream),
    with joint ``offsets`` (degrees, see :func:`~datagen.people.poses.sample_angles`); skirts
    hang when the family is upright."""
    return dress_body(body, library_body(body, look, family, rng, offsets))


def library_body(body: BodyModel, look: Look, family: str, rng: np.random.Generator,
                 offsets: dict[str, tuple[float, float, float]] | None = None) -> BareBody:
    """The bare body of :func:`library_person` (the same draws from ``rng``), to dress with
    :func:`dress_body`."""
    motion = library_pose(family, rng, offsets=offsets)
    return pose_body(body, look, motion, loose_ok=pose_family(family).upright)
