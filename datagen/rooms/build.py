"""(room recipe, seeds) -> furnished :class:`~datagen.spec.RoomSpec`: plan, shell, furniture,
decor, lights, seats and the free floor grid. Pure numpy/shapely, no bpy.

Every stage draws from its own stream of the scene's :class:`~datagen.seeds.Seeds` node, so one
extra draw in one stage changes nothing in any other (see :func:`build_room`); stages see each
other's results only as data (the placed furniture, the plan).
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon

from datagen.rooms import furniture as fu
from datagen.rooms import palettes as pal
from datagen.rooms.dressing import dress_room
from datagen.rooms.furniture import Piece
from datagen.rooms.layout import Plan, sample_plan
from datagen.rooms.lighting import (
    Lighting,
    exposure_scale,
    fixture_light,
    kelvin_to_rgb,
    luminance,
    sample_lighting,
    wall_radiance,
)
from datagen.rooms.placement import Occupancy, Placed, footprint
from datagen.rooms.programs import PROGRAMS, Furnishing, decorate, scatter_tabletop
from datagen.rooms.shell import ShellMaterials, shell_meshes
from datagen.seeds import Seeds
from datagen.spec import FloorGrid, LightSpec, RoomSpec, Seat, StaticMesh

GRID_CELL = 0.1
FREE_WALL_MARGIN = 0.15  # people keep this far from walls in the free-floor grid
FREE_FURNITURE_MARGIN = 0.05
WINDOW_ZONE_DEPTH = 0.35
SHELF_FILL_DRESSED = 0.3  # share of bookshelf shelves holding their own books when clutter dresses the rest


def _floor_material(rng: np.random.Generator, room_type: str):
    r = rng.random()
    if room_type == "kitchen":
        return pal.tiles(rng) if r < 0.7 else pal.wood(rng, "floor")
    if room_type in ("bedroom", "office"):
        return pal.carpet(rng) if r < 0.3 else pal.wood(rng, "floor")
    if room_type == "gym":
        return pal.wood(rng, "floor", ("ash", "oak", "pine")) if r < 0.5 else \
            pal.plastic(rng, (0.03, 0.03, 0.035), glossy=False)
    if room_type == "hall":
        return pal.marble(rng) if r < 0.4 else (pal.tiles(rng) if r < 0.7 else pal.wood(rng, "floor"))
    return pal.wood(rng, "floor") if r < 0.65 else (pal.tiles(rng) if r < 0.85 else pal.marble(rng))


def _shell_materials(rng: np.random.Generator, plan: Plan) -> ShellMaterials:
    white_trim = rng.random() < 0.7
    frame = pal.paint(rng) if white_trim else pal.wood(rng)
    if white_trim:
        frame.base_color = pal._jitter(rng, (0.8, 0.8, 0.78), 0.03)
        frame.roughness = 0.4
    return ShellMaterials(
        floors=[_floor_material(rng, r.room_type) for r in plan.rooms],
        walls=[pal.paint(rng, accent=rng.random() < 0.12) for _ in plan.rooms],
        ceiling=pal.ceiling_paint(rng), frame=frame,
        door=pal.wood(rng) if rng.random() < 0.6 else frame,
        glass=pal.glass(rng), handle=pal.metal(rng, ("steel", "chrome", "brass", "black")),
        skirting=frame, ground=pal.ground(rng))


def _window_zones(plan: Plan, room: int) -> list[tuple[Polygon, float]]:
    return [(op.zone(run, 0, WINDOW_ZONE_DEPTH, 0.1), op.z0) for op, run in plan.windows_of_room(room)]


CURTAIN_WALL_GAP = 0.06  # curtains hang this far off the wall: in front of the window sill board
CURTAIN_WIDTHS = (1.0, 0.7, 0.5)  # a panel that does not fit beside a window is tried narrower


def _curtains(ctx: Furnishing, plan: Plan, room: int, curtain_prob: float) -> None:
    """With probability ``curtain_prob``, a pair of curtains beside each of the room's windows,
    each reaching at most 0.12 m over the window's edge (so the window stays mostly open).
    Curtains hang from the wall, collide with nothing people or cameras care about, and are
    exempt from the strip kept clear in front of windows (which keeps furniture out of the
    view)."""
    pl, rng = ctx.placer, ctx.rng
    if rng.random() >= curtain_prob:
        return
    fabric = pal.fabric(rng, str(rng.choice(["plain", "plain", "stripes", "noise"])))
    for op, run in plan.windows_of_room(room):
        height = plan.height - 0.12
        inward = -run.normal
        facing = float(np.arctan2(inward[1], inward[0]))
        for side in (-1, 1):
            width = float(rng.uniform(0.25, 0.45))
            overlap = float(rng.uniform(-0.03, 0.12))  # how far it reaches over the window
            for shrink in CURTAIN_WIDTHS:
                piece = fu.sample_curtain(ctx.piece_rng(), width * shrink, height, fabric)
                u = op.u + side * (op.width / 2 - overlap + piece.size[0] / 2)
                c = run.point(u, run.w0) + inward * (piece.size[1] / 2 + CURTAIN_WALL_GAP)
                if pl.try_at(piece, c[0], c[1], facing, support="wall", keep_windows_clear=False):
                    break


def _ceiling_lights(ctx: Furnishing, lighting: Lighting, over: list[Placed]) -> list[Placed]:
    """Fixtures on a grid over the room (about one per 12 m^2), a pendant over a table."""
    pl, rng = ctx.placer, ctx.rng
    room = pl.room
    area = room.area
    x0, y0, x1, y1 = room.bounds
    n = max(1, round(area / 12.0))
    nx = max(1, round(np.sqrt(n * (x1 - x0) / max(y1 - y0, 1e-3))))
    ny = max(1, int(np.ceil(n / nx)))
    spots = [np.array([x0 + (x1 - x0) * (i + 0.5) / nx, y0 + (y1 - y0) * (j + 0.5) / ny])
             for i in range(nx) for j in range(ny)]
    spots = [s for s in spots if room.contains(shapely.Point(*s))] or \
        [np.asarray(room.representative_point().coords[0])]
    if over:
        spots[0] = np.array([over[0].x, over[0].y])
    power = lighting.ceiling_w_per_m2 * area / len(spots)
    out = []
    pendant_style = rng.random() < 0.5
    for k, s in enumerate(spots):
        for pendant in ((True, False) if (pendant_style or (k == 0 and over)) else (False,)):
            piece = fu.sample_ceiling_light(ctx.piece_rng(), pendant, power)
            placed = pl.try_at(piece, s[0], s[1], 0.0, z=ctx.height - piece.size[2], support="ceiling")
            if placed is not None:
                out.append(placed)
                break
    return out


def _window_fills(plan: Plan, lighting: Lighting) -> list[LightSpec]:
    """Skylight through each window as an area light in the window, shining into the room
    (lights are invisible to camera rays, so the window still shows the sky): the sky texture
    alone, at a strength that keeps the windows unclipped, lights a room too little. A room's
    fills share ``window_w_per_m2`` watts per m^2 of its floor, split by window area."""
    out = []
    colour = kelvin_to_rgb(7500.0)
    for room in plan.rooms:
        windows = plan.windows_of_room(room.index)
        areas = [(op.width - 0.1) * (op.z1 - op.z0 - 0.1) for op, _ in windows]
        total = lighting.window_w_per_m2 * room.area
        for (op, run), area in zip(windows, areas):
            inward = -run.normal
            c = run.point(op.u, run.w0) + inward * 0.06
            out.append(LightSpec(name=f"r{room.index}_window{len(out)}_sky", kind="AREA",
                                 location=(float(c[0]), float(c[1]), float((op.z0 + op.z1) / 2)),
                                 direction=(float(inward[0]), float(inward[1]), 0.0),
                                 energy=float(total * area / sum(areas)), color=colour,
                                 size=float(op.width - 0.1), size_y=float(op.z1 - op.z0 - 0.1)))
    return out


def _normalise_exposure(rng: np.random.Generator, plan: Plan, mats: ShellMaterials,
                        lights: list[LightSpec]) -> float:
    """Scale the lamps (not the sun) so the rough wall radiance estimate lands in a band
    that renders without much clipping; returns the factor applied."""
    floor = sum(r.area for r in plan.rooms)
    perimeter = sum(2 * ((x1 - x0) + (y1 - y0)) for r in plan.rooms for x0, y0, x1, y1 in r.rects)
    walls = perimeter * plan.height
    area = 2 * floor + walls
    rho_wall = float(np.mean([luminance(m.base_color) for m in mats.walls]))
    rho_floor = float(np.mean([luminance(m.base_color) for m in mats.floors]))
    rho = (walls * rho_wall + floor * rho_floor + floor * luminance(mats.ceiling.base_color)) / area
    sun_w = 0.0
    for light in lights:
        if light.kind != "SUN":
            continue
        d = np.asarray(light.direction)
        for op in plan.openings:
            if op.kind == "window":
                inward = -plan.runs[op.run].normal
                sun_w += light.energy * op.width * (op.z1 - op.z0) * max(0.0, float(d[:2] @ inward))
    lamp_w = sum(light.energy for light in lights if light.kind != "SUN")
    scale = exposure_scale(rng, wall_radiance(lamp_w, sun_w, area, rho, rho_wall))
    for light in lights:
        if light.kind != "SUN":
            light.energy *= scale
    return scale


def _placed_mesh(p: Placed) -> StaticMesh:
    v, f, s = p.piece.mesh.arrays()
    world = p.to_world(v)
    mats = p.piece.materials
    used = int(s.max()) + 1 if len(s) else 1
    mats = mats[:used] if len(mats) >= used else mats + [mats[-1]] * (used - len(mats))
    local_to_world = None
    if p.prototype:
        local_to_world = np.eye(4)
        local_to_world[:3, :3] = p.rotation
        local_to_world[:3, 3] = (p.x, p.y, p.z)
    return StaticMesh(name=p.name, category=p.params.category, vertices=world.astype(np.float32),
                      faces=f.astype(np.int64), materials=list(mats),
                      face_material=s.astype(np.int64) if len(mats) > 1 else None,
                      collides=p.collides, prototype=p.prototype, local_to_world=local_to_world)


def _instances(placed: list[Placed]) -> list[dict]:
    """One record per placed object, in the order of their meshes: category, what holds it up
    ("floor", "wall", "ceiling" or the index of the supporting record) and its box size."""
    index = {id(p): k for k, p in enumerate(placed)}
    return [{"category": p.params.category,
             "support": p.support if isinstance(p.support, str) else index[id(p.support)],
             "size_m": [round(float(x), 4) for x in p.params.size]} for p in placed]


def _free_floor(plan: Plan, placed: list[Placed], door_zones: list[Polygon]) -> FloorGrid:
    rooms = shapely.union_all([r.polygon for r in plan.rooms])
    free = rooms.buffer(-FREE_WALL_MARGIN, join_style="mitre")
    blocked = [p.footprint.buffer(FREE_FURNITURE_MARGIN, join_style="mitre") for p in placed
               if p.collides and p.z0 < 2.0]
    if blocked:
        free = free.difference(shapely.union_all(blocked))
    if door_zones:
        free = free.difference(shapely.union_all(door_zones))
    # A cell is free when the whole cell is: test its centre against the region shrunk by
    # half a cell diagonal.
    free = free.buffer(-GRID_CELL * 0.71)
    xs, ys = plan.outline[:, 0], plan.outline[:, 1]
    ox, oy = float(np.floor(xs.min() / GRID_CELL) * GRID_CELL), float(np.floor(ys.min() / GRID_CELL) * GRID_CELL)
    nx = int(np.ceil((xs.max() - ox) / GRID_CELL))
    ny = int(np.ceil((ys.max() - oy) / GRID_CELL))
    cx = ox + (np.arange(nx) + 0.5) * GRID_CELL
    cy = oy + (np.arange(ny) + 0.5) * GRID_CELL
    gx, gy = np.meshgrid(cx, cy)
    mask = shapely.contains_xy(free, gx, gy) if not free.is_empty else np.zeros(gx.shape, bool)
    return FloorGrid(origin=(ox, oy), cell=GRID_CELL, free=np.asarray(mask, dtype=bool))


def _seats(placed: list[Placed]) -> list[Seat]:
    out = []
    for p in placed:
        for s in p.piece.seats:
            pos = p.to_world(np.array([s.x, s.y, s.z]))
            yaw = float(np.angle(np.exp(1j * (p.facing + s.yaw))))
            out.append(Seat(object=p.name, category=p.piece.category,
                            position=(float(pos[0]), float(pos[1]), float(pos[2])),
                            yaw=yaw, width=float(s.width), depth=float(s.depth)))
    return out


def _opening_json(plan: Plan) -> list[dict]:
    out = []
    for op in plan.openings:
        run = plan.runs[op.run]
        seg = op.face_segment(run, 0)
        out.append({"kind": op.kind, "a": seg[0].round(4).tolist(), "b": seg[1].round(4).tolist(),
                    "z": [round(op.z0, 4), round(op.z1, 4)],
                    "normal": (-run.normal).round(4).tolist(),
                    "thickness": round(float(run.w1 - run.w0), 4)})
    return out


def _entry(plan: Plan, room: int) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The room's entry door as (centre on the wall's room face (2,), inward normal (2,),
    width), if it has it."""
    for op in plan.openings:
        if op.kind == "entry" and op.room == room:
            run = plan.runs[op.run]
            return run.point(op.u, run.w0), -run.normal, op.width
    return None


def _furnish_room(cfg, plan: Plan, room_index: int, door_zones: list[Polygon], lighting: Lighting,
                  seeds: Seeds, prototypes: dict[str, Piece],
                  coverage: dict[str, list[float]]) -> list[Placed]:
    """One room's stages, each on its own stream of ``seeds`` (the room's node): its style and
    clutter level, curtains, the furniture program, decor, tabletop items (without the
    dressing) and ceiling lights, then the dressing (clutter on surfaces, floor and walls; last,
    so it changes nothing placed before it), adding to ``coverage`` (support kind -> [usable
    area, covered area])."""
    room = plan.rooms[room_index]
    occupancy = Occupancy(room.polygon, door_zones, _window_zones(plan, room_index), f"r{room_index}_")
    shared = seeds.rng("style")
    style = fu.Style.sample(shared)
    clutter = float(shared.uniform(*cfg.clutter))

    def stage(name: str) -> Furnishing:
        return Furnishing(occupancy, seeds.child(name), style, clutter, plan.height, lighting.lamp_w,
                          cfg.min_free_fraction, SHELF_FILL_DRESSED if cfg.dressing else 1.0)

    if room.room_type not in ("kitchen", "gym"):
        _curtains(stage("curtains"), plan, room_index, cfg.curtain_prob)
    program = PROGRAMS[room.room_type]
    anchors = program.furnish(stage("furniture")) or []
    decorate(stage("decor"), program.plants, program.pictures)
    if not cfg.dressing:
        scatter_tabletop(stage("tabletop"))
    _ceiling_lights(stage("ceiling_lights"), lighting, anchors)
    if cfg.dressing:
        ctx = stage("dressing")
        dressed = dress_room(ctx.placer, ctx.seeds, room.room_type, style, plan.height, cfg.min_free_fraction,
                             _entry(plan, room_index), prototypes)
        for kind, (area, covered) in dressed.items():
            tally = coverage.setdefault(kind, [0.0, 0.0])
            tally[0] += area
            tally[1] += covered
    return occupancy.placed


def build_room(cfg, seeds: Seeds) -> RoomSpec:
    """A furnished room or apartment drawn from the :class:`~datagen.recipe.RoomRecipe` ``cfg``.

    Streams below ``seeds``: ``layout`` (the plan), ``lighting`` (the draw and the sun's
    azimuth), ``shell`` (floor, wall, ceiling, frame materials), per plan room ``k`` the node
    ``room/k`` (see :func:`_furnish_room`), ``lamps_off`` (the shades of switched-off lamps)
    and ``exposure`` (the exposure target).
    """
    plan = sample_plan(seeds.rng("layout"), dict(cfg.types), dict(cfg.area_m2), cfg.height,
                       cfg.apartment_prob, cfg.apartment_rooms, cfg.l_shape_prob)
    light_rng = seeds.rng("lighting")
    lighting = sample_lighting(light_rng, cfg.daylight_prob, cfg.light_intensity, cfg.color_temp_k,
                               cfg.sun_elevation_deg)
    windows = [op for op in plan.openings if op.kind == "window"]
    if windows:
        # Let the sun stand in front of one of the windows (+-60 deg), so light falls in.
        normal = plan.runs[windows[int(light_rng.integers(len(windows)))].run].normal
        lighting.sun_azimuth_deg = float(np.degrees(np.arctan2(normal[1], normal[0]))
                                         + light_rng.uniform(-60.0, 60.0)) % 360.0
    mats = _shell_materials(seeds.rng("shell"), plan)
    meshes = shell_meshes(plan, mats)
    door_zones = plan.door_zones()
    placed: list[Placed] = []
    prototypes: dict[str, Piece] = {}  # clutter built once per distinct parameters
    coverage: dict[str, list[float]] = {}
    for room in plan.rooms:
        placed += _furnish_room(cfg, plan, room.index, door_zones, lighting, seeds.child("room", room.index),
                                prototypes, coverage)
    meshes += [_placed_mesh(p) for p in placed]
    lights: list[LightSpec] = []
    for p in placed:
        for k, lamp in enumerate(p.piece.lights):
            pos = p.to_world(np.array([lamp.x, lamp.y, lamp.z]))
            if p.params.category == "ceiling_light":
                lights.append(fixture_light(f"{p.name}_light", pos, "POINT" if lamp.radius < 0.1 else "AREA",
                                            lamp.energy, lighting.ceiling_color, max(lamp.radius, 0.05)))
            elif lighting.lamps_on:
                lights.append(fixture_light(f"{p.name}_bulb{k}", pos, "POINT", lamp.energy,
                                            lighting.lamp_color, lamp.radius))
    if not lighting.lamps_on:
        # Lamps off: their shades stop glowing.
        rng = seeds.rng("lamps_off")
        for m in meshes:
            if m.category == "lamp":
                m.materials = [mt if mt.kind != "emission" else pal.fabric(rng, "plain", ("cream", "white"))
                               for mt in m.materials]
    sun = lighting.sun()
    if sun is not None:
        lights.append(sun)
        lights += _window_fills(plan, lighting)
    exposure = _normalise_exposure(seeds.rng("exposure"), plan, mats, lights)
    xs, ys = plan.outline[:, 0], plan.outline[:, 1]
    size = [float(xs.max() - xs.min()), float(ys.max() - ys.min()), float(plan.height)]
    free = _free_floor(plan, placed, door_zones)
    sky = lighting.sky()
    return RoomSpec(
        room_type=plan.rooms[0].room_type,
        outline=plan.outline.copy(),
        height=plan.height,
        meshes=meshes,
        lights=lights,
        free_floor=free,
        seats=_seats(placed),
        world_color=(0.35, 0.45, 0.6) if lighting.daylight else (0.01, 0.012, 0.02),
        world_strength=sky["strength"],
        sky=sky,
        instances=_instances(placed),
        meta={
            "size": size,
            "rooms": [{"type": r.room_type, "area_m2": round(r.area, 3),
                       "rects": [[round(c, 4) for c in rect] for rect in r.rects]} for r in plan.rooms],
            "openings": _opening_json(plan),
            "daylight": lighting.daylight,
            "color_temp_k": round(lighting.color_temp_k, 1),
            "faces": int(sum(len(m.faces) for m in meshes)),
            "exposure_scale": round(exposure, 4),
            "surfaces": {kind: {"area_m2": round(float(area), 4), "covered_m2": round(float(covered), 4)}
                         for kind, (area, covered) in sorted(coverage.items())},
        },
    )


__all__ = ["build_room", "footprint"]
