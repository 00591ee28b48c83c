"""Furniture as obstacles of people placement: a mesh of overlapping closed pieces is measured
piece by piece."""

import dataclasses

import numpy as np
import trimesh

from datagen.people.collide import furniture_obstacles
from datagen.spec import Material, StaticMesh


@dataclasses.dataclass
class _Room:
    meshes: list


def _armchair() -> StaticMesh:
    """A seat cushion 0.6 x 0.6 x 0.45 m and an arm 0.15 m wide standing on it (overlapping its
    top by 5 cm), drawn as two closed boxes sharing no vertex."""
    seat = trimesh.creation.box(bounds=[[0.0, 0.0, 0.0], [0.6, 0.6, 0.45]])
    arm = trimesh.creation.box(bounds=[[0.0, 0.0, 0.40], [0.15, 0.6, 0.65]])
    both = trimesh.util.concatenate([seat, arm])
    return StaticMesh("armchair0", "armchair", np.asarray(both.vertices), np.asarray(both.faces),
                      [Material((0.5, 0.5, 0.5), (0.4, 0.4, 0.4), 0.1, 0.5)])


def test_a_point_in_an_arm_just_over_the_cushion_is_inside_the_armchair():
    (ob,) = furniture_obstacles(_Room([_armchair()]))
    assert len(ob.parts) == 2
    points = np.array([
        [0.075, 0.3, 0.452],  # in the arm, 2 mm over the cushion's top
        [0.40, 0.3, 0.452],  # on the cushion, beside the arm: outside
        [0.40, 0.3, 0.30],  # in the cushion, 15 cm under its top
        [0.30, 0.3, 0.70],  # above everything
    ])
    depth = ob.inside_depth(points)
    assert abs(depth[0] - 0.052) < 1e-6  # to the arm's own bottom face
    assert depth[1] <= 0.0 and depth[3] <= 0.0
    assert abs(depth[2] - 0.15) < 1e-6


def test_a_room_is_sampled_once_and_again_when_its_meshes_change():
    room = _Room([_armchair()])
    first = furniture_obstacles(room)
    assert furniture_obstacles(room) is first
    room.meshes.append(dataclasses.replace(_armchair(), name="armchair1"))
    assert [ob.name for ob in furniture_obstacles(room)] == ["armchair0", "armchair1"]


def test_a_part_holds_the_same_samples_whichever_part_is_asked_first():
    a, b = furniture_obstacles(_Room([_armchair()]))[0], furniture_obstacles(_Room([_armchair()]))[0]
    arm_first = a.parts[1].samples.copy()
    b.parts[0].inside_depth(np.zeros((1, 3)))
    assert np.array_equal(b.parts[1].samples, arm_first)
    assert len(arm_first) >= 64 + 12 + 8  # surface samples, face centres, corners
