"""Room-type furnishing programs: what goes into a living room, bedroom, kitchen, dining room,
office, gym, studio or hall, and in which arrangement (anchors against walls, groups around
tables, decor last). ``clutter`` in [0, 2] scales how many optional pieces are attempted."""

from __future__ import annotations

import numpy as np

from datagen.rooms import furniture as fu
from datagen.rooms import palettes as pal
from datagen.rooms.placement import Placed, Placer

MIN_FREE_FRACTION = 0.3  # optional pieces stop before the room's free floor falls below this


def _n(rng: np.random.Generator, mean: float, clutter: float) -> int:
    return int(rng.poisson(mean * clutter))


def _optional_ok(pl: Placer, piece: fu.Piece, min_free: float) -> bool:
    w, d, _ = piece.size
    return pl.floor_used() + w * d <= (1 - min_free) * pl.room.area


def _front_of(anchor: Placed, distance: float) -> np.ndarray:
    f = np.array([np.cos(anchor.facing), np.sin(anchor.facing)])
    return np.array([anchor.x, anchor.y]) + f * distance


def table_with_chairs(pl: Placer, rng, style: fu.Style, max_len: float, n_min: int = 2,
                      office: bool = False) -> list[Placed]:
    """A dining table somewhere in the room with chairs around it, facing it."""
    x0, y0, x1, y1 = pl.room.bounds
    for attempt in range(30):
        scale = 1.0 - attempt / 40
        long_axis = 0.0 if (x1 - x0) >= (y1 - y0) else np.pi / 2
        round_top = rng.random() < 0.25
        length = float(np.clip(rng.uniform(0.9, max_len) * scale, 0.75, max_len))
        width = float(rng.uniform(0.75, 1.0)) if not round_top else length
        table = fu.dining_table(rng, style, length, width, round_top)
        tw, td, _ = table.size
        facing = long_axis + np.pi / 2 + (np.pi / 2 if rng.random() < 0.15 else 0.0)
        spot = pl.free_spot(table, tries=8, facing=facing, margin=0.55)
        if spot is None:
            continue
        chairs = []
        seats_long = max(1, int(tw / 0.62))
        positions = []
        for side in (-1, 1):  # along the two long sides
            for i in range(seats_long):
                lx = -tw / 2 + tw * (i + 0.5) / seats_long
                positions.append((lx, side, 0))
        if tw >= 1.5 or round_top:
            positions += [(side, 0, 1) for side in (-1, 1)]
        rng.shuffle(positions)
        for lx, side, end in positions:
            c = fu.office_chair(rng, style) if office else fu.chair(rng, style)
            _cw, cd, _ = c.size
            if end:
                local = np.array([lx * (tw / 2 + 0.05 + cd / 2), 0.0, 0.0])
                chair_facing = spot.facing + (np.pi / 2 if lx < 0 else -np.pi / 2)
            else:
                local = np.array([lx, side * (td / 2 + 0.05 + cd / 2), 0.0])
                chair_facing = spot.facing + (np.pi if side > 0 else 0.0)
            w = spot.to_world(local)
            placed = pl.try_at(c, w[0], w[1], chair_facing)
            if placed is not None:
                chairs.append(placed)
        if len(chairs) >= n_min:
            return [spot, *chairs]
        for p in chairs + [spot]:
            pl.placed.remove(p)
    return []


def rug_under(pl: Placer, rng, anchors: list[Placed], pad: float) -> Placed | None:
    import shapely

    hull = shapely.union_all([a.footprint for a in anchors]).minimum_rotated_rectangle
    facing = anchors[0].facing
    c = np.asarray(hull.centroid.coords[0])
    # Size of the group along the first anchor's axes.
    r = np.array([[np.cos(facing - np.pi / 2), -np.sin(facing - np.pi / 2)],
                  [np.sin(facing - np.pi / 2), np.cos(facing - np.pi / 2)]])
    pts = (np.asarray(hull.exterior.coords) - c) @ r
    w, d = np.ptp(pts[:, 0]) + pad, np.ptp(pts[:, 1]) + pad
    for shrink in (1.0, 0.85, 0.7, 0.55):
        rug = fu.rug(rng, max(w * shrink, 0.6), max(d * shrink, 0.6))
        placed = pl.try_at(rug, c[0], c[1], facing)
        if placed is not None:
            return placed
    return None


def decorate(pl: Placer, rng, style: fu.Style, clutter: float, room_height: float,
             min_free: float, plants: float = 1.0, pictures: float = 1.5) -> None:
    for _ in range(_n(rng, plants, clutter)):
        p = fu.plant(rng, max_height=min(1.8, room_height - 0.3))
        if _optional_ok(pl, p, min_free):
            pl.against_wall(p, tries=15, corner=rng.random() < 0.7, gap=0.05)
    for _ in range(_n(rng, pictures, clutter)):
        pic = fu.picture(rng, 1.2)
        z = float(rng.uniform(1.2, 1.6))
        if z + pic.size[2] < room_height - 0.15:
            pl.on_wall(pic, z)


SURFACES = ("coffee_table", "dining_table", "cabinet", "nightstand", "tv_stand")


def scatter_tabletop(pl: Placer, rng, style: fu.Style, clutter: float) -> None:
    """Small items (vases, bowls, books, cups, candles, boxes) on tables and cabinets."""
    for support in [p for p in pl.placed if p.piece.category in SURFACES]:
        for _ in range(_n(rng, 1.2, clutter)):
            pl.on_top(support, fu.tabletop_item(rng, style), tries=6)


def _lamp_next_to(pl: Placer, rng, style, anchor: Placed, lamp_power: float) -> None:
    lamp = fu.floor_lamp(rng, style, lamp_power)
    for side in (-1, 1) if rng.random() < 0.5 else (1, -1):
        if pl.beside(anchor, lamp, side, gap=0.08, along=0.05) is not None:
            return


def living(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    sofa = pl.against_wall(fu.sofa(rng, style), access_depth=0.8)
    if sofa is not None:
        table = fu.coffee_table(rng, style)
        dist = sofa.piece.size[1] / 2 + float(rng.uniform(0.35, 0.5)) + table.size[1] / 2
        c = _front_of(sofa, dist)
        ct = pl.try_at(table, c[0], c[1], sofa.facing + np.pi, ignore_access=(sofa.name,))
        group = [sofa] + ([ct] if ct else [])
        for _ in range(_n(rng, 0.8, clutter)):
            arm = fu.armchair(rng, style)
            if ct is None:
                break
            side = 1 if rng.random() < 0.5 else -1
            local = np.array([side * (ct.piece.size[0] / 2 + 0.35 + arm.size[1] / 2), 0.0, 0.0])
            w = ct.to_world(local)
            a = pl.try_at(arm, w[0], w[1], ct.facing + side * np.pi / 2 + np.pi,
                          ignore_access=(sofa.name,))
            if a is not None:
                group.append(a)
        if ct is not None and rng.random() < 0.8:
            rug_under(pl, rng, [ct], float(rng.uniform(0.8, 1.4)))
        if rng.random() < 0.7 * clutter:
            _lamp_next_to(pl, rng, style, sofa, lamp_power)
        # TV on a stand facing the sofa where possible.
        stand = fu.tv_stand(rng, style)
        target = np.array([sofa.x, sofa.y])
        best = None
        for _ in range(6):
            cand = pl.against_wall(stand, tries=8)
            if cand is None:
                continue
            score = np.cos(cand.facing - sofa.facing - np.pi) - 0.05 * np.linalg.norm(
                np.array([cand.x, cand.y]) - target)
            if best is None or score > best[0]:
                if best is not None:
                    pl.placed.remove(best[1])
                best = (score, cand)
            else:
                pl.placed.remove(cand)
        if best is not None:
            pl.on_top(best[1], fu.tv(rng, best[1].piece.size[0] - 0.1), tries=1)
    else:
        pl.against_wall(fu.armchair(rng, style), access_depth=0.6)
    for _ in range(_n(rng, 0.8, clutter)):
        pl.against_wall(fu.bookshelf(rng, style), corner=rng.random() < 0.5)
    if rng.random() < 0.5 * clutter:
        cab = pl.against_wall(fu.cabinet(rng, style))
        if cab is not None and rng.random() < 0.6:
            pl.on_top(cab, fu.table_lamp(rng, style, lamp_power))
    decorate(pl, rng, style, clutter, h, min_free, plants=1.5, pictures=2.0)


def bedroom(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    double = pl.room.area > 10.5 and rng.random() < 0.8
    bed = None
    for _ in range(3):
        bed = pl.against_wall(fu.bed(rng, style, double), tries=30, access_depth=0.0)
        if bed is not None:
            break
        double = False
    if bed is not None:
        for side in (-1, 1):
            if rng.random() < 0.85:
                ns = pl.beside(bed, fu.nightstand(rng, style), side, gap=0.04)
                if ns is not None and rng.random() < 0.8:
                    pl.on_top(ns, fu.table_lamp(rng, style, lamp_power))
        if rng.random() < 0.5 * clutter:
            bw, bl, _ = bed.piece.size
            c = bed.to_world(np.array([0.0, bl / 2 + 0.1, 0.0]))
            rug = fu.rug(rng, bw + float(rng.uniform(0.3, 0.8)), float(rng.uniform(0.7, 1.2)))
            pl.try_at(rug, c[0], c[1], bed.facing)
    pl.against_wall(fu.wardrobe(rng, style), access_depth=0.6, corner=rng.random() < 0.6)
    if rng.random() < 0.5 * clutter:
        cab = pl.against_wall(fu.cabinet(rng, style), access_depth=0.4)
        if cab is not None and rng.random() < 0.4:
            pl.on_top(cab, fu.table_lamp(rng, style, lamp_power))
    if rng.random() < 0.35 * clutter:
        office(pl, rng, style, 0.0, h, lamp_power, min_free)
    if rng.random() < 0.3 * clutter:
        pl.against_wall(fu.armchair(rng, style), access_depth=0.4)
    decorate(pl, rng, style, clutter, h, min_free, plants=0.8, pictures=1.5)


def kitchen(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    counter = pal.marble(rng) if rng.random() < 0.4 else (pal.wood(rng) if rng.random() < 0.5 else
                                                         pal.plastic(rng, glossy=False))
    edges = sorted(pl.wall_edges(), key=lambda e: -e[2])
    runs = 0
    for k, (a, direction, length) in enumerate(edges[:3]):
        if runs >= (2 if rng.random() < 0.6 else 1):
            break
        run_len = float(np.clip(length * rng.uniform(0.55, 0.9), 1.2, 4.0))
        for shrink in (1.0, 0.8, 0.6, 0.45):
            piece = fu.kitchen_counter(rng, style, run_len * shrink, sink=runs == 0, cooktop=runs == 0 or
                                       rng.random() < 0.3, uppers=rng.random() < 0.6, counter=counter)
            placed = pl.against_wall(piece, tries=20, access_depth=0.9, corner=True,
                                     edge_filter=lambda e, a=a: np.allclose(e[0], a))
            if placed is not None:
                runs += 1
                if runs == 1:
                    fr = fu.fridge(rng, style)
                    for side in (-1, 1):
                        if pl.beside(placed, fr, side, gap=0.02) is not None:
                            break
                break
    if runs == 0:
        pl.against_wall(fu.kitchen_counter(rng, style, 1.2, True, True, False, counter), access_depth=0.8)
    if pl.room.area > 11 and rng.random() < 0.7:
        table_with_chairs(pl, rng, style, max_len=1.4, n_min=2)
    decorate(pl, rng, style, clutter, h, min_free, plants=0.6, pictures=0.6)


def dining(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> list[Placed]:
    group = table_with_chairs(pl, rng, style, max_len=float(np.clip(np.sqrt(pl.room.area) * 0.6, 1.0, 2.4)),
                              n_min=2)
    if group and rng.random() < 0.6:
        rug_under(pl, rng, group, 0.4)
    for _ in range(1 + _n(rng, 0.5, clutter)):
        cab = pl.against_wall(fu.cabinet(rng, style), access_depth=0.4)
        if cab is not None and rng.random() < 0.5:
            pl.on_top(cab, fu.table_lamp(rng, style, lamp_power))
    if rng.random() < 0.4 * clutter:
        pl.against_wall(fu.bookshelf(rng, style))
    decorate(pl, rng, style, clutter, h, min_free, plants=1.2, pictures=2.0)
    return group[:1]


def office(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    desk = pl.against_wall(fu.desk(rng, style), access_depth=0.0)
    if desk is not None:
        ch = fu.office_chair(rng, style)
        c = _front_of(desk, desk.piece.size[1] / 2 + 0.12 + ch.size[1] / 2)
        pl.try_at(ch, c[0], c[1], desk.facing + np.pi)
    if clutter <= 0:
        return
    for _ in range(1 + _n(rng, 0.8, clutter)):
        pl.against_wall(fu.bookshelf(rng, style), corner=rng.random() < 0.5)
    if rng.random() < 0.6 * clutter:
        pl.against_wall(fu.cabinet(rng, style), access_depth=0.4)
    if rng.random() < 0.3 * clutter:
        pl.against_wall(fu.armchair(rng, style), access_depth=0.5)
    if rng.random() < 0.5 * clutter:
        pl.free_spot(fu.rug(rng, float(rng.uniform(1.2, 2.0)), float(rng.uniform(0.8, 1.5))), tries=10,
                     margin=0.2)
    decorate(pl, rng, style, clutter, h, min_free, plants=1.0, pictures=1.2)


def gym(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    for _ in range(1 + int(rng.integers(0, 3))):
        pl.against_wall(fu.treadmill(rng), access_depth=0.5)
    pl.against_wall(fu.dumbbell_rack(rng), access_depth=0.8)
    for _ in range(1 + int(rng.integers(0, 3))):
        pl.free_spot(fu.weight_bench(rng, style), tries=15, margin=0.5)
    for _ in range(int(rng.integers(1, 5))):
        pl.free_spot(fu.yoga_mat(rng), tries=10, margin=0.3)
    for _ in range(int(rng.integers(1, 3))):
        pl.on_wall(fu.mirror(rng, 2.0), float(rng.uniform(0.3, 0.5)))
    decorate(pl, rng, style, clutter, h, min_free, plants=1.0, pictures=0.5)


def studio(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    """A large open-plan room: a kitchen run, a dining group and a lounge."""
    counter = pal.marble(rng) if rng.random() < 0.5 else pal.wood(rng)
    pl.against_wall(fu.kitchen_counter(rng, style, float(rng.uniform(2.0, 3.6)), True, True,
                                       rng.random() < 0.5, counter), access_depth=0.9, corner=True)
    living(pl, rng, style, clutter * 0.7, h, lamp_power, min_free)
    group = table_with_chairs(pl, rng, style, max_len=2.0, n_min=2)
    if group and rng.random() < 0.4:
        rug_under(pl, rng, group, 0.4)


def hall(pl: Placer, rng, style, clutter, h, lamp_power, min_free) -> None:
    """A large, mostly open room (hall / event space): benches, plants and art along the walls."""
    for _ in range(2 + int(rng.integers(0, 3))):
        bench = fu.weight_bench(rng, style)
        bench.materials[1] = style.fabric
        bench.category = "bench"
        pl.against_wall(bench, tries=10, gap=0.2)
    for _ in range(1 + _n(rng, 1.0, clutter)):
        pl.against_wall(fu.cabinet(rng, style), tries=10)
    if rng.random() < 0.5:
        pl.free_spot(fu.rug(rng, float(rng.uniform(2.0, 3.5)), float(rng.uniform(1.5, 2.5))), tries=10)
    decorate(pl, rng, style, clutter, h, min_free, plants=3.0, pictures=3.0)


PROGRAMS = {"living": living, "bedroom": bedroom, "kitchen": kitchen, "dining": dining,
            "office": office, "gym": gym, "studio": studio, "hall": hall}
ROOM_TYPES = tuple(PROGRAMS)
