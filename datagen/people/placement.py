"""Put people into a room: on free floor or on seats, never inside each other, furniture or walls.

Standing people (and crouching ones) stand on a free cell of ``RoomSpec.free_floor`` with
their lowest point at z = 0, facing roughly the room's centre (:mod:`~datagen.people.standing`).
Sitters go on an unused ``RoomSpec.seats`` place (sofas hold several), buttocks on the seat
surface, back against the seat's back edge, facing the seat's yaw; their feet must not go through
the floor; lying people lie on a bed or a long sofa (:mod:`~datagen.people.seating`), and sit
where none takes them. Others stand
at furniture or lean on a wall (:mod:`~datagen.people.furniture_contact`), or join someone already
placed (:mod:`~datagen.people.pairs`): by ``persons.pair_prob``, and in a scene drawn to have a
touching pair (``persons.touch_pair_prob``) whoever would stand or sit (on free floor, at
furniture or on a seat: the touch is tried first; a would-be lier keeps its bed), until two
people touch. Every
candidate passes the mesh-level check of
:mod:`~datagen.people.collide`.

Random streams, below the persons stage's :class:`~datagen.seeds.Seeds` node: "count", "seats"
(the order seat places are offered in), "beds" (the order lying places are offered in),
"touch" (whether the scene seeks a touching pair, ``persons.touch_pair_prob``) and per
person ``child("person", pid)``: its look (:func:`~datagen.people.person.sample_look`),
"placement" (sit or stand, positions and facings tried), "touch" (the touch kind it tries
when the scene seeks one) and one pose stream per pose tried:
("pose", "floor", k) for the k-th pose on free floor (family and angles), ("pose", "seat", k)
for the k-th sitting one, ("pose", "lie", k), ("pose", "near", k) and ("pose", "pair", k). A
person's draws thus never shift another's, nor one stage's another stage's; only the collision
checks couple them.
"""

from __future__ import annotations

import numpy as np

from datagen.humans import BodyModel
from datagen.people.collide import (
    PERSON_CLEARANCE,
    PlacedPerson,
    collision,
    furniture_obstacles,
)
from datagen.people.furniture_contact import try_near
from datagen.people.pairs import partner_look, touch_kind, try_partner
from datagen.people.person import sample_look
from datagen.people.seating import lying_places, seat_places, try_lie, try_sit
from datagen.people.standing import try_stand
from datagen.seeds import Seeds
from datagen.spec import PersonSpec, RoomSpec

__all__ = ["PlacementError", "collision", "lying_places", "place_persons"]


class PlacementError(RuntimeError):
    pass


def _count(rng: np.random.Generator, lo: int, hi: int, mode: float) -> int:
    ks = np.arange(lo, hi + 1)
    w = np.exp(-0.5 * ((ks - np.clip(mode, lo, hi)) / 1.8) ** 2)
    return int(rng.choice(ks, p=w / w.sum()))



def _touching(placed: list[PlacedPerson]) -> bool:
    """Whether two of the ``placed`` people touch (a contact with a pair kind)."""
    return any("kind" in c for p in placed for c in p.spec.contacts)


def _touch_partner(person_seeds: Seeds, where: np.random.Generator, poses: Seeds,
                   body: BodyModel, look, room: RoomSpec, obstacles, placed: list[PlacedPerson],
                   pid: int, cfg, clearance: float) -> PlacedPerson | None:
    """Person ``pid`` joining someone with a touch kind drawn from its "touch" stream
    (:func:`~datagen.people.pairs.touch_kind`); None when none is weighted or it fails."""
    kind = touch_kind(person_seeds.rng("touch"), cfg)
    if kind is None:
        return None
    return try_partner(where, poses, body, partner_look(kind, look, poses, body, cfg), room,
                       obstacles, placed, pid, cfg, clearance, kind=kind)


def place_persons(recipe, room: RoomSpec, seeds: Seeds, body: BodyModel,
                  count: int | None = None) -> list[PersonSpec]:
    """``recipe.persons`` says how many (count range, mode), which pose families, how often
    people sit; raises :class:`PlacementError` when not even one person fits."""
    cfg = recipe.persons
    n = count if count is not None else _count(seeds.rng("count"), *cfg.count, cfg.count_mode)
    obstacles = furniture_obstacles(room)
    places = seat_places(room)
    seeds.rng("seats").shuffle(places)
    beds = lying_places(room)
    seeds.rng("beds").shuffle(beds)
    free_cells = np.argwhere(room.free_floor.free)  # (K, 2) as (j, i)
    centre = np.asarray(room.outline, float).mean(axis=0)
    placed: list[PlacedPerson] = []
    clearance = max(PERSON_CLEARANCE, cfg.spacing)
    wants_touch = seeds.rng("touch").random() < cfg.touch_pair_prob
    for pid in range(1, n + 1):
        person_seeds = seeds.child("person", pid)
        look = sample_look(person_seeds, body, cfg)
        where = person_seeds.rng("placement")
        poses = person_seeds.child("pose")
        person = None
        wants_pair = bool(placed) and where.random() < cfg.pair_prob
        draw = where.random()
        # Partners come from people who would stand: a pair must not take a would-be sitter
        # or lier (they keep their share of the scene).
        lies = bool(beds) and draw < cfg.lying_prob
        sits = bool(places) and draw < cfg.lying_prob + cfg.sitting_prob
        seeks_touch = wants_touch and bool(placed) and not _touching(placed)
        if wants_pair and not (lies or sits):
            person = try_partner(where, poses, body, look, room, obstacles, placed, pid, cfg,
                                  clearance)
        elif sits and not lies and seeks_touch:
            # Until two touch, a would-be sitter too first tries to join someone with a touch
            # (the seated share, ~45 %, is well over its goal; a lier keeps its bed).
            person = _touch_partner(person_seeds, where, poses, body, look, room, obstacles,
                                    placed, pid, cfg, clearance)
            if person is None:
                person = try_sit(poses, body, look, room, obstacles, placed, places, pid,
                                 clearance)
        elif lies:
            person = try_lie(poses, body, look, room, obstacles, placed, beds, pid, clearance)
            if person is None and places:  # no bed or sofa took them: they sit instead
                person = try_sit(poses, body, look, room, obstacles, placed, places, pid,
                                 clearance)
        elif sits:
            person = try_sit(poses, body, look, room, obstacles, placed, places, pid, clearance)
        near = person is None and where.random() < cfg.near_furniture_prob
        if person is None and seeks_touch and not (sits and not lies):
            # A scene drawn to have a touching pair: until two touch, whoever would stand
            # (on free floor or at furniture) first tries to join someone with a touch.
            person = _touch_partner(person_seeds, where, poses, body, look, room, obstacles,
                                    placed, pid, cfg, clearance)
        if person is None and near:
            person = try_near(where, poses, body, look, room, obstacles, placed, pid, cfg,
                               clearance)
        if person is None:
            person = try_stand(where, poses, body, look, room, obstacles, placed, free_cells,
                                centre, pid, cfg, clearance)
        if person is None:
            if not placed:
                raise PlacementError(f"no room for even one person in a {room.room_type} room "
                                     f"with {room.free_floor.free_area_m2():.1f} m^2 free floor")
            break  # the room is full: fewer people than drawn
        placed.append(person)
    return [p.spec for p in placed]

