"""Placing people: on the floor or on seats, never inside each other, furniture or walls."""

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import interactions as ia
from datagen.people.placement import PlacementError, _count, place_persons
from datagen.recipe import Recipe, recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import FloorGrid, Material, Seat, StaticMesh

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.6)
TOLERANCE = 0.01  # the 1 cm of the people contract


def _points(person):
    return np.concatenate([m.vertices for m in person.meshes]).astype(float)


def _box(name, category, lo, hi):
    box = trimesh.creation.box(bounds=np.array([lo, hi], dtype=float))
    return StaticMesh(name, category, box.vertices.astype(np.float32), box.faces.astype(np.int32),
                      [MAT])


def _furnished_room():
    """A 5 x 4 m room with a sofa (seat + backrest + arms) and a table, and their seats."""
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    sofa = [_box("sofa_seat", "sofa", (-1.0, 1.15, 0.0), (1.0, 1.75, 0.45)),
            _box("sofa_back", "sofa", (-1.0, 1.75, 0.0), (1.0, 1.95, 0.9)),
            _box("sofa_arm_l", "sofa", (-1.2, 1.15, 0.0), (-1.0, 1.95, 0.62)),
            _box("sofa_arm_r", "sofa", (1.0, 1.15, 0.0), (1.2, 1.95, 0.62))]
    table = _box("table", "table", (-0.6, -0.2, 0.0), (0.6, 0.6, 0.75))
    chair = [_box("chair_seat", "chair", (1.6, -0.25, 0.0), (2.05, 0.25, 0.46)),
             _box("chair_back", "chair", (2.05, -0.25, 0.0), (2.15, 0.25, 0.95))]
    room.meshes += sofa + [table] + chair
    grid = room.free_floor
    free = grid.free.copy()
    ys, xs = np.mgrid[0:free.shape[0], 0:free.shape[1]]
    centres = np.stack([xs, ys], -1) * grid.cell + np.asarray(grid.origin) + grid.cell / 2
    for m in room.meshes[6:]:
        lo, hi = m.bounds()
        inside = np.all((centres >= lo[:2] - 0.1) & (centres <= hi[:2] + 0.1), axis=-1)
        free &= ~inside
    room.free_floor = FloorGrid(grid.origin, grid.cell, free)
    room.seats = [Seat("sofa_seat", "sofa", (0.0, 1.45, 0.45), -np.pi / 2, 2.0, 0.6),
                  Seat("chair_seat", "chair", (1.82, 0.0, 0.46), np.pi, 0.45, 0.45)]
    return room


def _inside_furniture(points, mesh: StaticMesh) -> float:
    """Deepest point inside a closed furniture mesh (trimesh containment + distance)."""
    tm = trimesh.Trimesh(mesh.vertices.astype(float), mesh.faces, process=False)
    lo, hi = mesh.bounds()
    near = points[np.all((points > lo) & (points < hi), axis=1)]
    if len(near) == 0:
        return 0.0
    inside = tm.contains(near)
    if not inside.any():
        return 0.0
    return float(trimesh.proximity.closest_point(tm, near[inside])[1].max())


def _check_scene(room, persons, furniture=()):
    pts = [_points(p) for p in persons]
    for p, v in zip(persons, pts):
        assert room.contains(v[:, :2]).all(), f"person {p.id} is in a wall"
        low = v[:, 2].min()
        assert low > -TOLERANCE, f"person {p.id} sunk {-low * 100:.1f} cm into the floor"
        if p.seat is None:
            assert low < TOLERANCE, f"person {p.id} floats {low * 100:.1f} cm"
        for m in furniture:
            depth = _inside_furniture(v, m)
            assert depth <= TOLERANCE, f"person {p.id} is {depth * 100:.1f} cm inside {m.name}"
    for i in range(len(pts)):
        tree = cKDTree(pts[i])
        for j in range(i + 1, len(pts)):
            a, b = persons[i], persons[j]
            if any(c["with"] == b.id for c in a.contacts):
                # A declared touch: closer than 1 cm on purpose, but never deeper than 1 cm
                # inside the other (interactions.contact measures both ways).
                toucher, touched = (b, a) if any(c["with"] == a.id for c in b.contacts
                                                 if c["part"].endswith("_hand")) else (a, b)
                side = next(c["part"] for c in toucher.contacts
                            if c["with"] == touched.id).split("_")[0]
                assert ia.contact(toucher, touched, side)[1] <= ia.MAX_DEPTH_M + 1e-3, \
                    f"persons {a.id} and {b.id} touch too deep"
                continue
            gap, _ = tree.query(pts[j], distance_upper_bound=TOLERANCE)
            assert not np.isfinite(gap).any(), f"persons {i + 1} and {j + 1} interpenetrate"


def _place_six_and_check(seed: int) -> int:
    """One seeded room with six people, checked; returns how many were placed."""
    seeds = Seeds(seed)
    rng = seeds.rng("room")
    room = box_room((rng.uniform(4.5, 7.0), rng.uniform(4.0, 6.0), 2.6), MAT, MAT, MAT,
                    100.0, (1.0, 1.0, 1.0))
    persons = place_persons(Recipe(), room, seeds.child("persons"), body_model(), count=6)
    assert len(persons) == 6
    _check_scene(room, persons)
    return len(persons)


def test_no_interpenetration_in_seeded_scenes_of_six_people():
    # Two rooms here; bench/poses.py checks the same contract over hundreds of default scenes.
    assert sum(_place_six_and_check(seed) for seed in range(2)) == 12


def test_sitters_sit_on_seats_and_nobody_enters_furniture():
    body = body_model()
    recipe = recipe_from_dict({"persons": {"sitting_prob": 0.9}})
    sat = 0
    for seed in range(4):
        room = _furnished_room()
        persons = place_persons(recipe, room, Seeds(seed), body, count=4)
        _check_scene(room, persons, room.meshes[6:])
        for p in persons:
            if p.seat is None or p.activity == "lying":  # lying people name their bed/sofa too
                continue
            sat += 1
            assert p.pose["family"] == "sitting" and p.activity == "sitting"
            seat_z = p.seat["position"][2]
            body_v = p.meshes[0].vertices
            rel = body_v[:, :2] - np.array(p.seat["place"][:2])
            yaw = p.seat["yaw"]
            along = rel @ [np.cos(yaw), np.sin(yaw)]
            across = rel @ [-np.sin(yaw), np.cos(yaw)]
            # Over the seat (sitters slide forward and sit with their legs apart or tucked,
            # so the buttocks need not be over its middle): the lowest point rests on it.
            on_seat = (np.abs(along) < p.seat["depth"] / 2) & (np.abs(across) < 0.25)
            on_seat &= body_v[:, 2] > seat_z - 0.1
            lowest = body_v[on_seat, 2].min()
            assert seat_z - TOLERANCE < lowest < seat_z + 0.03, "buttocks on the seat surface"
            assert np.isclose(p.yaw, p.seat["yaw"])
            # Faces the way the seat faces: the knees are well ahead of the hips along the yaw
            # (the nose may be a little behind them when someone leans back into a sofa).
            knees, hips = p.joints3d[13:15].mean(axis=0), p.joints3d[11:13].mean(axis=0)
            facing = np.array([np.cos(p.yaw), np.sin(p.yaw)])
            assert np.dot(knees[:2] - hips[:2], facing) > 0.2
    assert sat >= 4


def test_standing_people_face_into_the_room_and_spread_out():
    body = body_model()
    room = box_room((6.0, 5.0, 2.7), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    persons = place_persons(Recipe(), room, Seeds(11), body, count=6)
    xy = np.array([p.position for p in persons])
    assert np.ptp(xy, axis=0).min() > 1.0, "spread over the room"
    toward = -xy / np.linalg.norm(xy, axis=1, keepdims=True)
    facing = np.stack([np.cos([p.yaw for p in persons]), np.sin([p.yaw for p in persons])], 1)
    assert np.mean(np.sum(toward * facing, axis=1)) > 0.3


def test_count_prior_and_full_rooms():
    rng = np.random.default_rng(0)
    counts = [_count(rng, 1, 8, 5.0) for _ in range(2000)]
    assert min(counts) >= 1 and max(counts) <= 8 and 4.5 < np.mean(counts) < 5.5
    tiny = box_room((0.4, 0.4, 2.5), MAT, MAT, MAT, 50.0, (1.0, 1.0, 1.0))
    with pytest.raises(PlacementError, match="no room for even one person"):
        place_persons(Recipe(), tiny, Seeds(0), body_model(), count=2)


def _long_haired_look(body, recipe):
    """A look whose hair has strands, no hat, and shoes (seeds tried in order)."""
    from datagen.people import hair as hr
    from datagen.people.person import sample_look

    for seed in range(80):
        look = sample_look(Seeds(seed).child("person", 1), body, recipe.persons)
        if (hr.hair_cut(look.hair.style).strands and look.headwear.hat is None
                and look.hair.style.startswith("long")
                and any(g.sole is not None for g in look.garments)):
            return look
    raise AssertionError("no long-haired look with shoes and without a hat in 80 seeds")


def test_what_a_sitter_is_tested_in_before_dressing_is_what_it_is_dressed_in(monkeypatch):
    """:func:`person.undraped` is the bare body with the hair and the shoes the dressed person
    wears, up to the dressed person's z shift, each built once for both."""
    from datagen.people import garments as gm
    from datagen.people import hair as hr
    from datagen.people.person import dress_body, library_body, undraped

    body = body_model()
    recipe = recipe_from_dict({"persons": {"sitting_prob": 1.0}})
    look = _long_haired_look(body, recipe)
    built = []
    build_hair, build_garment = hr.build_hair, gm.build_garment
    monkeypatch.setattr(hr, "build_hair",
                        lambda *a, **k: built.append("hair") or build_hair(*a, **k))
    monkeypatch.setattr(gm, "build_garment",
                        lambda *a, **k: built.append(a[0].kind) or build_garment(*a, **k))
    bare = library_body(body, look, "sitting", np.random.default_rng(0))
    before = undraped(body, bare)
    dressed = dress_body(body, bare)
    assert sorted(built) == sorted(["hair", *(g.kind for g in look.garments)])
    dz = float(np.median(dressed.meshes[0].vertices[:, 2] - before.meshes[0].vertices[:, 2]))
    tried = {m.name: m.vertices for m in before.meshes[1:]}
    worn = {m.name: m.vertices for m in dressed.meshes if m.name in tried}
    assert "shoes" in tried and any(m.role == "hair" for m in before.meshes)
    assert worn.keys() == tried.keys()
    for name, v in tried.items():
        assert np.abs(worn[name] - v - np.array([0.0, 0.0, dz])).max() < 1e-5


def _hair_through_walls(body, bare):
    """:func:`person.undraped` with hair reaching out of the room wherever the person is."""
    import dataclasses

    from datagen.people.person import undraped

    local = undraped(body, bare)
    out = local.meshes[0]
    return dataclasses.replace(local, meshes=[*local.meshes, dataclasses.replace(
        out, role="hair", name="hair", vertices=out.vertices * np.float32(20.0))])


def test_a_sitter_whose_hair_or_shoes_cannot_sit_is_not_dressed(monkeypatch):
    """Where the bare body with its hair and shoes (:func:`person.undraped`) fits at no slide
    of the seat, the sitter is turned away before it is dressed (the dressed sitter wears
    them there)."""
    from datagen.people import collide, seating
    from datagen.people.collide import furniture_obstacles

    body = body_model()
    recipe = recipe_from_dict({"persons": {"sitting_prob": 1.0}})
    look = _long_haired_look(body, recipe)
    dressed = []
    dress_body = collide.dress_body
    monkeypatch.setattr(collide, "dress_body",
                        lambda body, bare: dressed.append(1) or dress_body(body, bare))

    def sit():
        room = _furnished_room()
        places = seating.seat_places(room)
        return seating.try_sit(Seeds(0).child("pose"), body, look, room,
                               furniture_obstacles(room), [], places, 1, 0.05)

    assert sit() is not None and len(dressed) == 1
    dressed.clear()

    monkeypatch.setattr(seating, "undraped", _hair_through_walls)
    assert sit() is None
    assert dressed == []


def test_a_sitter_at_a_table_whose_hair_or_shoes_cannot_sit_is_not_dressed(monkeypatch):
    """The sitter with its hands on a table is tested with its hair and shoes
    (:func:`person.undraped`) at each step back before it is dressed: where they fit at none,
    it is not dressed (before, it was, ~0.4 s, and then turned away)."""
    from datagen.people import collide, seating
    from datagen.people.collide import furniture_obstacles

    body = body_model()
    recipe = recipe_from_dict({"persons": {"sitting_prob": 1.0}})
    look = _long_haired_look(body, recipe)

    def sit(seed: int):
        # A chair facing a dining table's top, close enough for the hands to rest on it.
        room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
        room.meshes += [_box("table", "dining_table", (-0.6, -0.4, 0.7), (0.6, 0.4, 0.75)),
                        _box("chair_seat", "chair", (0.75, -0.22, 0.0), (1.2, 0.22, 0.46)),
                        _box("chair_back", "chair", (1.2, -0.22, 0.0), (1.3, 0.22, 0.95))]
        room.seats = [Seat("chair_seat", "chair", (0.97, 0.0, 0.46), np.pi, 0.44, 0.45)]
        return seating.try_sit(Seeds(seed).child("pose"), body, look, room,
                               furniture_obstacles(room), [], seating.seat_places(room), 1,
                               0.05)

    on_table = []
    hands_on_table = seating.hands_on_table
    monkeypatch.setattr(seating, "hands_on_table",
                        lambda *a: on_table.append(hands_on_table(*a)) or on_table[-1])
    # The first pose seed whose sitter rests a hand on the top (about half do).
    seed = next((seed for seed in range(10) if (seated := sit(seed)) is not None
                 and any(c["with"] == "table" for c in seated.spec.contacts)), None)
    assert seed is not None
    dressed, on_table[:] = [], []
    dress_body = collide.dress_body
    monkeypatch.setattr(collide, "dress_body",
                        lambda body, bare: dressed.append(1) or dress_body(body, bare))

    monkeypatch.setattr(seating, "undraped", _hair_through_walls)
    assert sit(seed) is None
    assert on_table and not any(on_table) and dressed == []
