"""The room shell as meshes: floors, ceiling, walls with door and window holes, frames, glass
panes, the closed entry door and skirting boards."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from datagen.rooms.geometry import MeshBuilder
from datagen.rooms.layout import Opening, Plan, WallRun
from datagen.spec import Material, StaticMesh

FRAME_WIDTH = 0.06
FRAME_PROUD = 0.015  # how far door casings stand out of the wall face
GROUND_HALF_SIZE = 80.0
# No two surfaces of the shell may be coplanar where they overlap: a ray would hit either, so
# they flicker in the beauty render and a depth or ID pass can report either. Parts that meet
# therefore reach into each other: walls into the ceiling and subfloor slabs, window frames
# into their reveals, panes into their frames (tests/test_shell_geometry.py checks).
EMBED = 0.01
CEILING_SLAB = 0.06
SUBFLOOR_TOP = -0.002


@dataclasses.dataclass
class ShellMaterials:
    floors: list[Material]  # per plan room
    walls: list[Material]  # per plan room
    ceiling: Material
    frame: Material
    door: Material
    glass: Material
    handle: Material
    skirting: Material
    ground: Material | None = None  # outside, seen through windows


def _run_frame(run: WallRun) -> np.ndarray:
    """(3, 3) columns: world directions of the run's local (u, w, z) axes."""
    return np.array([[run.direction[0], run.normal[0], 0.0],
                     [run.direction[1], run.normal[1], 0.0],
                     [0.0, 0.0, 1.0]])


def _to_world(run: WallRun, v: np.ndarray) -> np.ndarray:
    return v @ _run_frame(run).T + np.array([run.origin[0], run.origin[1], 0.0])


def _mesh(name: str, category: str, builder: MeshBuilder, run: WallRun | None,
          materials: list[Material], collides: bool = True) -> StaticMesh:
    v, f, s = builder.arrays()
    if run is not None:
        v = _to_world(run, v)
        # The (u, w) frame may be mirrored: keep faces wound outwards.
        if np.linalg.det(_run_frame(run)) < 0:
            f = f[:, ::-1]
    return StaticMesh(name=name, category=category, vertices=v.astype(np.float32),
                      faces=f.astype(np.int64), materials=materials,
                      face_material=s if len(materials) > 1 else None, collides=collides)


def _room_at(plan: Plan, run: WallRun, u: float, side: int) -> int:
    import shapely

    w = (run.w0 - 0.03) if side == 0 else (run.w1 + 0.03)
    p = shapely.Point(*run.point(u, w))
    for room in plan.rooms:
        if room.polygon.contains(p):
            return room.index
    return run.rooms[side] if run.rooms[side] >= 0 else run.rooms[0]


def _wall_run_mesh(plan: Plan, k: int, run: WallRun, mats: ShellMaterials) -> StaticMesh:
    """The run split into boxes around its openings; faces coloured by the room they face."""
    h = plan.height
    ops = sorted((op for op in plan.openings if op.run == k), key=lambda o: o.u)
    cuts = {run.u0, run.u1}
    for op in ops:
        cuts |= {op.u - op.width / 2, op.u + op.width / 2}
    # Also split where the room on the w0 side changes, so each piece takes its room's paint.
    for room in plan.rooms:
        for r in room.rects:
            for x in (r[0], r[2]) if abs(run.direction[0]) > 0.5 else (r[1], r[3]):
                u = float((x - (run.origin[0] if abs(run.direction[0]) > 0.5 else run.origin[1]))
                          * (run.direction[0] + run.direction[1]))
                if run.u0 < u < run.u1:
                    cuts.add(u)
    cuts = sorted(cuts)
    builder = MeshBuilder()
    for a, b in itertools.pairwise(cuts):
        if b - a < 1e-6:
            continue
        mid = (a + b) / 2
        inside = [op for op in ops if op.u - op.width / 2 - 1e-9 <= mid <= op.u + op.width / 2 + 1e-9]
        bottom, top = -CEILING_SLAB / 2, h + CEILING_SLAB / 2
        if not inside:
            spans = [(bottom, top)]
        else:
            # A doorway (z0 = 0) gets no piece below it: the subfloor slab is there.
            spans = [(bottom, inside[0].z0)] if inside[0].z0 > 0 else []
            spans.append((inside[0].z1, top))
        side0 = _room_at(plan, run, mid, 0)
        side1 = side0 if run.exterior else _room_at(plan, run, mid, 1)
        for z0, z1 in spans:
            if z1 - z0 < 1e-6:
                continue
            piece = MeshBuilder()
            piece.box((a, run.w0, z0), (b, run.w1, z1), 0)
            v, f, _ = piece.arrays()
            # Box face order: bottom, top, w0 side (faces 4-5), w1 side (6-7), u ends.
            slots = np.full(12, side0)
            slots[6:8] = side1
            builder.add(v, f, slots)
    # Materials: one slot per plan room (the wall paints).
    return _mesh(run.name, "wall", builder, run, mats.walls)


def _door_frame(run: WallRun, op: Opening, mats: ShellMaterials, name: str) -> list[StaticMesh]:
    fw, p = FRAME_WIDTH, FRAME_PROUD
    a, b = op.u - op.width / 2, op.u + op.width / 2
    w0, w1 = run.w0 - p, run.w1 + p
    frame = MeshBuilder()
    # Two jambs and the head between them: boxes that touch, none overlapping another.
    frame.box((a - fw, w0, 0.0), (a + 0.02, w1, op.z1 + fw), 0)
    frame.box((b - 0.02, w0, 0.0), (b + fw, w1, op.z1 + fw), 0)
    frame.box((a + 0.02, w0, op.z1 - 0.02), (b - 0.02, w1, op.z1 + fw), 0)
    meshes = [_mesh(f"{name}_frame", "door_frame", frame, run, [mats.frame])]
    if op.kind == "entry":
        # A closed door leaf set into the frame, with a handle on the room side.
        leaf = MeshBuilder()
        wm = (run.w0 + run.w1) / 2
        leaf.box((a + 0.02, wm - 0.02, 0.005), (b - 0.02, wm + 0.02, op.z1 - 0.02), 0)
        # Raised panels on the room side.
        for z0, z1 in ((0.15, op.z1 * 0.45), (op.z1 * 0.52, op.z1 - 0.15)):
            leaf.box((a + 0.12, wm - 0.03, z0), (b - 0.12, wm - 0.02, z1), 0)
        hu = b - 0.1 if op.u > 0 else a + 0.1
        leaf.box((hu - 0.07, wm - 0.08, 0.98), (hu + 0.07, wm - 0.06, 1.01), 1)
        leaf.box((hu - 0.01, wm - 0.065, 0.97), (hu + 0.01, wm - 0.02, 1.02), 1)
        meshes.append(_mesh(f"{name}_leaf", "door", leaf, run, [mats.door, mats.handle]))
    return meshes


def _window(run: WallRun, op: Opening, mats: ShellMaterials, name: str) -> list[StaticMesh]:
    a, b = op.u - op.width / 2, op.u + op.width / 2
    wm = (run.w0 + run.w1) / 2
    fw, fd, e = 0.05, 0.035, EMBED
    frame = MeshBuilder()
    # Rails and stiles reach ``e`` into the reveal; the stiles stand between the rails.
    frame.box((a - e, wm - fd, op.z0 - e), (b + e, wm + fd, op.z0 + fw), 0)
    frame.box((a - e, wm - fd, op.z1 - fw), (b + e, wm + fd, op.z1 + e), 0)
    frame.box((a - e, wm - fd, op.z0 + fw), (a + fw, wm + fd, op.z1 - fw), 0)
    frame.box((b - fw, wm - fd, op.z0 + fw), (b + e, wm + fd, op.z1 - fw), 0)
    panes = 2 if op.width > 1.1 else 1
    if panes == 2:
        frame.box((op.u - fw / 2, wm - fd, op.z0 + fw), (op.u + fw / 2, wm + fd, op.z1 - fw), 0)
    # Interior sill board: over the reveal's floor (its top above the wall's) and into the frame.
    frame.box((a - 0.05, run.w0 - 0.04, op.z0 - 0.03), (b + 0.05, wm, op.z0 + e), 0)
    glass = MeshBuilder()
    # The pane's edges sit in the frame's grooves (and through the mullion).
    glass.box((a + fw - e, wm - 0.003, op.z0 + fw - e), (b - fw + e, wm + 0.003, op.z1 - fw + e), 0)
    return [_mesh(f"{name}_frame", "window", frame, run, [mats.frame]),
            _mesh(f"{name}_glass", "glass", glass, run, [mats.glass])]


def _skirting(plan: Plan, mats: ShellMaterials) -> StaticMesh:
    """Skirting boards along every room's walls, interrupted at doors."""
    import shapely
    from shapely.geometry import LineString

    builder = MeshBuilder()
    hgt, dep = 0.07, 0.012
    door_spans = []
    for op in plan.openings:
        if op.kind != "window":
            run = plan.runs[op.run]
            door_spans.append(LineString([run.point(op.u - op.width / 2 - FRAME_WIDTH, 0),
                                          run.point(op.u + op.width / 2 + FRAME_WIDTH, 0)])
                              .buffer(max(abs(run.w0), abs(run.w1)) + 0.05, cap_style="flat"))
    blocked = shapely.union_all(door_spans) if door_spans else None
    for room in plan.rooms:
        # Counter-clockwise, so the room lies left of every segment.
        ring = shapely.geometry.polygon.orient(room.polygon, 1.0).exterior
        lines = ring if blocked is None else ring.difference(blocked)
        parts = [lines] if lines.geom_type == "LineString" else list(getattr(lines, "geoms", [lines]))
        segments = [(p0, p1) for part in parts for p0, p1 in itertools.pairwise(np.asarray(part.coords))
                    if np.linalg.norm(p1 - p0) >= 0.05]
        for p0, p1 in _mitred(segments, dep):
            d = p1 - p0
            length = float(np.linalg.norm(d))
            d = d / length
            inward = np.array([-d[1], d[0]])
            c = (p0 + p1) / 2 + inward * dep / 2
            frame = np.array([[d[0], inward[0], 0], [d[1], inward[1], 0], [0, 0, 1.0]])
            builder.oriented_box((c[0], c[1], hgt / 2), (length, dep, hgt), frame, 0)
    return _mesh("skirting", "skirting", builder, None, [mats.skirting], collides=False)


def _mitred(segments: list[tuple[np.ndarray, np.ndarray]], depth: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Boards of ``depth`` along counter-clockwise wall segments ((2,), (2,)) that meet at
    corners without overlapping: at an inner corner the next board starts ``depth`` later (it
    butts against the previous one), at an outer corner the previous one runs ``depth`` on
    (it covers the next one's end)."""
    out = [[np.asarray(a, float), np.asarray(b, float)] for a, b in segments]
    for prev in out:
        for nxt in out:
            if nxt is prev or np.linalg.norm(nxt[0] - prev[1]) > 1e-6:
                continue
            d0 = (prev[1] - prev[0]) / np.linalg.norm(prev[1] - prev[0])
            d1 = (nxt[1] - nxt[0]) / np.linalg.norm(nxt[1] - nxt[0])
            turn = d0[0] * d1[1] - d0[1] * d1[0]
            if turn > 1e-6:
                nxt[0] = nxt[0] + d1 * depth
            elif turn < -1e-6:
                prev[1] = prev[1] + d0 * depth
    return [(a, b) for a, b in out]


def shell_meshes(plan: Plan, mats: ShellMaterials) -> list[StaticMesh]:
    meshes = []
    for room in plan.rooms:
        b = MeshBuilder()
        for x0, y0, x1, y1 in room.floor_rects:
            b.add(np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], float),
                  np.array([[0, 1, 2], [0, 2, 3]]), 0)
        meshes.append(_mesh(f"floor{room.index}", "floor", b, None, [mats.floors[room.index]]))
    # The ceiling is one slab over the whole plan, walls included: its underside at the room
    # height is the ceiling, and no light can leak in at wall tops. A slab under the floor
    # closes the floor seams the same way.
    t = plan.exterior_thickness + 0.02
    xs, ys = plan.outline[:, 0], plan.outline[:, 1]
    x0, y0, x1, y1 = xs.min() - t, ys.min() - t, xs.max() + t, ys.max() + t
    b = MeshBuilder()
    b.box((x0, y0, plan.height), (x1, y1, plan.height + 0.06), 0)
    meshes.append(_mesh("ceiling", "ceiling", b, None, [mats.ceiling]))
    b = MeshBuilder()
    b.box((x0, y0, -0.06), (x1, y1, -0.002), 0)
    meshes.append(_mesh("subfloor", "floor", b, None, [mats.floors[0]]))
    if mats.ground is not None:
        # The ground outside, below the subfloor, for views out of the windows.
        g = MeshBuilder()
        r = GROUND_HALF_SIZE
        g.add(np.array([[-r, -r, -0.07], [r, -r, -0.07], [r, r, -0.07], [-r, r, -0.07]]),
              np.array([[0, 1, 2], [0, 2, 3]]), 0)
        meshes.append(_mesh("ground", "ground", g, None, [mats.ground], collides=False))
    for k, run in enumerate(plan.runs):
        # A notch in the outline narrower than the wall leaves an exterior run with u1 <= u0:
        # an empty box by WallRun's definition, its corner covered by the neighbouring runs.
        if run.u1 > run.u0:
            meshes.append(_wall_run_mesh(plan, k, run, mats))
    for j, op in enumerate(plan.openings):
        run = plan.runs[op.run]
        if op.kind == "window":
            meshes += _window(run, op, mats, f"window{j}")
        else:
            meshes += _door_frame(run, op, mats, f"door{j}")
    meshes.append(_skirting(plan, mats))
    return meshes
