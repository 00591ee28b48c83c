"""Signed distance to a triangle mesh: the fast closest-point path against the plain one."""

import numpy as np
import trimesh

from datagen.people.surface_distance import SurfaceDistance, closest_on_triangles


def test_signed_distance_is_the_closest_of_all_faces_near_a_bumpy_sphere():
    rng = np.random.default_rng(0)
    sphere = trimesh.creation.icosphere(3)
    verts = sphere.vertices * (1 + 0.05 * rng.normal(size=(len(sphere.vertices), 1)))
    tri = verts[sphere.faces]
    surface = SurfaceDistance(verts, sphere.faces)
    dirs = rng.normal(size=(300, 3))
    points = dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * rng.uniform(0.9, 1.1, (300, 1))
    sd, q, out = surface.signed(points)
    # Brute force over every face: the same closest point (near points, so the 12 candidate
    # faces hold the closest one) and the sign of the side.
    every = closest_on_triangles(points[:, None], tri[None, :, 0], tri[None, :, 1],
                                 tri[None, :, 2])
    dist = np.linalg.norm(points[:, None] - every, axis=2)
    assert np.allclose(np.abs(sd), dist.min(axis=1), atol=1e-12)
    assert np.allclose(q, every[np.arange(len(points)), dist.argmin(axis=1)], atol=1e-12)
    radius = np.linalg.norm(points, axis=1)
    clear = np.abs(sd) > 0.02  # well off the bumps: inside the sphere is inside the mesh
    assert (np.sign(sd[clear]) == np.sign(radius[clear] - np.linalg.norm(q[clear], axis=1))).all()
    assert np.allclose(np.linalg.norm(out, axis=1), 1.0)


def test_push_out_moves_points_deep_inside_out_as_well_as_shallow_ones():
    rng = np.random.default_rng(1)
    sphere = trimesh.creation.icosphere(3)  # radius 1, edges ~0.15
    surface = SurfaceDistance(sphere.vertices, sphere.faces)
    dirs = rng.normal(size=(200, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    # Deep inside (far from every face: skipped by a bound that assumes far means outside),
    # just inside, and far outside (left where they are).
    depth = np.r_[rng.uniform(0.3, 0.7, 100), rng.uniform(0.95, 0.999, 50), np.full(50, 1.5)]
    points = dirs * depth[:, None]
    pushed = surface.push_out(points.copy(), 0.01)
    sd, _, _ = surface.signed(pushed)
    assert sd.min() > 0.01 - 1e-6
    assert np.allclose(pushed[150:], points[150:])
