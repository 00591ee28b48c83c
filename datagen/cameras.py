"""Camera rigs: where the views of a scene are, what they see. Pure numpy, no bpy.

Rigs (``recipe.cameras.rigs`` picks one per scene by weight):

- ``arc``: ``views`` cameras spread over ``arc_deg`` of azimuth around the people, each at its own
  distance and height, aimed at the group;
- ``ring``: the same all around (360 degrees);
- ``free``: each camera anywhere in the free space, aimed at one person;
- ``video``: a smooth trajectory of ``video_frames`` closely spaced frames (30 fps at a walking
  or panning speed), one set of intrinsics.

In the ``free`` rig a view is a *close view* with chance ``close_prob``: 0.8-1.5 m
(``close_distance``) from one person, aimed at their face, a hand or the torso (``close_aims``
weights), from the front half of the person for the face, as photos of people are taken. A close
view must see its target (the face keypoints, the wrist, the torso) in the image and unoccluded,
and a face-aimed or torso-aimed view keeps the whole head in frame unless it is the rare view
that tolerates a cut (chance ``face_cut_prob``); a hand-aimed view shows the head whole or not
at all, with the same exception. Each view records what it aims at
(``CameraSpec.aim``: "group", "person:<id>", "face:<id>", "hand:<id>", "torso:<id>").

A scene draws one rig by weight; where that rig finds no cameras (an arc round people in a
tight room), the recipe's other rigs are tried, heaviest first, on the same stream, before
:class:`CameraPlacementError` makes the scene be drawn again (a scene whose first rig is placed
draws exactly as before).

Every camera is inside the room (at least ``clearance_m`` from the outline, floor and ceiling),
outside every furniture box and wall, not closer than 0.5 m to a person, and sees at least one
person with ``min_keypoints_in_frame`` of their keypoints inside the image and unoccluded by
furniture boxes and walls.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from datagen.recipe import CamerasRecipe
from datagen.spec import CameraSpec, PersonSpec, RoomSpec, intrinsics, look_at_cam2world

FPS = 30.0
PERSON_CLEARANCE_M = 0.5
CLOSE_PERSON_CLEARANCE_M = 0.3  # a close view keeps this far from every vertex of a person
FACE = [0, 1, 2, 3, 4]  # COCO nose, eyes, ears
# A keypoint this near a furniture box is at that furniture (on a bed, in a sofa, a hand on a
# table): the box hides it only with its part below the keypoint.
AT_FURNITURE_M = 0.05
HEAD_RADIUS_M = 0.13  # the head (and hair) around the face keypoints' centre


class CameraPlacementError(RuntimeError):
    """No camera position satisfies the rig's constraints in this scene."""


def keypoints_in_frame(cam: CameraSpec, joints: np.ndarray) -> np.ndarray:
    """(N,) bool: joints (N, 3) in front of the camera and inside the image."""
    uv, z = cam.project(joints)
    return (z > 0.05) & (uv[:, 0] >= -0.5) & (uv[:, 0] <= cam.width - 0.5) \
        & (uv[:, 1] >= -0.5) & (uv[:, 1] <= cam.height - 0.5)


def segments_hit_boxes(start: np.ndarray, ends: np.ndarray, lo: np.ndarray,
                       hi: np.ndarray, holding_margin: float | None = None) -> np.ndarray:
    """(N,) bool: whether the segment start -> ends[n] passes through any box [lo[k], hi[k]].

    start (3,), ends (N, 3), lo/hi (K, 3). Slab test on the open segment (0, 1), so a segment
    that ends on a box face (a keypoint on a seat) is not blocked by it. ``holding_margin``:
    a box holding the end point (within that margin: a lier on a bed, a sitter in a sofa's
    box, a hand on a table) blocks it only with its part below the point -- the bed's body
    hides a lier from a camera under the mattress, not from one above it.
    """
    if len(lo) == 0:
        return np.zeros(len(ends), dtype=bool)
    d = ends - start  # (N, 3)
    lo_nk = np.broadcast_to(lo[None], (len(ends), *lo.shape))  # (N, K, 3)
    hi_nk = np.broadcast_to(hi[None], (len(ends), *hi.shape)).copy()
    if holding_margin is not None:
        holding = np.all((ends[:, None] >= lo[None] - holding_margin)
                         & (ends[:, None] <= hi[None] + holding_margin), axis=-1)  # (N, K)
        below = np.minimum(hi_nk[..., 2], ends[:, None, 2] - holding_margin)
        hi_nk[..., 2] = np.where(holding, below, hi_nk[..., 2])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d[:, None, :]  # (N, 1, 3)
        t0 = (lo_nk - start) * inv
        t1 = (hi_nk - start) * inv
    tmin = np.nanmax(np.minimum(t0, t1), axis=-1)  # (N, K)
    tmax = np.nanmin(np.maximum(t0, t1), axis=-1)
    # A zero direction component: inside the slab iff start is within it.
    inside_slab = (start >= lo_nk) & (start <= hi_nk)  # (N, K, 3)
    parallel = (d[:, None, :] == 0) & ~inside_slab
    empty = lo_nk[..., 2] >= hi_nk[..., 2]  # a holding box with nothing under the point
    hit = (tmin < tmax) & (tmax > 1e-3) & (tmin < 1.0 - 1e-3) & ~parallel.any(-1) & ~empty
    return hit.any(axis=1)


class WallTriangles:
    """The triangles of a room's wall meshes, for the two questions cameras ask of walls: how
    near a camera is to one (:meth:`within`) and whether one lies on a line of sight
    (:meth:`blocks`). Exact point-triangle distances and ray-triangle hits in numpy, each
    triangle's box tested first: a room's walls are a few hundred triangles, most far away."""

    def __init__(self, walls: list) -> None:
        tris = np.concatenate([np.asarray(w.vertices, float)[np.asarray(w.faces)] for w in walls])
        cross = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        norm = np.linalg.norm(cross, axis=1)
        self.tris = tris  # (T, 3, 3)
        self.normals = np.divide(cross, norm[:, None], out=np.zeros_like(cross),
                                 where=norm[:, None] > 1e-12)  # (T, 3), zero where no area
        self.lo, self.hi = tris.min(axis=1), tris.max(axis=1)  # (T, 3)

    def within(self, point: np.ndarray, distance: float) -> bool:
        """Whether ``point`` (3,) is nearer than ``distance`` to a wall triangle."""
        gap = np.maximum(np.maximum(self.lo - point, point - self.hi), 0.0)
        near = np.flatnonzero(np.einsum("ij,ij->i", gap, gap) < distance ** 2)
        return bool(len(near)) and bool(
            (_point_triangle_distance(point, self.tris[near], self.normals[near])
             < distance).any())

    def blocks(self, eye: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(N,) bool: whether a wall triangle crosses the segment from ``eye`` (3,) to each of
        ``points`` (N, 3) short of 1 mm before the point (a keypoint on a wall is seen)."""
        out = np.zeros(len(points), dtype=bool)
        seg_lo = np.minimum(points, eye)
        seg_hi = np.maximum(points, eye)
        # (N, T): triangle boxes that meet the segment's box.
        meet = np.all((self.lo[None] <= seg_hi[:, None] + 1e-9)
                      & (self.hi[None] >= seg_lo[:, None] - 1e-9), axis=-1)
        rays, tri = np.nonzero(meet)
        if len(rays) == 0:
            return out
        d = points[rays] - eye
        length = np.linalg.norm(d, axis=1)
        d = d / np.maximum(length, 1e-12)[:, None]
        n, t0 = self.normals[tri], self.tris[tri]
        denom = np.einsum("ij,ij->i", n, d)
        ok = np.abs(denom) > 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.einsum("ij,ij->i", n, t0[:, 0] - eye) / denom
        hit_point = eye + t[:, None] * d
        ok &= (t > -1e-6) & (t < length - 1e-3)
        ok &= _inside_triangle(hit_point, t0, n)
        out[rays[ok]] = True
        return out


def _inside_triangle(points: np.ndarray, tris: np.ndarray, normals: np.ndarray,
                     tolerance: float = 1e-12) -> np.ndarray:
    """(M,) bool: whether each of ``points`` (M, 3), on the plane of its triangle ``tris``
    (M, 3, 3) with unit normal ``normals`` (M, 3), lies inside it (barycentric coordinates
    all within ``tolerance`` of [0, 1])."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    v0, v1, v2 = b - a, c - a, points - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    det = d00 * d11 - d01 * d01
    with np.errstate(divide="ignore", invalid="ignore"):
        v = (d11 * d20 - d01 * d21) / det
        w = (d00 * d21 - d01 * d20) / det
    u = 1.0 - v - w
    bary = np.stack([u, v, w], axis=1)
    good = np.abs(det) > 1e-18
    return good & (bary > -tolerance).all(axis=1) & (bary < 1 + tolerance).all(axis=1)


def _point_triangle_distance(point: np.ndarray, tris: np.ndarray,
                             normals: np.ndarray) -> np.ndarray:
    """(T,) distance from ``point`` (3,) to each triangle ``tris`` (T, 3, 3) with unit normal
    ``normals`` (T, 3) (zero for a triangle with no area): to its plane where the point's
    projection falls inside it, else to the nearest of its edges."""
    edges = np.inf
    for i, j in ((0, 1), (1, 2), (2, 0)):
        a, ab = tris[:, i], tris[:, j] - tris[:, i]
        s = np.clip(np.einsum("ij,ij->i", point - a, ab)
                    / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-24), 0.0, 1.0)
        edges = np.minimum(edges, np.linalg.norm(point - (a + s[:, None] * ab), axis=1))
    height = np.einsum("ij,ij->i", point - tris[:, 0], normals)
    foot = point - height[:, None] * normals
    flat = _inside_triangle(foot, tris, normals, 0.0) & (np.abs(normals).sum(axis=1) > 0)
    return np.where(flat, np.abs(height), edges)


class FreeSpace:
    """The room as cameras see it: where a camera may be, and what blocks its lines of sight."""

    def __init__(self, room: RoomSpec, persons: list[PersonSpec], clearance: float) -> None:
        self.room = room
        self.persons = persons
        self.clearance = clearance
        boxes = [(lo, hi) for name, lo, hi in room.obstacles()]
        self.lo = np.array([b[0] for b in boxes]).reshape(-1, 3)
        self.hi = np.array([b[1] for b in boxes]).reshape(-1, 3)
        self.walls = [m for m in room.meshes if m.category == "wall" and m.collides]
        # A wall mesh may span the whole outline (its box would cover the room), so walls are
        # tested against their triangles, furniture against its boxes.
        furniture = [i for i, (name, _, _) in enumerate(room.obstacles())
                     if not any(w.name == name for w in self.walls)]
        self.f_lo, self.f_hi = self.lo[furniture], self.hi[furniture]
        self._wall_tris = WallTriangles(self.walls) if self.walls else None
        self._trees: dict[int, object] = {}
        self._boxes: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def camera_ok(self, eye: np.ndarray, close: bool = False) -> bool:
        """Whether a camera may stand at ``eye``; ``close``: people need only keep
        :data:`CLOSE_PERSON_CLEARANCE_M` from their actual surface, not their footprint."""
        c = self.clearance
        if not (c <= eye[2] <= self.room.height - c):
            return False
        if not self.room.contains(eye[None, :2], margin=c)[0]:
            return False
        if len(self.f_lo) and np.any(np.all((eye >= self.f_lo - c) & (eye <= self.f_hi + c),
                                            axis=1)):
            return False
        for p in self.persons:
            if close:
                if self._near_box(p, eye) and \
                        self._person_tree(p).query(eye)[0] < CLOSE_PERSON_CLEARANCE_M:
                    return False
            elif np.linalg.norm(eye[:2] - np.asarray(p.position)) < p.footprint_radius + \
                    PERSON_CLEARANCE_M:
                return False
        return self._wall_tris is None or not self._wall_tris.within(eye, c)

    def _person_points(self, p: PersonSpec) -> np.ndarray:
        """(N, 3) every vertex of ``p``; a person without meshes (a keypoint-only spec) keeps
        clear of its joints."""
        return np.concatenate([m.vertices for m in p.meshes]
                              or [np.asarray(p.joints3d, dtype=float)])

    def _near_box(self, p: PersonSpec, eye: np.ndarray) -> bool:
        """Whether ``eye`` (3,) lies within :data:`CLOSE_PERSON_CLEARANCE_M` (and a micron) of
        the box of ``p``'s vertices: farther from the box, it is farther from every vertex, and
        the person's tree (a build over tens of thousands of vertices) is not needed."""
        box = self._boxes.get(p.id)
        if box is None:
            points = self._person_points(p)
            box = self._boxes[p.id] = (points.min(axis=0), points.max(axis=0))
        reach = CLOSE_PERSON_CLEARANCE_M + 1e-6
        return bool(np.all((eye >= box[0] - reach) & (eye <= box[1] + reach)))

    def _person_tree(self, p: PersonSpec):
        from scipy.spatial import cKDTree

        tree = self._trees.get(p.id)
        if tree is None:
            tree = self._trees[p.id] = cKDTree(self._person_points(p))
        return tree

    def sees_points(self, cam: CameraSpec, points: np.ndarray) -> bool:
        """Whether every point (N, 3) is in the image and unoccluded by furniture and walls."""
        return bool(keypoints_in_frame(cam, points).all()
                    and self.unoccluded(cam.cam2world[:3, 3], points).all())

    def unoccluded(self, eye: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(N,) bool: the segment eye -> point crosses no wall and no furniture box (a box
        holding the point counts only below it: :data:`AT_FURNITURE_M`)."""
        free = ~segments_hit_boxes(eye, points, self.f_lo, self.f_hi, AT_FURNITURE_M)
        if self._wall_tris is not None and free.any():
            free[free] = ~self._wall_tris.blocks(eye, points[free])
        return free

    def sees_a_person(self, cam: CameraSpec, min_fraction: float) -> bool:
        eye = cam.cam2world[:3, 3]
        for p in self.persons:
            ok = keypoints_in_frame(cam, p.joints3d)
            if ok.mean() < min_fraction:
                continue
            ok[ok] = self.unoccluded(eye, p.joints3d[ok])
            if ok.mean() >= min_fraction:
                return True
        return False


def _uniform(rng: np.random.Generator, r: tuple[float, float]) -> float:
    return float(rng.uniform(r[0], r[1])) if r[1] > r[0] else float(r[0])


def sample_intrinsics(cfg: CamerasRecipe, rng: np.random.Generator) -> np.ndarray:
    hfov = _uniform(rng, cfg.hfov_deg)
    jitter = np.clip(rng.normal(0.0, cfg.principal_jitter, size=2), -3 * cfg.principal_jitter,
                     3 * cfg.principal_jitter)
    cx = (cfg.width - 1) / 2.0 + jitter[0] * cfg.width
    cy = (cfg.height - 1) / 2.0 + jitter[1] * cfg.height
    return intrinsics(cfg.width, cfg.height, hfov, cx, cy)


def _torso_target(p: PersonSpec) -> np.ndarray:
    """A point between the person's hips and shoulders (COCO indices 5, 6, 11, 12)."""
    return p.joints3d[[5, 6, 11, 12]].mean(axis=0)


def place_cameras(cfg: CamerasRecipe, room: RoomSpec, persons: list[PersonSpec],
                  rng: np.random.Generator) -> tuple[str, list[CameraSpec]]:
    """(rig name, cameras) for one scene; raises :class:`CameraPlacementError`. With
    ``cfg.mix_rigs`` the scene's ``views`` are split over every rig by weight
    (:func:`rig_shares`; a video share is that many consecutive frames) and the rig name is
    ``"mixed"``; each view's ``rig`` says which placed it."""
    if not persons:
        raise CameraPlacementError("a scene needs at least one person to aim cameras at")
    space = FreeSpace(room, persons, cfg.clearance_m)
    if cfg.mix_rigs:
        cams: list[CameraSpec] = []
        for rig, count in rig_shares(cfg.rigs, cfg.views).items():
            part = dataclasses.replace(cfg, views=count, video_frames=(count, count))
            cams += _rig(rig, part, space, rng)
        for k, cam in enumerate(cams):
            cam.name = f"v{k:02d}"
        return "mixed", cams
    names = sorted(cfg.rigs)
    weights = np.array([cfg.rigs[n] for n in names], dtype=float)
    rig = names[int(rng.choice(len(names), p=weights / weights.sum()))]
    try:
        return rig, _rig(rig, cfg, space, rng)
    except CameraPlacementError:
        # A rig that cannot be placed here (an arc round people in a tight room) gives way to
        # the recipe's other rigs, heaviest first, before the scene is drawn again: its room
        # and people cost a hundred times its cameras.
        others = sorted((n for n in names if n != rig and cfg.rigs[n] > 0),
                        key=lambda n: (-cfg.rigs[n], n))
        for other in others:
            try:
                return other, _rig(other, cfg, space, rng)
            except CameraPlacementError:
                continue
        raise


def rig_shares(weights: dict[str, float], views: int) -> dict[str, int]:
    """Views per rig in proportion to ``weights`` (largest remainders; rigs sorted by name,
    those with no view left out). A video share is at least 2 frames or none."""
    names = sorted(n for n, w in weights.items() if w > 0)
    w = np.array([weights[n] for n in names], dtype=float)
    exact = views * w / w.sum()
    counts = np.floor(exact).astype(int)
    for k in np.argsort(-(exact - counts), kind="stable")[:views - counts.sum()]:
        counts[k] += 1
    shares = dict(zip(names, counts.tolist()))
    if shares.get("video", 0) == 1:  # one frame is not a video: give it to the largest rig
        del shares["video"]
        largest = max(shares, key=lambda n: (shares[n], n))
        shares[largest] += 1
    return {n: c for n, c in shares.items() if c > 0}


def _rig(rig: str, cfg: CamerasRecipe, space: FreeSpace,
         rng: np.random.Generator) -> list[CameraSpec]:
    if rig in ("arc", "ring"):
        cams = _arc_rig(cfg, space, rng, 360.0 if rig == "ring" else cfg.arc_deg)
    elif rig == "free":
        cams = _free_rig(cfg, space, rng)
    else:
        cams = _video_rig(cfg, space, rng)
    for cam in cams:
        cam.rig = rig
    return cams


def _camera(cfg: CamerasRecipe, name: str, K: np.ndarray, eye: np.ndarray,
            target: np.ndarray, frame: int = 0, aim: str = "") -> CameraSpec | None:
    if np.linalg.norm((target - eye)[:2]) < 1e-3:
        return None
    return CameraSpec(name=name, width=cfg.width, height=cfg.height, K=K,
                      cam2world=look_at_cam2world(eye, target), frame=frame, aim=aim)


def head_framing(cam: CameraSpec, joints: np.ndarray) -> str:
    """Where the head (a :data:`HEAD_RADIUS_M` sphere around the face keypoints' centre of
    ``joints`` (23, 3)) projects: "in" (wholly inside the image), "out" (wholly outside or
    behind the camera) or "cut" (across the image edge: a face cut)."""
    centre = joints[FACE].mean(axis=0)
    uv, z = cam.project(centre[None])
    if z[0] <= HEAD_RADIUS_M:
        return "out" if z[0] <= -HEAD_RADIUS_M else "cut"
    r = cam.K[0, 0] * HEAD_RADIUS_M / z[0]
    u, v = uv[0]
    lo_u, hi_u, lo_v, hi_v = -0.5, cam.width - 0.5, -0.5, cam.height - 0.5
    if u - r >= lo_u and u + r <= hi_u and v - r >= lo_v and v + r <= hi_v:
        return "in"
    if u + r < lo_u or u - r > hi_u or v + r < lo_v or v - r > hi_v:
        return "out"
    return "cut"


def _close_view(cfg: CamerasRecipe, space: FreeSpace, rng: np.random.Generator, name: str,
                person: PersonSpec) -> CameraSpec | None:
    """A view 0.8-1.5 m from ``person`` aimed at their face, a hand or torso (module doc)."""
    aims = sorted(cfg.close_aims)
    w = np.array([cfg.close_aims[a] for a in aims])
    aim = aims[int(rng.choice(len(aims), p=w / w.sum()))]
    j = np.asarray(person.joints3d, dtype=float)
    if aim == "face":
        target, must_see = j[FACE].mean(axis=0), j[FACE]
    elif aim == "hand":
        wrist = j[9] if rng.random() < 0.5 else j[10]  # COCO left / right wrist
        elbow = j[7] if wrist is j[9] else j[8]
        target = wrist + 0.4 * (wrist - elbow)  # the hand beyond the wrist
        must_see = np.stack([wrist, target])
    else:
        target, must_see = _torso_target(person), j[[5, 6, 11, 12]]
    facing = np.array([np.cos(person.yaw), np.sin(person.yaw)])
    tolerate_cut = rng.random() < cfg.face_cut_prob
    for _ in range(40):
        az = np.arctan2(facing[1], facing[0]) + rng.uniform(-1.3, 1.3)
        dist = _uniform(rng, cfg.close_distance)
        elevation = rng.uniform(-0.35, 0.5)
        offset = dist * np.array([np.cos(az) * np.cos(elevation), np.sin(az) * np.cos(elevation),
                                  np.sin(elevation)])
        eye = target + offset
        eye[2] = min(eye[2], space.room.height - cfg.clearance_m - 1e-3)
        if not space.camera_ok(eye, close=True):
            continue
        cam = _camera(cfg, name, sample_intrinsics(cfg, rng), eye,
                      target + rng.normal(0.0, 0.02, 3), aim=f"{aim}:{person.id}")
        if cam is None or not space.sees_points(cam, must_see):
            continue
        framing = head_framing(cam, j)
        if not tolerate_cut and (framing == "cut" or (aim != "hand" and framing != "in")):
            continue
        return cam
    return None


def _arc_rig(cfg: CamerasRecipe, space: FreeSpace, rng: np.random.Generator,
             arc_deg: float) -> list[CameraSpec]:
    persons = space.persons
    centre = np.mean([p.position for p in persons], axis=0)
    target_z = float(np.mean([_torso_target(p)[2] for p in persons]))
    full = arc_deg >= 360.0
    step = np.deg2rad(arc_deg) / max(cfg.views - (0 if full else 1), 1)
    cameras: list[CameraSpec] = []
    for _attempt_rig in range(8):
        base_az = rng.uniform(-np.pi, np.pi)
        cameras = []
        for v in range(cfg.views):
            for attempt in range(120):
                # Stay near the rig's slot first; later attempts may wander around the group.
                spread = 0.25 * step if attempt < 60 else np.pi
                az = base_az + v * step + rng.uniform(-1.0, 1.0) * spread
                dist = _uniform(rng, cfg.distance) * (1.0 if attempt < 40 else
                                                     rng.uniform(0.5, 1.0))
                eye = np.array([*(centre + dist * np.array([np.cos(az), np.sin(az)])),
                                _uniform(rng, cfg.height_m)])
                eye[2] = min(eye[2], space.room.height - cfg.clearance_m - 1e-3)
                if not space.camera_ok(eye):
                    continue
                target = np.array([centre[0], centre[1], target_z]) + rng.normal(0.0, 0.1, 3)
                cam = _camera(cfg, f"v{v:02d}", sample_intrinsics(cfg, rng), eye, target,
                              aim="group")
                if cam is not None and space.sees_a_person(cam, cfg.min_keypoints_in_frame):
                    cameras.append(cam)
                    break
            else:
                break
        if len(cameras) == cfg.views:
            return cameras
    raise CameraPlacementError(f"arc rig: found only {len(cameras)} of {cfg.views} camera "
                               f"positions that see a person")


def _random_eye(cfg: CamerasRecipe, space: FreeSpace, rng: np.random.Generator,
                tries: int = 200) -> np.ndarray | None:
    grid = space.room.free_floor
    free_cells = np.argwhere(grid.free)
    if len(free_cells) == 0:
        return None
    for _ in range(tries):
        j, i = free_cells[rng.integers(len(free_cells))]
        xy = np.asarray(grid.origin) + (np.array([i, j]) + rng.uniform(0, 1, 2)) * grid.cell
        eye = np.array([xy[0], xy[1], _uniform(rng, cfg.height_m)])
        eye[2] = min(eye[2], space.room.height - cfg.clearance_m - 1e-3)
        if space.camera_ok(eye):
            return eye
    return None


def _free_rig(cfg: CamerasRecipe, space: FreeSpace, rng: np.random.Generator) -> list[CameraSpec]:
    cameras: list[CameraSpec] = []
    for v in range(cfg.views):
        if rng.random() < cfg.close_prob:
            person = space.persons[int(rng.integers(len(space.persons)))]
            cam = _close_view(cfg, space, rng, f"v{v:02d}", person)
            if cam is not None:
                cameras.append(cam)
                continue
        for _attempt in range(150):
            eye = _random_eye(cfg, space, rng, tries=20)
            if eye is None:
                continue
            person = space.persons[int(rng.integers(len(space.persons)))]
            target = _torso_target(person) + rng.normal(0.0, 0.15, 3)
            cam = _camera(cfg, f"v{v:02d}", sample_intrinsics(cfg, rng), eye, target,
                          aim=f"person:{person.id}")
            if cam is not None and space.sees_a_person(cam, cfg.min_keypoints_in_frame):
                cameras.append(cam)
                break
        else:
            raise CameraPlacementError(f"free rig: no position for view v{v:02d} sees a person")
    return cameras


def _video_rig(cfg: CamerasRecipe, space: FreeSpace, rng: np.random.Generator) -> list[CameraSpec]:
    lo, hi = cfg.video_frames
    n = int(rng.integers(lo, hi + 1))
    for _attempt in range(60):
        start = _random_eye(cfg, space, rng, tries=20)
        if start is None:
            continue
        person = space.persons[int(rng.integers(len(space.persons)))]
        look = _torso_target(person)
        # A dolly along a gently curving path while the aim drifts smoothly over the person.
        speed = _uniform(rng, cfg.video_speed_mps) / FPS
        heading = rng.uniform(-np.pi, np.pi)
        turn = rng.uniform(-0.02, 0.02)
        bob = rng.uniform(0.0, 0.01)
        drift = rng.normal(0.0, 0.004, 3)
        K = sample_intrinsics(cfg, rng)
        frames = []
        eye = start.copy()
        for f in range(n):
            if f:
                heading += turn
                eye = eye + speed * np.array([np.cos(heading), np.sin(heading), 0.0])
                eye[2] = start[2] + bob * np.sin(0.5 * f)
            if not space.camera_ok(eye):
                break
            cam = _camera(cfg, f"v{f:02d}", K, eye, look + f * drift, frame=f,
                          aim=f"person:{person.id}")
            if cam is None or not space.sees_a_person(cam, cfg.min_keypoints_in_frame):
                break
            frames.append(cam)
        if len(frames) == n:
            return frames
    raise CameraPlacementError(f"video rig: no {n}-frame trajectory stays clear and sees a "
                               "person")
