"""People doing things with furniture: lying on beds and sofas, resting on the surface (a touch,
not a float) and never inside it (mesh-level)."""

from __future__ import annotations

import numpy as np
import trimesh

from datagen.humans import body_model
from datagen.people.placement import lying_places, place_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import FloorGrid, Material, Seat, StaticMesh

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)
TOLERANCE = 0.011  # the placement's furniture tolerance (1 cm) plus float slack


def _box(name, category, lo, hi):
    box = trimesh.creation.box(bounds=np.array([lo, hi], dtype=float))
    return StaticMesh(name, category, box.vertices.astype(np.float32), box.faces.astype(np.int32),
                      [MAT])


def _bedroom():
    """A 5 x 4 m room with a double bed (frame + mattress + headboard at +y) and its two edge
    seats, and free floor around it."""
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    bed = _box("bed", "bed", (-0.8, -0.4, 0.0), (0.8, 1.7, 0.55))
    headboard = _box("bed_head", "bed", (-0.8, 1.7, 0.0), (0.8, 1.8, 1.1))
    room.meshes += [bed, headboard]
    # One mesh per bed in the rooms engine: merge so the seat names one object.
    merged = trimesh.util.concatenate([trimesh.Trimesh(m.vertices, m.faces) for m in (bed, headboard)])
    room.meshes[-2:] = [StaticMesh("bed", "bed", merged.vertices.astype(np.float32),
                                   merged.faces.astype(np.int32), [MAT])]
    grid = room.free_floor
    ys, xs = np.mgrid[0:grid.free.shape[0], 0:grid.free.shape[1]]
    centres = np.stack([xs, ys], -1) * grid.cell + np.asarray(grid.origin) + grid.cell / 2
    inside = np.all((centres >= np.array([-0.9, -0.5])) & (centres <= np.array([0.9, 1.9])), axis=-1)
    room.free_floor = FloorGrid(grid.origin, grid.cell, grid.free & ~inside)
    room.seats = [Seat("bed", "bed", (sx * 0.575, 0.2, 0.55), 0.0 if sx > 0 else np.pi,
                       0.8, 0.45) for sx in (1, -1)]
    return room


def _deepest_inside(points: np.ndarray, mesh: StaticMesh) -> float:
    tm = trimesh.Trimesh(np.asarray(mesh.vertices, float), mesh.faces, process=False)
    lo, hi = mesh.bounds()
    near = points[np.all((points > lo) & (points < hi), axis=1)]
    if len(near) == 0:
        return 0.0
    inside = tm.contains(near)
    return float(trimesh.proximity.closest_point(tm, near[inside])[1].max()) if inside.any() else 0.0


def test_bed_lying_place_finds_the_head_end_and_the_mattress_centre():
    # The 1.6 m double bed holds two liers, one on each half.
    places = lying_places(_bedroom())
    assert len(places) == 2
    for place in places:
        assert place.category == "bed"
        np.testing.assert_allclose(place.head, [0.0, 1.0], atol=1e-9)  # the headboard is at +y
        assert abs(place.centre[1] - 0.7) < 0.06
        assert abs(place.length - 2.2) < 1e-3
        # Each centred on its half, its front towards that half's edge.
        assert abs(abs(place.centre[0]) - 0.4) < 1e-6
        assert np.sign(place.front[0]) == np.sign(place.centre[0])
    assert sorted(np.sign(p.centre[0]) for p in places) == [-1.0, 1.0]


def test_people_lie_on_the_bed_resting_on_it():
    room = _bedroom()
    recipe = recipe_from_dict({"persons": {"lying_prob": 1.0, "sitting_prob": 0.0}})
    (person,) = place_persons(recipe, room, Seeds(5).child("persons"), body_model(), count=1)
    assert person.activity == "lying"
    assert person.contacts == [{"with": "bed", "part": "back"}]
    assert person.seat["object"] == "bed" and person.seat["lying"]
    body = person.meshes[0].vertices.astype(float)
    everything = np.concatenate([m.vertices for m in person.meshes]).astype(float)
    # On the mattress (top at 0.55), within its outline, resting: the lowest point within 1 cm
    # of the top, nothing inside the bed beyond the tolerance.
    assert abs(everything[:, 2].min() - 0.55) <= TOLERANCE
    assert np.all(np.abs(body[:, 0]) < 0.8 + 0.05)
    assert _deepest_inside(everything, room.meshes[-1]) <= TOLERANCE
    # Lying: the body's long axis is horizontal, along the bed, the head towards the headboard.
    extent = np.ptp(body, axis=0)
    assert extent[1] > 2.5 * extent[2]
    assert person.joints3d[0, 1] > person.joints3d[15:17, 1].mean()  # nose beyond the ankles


def test_no_lying_place_means_nobody_lies():
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    recipe = recipe_from_dict({"persons": {"lying_prob": 1.0, "sitting_prob": 0.0}})
    persons = place_persons(recipe, room, Seeds(6).child("persons"), body_model(), count=2)
    assert all(p.activity != "lying" or not p.seat for p in persons)


def _kitchen():
    """A 5 x 4 m room with a counter along the +y wall and free floor in front of it."""
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    room.meshes.append(_box("counter", "kitchen_counter", (-1.5, 1.4, 0.0), (1.5, 2.0, 0.9)))
    grid = room.free_floor
    ys, xs = np.mgrid[0:grid.free.shape[0], 0:grid.free.shape[1]]
    centres = np.stack([xs, ys], -1) * grid.cell + np.asarray(grid.origin) + grid.cell / 2
    room.free_floor = FloorGrid(grid.origin, grid.cell, grid.free & (centres[..., 1] < 1.3))
    return room


def test_people_stand_at_counters_and_lean_on_walls():
    room = _kitchen()
    recipe = recipe_from_dict({"persons": {"sitting_prob": 0.0, "lying_prob": 0.0,
                                           "near_furniture_prob": 1.0, "pair_prob": 0.0}})
    persons = place_persons(recipe, room, Seeds(8).child("persons"), body_model(), count=4)
    assert len(persons) == 4
    counter = room.meshes[-1]
    kinds = set()
    for p in persons:
        pts = np.concatenate([m.vertices for m in p.meshes]).astype(float)
        assert _deepest_inside(pts, counter) <= TOLERANCE
        assert abs(pts[:, 2].min()) <= TOLERANCE  # on the floor
        assert room.contains(pts[:, :2]).all()
        lo, hi = counter.bounds()
        d = np.maximum(np.maximum(lo - pts, pts - hi), 0.0)
        counter_gap = float(np.linalg.norm(d, axis=1).min())
        if p.activity == "leaning":
            kinds.add("wall")
            assert p.contacts and p.contacts[0]["with"] == "wall"
        elif counter_gap <= 0.10:
            kinds.add("counter")
            if p.contacts:
                assert p.contacts[0]["with"] == "counter" and counter_gap <= 0.012
    assert kinds == {"wall", "counter"}


def _dining():
    """A table with one chair facing it (from +x), free floor elsewhere."""
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    legs = [_box(f"table_leg{k}", "dining_table", (x - 0.03, y - 0.03, 0.0), (x + 0.03, y + 0.03, 0.72))
            for k, (x, y) in enumerate([(-0.45, -0.35), (-0.45, 0.35), (0.4, -0.35), (0.4, 0.35)])]
    room.meshes += legs + [
                    _box("table", "dining_table", (-0.5, -0.4, 0.72), (0.45, 0.4, 0.75)),
                    _box("chair_seat", "chair", (0.62, -0.22, 0.0), (1.07, 0.22, 0.46)),
                    _box("chair_back", "chair", (1.07, -0.22, 0.0), (1.13, 0.22, 0.95))]
    grid = room.free_floor
    ys, xs = np.mgrid[0:grid.free.shape[0], 0:grid.free.shape[1]]
    centres = np.stack([xs, ys], -1) * grid.cell + np.asarray(grid.origin) + grid.cell / 2
    inside = np.all((centres >= np.array([-0.6, -0.5])) & (centres <= np.array([1.25, 0.5])), -1)
    room.free_floor = FloorGrid(grid.origin, grid.cell, grid.free & ~inside)
    room.seats = [Seat("chair_seat", "chair", (0.845, 0.0, 0.46), np.pi, 0.45, 0.45)]
    return room


def test_sitters_at_a_table_rest_their_hands_on_it():
    room = _dining()
    recipe = recipe_from_dict({"persons": {"sitting_prob": 1.0, "lying_prob": 0.0,
                                           "pair_prob": 0.0}})
    found = None
    for seed in range(8):  # many composed sitting poses do not fit a dining chair at all
        (person,) = place_persons(recipe, room, Seeds(seed).child("persons"), body_model(),
                                  count=1)
        if person.activity == "sitting" and person.contacts:
            found = person
            break
    assert found is not None, "no sitter rested their hands on the table in 8 seeds"
    resting = {c["part"] for c in found.contacts}
    assert resting and resting <= {"left_hand", "right_hand"}
    assert all(c["with"] == "table" for c in found.contacts)
    table = next(m for m in room.meshes if m.name == "table")
    everything = np.concatenate([m.vertices for m in found.meshes]).astype(float)
    assert _deepest_inside(everything, table) <= TOLERANCE
    body = np.asarray(found.meshes[0].vertices, float)
    over_top = body[np.all((body[:, :2] >= [-0.5, -0.4]) & (body[:, :2] <= [0.45, 0.4]), axis=1)]
    assert over_top[:, 2].min() - 0.75 <= 0.012  # something of the body touches the top
    top = 0.75
    from datagen.people.interactions import palm_centre

    for side in (part.split("_")[0] for part in resting):  # just above the top, over it
        palm = palm_centre(found.joints3d, side)
        assert 0.0 < palm[2] - top < 0.10
        assert palm[0] <= 0.45


def _bench_room(height: float):
    """A room with one bench ``height`` m high near the +x wall, its seat facing -x, and a
    recipe in which one adult sits."""
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    room.meshes.append(_box("bench", "bench", (1.5, -0.5, 0.0), (1.9, 0.5, height)))
    room.seats = [Seat("bench", "bench", (1.7, 0.0, height), np.pi, 0.9, 0.4)]
    recipe = recipe_from_dict({"persons": {"sitting_prob": 1.0, "lying_prob": 0.0,
                                           "pair_prob": 0.0, "age_mix": {"adult": 1.0}}})
    return room, recipe


def test_a_sitter_on_a_low_seat_opens_the_knees_to_keep_the_feet_on_the_floor():
    """A 34 cm bench near the +x wall, its sitter facing -x: buttocks on the seat, the feet
    at the floor (not through it), the knees opened from the drawn pose to get there."""
    room, recipe = _bench_room(0.34)
    # A look in shoes (their soles lift the feet), trousers and a jacket.
    (person,) = place_persons(recipe, room, Seeds(9).child("persons"), body_model(), count=1)
    assert person.activity == "sitting" and person.seat["object"] == "bench"
    everything = np.concatenate([m.vertices for m in person.meshes]).astype(float)
    body = np.asarray(person.meshes[0].vertices, float)
    assert -TOLERANCE < everything[:, 2].min() < 0.03  # the feet (soles) at the floor
    over = body[body[:, 0] > 1.5]
    assert 0.34 - TOLERANCE < over[:, 2].min() < 0.34 + 0.03  # resting on the seat
    assert _deepest_inside(everything, room.meshes[-1]) <= TOLERANCE


def test_every_chair_round_a_dining_table_faces_it():
    """Chairs at the table's ends as well as along its sides face the table (a sitter faces
    the way its chair does): an end chair once faced away."""
    import shapely

    from datagen.rooms import furniture as fu
    from datagen.rooms.placement import Occupancy
    from datagen.rooms.programs import Furnishing, table_with_chairs

    ends = 0
    for seed in range(4):
        occupancy = Occupancy(shapely.box(-3.0, -2.5, 3.0, 2.5), [], [], "r0_")
        ctx = Furnishing(occupancy, Seeds(seed).child("furniture"),
                         fu.Style.sample(np.random.default_rng(seed)), 0.5, 2.6, 60.0)
        table, *chairs = table_with_chairs(ctx, max_len=2.4, n_min=2)
        along = np.array([np.cos(table.facing - np.pi / 2), np.sin(table.facing - np.pi / 2)])
        for chair in chairs:
            facing = np.array([np.cos(chair.facing), np.sin(chair.facing)])
            ahead = [shapely.Point(np.array([chair.x, chair.y]) + t * facing)
                     for t in np.arange(0.3, 0.95, 0.05)]
            assert any(table.footprint.contains(p) for p in ahead), chair.facing
            to_table = np.array([table.x - chair.x, table.y - chair.y])
            ends += abs(to_table @ along) > 0.8 * np.linalg.norm(to_table)
    assert ends > 0  # some table had a chair at an end


def test_cloth_pressed_onto_a_seat_is_lifted_onto_it_and_a_bag_is_put_down():
    """A garment's vertices up to 5 cm under a seat's top inside it go onto the top; deeper
    ones, an accessory's, those beside the seat and those the lift would put inside the
    wearer (a thigh lower than the top at the seat's front) stay (they are collisions); a
    sitter's bag is put down."""
    import dataclasses
    from types import SimpleNamespace

    from datagen.people.collide import furniture_obstacles
    from datagen.people.person import sample_look
    from datagen.people.seating import CLOTH_ON_TOP_M, bag_put_down, cloth_onto
    from datagen.spec import MeshPart

    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 100.0, (1.0, 1.0, 1.0))
    room.meshes.append(_box("bench", "bench", (-0.5, -0.2, 0.0), (0.5, 0.2, 0.45)))
    (seat,) = furniture_obstacles(room)
    points = np.array([[0.0, 0.0, 0.43], [0.1, 0.05, 0.41], [0.0, 0.0, 0.30], [0.0, 0.5, 0.43]])
    faces = np.zeros((1, 3), np.int32)
    cloth = MeshPart("garment", points.astype(np.float32), faces, name="trousers")
    bag = MeshPart("accessory", points.astype(np.float32), faces, name="shoulderbag")
    # The wearer's thigh over the second point only, its underside 1 mm under the top.
    import trimesh
    thigh = trimesh.creation.box(bounds=[(0.05, -0.3, 0.449), (0.3, 0.3, 0.7)])
    body = MeshPart("body", np.asarray(thigh.vertices, np.float32),
                    np.asarray(thigh.faces, np.int32), name="body")
    spec = SimpleNamespace(meshes=[body, cloth, bag])
    assert cloth_onto(spec, seat, 0.45, 0.05) == 1
    np.testing.assert_allclose(cloth.vertices[0, 2], 0.45 + CLOTH_ON_TOP_M, atol=1e-6)
    np.testing.assert_allclose(cloth.vertices[1:], points[1:], atol=1e-6)
    np.testing.assert_allclose(bag.vertices, points, atol=1e-6)
    recipe = recipe_from_dict({})
    look = sample_look(Seeds(0).child("p"), body_model(), recipe.persons)
    look = dataclasses.replace(look, bag=look.bag or object())
    assert bag_put_down(look).bag is None


def test_a_sitters_feet_come_down_to_the_floor_where_the_shins_can_reach_it():
    """On a 47 cm bench the drawn legs (reaching forward, tucked back) often leave the feet in
    the air; the knees turn the shins towards upright until the soles are at the floor, unless
    even an upright shin leaves the foot in the air (short legs on a high seat: it hangs)."""
    from datagen.people.seating import FEET_FLOAT_M

    room, recipe = _bench_room(0.47)
    # Seeds 0, 3 and 13 leave a foot in the air without the knees turned (checked).
    for seed in (0, 1, 2, 3, 4, 6, 13):
        (person,) = place_persons(recipe, room, Seeds(seed).child("persons"), body_model(),
                                  count=1)
        assert person.activity == "sitting"
        lowest = min(float(np.asarray(m.vertices)[:, 2].min()) for m in person.meshes)
        j = np.asarray(person.joints3d, float)
        hip, knee, ankle = (11, 13, 15) if j[15, 2] <= j[16, 2] else (12, 14, 16)
        # How much lower the foot would come with its shin as upright as the knee can turn it
        # (in the plane of thigh and shin: a leg splayed at the hip keeps its shin's lean
        # aside): where even that leaves it floating, the legs are too short for the seat and
        # the foot hangs.
        thigh, shin = j[knee] - j[hip], j[ankle] - j[knee]
        hinge = np.cross(thigh, shin)
        hinge /= np.linalg.norm(hinge)
        down = np.array([0.0, 0.0, -1.0])
        lowest_reach = np.linalg.norm(shin) * np.linalg.norm(down - np.dot(down, hinge) * hinge)
        gain = lowest_reach - (j[knee, 2] - j[ankle, 2])
        assert lowest < FEET_FLOAT_M + TOLERANCE or lowest - gain > FEET_FLOAT_M + TOLERANCE, \
            (seed, lowest, gain)
