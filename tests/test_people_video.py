"""People who move over the frames of a video rig (datagen/people/animation.py): a clip per
person, checked per frame, and per-frame exact passes in the Blender backend."""

import dataclasses

import numpy as np
import pytest

from datagen.cameras import place_cameras
from datagen.humans import body_model
from datagen.people.animation import CAMERA_CLEARANCE_M, animate_persons
from datagen.people.collide import collision, furniture_obstacles
from datagen.people.placement import place_persons
from datagen.people.poses import library_motion
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.seeds import Seeds
from datagen.spec import Material, SceneSpec, look_at_cam2world
from datagen.spec_io import load_spec, save_spec

MAT = Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.6)
FRAMES = 3
CAMERAS = {"rigs": {"video": 1.0}, "video_frames": [FRAMES, FRAMES], "width": 64, "height": 48}
RECIPE = recipe_from_dict({
    "persons": {"count": [1, 1], "pose_families": {"walking": 1.0},
                "motion": {"library": 1.0, "prior": 0.0}, "sitting_prob": 0.0, "lying_prob": 0.0,
                "near_furniture_prob": 0.0, "pair_prob": 0.0},
    "cameras": CAMERAS})


@pytest.fixture(scope="module")
def placed():
    """One walker placed in a box room and a 3-frame video rig: (room, persons, cameras, seeds)."""
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 120.0, (1.0, 1.0, 1.0))
    seeds = Seeds(3)
    persons = place_persons(RECIPE, room, seeds.child("persons"), body_model())
    _, cams = place_cameras(RECIPE.cameras, room, persons, seeds.rng("cameras"))
    return room, persons, cams, seeds


@pytest.fixture(scope="module")
def video(placed):
    room, persons, cams, seeds = placed
    moving = animate_persons(RECIPE, room, persons, cams, seeds.child("persons"), body_model())
    return SceneSpec(index=0, seed=3, room=room, persons=moving, cameras=cams, rig="video")


def test_a_walker_walks_over_the_frames_and_frame_zero_is_the_placed_person(video):
    person = video.persons[0]
    assert person.clip["kind"] == "walk" and person.clip["moving_frames"] == FRAMES
    assert len(person.frames) == FRAMES
    first = person.frames[0]
    for mesh, verts in zip(person.meshes, first.vertices):
        assert np.array_equal(mesh.vertices, verts)
    assert np.array_equal(first.joints3d, person.joints3d)
    step = np.linalg.norm(person.frames[-1].joints3d - person.joints3d, axis=1)
    assert np.median(step) > 0.05, "the body travels forward"
    assert np.ptp(step) > 0.01, "and the limbs move relative to each other (a pose change)"
    # Garments and hair follow the body: every mesh of the person moves with it.
    for mesh, verts in zip(person.meshes, person.frames[-1].vertices):
        moved = np.linalg.norm(verts - mesh.vertices, axis=1)
        assert verts.shape == mesh.vertices.shape and np.median(moved) > 0.03, mesh.name


def test_every_frame_keeps_the_placement_rules(video):
    person = video.persons[0]
    obstacles = furniture_obstacles(video.room)
    for f, frame in enumerate(person.frames):
        points = np.concatenate(frame.vertices).astype(float)
        assert collision(points, video.room, obstacles, []) is None, f"frame {f}"
        assert frame.vertices[0].min(axis=0)[2] > -1e-4, "feet stay on or above the floor"
        assert abs(min(v[:, 2].min() for v in frame.vertices)) < 5e-3, "and on it"


def test_animation_is_deterministic_and_round_trips(video, placed, tmp_path):
    room, persons, cams, seeds = placed
    again = animate_persons(RECIPE, room, persons, cams, seeds.child("persons"), body_model())
    for a, b in zip(video.persons[0].frames, again[0].frames):
        assert all(np.array_equal(x, y) for x, y in zip(a.vertices, b.vertices))
        assert np.array_equal(a.joints3d, b.joints3d)
    save_spec(video, tmp_path / "spec.npz")
    loaded = load_spec(tmp_path / "spec.npz")
    assert np.array_equal(loaded.persons[0].frames[2].vertices[0],
                          video.persons[0].frames[2].vertices[0])
    record = video.to_json()["persons"][0]
    assert [f["frame"] for f in record["frames"]] == list(range(FRAMES))
    assert np.allclose(record["frames"][2]["joints3d"], video.persons[0].frames[2].joints3d,
                       atol=1e-6)
    assert record["clip"]["kind"] == "walk"


def test_a_clip_that_runs_into_a_camera_keeps_still(video, placed):
    room, persons, cams, seeds = placed
    head = video.persons[0].frames[1].joints3d[0]
    eye = head + np.array([0.0, 0.0, 0.5 * CAMERA_CLEARANCE_M])
    blocked = [dataclasses.replace(c, cam2world=look_at_cam2world(eye, head + [0.3, 0.0, -1.0]))
               if c.frame == 1 else c for c in cams]
    still = animate_persons(RECIPE, room, persons, blocked, seeds.child("persons"), body_model())
    assert still[0].frames == [] and still[0].clip["kind"] == "still"
    assert "camera" in still[0].clip["reason"]
    assert still[0].at_frame(2) is still[0]


def test_an_amass_posed_person_plays_its_clip_on(tmp_path):
    from scipy.spatial.transform import Rotation

    # A walking cycle in AMASS SMPL-H layout at 60 fps (AMASS itself may not be shipped).
    walk = library_motion("walking", np.random.default_rng(3), frames=60, fps=60.0)
    poses = np.zeros((60, 156))
    poses[:, :3] = (Rotation.from_rotvec([0.0, 0.0, 0.7])
                    * Rotation.from_rotvec(walk.root_orient)).as_rotvec()
    poses[:, 3:66] = walk.body.reshape(60, 63)
    np.savez(tmp_path / "walk_poses.npz", poses=poses, trans=np.zeros((60, 3)),
             mocap_framerate=np.array(60.0))
    recipe = recipe_from_dict({
        "persons": {"count": [1, 1], "sitting_prob": 0.0, "near_furniture_prob": 0.0,
                    "pair_prob": 0.0, "motion": {"library": 0.0, "prior": 0.0, "amass": {
                        "path": str(tmp_path), "fps": 30.0, "stride": 1}}},
        "cameras": CAMERAS})
    room = box_room((5.0, 4.0, 2.6), MAT, MAT, MAT, 120.0, (1.0, 1.0, 1.0))
    seeds = Seeds(5)
    persons = place_persons(recipe, room, seeds.child("persons"), body_model())
    _, cams = place_cameras(recipe.cameras, room, persons, seeds.rng("cameras"))
    person = animate_persons(recipe, room, persons, cams, seeds.child("persons"), body_model())[0]
    assert person.pose_source.startswith("amass:walk_poses.npz#")
    assert person.clip["kind"] == "amass" and person.clip["source"] == "amass:walk_poses.npz"
    change = np.linalg.norm(person.frames[-1].joints3d - person.joints3d, axis=1)
    assert change.max() > 0.02, "the clip's next frames change the pose"


@pytest.mark.blender
def test_every_video_frame_renders_exact_passes_of_its_own_pose(video):
    from test_exactness import raycast

    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    # The ray cast sees triangles, not hair curves: strands leave the comparison.
    keep = [k for k, m in enumerate(video.persons[0].meshes) if m.strand_count == 0]
    person = video.persons[0]
    person = dataclasses.replace(
        person, meshes=[person.meshes[k] for k in keep],
        frames=[dataclasses.replace(f, vertices=[f.vertices[k] for k in keep])
                for f in person.frames])
    video = dataclasses.replace(video, persons=[person])
    views = BlenderRenderer(RenderSettings(rgb=False, device="cpu")).render(video)
    person_px = 0
    for cam, view in zip(video.cameras, views):
        at_frame = dataclasses.replace(video, persons=video.persons_at(cam.frame))
        depth, ids, _, _ = raycast(at_frame, cam, True)
        _, body_ids, tpl, part = raycast(at_frame, cam, False)
        assert (view.inst == ids).mean() >= 0.999, cam.name
        same = (view.inst == ids) & (depth > 0)
        assert np.percentile(np.abs(view.depth - depth)[same] / depth[same], 99.9) < 1e-4
        assert (view.body == body_ids).mean() >= 0.999, cam.name
        on = (view.body > 0) & (body_ids > 0)
        assert (np.abs(view.dp[..., :3] - tpl)[on].max(axis=1) <= 1e-3).mean() >= 0.99
        assert (view.dp[..., 5][on] == part[on]).mean() >= 0.999
        person_px += int((ids > 0).sum())
    assert person_px > 50, "the views see the walker"
    # The last frame's passes are not those of the first frame's people: the motion shows.
    last = video.cameras[-1]
    _, frozen, _, _ = raycast(video, last, True)
    assert (views[-1].inst != frozen).sum() > 0
