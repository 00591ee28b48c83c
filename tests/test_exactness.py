"""Independent proof that the exact passes are exact.

A furnished room with three people (one in a loose garment) is rendered by Cycles with
``--no-rgb``; the same scene is ray-cast here through every pixel centre with mathutils' BVH
(plain geometry, no renderer), and the two must agree: depth within 1e-4 relative, instance IDs
on >= 99.9 % of pixels, template coordinates within 1e-3 on >= 99 % of body pixels, part index on
>= 99.9 %. Then depth reprojected from one view into another with K and cam2world must agree
within 1 % on co-visible pixels.
"""

import numpy as np
import pytest
import trimesh
from scipy.ndimage import map_coordinates, maximum_filter, minimum_filter
from synthetic import grey_material, standing_person

from datagen.cameras import place_cameras
from datagen.dataset.covisibility import reprojection_agreement
from datagen.geometry import backproject
from datagen.recipe import recipe_from_dict
from datagen.scene import box_room
from datagen.spec import Material, SceneSpec, StaticMesh

pytestmark = pytest.mark.blender
W, H = 128, 96


def make_scene() -> SceneSpec:
    room = box_room((6.0, 5.0, 2.7), grey_material(0.4), grey_material(0.7), grey_material(0.8), 150.0,
                    (1.0, 0.95, 0.9))
    table = trimesh.creation.box(bounds=[[-0.4, 1.2, 0.0], [0.5, 1.9, 0.75]])
    room.meshes.append(StaticMesh("table", "dining_table", table.vertices, table.faces,
                                  [grey_material(0.3)]))
    persons = [standing_person(1, (-1.2, 0.2), 0.3, 30.0, garment=True),
               standing_person(2, (0.2, -0.4), -0.8, 40.0, garment=False),
               standing_person(3, (1.5, 0.6), 2.5, 25.0, garment=False)]
    cfg = recipe_from_dict({"cameras": {"views": 3, "width": W, "height": H,
                                        "rigs": {"arc": 1.0}, "arc_deg": 70.0}}).cameras
    _, cams = place_cameras(cfg, room, persons, np.random.default_rng(4))
    return SceneSpec(index=0, seed=0, room=room, persons=persons, cameras=cams)


@pytest.fixture(scope="module")
def rendered():
    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    spec = make_scene()
    return spec, BlenderRenderer(RenderSettings(rgb=False, device="cpu")).render(spec)


def raycast(spec: SceneSpec, cam, with_garments: bool):
    """Per pixel centre: planar depth, person ID, template coordinate (3) and part, by BVH."""
    from mathutils import Vector
    from mathutils.bvhtree import BVHTree

    meshes = [(0, m.vertices, m.faces, None) for m in spec.room.meshes]
    for p in spec.persons:
        for part in p.meshes:
            if part.role == "body" or with_garments:
                meshes.append((p.id, part.vertices, part.faces, part if part.role == "body"
                               else None))
    verts = np.concatenate([np.asarray(m[1], float) for m in meshes])
    offsets = np.cumsum([0] + [len(m[1]) for m in meshes])
    faces = np.concatenate([np.asarray(m[2]) + o for m, o in zip(meshes, offsets)])
    face_owner = np.concatenate([np.full(len(m[2]), k) for k, m in enumerate(meshes)])
    face_start = np.cumsum([0] + [len(m[2]) for m in meshes])
    tree = BVHTree.FromPolygons(verts.tolist(), faces.tolist(), epsilon=0.0)

    eye = cam.cam2world[:3, 3]
    forward = cam.cam2world[:3, 2]
    h, w = cam.height, cam.width
    depth = np.zeros((h, w))
    ids = np.zeros((h, w), dtype=np.uint16)
    tpl = np.zeros((h, w, 3))
    part_idx = np.zeros((h, w))
    kinv = np.linalg.inv(cam.K)
    for v in range(h):
        for u in range(w):
            d = cam.cam2world[:3, :3] @ (kinv @ np.array([u, v, 1.0]))
            loc, _, f, _ = tree.ray_cast(Vector(eye), Vector(d / np.linalg.norm(d)))
            if loc is None:
                continue
            loc = np.array(loc)
            depth[v, u] = (loc - eye) @ forward
            owner = face_owner[f]
            pid, _, _, body = meshes[owner]
            ids[v, u] = pid
            if body is not None:
                local = f - face_start[owner]
                tri = np.asarray(body.vertices, float)[body.faces[local]]
                bary = trimesh.triangles.points_to_barycentric(tri[None], loc[None])[0]
                tpl[v, u] = bary @ body.template[body.faces[local]]
                part_idx[v, u] = body.part[local]
    return depth, ids, tpl, part_idx


@pytest.fixture(scope="module")
def raycasts(rendered):
    spec, _ = rendered
    return [(raycast(spec, cam, True), raycast(spec, cam, False)) for cam in spec.cameras]


def test_depth_and_instance_ids_match_an_independent_ray_cast(rendered, raycasts):
    _, views = rendered
    for view, ((depth, ids, _, _), _) in zip(views, raycasts):
        assert (depth > 0).all() and (view.depth > 0).all(), "a closed room"
        same_id = view.inst == ids
        assert same_id.mean() >= 0.999, f"{view.name}: {(~same_id).sum()} pixels differ"
        rel = np.abs(view.depth - depth) / depth
        assert np.percentile(rel[same_id], 99.9) < 1e-4, view.name
        assert len(np.unique(ids)) >= 3, "the view sees at least two people"


def test_body_pass_matches_a_ray_cast_without_garments(rendered, raycasts):
    _, views = rendered
    dressed_px = 0
    for view, ((_, inst_ids, _, _), (_, body_ids, tpl, part)) in zip(views, raycasts):
        assert (view.body == body_ids).mean() >= 0.999, view.name
        on = (view.body > 0) & (body_ids > 0)
        assert on.sum() > 100
        err = np.abs(view.dp[..., :3] - tpl)[on].max(axis=1)
        assert (err <= 1e-3).mean() >= 0.99, f"{view.name}: template error {np.percentile(err, 99)}"
        assert (view.dp[..., 5][on] == part[on]).mean() >= 0.999
        assert not ((view.body > 0) & (view.inst != view.body)).any(), "body pixels keep their ID"
        dressed_px += int(((view.inst == 1) & (view.body != 1)).sum())
    assert dressed_px > 0, "person 1's skirt hides body pixels in the instance mask"


def test_annotation_views_rendered_in_chunks_are_identical(rendered):
    """Views split over several multi-view render calls give the very same maps."""
    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    spec, views = rendered
    chunked = BlenderRenderer(RenderSettings(rgb=False, device="cpu",
                                             views_per_render=2)).render(spec)
    assert len(chunked) == len(views) == 3
    for a, b in zip(views, chunked):
        for key in ("depth", "inst", "body", "dp"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


def test_depth_reprojects_across_views_on_covisible_pixels(rendered):
    """Co-visible = lands inside view j where j's depth is locally smooth (3x3 spread < 2 %: j's
    depth is interpolated between pixel centres, which is only meaningful off depth edges) and
    is not hidden there behind a nearer surface."""
    spec, views = rendered
    checked = 0
    for i, (ci, vi) in enumerate(zip(spec.cameras, views)):
        ys, xs = np.nonzero(vi.depth > 0)
        for j, (cj, vj) in enumerate(zip(spec.cameras, views)):
            if i == j:
                continue
            inside, _, _ = reprojection_agreement(ci, vi.depth, cj, vj.depth)
            uv, z = cj.project(backproject(vi.depth, ci.K, ci.cam2world, xs, ys))
            # j's depth at the exact sub-pixel position (bilinear; smooth surfaces only).
            target = map_coordinates(vj.depth, [uv[:, 1], uv[:, 0]], order=1, mode="nearest")
            rel = np.abs(target - z) / z
            u = np.rint(uv[:, 0]).astype(int).clip(0, W - 1)
            v = np.rint(uv[:, 1]).astype(int).clip(0, H - 1)
            spread = maximum_filter(vj.depth, 3) - minimum_filter(vj.depth, 3)
            smooth = inside & (spread[v, u] < 0.02 * z)
            covisible = smooth & (target > z * 0.99)  # not hidden behind a nearer surface
            if covisible.sum() < 200:
                continue
            checked += 1
            assert (rel[covisible] < 0.01).mean() >= 0.99, (i, j, np.percentile(rel[covisible], 99))
            # Nothing is seen through: a wrong K, pose or ray-length depth would put view j's
            # surface behind reprojected points.
            assert (target > z * 1.01)[smooth].mean() < 0.01, (i, j)
    assert checked >= 4


def test_linear_exr_output_matches_the_srgb_png():
    """rgb_format exr: the same render saved scene-linear; the Standard view transform of it
    is the 8-bit PNG (up to dithering and quantisation)."""
    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.dataset.format import SceneData, SceneSample, encode_scene
    from datagen.render_presets import preset

    spec = make_scene()
    spec.cameras = spec.cameras[:1]
    settings = RenderSettings(preset=preset("draft"), device="cpu", rgb_format="exr")
    view = BlenderRenderer(settings).render(spec)[0]
    lin = view.rgb_linear
    assert lin.shape == (H, W, 3) and lin.dtype == np.float32 and lin.min() >= 0
    c = np.clip(lin, 0.0, 1.0)
    srgb = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055) * 255
    assert np.median(np.abs(srgb - view.rgb)) <= 1.0 and np.percentile(np.abs(srgb - view.rgb), 99) <= 3
    members = dict(encode_scene(SceneData(0, {"views": [{"name": view.name}]}, [view])))
    back = SceneSample("scene-0000000", {k.split(".", 1)[1]: v for k, v in members.items()}).view(0)
    np.testing.assert_array_equal(back.rgb_linear, lin)


def test_glass_is_transparent_to_the_exact_passes():
    """Cycles picks transparency per sample, so a 1-sample pass would hit a pane on a random
    subset of pixels; the data passes make glass fully transparent: the wall behind a pane has
    the same depth as without it, on every pixel."""
    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.spec import CameraSpec, intrinsics, look_at_cam2world

    def scene(with_glass: bool) -> SceneSpec:
        room = box_room((4.0, 4.0, 2.6), grey_material(0.4), grey_material(0.7), grey_material(0.8), 120.0,
                        (1, 1, 1))
        if with_glass:
            pane = np.array([[-1.5, 0.5, 0.2], [1.5, 0.5, 0.2], [1.5, 0.5, 2.4], [-1.5, 0.5, 2.4]])
            glass = Material((0.9, 0.95, 0.95), (0.9, 0.95, 0.95), 1.0, 0.02, kind="glass",
                             transmission=1.0)
            room.meshes.append(StaticMesh("pane", "window_glass", pane, np.array(
                [[0, 1, 2], [0, 2, 3]]), [glass]))
        eye = np.array([0.0, -1.2, 1.3])
        cam = CameraSpec("v00", 64, 48, intrinsics(64, 48, 60.0),
                         look_at_cam2world(eye, eye + np.array([0.0, 1.0, 0.0])))
        return SceneSpec(index=0, seed=0, room=room, persons=[], cameras=[cam])

    renderer = BlenderRenderer(RenderSettings(rgb=False, device="cpu"))
    bare = renderer.render(scene(False))[0]
    behind_glass = renderer.render(scene(True))[0]
    np.testing.assert_array_equal(behind_glass.depth, bare.depth)
    np.testing.assert_array_equal(behind_glass.inst, bare.inst)


def _strand_curtain(person, layers: int, radius: float):
    """Vertical straight strands (5 collinear points each, so Cycles' Catmull-Rom curve is the
    segment itself) in ``layers`` planes 6 mm apart in front of the person's chest, 3.5 radii
    apart within a plane and staggered between planes: (N, 5, 3)."""
    body = person.meshes[0].vertices
    chest = body[(body[:, 2] > 1.15) & (body[:, 2] < 1.35)]
    front = float(chest[:, 1].min())
    x0, x1, z0, z1 = -0.12, 0.12, 1.05, 1.4
    strands = []
    for k in range(layers):
        y = front - 0.05 - 0.006 * k
        xs = np.arange(x0, x1, 3.5 * radius) + (k % 3) * 3.5 * radius / 3
        for x in xs:
            strands.append(np.stack([np.full(5, x), np.full(5, y), np.linspace(z0, z1, 5)], 1))
    return np.array(strands)


def _ray_strand_distance(eye, dirs, strands):
    """Per ray (N, 3) unit from ``eye``: the distance to the nearest strand axis (segment
    from point 0 to point -1 of each strand (S, P, 3)), the ray parameter there and where along
    that segment (0 root .. 1 tip)."""
    a, b = strands[:, 0].astype(float), strands[:, -1].astype(float)
    u = b - a
    best = np.full(len(dirs), np.inf)
    depth_t, along = np.zeros(len(dirs)), np.zeros(len(dirs))
    for k in range(len(a)):
        w0 = eye - a[k]
        bb, cc = dirs @ u[k], u[k] @ u[k]
        d, e = dirs @ w0, u[k] @ w0
        denom = cc - bb ** 2
        t_ray = (bb * e - cc * d) / denom
        s_seg = np.clip((e + t_ray * bb) / cc, 0.0, 1.0)
        t_ray = (s_seg * bb - d)  # the ray point closest to the clipped segment point
        dist = np.linalg.norm(eye + t_ray[:, None] * dirs - (a[k] + s_seg[:, None] * u[k]), axis=1)
        nearer = dist < best
        best[nearer], depth_t[nearer], along[nearer] = dist[nearer], t_ray[nearer], s_seg[nearer]
    return best, depth_t, along


@pytest.mark.parametrize("layers", [1, 24])
def test_hair_strands_are_exact_in_the_instance_and_absent_from_the_body_pass(layers):
    """Strands are curves (real geometry): a pixel is hair where its ray's first hit is a strand.
    Where the ray passes within half a radius of a strand axis the instance mask is the person
    and the depth is the strand's; where it passes more than 1.5 radii (plus a pixel) from every
    strand the passes equal a ray cast without hair. The body pass ignores the strands however
    many a ray crosses (24 layers: more than the old 16 transparent layers)."""
    from datagen.blender.renderer import BlenderRenderer, RenderSettings
    from datagen.spec import CameraSpec, MeshPart, intrinsics, look_at_cam2world

    w, h = 96, 72
    person = standing_person(1, (0.0, 0.5), 0.0, 30.0, garment=False)
    radius = 0.002
    strands = _strand_curtain(person, layers, radius)
    person.meshes.append(MeshPart(
        "hair", strands.reshape(-1, 3).astype(np.float32), np.zeros((0, 3), np.int32),
        uv=np.zeros((0, 3, 2), np.float32), material=Material((0.05, 0.03, 0.02),
                                                              (0.05, 0.03, 0.02), 0.004, 0.4),
        name="curtain", strand_count=len(strands), curve_points=5,
        curve_radius=np.full(5, radius, np.float32)))
    room = box_room((5.0, 5.0, 2.7), grey_material(0.4), grey_material(0.7), grey_material(0.8),
                    120.0, (1.0, 1.0, 1.0))
    eye = np.array([0.05, -0.6, 1.25])
    cam = CameraSpec("v00", w, h, intrinsics(w, h, 50.0),
                     look_at_cam2world(eye, np.array([0.0, 0.5, 1.2])))
    spec = SceneSpec(index=0, seed=0, room=room, persons=[person], cameras=[cam])
    view = BlenderRenderer(RenderSettings(rgb=False, device="cpu")).render(spec)[0]

    bare_depth, bare_ids, _, _ = raycast(spec, cam, True)  # the hair part has no faces
    _, body_ids, _, _ = raycast(spec, cam, False)
    assert (view.body == body_ids).mean() >= 0.999, "strands are see-through for the body pass"
    assert not ((view.body > 0) & (view.inst != view.body)).any()

    v, u = np.mgrid[0:h, 0:w]
    rays = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], 1) @ np.linalg.inv(cam.K).T
    dirs = rays @ cam.cam2world[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dist, t, along = (a.reshape(h, w) for a in _ray_strand_distance(eye, dirs, strands))
    strand_depth = t * (dirs @ cam.cam2world[:3, 2]).reshape(h, w)
    pixel_m = strand_depth / cam.K[0, 0]
    # Away from the strands' ends, where Cycles' curve stops a little short of the last point.
    on = (dist < 0.5 * radius) & ((strand_depth < bare_depth) | (bare_depth == 0)) & (
        along > 0.05) & (along < 0.95)
    off = dist > 1.5 * radius + pixel_m
    assert on.sum() > 50, "the view sees strands"
    assert (view.inst[on] == 1).all(), "a ray through a strand's axis is hair"
    # The first hit is this strand or one in front of it (layers), never anything behind.
    err = view.depth[on] - strand_depth[on]
    assert err.max() < 3 * radius + 1e-3
    if layers == 1:
        assert np.abs(err).max() < 3 * radius + 1e-3
    assert (view.inst[off] == bare_ids[off]).mean() >= 0.999
    rel = np.abs(view.depth - bare_depth) / np.maximum(bare_depth, 1e-6)
    assert np.percentile(rel[off & (view.inst == bare_ids)], 99.9) < 1e-4
    added = (view.inst == 1) & (bare_ids != 1)
    assert added.sum() > (200 if layers > 1 else 50), "the hair adds to the instance mask"
