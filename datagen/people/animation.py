"""People who move over the frames of a video rig: one short clip per person, checked per frame.

A scene whose cameras span frames 0..n-1 (:attr:`~datagen.spec.CameraSpec.frame`, a ``video``
rig at :data:`FPS`) gets, after cameras are placed, per-frame people
(:attr:`~datagen.spec.PersonSpec.frames`). Frame 0 is the placed person itself; each later frame
adds to the placed pose the motion of a clip, so the clip starts exactly where placement left
the person:

- ``walk`` (people placed walking): the library's walking cycle
  (:func:`~datagen.people.poses.family_angles`, ~0.9 strides/s) from the phase that best matches
  the placed legs, with the body moving forward at :data:`WALK_SPEED_MPS` (scaled by stature);
- ``amass`` (people posed from an AMASS frame): the clip's next frames, resampled to 30 fps, with
  its root turn and horizontal travel in the person's own heading;
- ``gesture``: smooth sinusoidal joint offsets of the head, neck, spine and arms (0.3-0.9 Hz);
- ``head``: the same for the head and neck alone.

Each clip is a rotation delta per SMPL joint (``delta(t) @ base``, the identity at frame 0) on
the person's recorded pose (:attr:`~datagen.spec.PersonSpec.pose`), posed through Anny like any
other motion, so the body of every frame is exact Anny. Garments, hair and accessories are not
re-dressed: each of their vertices is skinned to Anny's bones with the blended skinning weights
of its :data:`BIND_NEIGHBOURS` nearest body vertices at frame 0 and follows them (linear blend
skinning from frame 0's bone frames), which costs a few milliseconds per frame instead of a
re-dress per frame (hundreds of milliseconds).

Every frame is checked like a placement (:func:`~datagen.people.collide.collision`: walls,
ceiling, floor, furniture deeper than 1 cm, other people at their own frame) and against the
cameras of that frame (:data:`CAMERA_CLEARANCE_M`). The first frame that fails ends the clip:
the person holds the last good frame (a shorter clip); a person whose clips all fail at frame 1
keeps still, and so does a person with a recorded contact (a touch would break) or whose pose
record cannot be reproduced. The candidates, in order: walkers ``walk``, ``gesture``, ``head``;
AMASS-posed people ``amass``, ``head``; people lying ``head``; everyone else ``gesture``,
``head``; the longest prefix wins (the first on ties).

Random stream: ``persons/person/<id>/clip`` (one per person, all candidates drawn from it in
order). The person's look is the one placement built it from (``looks``); one not given is
drawn again from its own streams (the same values placement drew, but for a look placement
changed, such as a handshake's gripping fingers).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from datagen.humans import BodyModel
from datagen.people import motions
from datagen.people import skeleton as sk
from datagen.people.amass import load_amass
from datagen.people.catalogue import pose_family
from datagen.people.collide import (
    PERSON_CLEARANCE,
    PlacedPerson,
    as_placed,
    collision,
    furniture_obstacles,
)
from datagen.people.person import Look, sample_look
from datagen.people.poses import clip_angles, family_angles, to_axis_angle
from datagen.people.retarget import Motion, anny_world_rotations
from datagen.seeds import Seeds
from datagen.spec import CameraSpec, PersonFrame, PersonSpec, RoomSpec

FPS = 30.0
WALK_SPEED_MPS = 1.1  # forward speed of a 1.7 m walker; scales with stature
CAMERA_CLEARANCE_M = 0.3  # a frame's cameras keep this far from every vertex of a person
POSE_TOLERANCE_M = 1e-3  # the reproduced frame 0 may differ this much from the placed person
BIND_NEIGHBOURS = 4
WALK_PHASES = 32  # phases tried to match a walker's placed stride
MOVED_M = 1e-4  # a vertex closer than this to its frame-0 place is not tested again
FLOOR_TOUCH_M = 0.005  # a person whose lowest point is this close to z = 0 stands on the floor

# Gesture amplitudes (degrees) per SMPL joint and Euler axis (x nods/bends, y turns/swings the
# arm forward, z leans / lowers the arm; left-side conventions of datagen.people.poses).
HEAD_GESTURE = {"head": ((-6, 6), (-25, 25), (-5, 5)), "neck": ((-8, 8), (-10, 10), (-3, 3))}
BODY_GESTURE = {"spine2": ((-3, 3), (-8, 8), (-3, 3)), "spine3": ((-3, 3), (-6, 6), (-2, 2)),
                "shoulder": ((-5, 5), (-35, 35), (-15, 15)), "elbow": ((0, 0), (-40, 40), (0, 0))}


def video_frame_count(cameras: list[CameraSpec]) -> int:
    """How many frames the views span (1 when no view is past frame 0)."""
    return max((c.frame for c in cameras), default=0) + 1


@dataclasses.dataclass
class _Pose:
    """One person's placed pose, reproduced: what posing a clip needs."""

    rest: object  # datagen.humans.RestBody with the person's expression
    base: Motion  # one frame, the recorded pose (hands included)
    rotation: np.ndarray  # (3, 3) Anny's posed frame -> world
    shift: np.ndarray  # (3,) world = posed @ rotation.T + shift
    # Per mesh: (N, BIND_NEIGHBOURS) nearest body vertices and their blend weights; None: the body.
    binding: list[tuple[np.ndarray, np.ndarray] | None]
    local: list[np.ndarray]  # per mesh: (N, 3) frame-0 vertices in the posed frame
    on_floor: bool
    lowest: float


def animate_persons(recipe, room: RoomSpec, persons: list[PersonSpec],
                    cameras: list[CameraSpec], seeds: Seeds, body: BodyModel,
                    looks: dict[int, Look] | None = None) -> list[PersonSpec]:
    """``persons`` with per-frame meshes and joints for the frames ``cameras`` span (module
    doc); unchanged when every camera is at frame 0. ``seeds``: the scene's persons node;
    ``looks``: person id -> the look placement built it from (``PlacedPerson.look``); a person
    not in it has its look drawn again from its own streams."""
    n = video_frame_count(cameras)
    if n < 2:
        return persons
    obstacles = furniture_obstacles(room)
    clearance = max(PERSON_CLEARANCE, recipe.persons.spacing)
    out = list(persons)
    cache: dict[tuple[int, int], PlacedPerson] = {}

    def others_at(frame: int, skip: int) -> list[PlacedPerson]:
        bodies = []
        for p in out:
            if p.id == skip:
                continue
            key = (p.id, frame if p.frames else 0)
            if key not in cache:
                cache[key] = as_placed(p.at_frame(frame))
            bodies.append(cache[key])
        return bodies

    for k, person in enumerate(persons):
        look = (looks or {}).get(person.id)
        if look is None and not person.contacts:  # people in contact keep still
            look = sample_look(seeds.child("person", person.id), body, recipe.persons)
        out[k] = _animate(recipe, room, person, look, n, cameras,
                          seeds.child("person", person.id), body,
                          lambda f, pid=person.id: others_at(f, pid), obstacles, clearance)
    return out


def _still(person: PersonSpec, reason: str) -> PersonSpec:
    return dataclasses.replace(person, frames=[], clip={"kind": "still", "reason": reason})


def _animate(recipe, room, person: PersonSpec, look: Look | None, n: int, cameras, seeds: Seeds,
             body: BodyModel, others_at, obstacles, clearance: float) -> PersonSpec:
    if person.contacts:
        return _still(person, "contact")
    if "smpl_axis_angle" not in person.pose:
        return _still(person, "no pose record")
    pose = _reproduce(person, look, body)
    if pose is None:
        return _still(person, "pose not reproduced")
    rng = seeds.rng("clip")
    source = str(person.pose.get("source", ""))
    if source.startswith("amass:") and recipe.persons.motion.amass is not None:
        kinds = ["amass", "head"]
    elif person.activity == "walking" or person.pose.get("family") == "walking":
        kinds = ["walk", "gesture", "head"]
    elif person.activity == "lying":
        kinds = ["head"]
    else:
        kinds = ["gesture", "head"]
    best: tuple[int, str, list[PersonFrame], str] = (1, "", [], "")
    for kind in kinds:
        clip = _clip(kind, pose.base, n, rng, person, recipe)
        if clip is None:
            continue
        motion, travel = clip
        frames = _frames(person, pose, motion, travel, body)
        good, why = _valid_prefix(frames, person, room, obstacles, others_at, cameras,
                                  clearance)
        if good > best[0] or not best[3]:
            best = (good, kind, frames[:good], why) if good > best[0] else (*best[:3], why)
        if good == n:
            break
    good, kind, frames, why = best
    if good < 2:
        return _still(person, f"frame 1 collides ({why})")
    clip_record = {"kind": kind, "fps": FPS, "moving_frames": good,
                   "source": source if kind == "amass" else f"generated:{kind}"}
    if good < n:
        clip_record["held"] = {"from_frame": good - 1, "because": why}
    frames = frames + [frames[-1]] * (n - good)
    return dataclasses.replace(person, frames=frames, clip=clip_record)


def _reproduce(person: PersonSpec, look: Look, body: BodyModel) -> _Pose | None:
    """The placed person's pose as a one-frame motion on its rest body, with the rigid map from
    Anny's posed frame to the world and the skinning binding of every non-body mesh; None
    when posing the record does not give back the placed body (within POSE_TOLERANCE_M)."""
    rest = body.with_expression(body.rest(person.phenotype), look.expression.weights)
    aa = np.asarray(person.pose["smpl_axis_angle"], dtype=float)
    hands = aa[None, 22:52] if len(aa) >= 52 else (
        None if look.hands is None else np.asarray(look.hands.axis_angle, float)[None])
    base = Motion(aa[None, 0], aa[None, 1:22], np.zeros((1, 3)), FPS, hands,
                  str(person.pose.get("source", "")), {})
    posed = body.pose(rest, anny_world_rotations(base, body.bone_labels, body.bone_parents,
                                                 rest.bone_poses))
    body_index = next((k for k, m in enumerate(person.meshes) if m.role == "body"), None)
    if body_index is None:
        return None
    world_body = np.asarray(person.meshes[body_index].vertices, dtype=float)
    local_body = posed.vertices[0]
    if local_body.shape != world_body.shape:
        return None
    theta = person.yaw + np.pi / 2
    c, s = np.cos(theta), np.sin(theta)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shift = (world_body - local_body @ rotation.T).mean(axis=0)
    if np.abs(local_body @ rotation.T + shift - world_body).max() > POSE_TOLERANCE_M:
        return None
    tree = cKDTree(world_body)
    binding: list[tuple[np.ndarray, np.ndarray] | None] = []
    local: list[np.ndarray] = []
    for k, mesh in enumerate(person.meshes):
        v = np.asarray(mesh.vertices, dtype=float)
        local.append((v - shift) @ rotation)
        if k == body_index:
            binding.append(None)
            continue
        dist, idx = tree.query(v, k=BIND_NEIGHBOURS)
        w = 1.0 / np.maximum(dist, 1e-4)
        binding.append((idx, w / w.sum(axis=1, keepdims=True)))
    lowest = min(float(np.asarray(m.vertices)[:, 2].min()) for m in person.meshes)
    return _Pose(rest, base, rotation, shift, binding, local, lowest < FLOOR_TOUCH_M, lowest)


def _clip(kind: str, base: Motion, n: int, rng: np.random.Generator, person: PersonSpec,
          recipe) -> tuple[Motion, np.ndarray] | None:
    """(n-frame motion starting at ``base``, (n, 3) root travel in the posed frame) of one clip
    kind; None when the kind has nothing to play (an AMASS clip no longer found)."""
    travel = np.zeros((n, 3))
    root = np.repeat(base.root_orient, n, axis=0)
    if kind == "walk":
        delta = _deltas(_walk_cycle(base, n, rng))
        height = max(float(np.asarray(m.vertices)[:, 2].max()) for m in person.meshes
                     if m.role == "body")
        speed = WALK_SPEED_MPS * height / 1.7
        # Anny's posed frame faces -Y (datagen.people.person).
        travel[:, 1] = -speed * np.arange(n) / FPS
    elif kind == "amass":
        found = _amass_continuation(person, recipe, n)
        if found is None:
            return None
        clip, idx = found
        delta = _deltas(clip.body[idx])
        turn = Rotation.from_rotvec(base.root_orient[0]) * Rotation.from_rotvec(
            clip.root_orient[idx[0]]).inv()
        root = (turn * Rotation.from_rotvec(clip.root_orient[idx])).as_rotvec()
        travel = turn.apply(clip.trans[idx] - clip.trans[idx[0]])
        travel[:, 2] = 0.0
    else:
        delta = _gesture(rng, n, HEAD_GESTURE if kind == "head" else {**HEAD_GESTURE,
                                                                       **BODY_GESTURE})
    body = (Rotation.from_rotvec(delta.reshape(-1, 3))
            * Rotation.from_rotvec(np.repeat(base.body, n, axis=0).reshape(-1, 3))).as_rotvec()
    hands = None if base.hands is None else np.repeat(base.hands, n, axis=0)
    motion = Motion(root, body.reshape(n, 21, 3), np.zeros((n, 3)), FPS, hands, base.source, {})
    return motion, travel


def _walk_cycle(base: Motion, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 21, 3) body rotations of the library's walking cycle from the phase that best matches
    ``base``'s legs (hips and knees), so the cycle's deltas carry the placed stride on instead of
    adding a second one out of phase."""
    seed = int(rng.integers(2**63))
    rate = pose_family("walking").cycle_hz

    def at(phase: float) -> np.ndarray:
        # The same draws at every phase (one seed): only the phase moves.
        return to_axis_angle(clip_angles(family_angles("walking", np.random.default_rng(seed),
                                                       phase % 1.0)))

    legs = [sk.BODY_JOINTS.index(j) - 1 for j in ("left_hip", "right_hip", "left_knee",
                                                   "right_knee")]
    placed = Rotation.from_rotvec(base.body[0, legs])
    phases = np.arange(WALK_PHASES) / WALK_PHASES
    misfit = [np.sum((Rotation.from_rotvec(at(ph)[legs]) * placed.inv()).magnitude() ** 2)
              for ph in phases]
    start = phases[int(np.argmin(misfit))]
    return np.stack([at(start + rate * t / FPS) for t in range(n)])


def _deltas(body: np.ndarray) -> np.ndarray:
    """(T, 21, 3) axis-angle of R(t) @ R(0)^T per joint of a clip's body rotations (T, 21, 3)."""
    t = len(body)
    now = Rotation.from_rotvec(body.reshape(-1, 3))
    first = Rotation.from_rotvec(np.repeat(body[:1], t, axis=0).reshape(-1, 3))
    return (now * first.inv()).as_rotvec().reshape(t, 21, 3)


def _gesture(rng: np.random.Generator, n: int, amplitudes: dict) -> np.ndarray:
    """(n, 21, 3) axis-angle deltas: per joint and axis A sin(2 pi f t + phi) - A sin(phi), with
    one frequency per joint in 0.3-0.9 Hz; left/right joints move independently (mirrored
    conventions)."""
    t = np.arange(n) / FPS
    out = np.zeros((n, 21, 3))
    for i, joint in enumerate(sk.BODY_JOINTS[1:]):
        key = joint.split("_", 1)[1] if joint.startswith(("left_", "right_")) else joint
        if key not in amplitudes:
            continue
        lo, hi = np.array(amplitudes[key], dtype=float).T
        amp = rng.uniform(lo, hi)
        freq = rng.uniform(0.3, 0.9)
        phase = rng.uniform(0.0, 2 * np.pi, 3)
        deg = amp * (np.sin(2 * np.pi * freq * t[:, None] + phase) - np.sin(phase))
        if joint.startswith("right_"):
            deg = deg * np.array([1.0, -1.0, -1.0])
        out[:, i] = Rotation.from_euler("xyz", deg, degrees=True).as_rotvec()
    return out


def _amass_continuation(person: PersonSpec, recipe, n: int) -> tuple[Motion, np.ndarray] | None:
    """(the clip, (n,) frame indices at 30 fps from the placed frame on, the last one repeated
    past the clip's end) of an AMASS-posed person; None when the file is gone."""
    name = str(person.pose.get("source", ""))[len("amass:"):]
    files = [f for f in motions.amass_files(recipe.persons.motion.amass.path) if f.name == name]
    if not files:
        return None
    clip = load_amass(files[0])
    start = int(person.pose.get("frame", 0))
    idx = np.round(start + np.arange(n) * clip.fps / FPS).astype(int)
    return clip, np.minimum(idx, clip.frames - 1)


def _frames(person: PersonSpec, pose: _Pose, motion: Motion, travel: np.ndarray,
            body: BodyModel) -> list[PersonFrame]:
    """Every frame of ``motion`` on the person: the body posed by Anny, the other meshes skinned
    from frame 0, moved by ``travel`` and, for people on the floor, kept on it."""
    posed = body.pose(pose.rest, anny_world_rotations(motion, body.bone_labels,
                                                      body.bone_parents, pose.rest.bone_poses))
    first_inv = np.linalg.inv(posed.bone_poses[0])
    bones, bone_weights = body.vertex_bone_indices, body.vertex_bone_weights
    frames = [PersonFrame([m.vertices for m in person.meshes], np.asarray(person.joints3d),
                          tuple(person.position))]
    for f in range(1, motion.frames):
        moves = (posed.bone_poses[f] @ first_inv)[:, :3, :].reshape(len(first_inv), 12)
        # Each body vertex's blended frame-0 -> frame-f transform (V, 12); the other meshes
        # blend those of their nearest body vertices.
        per_vertex = np.einsum("vk,vkm->vm", bone_weights, moves[bones])
        verts = []
        for k, bound in enumerate(pose.binding):
            if bound is None:
                v = posed.vertices[f]
            else:
                idx, w = bound
                m = np.einsum("nk,nkm->nm", w, per_vertex[idx]).reshape(-1, 3, 4)
                v = np.einsum("nij,nj->ni", m[:, :, :3], pose.local[k]) + m[:, :, 3]
            verts.append((v + travel[f]) @ pose.rotation.T + pose.shift)
        joints = (posed.joints[f] + travel[f]) @ pose.rotation.T + pose.shift
        lift = np.zeros(3)
        if pose.on_floor:
            lift[2] = pose.lowest - min(float(v[:, 2].min()) for v in verts)
        step = travel[f] @ pose.rotation.T
        frames.append(PersonFrame([(v + lift).astype(np.float32) for v in verts], joints + lift,
                                  (float(person.position[0] + step[0]),
                                   float(person.position[1] + step[1]))))
    return frames


def _valid_prefix(frames: list[PersonFrame], person: PersonSpec, room: RoomSpec, obstacles,
                  others_at, cameras: list[CameraSpec], clearance: float) -> tuple[int, str]:
    """(how many leading frames keep the placement rules, why the next one does not)."""
    rest = np.concatenate(frames[0].vertices).astype(float)
    for f in range(1, len(frames)):
        points = np.concatenate(frames[f].vertices).astype(float)
        # Frame 0 passed these tests, so only the vertices that moved need them again: every
        # person animated before this one was tested whole against this one's frame 0, and every
        # one after it will be tested whole against this one's frames.
        moved = np.abs(points - rest).max(axis=1) > MOVED_M
        why = collision(points[moved], room, obstacles, others_at(f), clearance) \
            if moved.any() else None
        if why is None:
            for cam in cameras:
                if cam.frame == f and np.linalg.norm(points - cam.cam2world[:3, 3],
                                                     axis=1).min() < CAMERA_CLEARANCE_M:
                    why = f"camera:{cam.name}"
                    break
        if why is not None:
            return f, why
    return len(frames), ""
