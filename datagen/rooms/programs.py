"""Room-type furnishing programs: what goes into a living room, bedroom, kitchen, dining room,
office, gym, studio or hall, and in which arrangement (anchors against walls, groups around
tables); then the decor (plants, pictures) and the small items on tables and cabinets, each as
a stage of its own. ``clutter`` in [0, 2] scales how many optional pieces are attempted.

Every stage gets a :class:`Furnishing`: the room's occupancy, the stage's own seed node (its
choices and placements draw from ``rng``, each sampled piece from its own ``piece_rng()``
stream) and the room's shared style and levels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import shapely

from datagen.rooms import furniture as fu
from datagen.rooms import palettes as pal
from datagen.rooms.catalogue import ROOM_TYPES
from datagen.rooms.placement import Occupancy, Placed, Placer
from datagen.seeds import Seeds

MIN_FREE_FRACTION = 0.3  # optional pieces stop before the room's free floor falls below this


@dataclasses.dataclass
class Furnishing:
    """One furnishing stage of one room: where it places, what it draws from, the room's
    shared choices."""

    occupancy: Occupancy
    seeds: Seeds  # the stage's node: rng("choices") and child("piece", i)
    style: fu.Style
    clutter: float
    height: float  # the room's wall height, m
    lamp_power: float  # watts of one lamp bulb
    min_free: float = MIN_FREE_FRACTION
    shelf_fill: float = 1.0  # share of bookshelf shelves filled with the shelf's own books
    rng: np.random.Generator = dataclasses.field(init=False)
    placer: Placer = dataclasses.field(init=False)
    _pieces: int = dataclasses.field(init=False, default=0)

    def __post_init__(self) -> None:
        self.rng = self.seeds.rng("choices")
        self.placer = Placer(self.occupancy, self.rng)

    def piece_rng(self) -> np.random.Generator:
        """A fresh stream for the next sampled piece: one piece's draws never shift another's."""
        self._pieces += 1
        return self.seeds.rng("piece", self._pieces - 1)


def _n(rng: np.random.Generator, mean: float, clutter: float) -> int:
    return int(rng.poisson(mean * clutter))


def _optional_ok(pl: Placer, piece: fu.PieceParams, min_free: float) -> bool:
    w, d, _ = piece.size
    return pl.floor_used() + w * d <= (1 - min_free) * pl.room.area


def _front_of(anchor: Placed, distance: float) -> np.ndarray:
    f = np.array([np.cos(anchor.facing), np.sin(anchor.facing)])
    return np.array([anchor.x, anchor.y]) + f * distance


# From a table's edge to its chairs' fronts (m): pulled out, so a sitter's knees clear the
# table's apron.
CHAIR_PULLED_OUT = (0.12, 0.26)


def table_with_chairs(ctx: Furnishing, max_len: float, n_min: int = 2, office: bool = False) -> list[Placed]:
    """A dining table somewhere in the room with chairs around it, facing it."""
    pl, rng, style = ctx.placer, ctx.rng, ctx.style
    x0, y0, x1, y1 = pl.room.bounds
    for attempt in range(30):
        scale = 1.0 - attempt / 40
        long_axis = 0.0 if (x1 - x0) >= (y1 - y0) else np.pi / 2
        round_top = rng.random() < 0.25
        length = float(np.clip(rng.uniform(0.9, max_len) * scale, 0.75, max_len))
        width = float(rng.uniform(0.75, 1.0)) if not round_top else length
        table = fu.sample_dining_table(ctx.piece_rng(), style, length, width, round_top)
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
            c = fu.sample_office_chair(ctx.piece_rng(), style) if office else fu.sample_chair(ctx.piece_rng(), style)
            _cw, cd, _ = c.size
            gap = float(rng.uniform(*CHAIR_PULLED_OUT))
            if end:
                local = np.array([lx * (tw / 2 + gap + cd / 2), 0.0, 0.0])
                # Local +x points to facing - pi/2: the chair at the -x end faces +x, the table.
                chair_facing = spot.facing + (-np.pi / 2 if lx < 0 else np.pi / 2)
            else:
                local = np.array([lx, side * (td / 2 + gap + cd / 2), 0.0])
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


def rug_under(ctx: Furnishing, anchors: list[Placed], pad: float) -> Placed | None:
    hull = shapely.union_all([a.footprint for a in anchors]).minimum_rotated_rectangle
    facing = anchors[0].facing
    c = np.asarray(hull.centroid.coords[0])
    # Size of the group along the first anchor's axes.
    r = np.array([[np.cos(facing - np.pi / 2), -np.sin(facing - np.pi / 2)],
                  [np.sin(facing - np.pi / 2), np.cos(facing - np.pi / 2)]])
    pts = (np.asarray(hull.exterior.coords) - c) @ r
    w, d = np.ptp(pts[:, 0]) + pad, np.ptp(pts[:, 1]) + pad
    for shrink in (1.0, 0.85, 0.7, 0.55):
        rug = fu.sample_rug(ctx.piece_rng(), max(w * shrink, 0.6), max(d * shrink, 0.6))
        placed = ctx.placer.try_at(rug, c[0], c[1], facing)
        if placed is not None:
            return placed
    return None


def decorate(ctx: Furnishing, plants: float, pictures: float) -> None:
    """Plants (mostly in corners) and pictures on the walls: Poisson counts of mean ``plants``
    and ``pictures`` times the room's clutter."""
    pl, rng = ctx.placer, ctx.rng
    for _ in range(_n(rng, plants, ctx.clutter)):
        p = fu.sample_plant(ctx.piece_rng(), max_height=min(1.8, ctx.height - 0.3))
        if _optional_ok(pl, p, ctx.min_free):
            pl.against_wall(p, tries=15, corner=rng.random() < 0.7, gap=0.05)
    for _ in range(_n(rng, pictures, ctx.clutter)):
        pic = fu.sample_picture(ctx.piece_rng(), 1.2)
        z = float(rng.uniform(1.2, 1.6))
        if z + pic.size[2] < ctx.height - 0.15:
            pl.on_wall(pic, z)


SURFACES = ("coffee_table", "dining_table", "cabinet", "nightstand", "tv_stand")


def scatter_tabletop(ctx: Furnishing) -> None:
    """Small items (vases, bowls, books, cups, candles, boxes) on tables and cabinets."""
    pl = ctx.placer
    for support in [p for p in pl.placed if p.params.category in SURFACES]:
        for _ in range(_n(ctx.rng, 1.2, ctx.clutter)):
            pl.on_top(support, fu.sample_tabletop_item(ctx.piece_rng(), ctx.style), tries=6)


def _lamp_next_to(ctx: Furnishing, anchor: Placed) -> None:
    lamp = fu.sample_floor_lamp(ctx.piece_rng(), ctx.style, ctx.lamp_power)
    for side in (-1, 1) if ctx.rng.random() < 0.5 else (1, -1):
        if ctx.placer.beside(anchor, lamp, side, gap=0.08, along=0.05) is not None:
            return


def _table_lamp(ctx: Furnishing) -> fu.TableLampParams:
    return fu.sample_table_lamp(ctx.piece_rng(), ctx.style, ctx.lamp_power)


# A living room's armchairs beside the coffee table: at least one, a second now and then (the
# seats people sit on, besides the sofa).
COFFEE_TABLE_GAP = (0.42, 0.55)  # from the sofa's front: a sitter's feet fit between
ARMCHAIRS_MIN = 1
ARMCHAIRS_MEAN = 0.5


def living(ctx: Furnishing, clutter: float | None = None) -> None:
    pl, rng, style = ctx.placer, ctx.rng, ctx.style
    clutter = ctx.clutter if clutter is None else clutter
    sofa = pl.against_wall(fu.sample_sofa(ctx.piece_rng(), style), access_depth=0.8)
    if sofa is not None:
        table = fu.sample_coffee_table(ctx.piece_rng(), style)
        dist = sofa.params.size[1] / 2 + float(rng.uniform(*COFFEE_TABLE_GAP)) + table.size[1] / 2
        c = _front_of(sofa, dist)
        ct = pl.try_at(table, c[0], c[1], sofa.facing + np.pi, ignore_access=(sofa.name,))
        first_side = 1 if rng.random() < 0.5 else -1
        for k in range(min(2, ARMCHAIRS_MIN + _n(rng, ARMCHAIRS_MEAN, clutter))):
            arm = fu.sample_armchair(ctx.piece_rng(), style)
            if ct is None:
                break
            side = first_side if k == 0 else -first_side
            local = np.array([side * (ct.params.size[0] / 2 + 0.35 + arm.size[1] / 2), 0.0, 0.0])
            w = ct.to_world(local)
            pl.try_at(arm, w[0], w[1], ct.facing + side * np.pi / 2 + np.pi, ignore_access=(sofa.name,))
        if ct is not None and rng.random() < 0.8:
            rug_under(ctx, [ct], float(rng.uniform(0.8, 1.4)))
        if rng.random() < 0.7 * clutter:
            _lamp_next_to(ctx, sofa)
        # TV on a stand facing the sofa where possible.
        stand = fu.sample_tv_stand(ctx.piece_rng(), style)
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
            pl.on_top(best[1], fu.sample_tv(ctx.piece_rng(), best[1].params.size[0] - 0.1), tries=1)
    else:
        pl.against_wall(fu.sample_armchair(ctx.piece_rng(), style), access_depth=0.6)
    for _ in range(_n(rng, 0.8, clutter)):
        pl.against_wall(fu.sample_bookshelf(ctx.piece_rng(), style, ctx.shelf_fill), corner=rng.random() < 0.5)
    if rng.random() < 0.5 * clutter:
        cab = pl.against_wall(fu.sample_cabinet(ctx.piece_rng(), style))
        if cab is not None and rng.random() < 0.6:
            pl.on_top(cab, _table_lamp(ctx))


def bedroom(ctx: Furnishing) -> None:
    pl, rng, style, clutter = ctx.placer, ctx.rng, ctx.style, ctx.clutter
    double = pl.room.area > 10.5 and rng.random() < 0.8
    bed = None
    for _ in range(3):
        bed = pl.against_wall(fu.sample_bed(ctx.piece_rng(), style, double), tries=30, access_depth=0.0)
        if bed is not None:
            break
        double = False
    if bed is not None:
        for side in (-1, 1):
            if rng.random() < 0.85:
                ns = pl.beside(bed, fu.sample_nightstand(ctx.piece_rng(), style), side, gap=0.04)
                if ns is not None and rng.random() < 0.8:
                    pl.on_top(ns, _table_lamp(ctx))
        if rng.random() < FOOT_BENCH_PROB:
            _bench_at_foot(ctx, bed)
        if rng.random() < 0.5 * clutter:
            bw, bl, _ = bed.params.size
            c = bed.to_world(np.array([0.0, bl / 2 + 0.1, 0.0]))
            rug = fu.sample_rug(ctx.piece_rng(), bw + float(rng.uniform(0.3, 0.8)), float(rng.uniform(0.7, 1.2)))
            pl.try_at(rug, c[0], c[1], bed.facing)
    pl.against_wall(fu.sample_wardrobe(ctx.piece_rng(), style), access_depth=0.6, corner=rng.random() < 0.6)
    if rng.random() < 0.8 * clutter:  # a dresser
        cab = pl.against_wall(fu.sample_cabinet(ctx.piece_rng(), style), access_depth=0.4)
        if cab is not None and rng.random() < 0.4:
            pl.on_top(cab, _table_lamp(ctx))
    if rng.random() < 0.35 * clutter:
        _desk_corner(ctx)
    if rng.random() < 0.5 * clutter:
        pl.against_wall(fu.sample_armchair(ctx.piece_rng(), style), access_depth=0.4)


FOOT_BENCH_PROB = 0.4  # a bench at the bed's foot


def _bench_at_foot(ctx: Furnishing, bed: Placed) -> None:
    """A bench across the bed's foot, facing away from the bed (a sitter's back to it)."""
    bw, bl, _ = bed.params.size
    bench = fu.sample_seat_bench(ctx.piece_rng(), ctx.style, float(np.clip(bw * 0.8, 0.9, 1.5)))
    c = bed.to_world(np.array([0.0, bl / 2 + 0.06 + bench.size[1] / 2, 0.0]))
    ctx.placer.try_at(bench, c[0], c[1], bed.facing)


STOOLS = (1, 3)  # counter stools at the first counter run (range), when there are any
STOOL_PROB = 0.6
STOOL_GAP = 0.42  # from the counter's front to a stool's centre: the sitter's knees fit


def _stools_at(ctx: Furnishing, counter: Placed) -> None:
    """Counter stools in front of a counter run, facing it, spread along it."""
    cw, cd, _ = counter.params.size
    n = int(ctx.rng.integers(STOOLS[0], STOOLS[1] + 1))
    for k in range(n):
        stool = fu.sample_stool(ctx.piece_rng(), ctx.style)
        lx = (k + 0.5) / n * cw - cw / 2 + float(ctx.rng.uniform(-0.1, 0.1))
        c = counter.to_world(np.array([lx, cd / 2 + STOOL_GAP, 0.0]))
        ctx.placer.try_at(stool, c[0], c[1], counter.facing + np.pi, ignore_access=(counter.name,))


def kitchen(ctx: Furnishing) -> None:
    pl, rng, style = ctx.placer, ctx.rng, ctx.style
    counter = pal.marble(rng) if rng.random() < 0.4 else (pal.wood(rng) if rng.random() < 0.5 else
                                                         pal.plastic(rng, glossy=False))
    edges = sorted(pl.wall_edges(), key=lambda e: -e[2])
    runs = 0
    for a, _direction, length in edges[:3]:
        if runs >= (2 if rng.random() < 0.6 else 1):
            break
        run_len = float(np.clip(length * rng.uniform(0.55, 0.9), 1.2, 4.0))
        for shrink in (1.0, 0.8, 0.6, 0.45):
            piece = fu.sample_kitchen_counter(ctx.piece_rng(), style, run_len * shrink, sink=runs == 0,
                                              cooktop=runs == 0 or rng.random() < 0.3,
                                              uppers=rng.random() < 0.6, counter=counter)
            placed = pl.against_wall(piece, tries=20, access_depth=0.9, corner=True,
                                     edge_filter=lambda e, a=a: np.allclose(e[0], a))
            if placed is not None:
                runs += 1
                if runs == 1 and rng.random() < STOOL_PROB:
                    _stools_at(ctx, placed)
                if runs == 1:
                    fr = fu.sample_fridge(ctx.piece_rng(), style)
                    for side in (-1, 1):
                        if pl.beside(placed, fr, side, gap=0.02) is not None:
                            break
                break
    if runs == 0:
        pl.against_wall(fu.sample_kitchen_counter(ctx.piece_rng(), style, 1.2, True, True, False, counter),
                        access_depth=0.8)
    if pl.room.area > 9 and rng.random() < 0.85:
        table_with_chairs(ctx, max_len=1.4, n_min=2)
    if rng.random() < 0.5 * ctx.clutter:  # a sideboard or pantry cabinet
        pl.against_wall(fu.sample_cabinet(ctx.piece_rng(), style), access_depth=0.5)


def dining(ctx: Furnishing) -> list[Placed]:
    pl, rng, style, clutter = ctx.placer, ctx.rng, ctx.style, ctx.clutter
    group = table_with_chairs(ctx, max_len=float(np.clip(np.sqrt(pl.room.area) * 0.6, 1.0, 2.4)), n_min=2)
    if group and rng.random() < 0.6:
        rug_under(ctx, group, 0.4)
    for _ in range(1 + _n(rng, 0.5, clutter)):
        cab = pl.against_wall(fu.sample_cabinet(ctx.piece_rng(), style), access_depth=0.4)
        if cab is not None and rng.random() < 0.5:
            pl.on_top(cab, _table_lamp(ctx))
    if rng.random() < 0.4 * clutter:
        pl.against_wall(fu.sample_bookshelf(ctx.piece_rng(), style, ctx.shelf_fill))
    return group[:1]


def _desk_corner(ctx: Furnishing) -> None:
    """A desk against a wall with its office chair in front."""
    pl = ctx.placer
    desk = pl.against_wall(fu.sample_desk(ctx.piece_rng(), ctx.style), access_depth=0.0)
    if desk is not None:
        ch = fu.sample_office_chair(ctx.piece_rng(), ctx.style)
        c = _front_of(desk, desk.params.size[1] / 2 + float(ctx.rng.uniform(*CHAIR_PULLED_OUT)) + ch.size[1] / 2)
        pl.try_at(ch, c[0], c[1], desk.facing + np.pi)


def office(ctx: Furnishing) -> None:
    pl, rng, style, clutter = ctx.placer, ctx.rng, ctx.style, ctx.clutter
    _desk_corner(ctx)
    if clutter <= 0:
        return
    for _ in range(1 + _n(rng, 0.8, clutter)):
        pl.against_wall(fu.sample_bookshelf(ctx.piece_rng(), style, ctx.shelf_fill), corner=rng.random() < 0.5)
    if rng.random() < 0.6 * clutter:
        pl.against_wall(fu.sample_cabinet(ctx.piece_rng(), style), access_depth=0.4)
    if rng.random() < 0.5 * clutter:
        pl.against_wall(fu.sample_armchair(ctx.piece_rng(), style), access_depth=0.5)
    if rng.random() < 0.5 * clutter:
        pl.free_spot(fu.sample_rug(ctx.piece_rng(), float(rng.uniform(1.2, 2.0)), float(rng.uniform(0.8, 1.5))),
                     tries=10, margin=0.2)


def gym(ctx: Furnishing) -> None:
    pl, rng, style = ctx.placer, ctx.rng, ctx.style
    for _ in range(1 + int(rng.integers(0, 3))):
        pl.against_wall(fu.sample_treadmill(ctx.piece_rng()), access_depth=0.5)
    pl.against_wall(fu.sample_dumbbell_rack(ctx.piece_rng()), access_depth=0.8)
    for _ in range(1 + int(rng.integers(0, 3))):
        pl.free_spot(fu.sample_weight_bench(ctx.piece_rng(), style), tries=15, margin=0.5)
    for _ in range(int(rng.integers(1, 5))):
        pl.free_spot(fu.sample_yoga_mat(ctx.piece_rng()), tries=10, margin=0.3)
    for _ in range(int(rng.integers(1, 3))):
        pl.on_wall(fu.sample_mirror(ctx.piece_rng(), 2.0), float(rng.uniform(0.3, 0.5)))


STUDIO_LOUNGE_CLUTTER = 0.7  # a studio's lounge corner is sparser than a living room


def studio(ctx: Furnishing) -> None:
    """A large open-plan room: a kitchen run, a dining group and a lounge."""
    pl, rng, style = ctx.placer, ctx.rng, ctx.style
    counter = pal.marble(rng) if rng.random() < 0.5 else pal.wood(rng)
    pl.against_wall(fu.sample_kitchen_counter(ctx.piece_rng(), style, float(rng.uniform(2.0, 3.6)), True, True,
                                              rng.random() < 0.5, counter), access_depth=0.9, corner=True)
    living(ctx, clutter=ctx.clutter * STUDIO_LOUNGE_CLUTTER)
    group = table_with_chairs(ctx, max_len=2.0, n_min=2)
    if group and rng.random() < 0.4:
        rug_under(ctx, group, 0.4)


def hall(ctx: Furnishing) -> None:
    """A large, mostly open room (hall / event space): benches, plants and art along the walls."""
    pl, rng, style = ctx.placer, ctx.rng, ctx.style
    for _ in range(2 + int(rng.integers(0, 3))):
        pl.against_wall(fu.sample_seat_bench(ctx.piece_rng(), style), tries=10, gap=0.1)
    for _ in range(1 + _n(rng, 1.0, ctx.clutter)):
        pl.against_wall(fu.sample_cabinet(ctx.piece_rng(), style), tries=10)
    if rng.random() < 0.5:
        pl.free_spot(fu.sample_rug(ctx.piece_rng(), float(rng.uniform(2.0, 3.5)), float(rng.uniform(1.5, 2.5))),
                     tries=10)


@dataclasses.dataclass(frozen=True)
class Program:
    """How a room type is furnished: ``furnish`` places the furniture (returning the pieces a
    pendant light should hang over, if any), then decor of mean ``plants`` and ``pictures``
    (times the room's clutter) follows."""

    furnish: Callable[[Furnishing], list[Placed] | None]
    plants: float
    pictures: float


PROGRAMS: dict[str, Program] = {
    "living": Program(living, plants=1.5, pictures=2.0),
    "bedroom": Program(bedroom, plants=0.8, pictures=1.5),
    "kitchen": Program(kitchen, plants=0.6, pictures=0.6),
    "dining": Program(dining, plants=1.2, pictures=2.0),
    "office": Program(office, plants=1.0, pictures=1.2),
    "gym": Program(gym, plants=1.0, pictures=0.5),
    # The lounge's decor, at its sparser clutter.
    "studio": Program(studio, plants=1.5 * STUDIO_LOUNGE_CLUTTER, pictures=2.0 * STUDIO_LOUNGE_CLUTTER),
    "hall": Program(hall, plants=3.0, pictures=3.0),
}
if set(PROGRAMS) != set(ROOM_TYPES):
    raise RuntimeError(f"rooms.programs: the programs {sorted(PROGRAMS)} do not match the catalogue's "
                       f"room types {sorted(ROOM_TYPES)} (datagen/rooms/catalogue.py)")
