"""Camera rigs: every camera inside the room, clear of furniture and people, seeing someone."""

import numpy as np
import pytest

from datagen.cameras import (
    CLOSE_PERSON_CLEARANCE_M,
    CameraPlacementError,
    FreeSpace,
    WallTriangles,
    keypoints_in_frame,
    place_cameras,
    segments_hit_boxes,
)
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.spec import Material, PersonSpec, StaticMesh

GREY = Material(base_color=(0.5, 0.5, 0.5), noise_color=(0.4, 0.4, 0.4), noise_scale_m=0.2,
                roughness=0.5)


def stick_person(pid: int, x: float, y: float) -> PersonSpec:
    """23 COCO-like keypoints of a 1.7 m person standing at (x, y): a thin column of points."""
    rng = np.random.default_rng(pid)
    z = np.linspace(0.08, 1.7, 23)[::-1]
    xy = np.array([x, y]) + rng.uniform(-0.15, 0.15, size=(23, 2))
    return PersonSpec(id=pid, phenotype={}, pose_source="test", position=(x, y), yaw=0.0,
                      joints3d=np.column_stack([xy, z]), meshes=[], skin_color=(0.8, 0.6, 0.5),
                      footprint_radius=0.3)


def box_mesh(name: str, lo, hi) -> StaticMesh:
    import trimesh

    box = trimesh.creation.box(bounds=np.array([lo, hi], dtype=float))
    return StaticMesh(name=name, category="wardrobe", vertices=box.vertices, faces=box.faces,
                      materials=[GREY])


def room_with(*meshes: StaticMesh, size=(6.0, 5.0, 2.8)):
    room = box_room(size, GREY, GREY, GREY, 100.0, (1.0, 1.0, 1.0))
    room.meshes.extend(meshes)
    return room


def cameras_cfg(**kw):
    return recipe_from_dict({"cameras": kw}).cameras


def check_constraints(cfg, room, persons, cams):
    space = FreeSpace(room, persons, cfg.clearance_m)
    for cam in cams:
        eye = cam.cam2world[:3, 3]
        assert room.contains(eye[None, :2], margin=cfg.clearance_m)[0]
        assert cfg.clearance_m <= eye[2] <= room.height - cfg.clearance_m
        for _, lo, hi in room.obstacles():
            if (hi - lo).min() > 0.05:  # furniture, not a flat wall quad
                assert not np.all((eye >= lo) & (eye <= hi)), "camera inside an object"
        aim, _, pid = cam.aim.partition(":")
        close = aim in ("face", "hand", "torso")
        for p in persons:
            if close:  # a close view keeps clear of the person's points, not its footprint
                assert np.linalg.norm(p.joints3d - eye, axis=1).min() >= CLOSE_PERSON_CLEARANCE_M
            else:
                assert np.linalg.norm(eye[:2] - np.asarray(p.position)) > p.footprint_radius
        R = cam.cam2world[:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-9)
        hfov = np.rad2deg(2 * np.arctan(cam.width / 2 / cam.K[0, 0]))
        assert cfg.hfov_deg[0] - 1e-6 <= hfov <= cfg.hfov_deg[1] + 1e-6
        assert abs(cam.K[0, 2] - (cam.width - 1) / 2) <= 3 * cfg.principal_jitter * cam.width
        if close:
            target = next(p for p in persons if p.id == int(pid))
            distance = np.linalg.norm(target.joints3d - eye, axis=1).min()
            assert distance <= cfg.close_distance[1] + 0.3
            seen = {"face": [0, 1, 2, 3, 4], "hand": [9, 10], "torso": [5, 6, 11, 12]}[aim]
            in_frame = keypoints_in_frame(cam, target.joints3d[seen])
            assert in_frame.all() if aim != "hand" else in_frame.any()
            continue
        assert space.sees_a_person(cam, cfg.min_keypoints_in_frame)
        best = max(keypoints_in_frame(cam, p.joints3d).mean() for p in persons)
        assert best >= cfg.min_keypoints_in_frame


@pytest.mark.parametrize("rig", ["arc", "ring", "free", "video"])
@pytest.mark.parametrize("seed", range(6))
def test_every_rig_meets_its_constraints_in_a_furnished_room(rig, seed):
    cfg = cameras_cfg(rigs={rig: 1.0}, views=6)
    room = room_with(box_mesh("wardrobe", (2.3, -1.0, 0.0), (3.0, 1.0, 2.0)),
                     box_mesh("table", (-1.0, -0.6, 0.0), (-0.2, 0.2, 0.75)))
    persons = [stick_person(1, 0.8, 0.8), stick_person(2, -1.5, 1.2), stick_person(3, 0.5, -1.5)]
    rng = np.random.default_rng(seed)
    name, cams = place_cameras(cfg, room, persons, rng)
    assert name == rig
    if rig == "video":
        assert cfg.video_frames[0] <= len(cams) <= cfg.video_frames[1]
    else:
        assert len(cams) == cfg.views
    check_constraints(cfg, room, persons, cams)


def test_video_frames_are_a_smooth_trajectory_with_one_camera():
    cfg = cameras_cfg(rigs={"video": 1.0}, video_frames=[12, 12])
    persons = [stick_person(1, 0.0, 0.0)]
    _, cams = place_cameras(cfg, room_with(), persons, np.random.default_rng(3))
    eyes = np.array([c.cam2world[:3, 3] for c in cams])
    steps = np.linalg.norm(np.diff(eyes, axis=0), axis=1)
    assert steps.max() <= cfg.video_speed_mps[1] / 30.0 + 0.01  # 30 fps, plus the height bob
    assert steps.min() > 0.0
    accel = np.linalg.norm(np.diff(eyes, n=2, axis=0), axis=1)
    assert accel.max() < 0.01, "no jumps: the second difference of the path stays small"
    forward = np.array([c.cam2world[:3, 2] for c in cams])
    assert (np.sum(forward[1:] * forward[:-1], axis=1) > np.cos(np.deg2rad(3))).all()
    assert [c.frame for c in cams] == list(range(12))
    assert all(np.array_equal(c.K, cams[0].K) for c in cams)


def test_same_generator_state_same_cameras():
    cfg = cameras_cfg()
    persons = [stick_person(1, 0.0, 0.5), stick_person(2, 1.0, -1.0)]
    a = place_cameras(cfg, room_with(), persons, np.random.default_rng(11))
    b = place_cameras(cfg, room_with(), persons, np.random.default_rng(11))
    assert a[0] == b[0]
    for ca, cb in zip(a[1], b[1]):
        np.testing.assert_array_equal(ca.cam2world, cb.cam2world)
        np.testing.assert_array_equal(ca.K, cb.K)


def test_segment_box_occlusion_known_cases():
    lo, hi = np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 1.0, 1.0]])
    start = np.array([-1.0, 0.5, 0.5])
    ends = np.array([
        [2.0, 0.5, 0.5],    # straight through
        [-0.5, 0.5, 0.5],   # stops before the box
        [0.0, 0.5, 0.5],    # ends on its face: a keypoint resting on the box is visible
        [2.0, 0.5, 2.5],    # passes over it
        [2.0, 2.5, 0.5],    # diagonal that misses the corner
        [2.0, 0.5, 0.9],    # grazes in through the top half
    ])
    np.testing.assert_array_equal(segments_hit_boxes(start, ends, lo, hi),
                                  [True, False, False, False, False, True])


def test_a_box_holding_the_point_hides_it_only_from_below():
    # A bed 0.5 m high with a lier's keypoint 0.2 m above the mattress but inside the bed's box
    # (its headboard makes the box 1.0 m high).
    lo, hi = np.array([[0.0, 0.0, 0.0]]), np.array([[2.0, 1.6, 1.0]])
    point = np.array([[1.0, 0.8, 0.7]])
    above = np.array([3.0, 0.8, 2.0])  # a camera looking down onto the bed
    under = np.array([3.0, 0.8, 0.3])  # one looking in through the mattress's side
    assert segments_hit_boxes(above, point, lo, hi)[0]  # the whole box counts
    assert not segments_hit_boxes(above, point, lo, hi, holding_margin=0.05)[0]
    # Seen from the side at mattress height, the box under the point still hides it.
    low_point = np.array([[1.0, 0.8, 0.52]])
    assert segments_hit_boxes(under, low_point, lo, hi, holding_margin=0.05)[0]
    # A box that does not hold the point blocks it whole.
    far = np.array([[5.0, 0.8, 0.7]])
    assert segments_hit_boxes(np.array([-1.0, 0.8, 0.7]), far, lo, hi, holding_margin=0.05)[0]


def test_a_person_hidden_behind_a_wardrobe_is_not_seen():
    persons = [stick_person(1, 2.0, 0.0)]
    wall = box_mesh("wardrobe", (1.0, -2.5, 0.0), (1.5, 2.5, 2.5))  # spans the room's width
    space = FreeSpace(room_with(wall), persons, 0.25)
    eye = np.array([-1.0, 0.0, 1.2])
    assert not space.unoccluded(eye, persons[0].joints3d).any()
    space_open = FreeSpace(room_with(), persons, 0.25)
    assert space_open.unoccluded(eye, persons[0].joints3d).all()
    # A narrow room cut by a full-width cupboard: the only places a camera may stand (away
    # from the person) are behind the cupboard.
    cut = room_with(box_mesh("cupboard", (-0.8, 1.1, 0.0), (0.8, 1.2, 2.5)), size=(1.6, 5.0, 2.8))
    with pytest.raises(CameraPlacementError, match="sees a person"):
        place_cameras(cameras_cfg(rigs={"free": 1.0}), cut, [stick_person(1, 0.0, 1.9)],
                      np.random.default_rng(0))


def test_wall_triangles_distance_and_sight_lines():
    # One wall quad in the plane x = 1 over y in [-1, 1], z in [0, 2].
    quad = StaticMesh(name="w", category="wall", materials=[GREY], faces=np.array([[0, 1, 2],
                      [0, 2, 3]]), vertices=np.array([[1.0, -1, 0], [1, 1, 0], [1, 1, 2],
                                                      [1, -1, 2]]))
    walls = WallTriangles([quad])
    assert walls.within(np.array([0.8, 0.0, 1.0]), 0.25)  # 0.2 m in front of its face
    assert not walls.within(np.array([0.7, 0.0, 1.0]), 0.25)
    assert walls.within(np.array([0.9, 1.1, 1.0]), 0.2)  # beside its edge: sqrt(0.02)
    assert not walls.within(np.array([0.8, 1.2, 1.0]), 0.25)  # off its corner edge: 0.283
    eye = np.array([0.0, 0.0, 1.0])
    ends = np.array([[2.0, 0.0, 1.0],  # through the wall
                     [2.0, 0.0, 3.5],  # over its top
                     [1.0, 0.5, 1.0],  # a point on its face is seen
                     [0.5, 0.0, 1.0]])  # short of it
    assert walls.blocks(eye, ends).tolist() == [True, False, False, False]


def test_a_rig_that_cannot_be_placed_gives_way_to_the_recipes_other_rigs():
    # A 2.5 m square room holds no camera 1.5 m or more from its centre: no arc at 3-4 m.
    room = room_with(size=(2.5, 2.5, 2.8))
    persons = [stick_person(1, 0.0, 0.0)]
    with pytest.raises(CameraPlacementError, match="arc rig"):
        place_cameras(cameras_cfg(rigs={"arc": 1.0}, distance=[3.0, 4.0]), room, persons,
                      np.random.default_rng(0))
    cfg = cameras_cfg(rigs={"arc": 0.999, "free": 0.001}, distance=[3.0, 4.0])
    rig, cams = place_cameras(cfg, room, persons, np.random.default_rng(0))
    assert rig == "free" and len(cams) == cfg.views
    check_constraints(cfg, room, persons, cams)


def test_unknown_rig_and_bad_ranges_are_recipe_errors():
    from datagen.recipe import RecipeError

    with pytest.raises(RecipeError, match=r"recipe.cameras.rigs.dolly: unknown name"):
        cameras_cfg(rigs={"dolly": 1.0})
    with pytest.raises(RecipeError, match=r"recipe.cameras.video_frames"):
        cameras_cfg(video_frames=[30, 5])
    with pytest.raises(RecipeError, match=r"recipe.cameras.rigs: at least one weight"):
        cameras_cfg(rigs={"arc": 0.0})


def test_close_views_aim_at_faces_and_hands_and_rarely_cut_the_face():
    from datagen.cameras import head_framing

    cfg = cameras_cfg(rigs={"free": 1.0}, views=8, close_prob=1.0, face_cut_prob=0.0)
    persons = [stick_person(1, 0.8, 0.8), stick_person(2, -1.5, 1.2)]
    aims, cuts = [], 0
    for seed in range(6):
        _, cams = place_cameras(cfg, room_with(), persons, np.random.default_rng(seed))
        for cam in cams:
            aim, _, pid = cam.aim.partition(":")
            aims.append(aim)
            target = next(p for p in persons if p.id == int(pid))
            cuts += head_framing(cam, target.joints3d) == "cut"
    assert {"face", "hand", "torso"} <= set(aims)
    assert cuts == 0  # face_cut_prob 0: no close view cuts its person's head


def test_mixed_rigs_split_the_views_by_weight():
    from datagen.cameras import rig_shares

    assert rig_shares({"arc": 0.3, "ring": 0.2, "free": 0.35, "video": 0.15}, 52) == \
        {"arc": 16, "free": 18, "ring": 10, "video": 8}
    assert sum(rig_shares({"arc": 1.0, "video": 0.01}, 7).values()) == 7
    assert "video" not in rig_shares({"arc": 1.0, "video": 0.1}, 10)  # 1 frame is no video
    cfg = cameras_cfg(views=12, mix_rigs=True, rigs={"arc": 1.0, "free": 1.0, "video": 1.0},
                      video_frames=[2, 2])
    room = room_with(box_mesh("table", (-1.0, -0.6, 0.0), (-0.2, 0.2, 0.75)))
    persons = [stick_person(1, 0.8, 0.8), stick_person(2, -1.5, 1.2)]
    name, cams = place_cameras(cfg, room, persons, np.random.default_rng(0))
    assert name == "mixed"
    assert [c.name for c in cams] == [f"v{k:02d}" for k in range(12)]
    assert [c.rig for c in cams].count("video") == 4
    assert [c.frame for c in cams if c.rig == "video"] == [0, 1, 2, 3]
    check_constraints(cfg, room, persons, cams)


def test_the_paper_recipe_loads():
    from pathlib import Path

    from datagen.recipe import load_recipe

    recipe = load_recipe(Path(__file__).parents[1] / "manifests" / "hamst3r.yaml")
    assert (recipe.cameras.width, recipe.cameras.height, recipe.cameras.views) == (518, 392, 52)
    assert recipe.cameras.mix_rigs and recipe.persons.count_mode == 5.0
