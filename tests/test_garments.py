"""Loose garments that hang, layers, soles, bags and clean cut edges (datagen/people/drape.py,
garments.py, bags.py), checked against the posed body mesh itself."""

import json

import numpy as np
import pytest
import trimesh

from datagen.humans import body_model
from datagen.people import bags as bg
from datagen.people import garments as gm
from datagen.people.person import garment_support
from datagen.people.poses import library_pose
from datagen.people.regions import BodySurface, body_regions, vertex_normals
from datagen.people.retarget import anny_world_rotations
from datagen.people.shells import boundary_neighbours, shell, smooth_boundary
from datagen.people.wardrobe import FITS, LOOSE_KINDS

FAMILIES = ("standing", "walking", "sitting")
HANGING = ("coat", "dress", "wide_trousers")  # mean gap to the body >= 3 cm


@pytest.fixture(scope="module")
def body():
    return body_model()


def _surface(body, family, seed):
    rng = np.random.default_rng(seed)
    ph = {k: float(rng.uniform(0.35, 0.65)) for k in body.phenotype_labels}
    rest = body.rest(ph)
    rot = anny_world_rotations(library_pose(family, rng), body.bone_labels, body.bone_parents,
                               rest.bone_poses)
    v = body.pose(rest, rot).vertices[0]
    return BodySurface(v, vertex_normals(v, body.faces), body_regions(body), body.face_uv,
                       rest.vertices, np.eye(4))


@pytest.fixture(scope="module")
def surfaces(body):
    return {family: _surface(body, family, k) for k, family in enumerate(FAMILIES)}


@pytest.fixture(scope="module")
def dressed(surfaces):
    """Every loose kind (two draws each) on every pose family, with its support."""
    out = {}
    for family, surface in surfaces.items():
        support = garment_support(surface, family == "sitting")
        for kind in LOOSE_KINDS:
            for seed in range(2):
                params = gm.sample_garment(np.random.default_rng(seed), kind.name)
                parts, _ = gm.dress([params], surface, family != "sitting", support)
                out[family, kind.name, seed] = (params, parts)
    return out


def _hanging(params, parts):
    tight = params.shell.name if params.shell is not None else None
    return [p for p in parts if p.name != tight]


def _garment_mesh(params, parts):
    """All hanging pieces of one garment as one mesh (a coat's body piece overlaps its skirt)."""
    return trimesh.util.concatenate([
        trimesh.Trimesh(p.vertices.astype(float), p.faces, process=False)
        for p in _hanging(params, parts)])


def _body_mesh(surface):
    return trimesh.Trimesh(surface.vertices.astype(float), surface.regions.faces, process=False)


def _signed_distance(mesh, points, confirm=True):
    """(N,) distance of ``points`` to the mesh surface, negative inside; independent of the
    drape's own distance. The closest face's normal side says inside; where the closest point
    is an edge or vertex of a crease that side can be wrong, so (``confirm``, for closed
    meshes) a point counts as inside only if rays in three directions also cross the mesh an
    odd number of times."""
    closest, dist, tri = trimesh.proximity.closest_point(mesh, points)
    side = np.einsum("ij,ij->i", points - closest, mesh.face_normals[tri])
    inside = side < 0
    check = np.flatnonzero(inside & (dist > 1e-4) & confirm)
    if len(check):
        dirs = np.array([[0.3, 0.5, 0.81], [-0.7, 0.2, -0.68], [0.1, -0.9, 0.42]])
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        origins = np.repeat(points[check], 3, axis=0)
        _, ray, _ = mesh.ray.intersects_location(origins, np.tile(dirs, (len(check), 1)),
                                                 multiple_hits=True)
        odd = (np.bincount(ray, minlength=len(origins)) % 2).reshape(-1, 3).sum(axis=1) >= 2
        inside[check[~odd]] = False
    return np.where(inside, -dist, dist)


def _interior(regions, mask, rings=2):
    """Mask vertices ``rings`` rings away from the mask's cut edge."""
    inner = mask.copy()
    for _ in range(rings):
        edge = np.zeros(len(mask), bool)
        edge[regions.faces[~inner[regions.faces].all(axis=1)].ravel()] = True
        inner &= ~edge
    return inner


def _in_crease(surface, idx):
    """Body vertices ``idx`` whose normal line, within 12 mm, comes nearer the body than half
    its length (exact distance to the body mesh, not the drape's): skin facing other skin
    across a crease no cloth fits into, or folded into the body by the pose, hidden by it."""
    mesh = _body_mesh(surface)
    v, n = surface.vertices[idx].astype(float), surface.normals[idx].astype(float)
    out = np.zeros(len(idx), bool)
    for t in (0.003, 0.006, 0.009, 0.012):
        out |= _signed_distance(mesh, v + t * n) < 0.5 * t
    return out


def _missed(surface, idx, mesh, reach):
    """Body vertices ``idx`` whose outward normal ray (from 5 mm inside) crosses no garment
    face within ``reach`` metres: the body pokes through there."""
    v, n = surface.vertices.astype(float), surface.normals.astype(float)
    origins = v[idx] - 0.005 * n[idx]
    loc, ray, _ = mesh.ray.intersects_location(origins, n[idx], multiple_hits=True)
    d = np.einsum("ij,ij->i", loc - origins[ray], n[idx][ray])
    hit = np.zeros(len(idx), bool)
    hit[ray[(d > 0) & (d < reach)]] = True
    return idx[~hit]


@pytest.mark.parametrize("family", FAMILIES)
def test_no_garment_vertex_lies_inside_the_body(surfaces, dressed, family):
    mesh = _body_mesh(surfaces[family])
    for (fam, name, seed), (params, parts) in dressed.items():
        if fam != family:
            continue
        # The hanging pieces (a dress's fitted top is a tight shell: tests/test_people.py).
        for part in _hanging(params, parts):
            sd = _signed_distance(mesh, part.vertices.astype(float))
            assert sd.min() > -0.002, (f"{family}/{name}#{seed}/{part.name}: a vertex "
                                       f"{-sd.min() * 1000:.1f} mm inside the body")


@pytest.mark.parametrize("family", FAMILIES)
def test_no_body_vertex_pokes_through_a_covered_region(surfaces, dressed, family):
    surface = surfaces[family]
    r = surface.regions
    rng = np.random.default_rng(0)
    # Every body vertex under a top or trousers, less those hidden in creases (once per pose).
    region_idx = np.flatnonzero((r.segment == "torso") | ~np.isnan(r.arm_s) | ~np.isnan(r.leg_s))
    creased = _in_crease(surface, region_idx)
    for (fam, name, seed), (params, parts) in dressed.items():
        if fam != family:
            continue
        c = params.cloth
        if c.body is not None:  # the body piece's region, under all pieces: every vertex
            mask = _interior(r, gm.cloth_region(c, r))
            if c.body == "trousers":  # the crotch looks down the open leg tubes
                mask &= surface.normals[:, 2] > -0.6
            if family == "sitting":  # the lap looks along the thighs out past the knees
                mask &= ~((r.segment == "torso") & (r.pos[:, 2] < r.landmarks["waist_z"])
                          & (surface.normals[:, 2] < -0.1))
            idx = np.flatnonzero(mask)
            idx = idx[~creased[np.searchsorted(region_idx, idx)]]
            # Wide legs: a ray from the inner thigh runs inside the leg tube to its far wall.
            bad = _missed(surface, idx, _garment_mesh(params, parts),
                          reach=0.3 if c.body == "trousers" else 0.15)
            # Not yet none everywhere: an open jacket's sleeve may leave one vertex of ~1700
            # (a forearm or an upper arm next to the armpit) uncovered (docs/people.md), and a
            # sitter bent forward over the knees two at the crotch, whose upward rays graze the
            # lap's fold though the cloth lies within 5 mm of them (wide trousers, measured).
            allowed = 2 if family == "sitting" else 1
            assert len(bad) <= allowed, (f"{family}/{name}#{seed}: {len(bad)} of {len(idx)} poke out "
                                   f"({', '.join(sorted(set(r.segment[bad])))})")
        if c.tail and family != "sitting":  # a hanging tail round the hips and thighs
            tail = _hanging(params, parts)[0]
            z = surface.vertices[:, 2]
            lm = r.landmarks
            covered = ((r.segment == "torso") & (r.pos[:, 2] <= lm["waist_z"] - 0.03)) | (
                ~np.isnan(r.leg_s) & (r.leg_s <= c.hem_s - 0.1))
            covered &= (z < tail.vertices[:, 2].max() - 0.08) & (
                z > tail.vertices[:, 2].min() + 0.1)
            covered &= np.abs(surface.normals[:, 2]) < 0.5
            # Not the inner thighs: their rays run between the legs and out of the hem.
            covered &= surface.normals[:, 0] * np.sign(r.pos[:, 0]) > -0.3
            if c.open_half_width > 0:  # an open coat shows the front
                covered &= surface.normals[:, 1] > -0.3
            idx = np.flatnonzero(covered)
            idx = rng.choice(idx, min(300, len(idx)), replace=False)
            bad = _missed(surface, idx, _garment_mesh(params, parts), reach=0.5)
            assert len(bad) == 0, f"{family}/{name}#{seed}: {len(bad)} outside the tail"


@pytest.mark.parametrize(("family", "outfit"), [
    ("crouching", ("dress", "coat")),
    ("lying", ("long_sleeve", "wide_trousers", "open_jacket")),
])
def test_bent_poses_in_layers_keep_every_vertex_out_and_covered(body, family, outfit):
    """Hard poses (a crouch folds knees and hips shut, lying presses arms and legs together) in
    layered outfits, tight shells included: no vertex of any piece more than 2 mm inside the
    body, and every body vertex under a tight piece (off its cut edge, not in a crease) under
    that piece."""
    surface = _surface(body, family, 4)
    r = surface.regions
    support = garment_support(surface, False)
    garments = [gm.sample_garment(np.random.default_rng(k), name) for k, name in enumerate(outfit)]
    parts, _ = gm.dress(garments, surface, False, support)
    mesh = _body_mesh(surface)
    for part in parts:
        sd = _signed_distance(mesh, part.vertices.astype(float))
        assert sd.min() > -0.002, (f"{family}/{part.name}: a vertex {-sd.min() * 1000:.1f} mm "
                                   "inside the body")
    for params in garments:
        if params.shell is None:
            continue
        part = next(p for p in parts if p.name == params.shell.name)
        mask = _interior(r, gm.coverage_mask(r, params.shell.cut), rings=1)
        idx = np.flatnonzero(mask)
        idx = idx[~_in_crease(surface, idx)]
        mesh_part = trimesh.Trimesh(part.vertices.astype(float), part.faces, process=False)
        bad = _missed(surface, idx, mesh_part, reach=0.05)
        assert len(bad) == 0, f"{family}/{part.name}: {len(bad)} of {len(idx)} poke out"


def test_loose_garments_hang_away_from_the_body(surfaces, dressed):
    for family in ("standing", "walking"):
        mesh = _body_mesh(surfaces[family])
        for name in HANGING:
            for seed in range(2):
                params, parts = dressed[family, name, seed]
                pts = np.concatenate([p.vertices for p in _hanging(params, parts)]).astype(float)
                gap = _signed_distance(mesh, pts).mean()
                assert gap >= 0.03, f"{family}/{name}#{seed}: mean gap {gap * 100:.1f} cm"


def test_sitting_skirts_rest_on_the_seat(surfaces, dressed):
    surface = surfaces["sitting"]
    support = garment_support(surface, True)
    for name in ("skirt", "dress", "coat"):
        for seed in range(2):
            params, parts = dressed["sitting", name, seed]
            tail = _hanging(params, parts)[0]
            v = tail.vertices.astype(float)
            on_seat = v[:, 1] >= support.seat_front_y
            assert (v[on_seat, 2] >= support.seat_z - 1e-6).all(), f"{name}: through the seat"
            lying = on_seat & (v[:, 2] < support.seat_z + 0.015)
            assert lying.sum() >= 20, f"{name}#{seed}: only {lying.sum()} vertices on the seat"
            # In front of the seat the hem falls below the seat, over the knees.
            front = ~on_seat
            if params.cloth.hem_s > 0.6:
                assert v[front, 2].min() < support.seat_z - 0.03, f"{name}#{seed}: hem in the air"


def test_layers_stay_outside_the_layers_under_them(surfaces):
    surface = surfaces["walking"]
    rng = np.random.default_rng(5)
    under = gm.sample_garment(rng, "dress")
    over = gm.sample_garment(rng, "coat")
    parts, entries = gm.dress([under, over], surface, True)
    skirt = next(p for p in parts if p.name == "dress_skirt")
    coat_tail = next(p for p in parts if p.name == "coat_skirt")
    assert [e["layer"] for e in entries] == ["base", "outer"]
    # Every coat-tail vertex is at least as far from the body as the dress skirt under it.
    skirt_tree = trimesh.Trimesh(skirt.vertices.astype(float), skirt.faces, process=False)
    sd = _signed_distance(skirt_tree, coat_tail.vertices.astype(float), confirm=False)
    near = np.abs(sd) < 0.05
    assert (sd[near] > -0.004).mean() > 0.97


def test_building_is_deterministic_and_draws_nothing(surfaces):
    state = np.random.get_state()[1].copy()
    surface = surfaces["sitting"]
    support = garment_support(surface, True)
    for kind in LOOSE_KINDS:
        params = gm.sample_garment(np.random.default_rng(11), kind.name)
        again = gm.sample_garment(np.random.default_rng(11), kind.name)
        assert params == again
        a, _ = gm.dress([params], surface, False, support)
        b, _ = gm.dress([again], surface, False, support)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x.vertices, y.vertices)
            np.testing.assert_array_equal(x.faces, y.faces)
    bag = bg.sample_bag(np.random.default_rng(3), 0.5, "adult", {"handbag": 0.0})
    assert bag is None or bag == bg.sample_bag(np.random.default_rng(3), 0.5, "adult",
                                               {"handbag": 0.0})
    assert np.array_equal(np.random.get_state()[1], state), "the global RNG was used"


def test_sampling_a_garment_draws_only_from_its_own_stream():
    """One garment's generator decides it alone: drawing another garment before it from a
    different generator changes nothing."""
    for kind in LOOSE_KINDS:
        alone = gm.sample_garment(np.random.default_rng(2), kind.name)
        np.random.default_rng(9).random(100)
        other = gm.sample_garment(np.random.default_rng(4), "coat")
        assert gm.sample_garment(np.random.default_rng(2), kind.name) == alone
        assert other != alone


def test_outfits_layer_and_record_type_and_fit():
    rng = np.random.default_rng(0)
    outfits = [gm.sample_outfit(rng, float(rng.random()), {}, "adult") for _ in range(400)]
    outer = [o for o in outfits if o.outer]
    assert 0.15 < len(outer) / len(outfits) < 0.5
    assert all(o.dress or o.top in ("tshirt", "long_sleeve", "tank") for o in outer)
    names = {n for o in outfits for n in o.names()}
    assert {"coat", "open_jacket", "hoodie", "wide_trousers", "skirt", "dress"} <= names
    simple = [gm.sample_outfit(rng, 0.5, {}, "adult", simple=True) for _ in range(200)]
    assert not any(o.outer for o in simple)
    assert not {"hoodie", "wide_trousers"} & {n for o in simple for n in o.names()}
    for name in gm.GARMENTS:
        params = gm.sample_garment(np.random.default_rng(1), name)
        entry = gm.clothing_entry(params)
        assert entry["type"] == name and entry["fit"] in FITS
        json.dumps(entry)
    assert gm.clothing_entry(gm.sample_garment(rng, "coat"))["fit"] == "loose"
    # A tight shell reports "regular" where it was drawn with a regular fit's ease.
    trousers = gm.sample_garment(rng, "trousers")
    assert gm.clothing_entry(trousers)["fit"] == ("regular" if trousers.shell.ease >= 0.008
                                                  else "tight")
    fits = {gm.clothing_entry(gm.sample_garment(np.random.default_rng(k), "tshirt"))["fit"]
            for k in range(20)}
    assert fits == {"tight", "regular"}


def test_shoes_stand_on_soles(surfaces):
    surface = surfaces["standing"]
    params = gm.sample_garment(np.random.default_rng(0), "shoes")
    simple = gm.sample_garment(np.random.default_rng(0), "shoes", simple=True)
    shoe = gm.build_garment(params, surface, True)[0]
    bare = gm.build_garment(simple, surface, True)[0]
    assert simple.sole is None and params.sole is not None
    toe, heel = params.sole
    foot_low = surface.vertices[:, 2].min()
    # The sole is the lowest point, at least the toe thickness below the foot plus the shell.
    assert shoe.vertices[:, 2].min() <= bare.vertices[:, 2].min() - toe + 1e-3
    assert shoe.vertices[:, 2].min() >= foot_low - params.shell.thickness - heel - 0.01
    assert len(shoe.faces) > len(bare.faces) and shoe.uv.shape == (len(shoe.faces), 3, 2)


def test_bags_are_carried_outside_the_body(surfaces):
    rng = np.random.default_rng(1)
    draws = [bg.sample_bag(rng, 0.5, "adult") for _ in range(400)]
    share = np.mean([d is not None for d in draws])
    assert 0.15 < share < 0.35
    assert {d.kind for d in draws if d} == {"shoulder_bag", "backpack", "handbag"}
    for family in FAMILIES:
        surface = surfaces[family]
        mesh = _body_mesh(surface)
        for kind in ("shoulder_bag", "backpack", "handbag"):
            params = next(d for d in draws if d and d.kind == kind)
            parts = bg.build_bag(params, surface)
            assert all(p.role == "accessory" for p in parts)
            assert parts[0].name == bg.MESH_NAME[kind]
            sd = _signed_distance(mesh, parts[0].vertices.astype(float))
            assert sd.min() > 0.0, f"{family}/{kind}: the bag is {-sd.min() * 1000:.0f} mm in"


def test_cut_edges_are_smooth_curves(surfaces):
    """A cut along mesh edges zig-zags by a triangle row; smoothed, each edge vertex lies within
    a millimetre or two of the middle of its neighbours along the edge."""
    surface = surfaces["standing"]
    r = surface.regions
    for name in ("tshirt", "tank", "trousers"):
        params = gm.sample_garment(np.random.default_rng(3), name)
        mask = gm.coverage_mask(r, params.shell.cut)
        rough = shell(name, surface.vertices, surface.normals, r, surface.face_uv, mask,
                      params.shell.thickness, params.material)
        clean = gm.build_shell(params.shell, params.material, surface)

        def wiggle(part):
            idx, nb = boundary_neighbours(part.faces, len(part.vertices))
            v = part.vertices.astype(float)
            return np.linalg.norm(v[idx] - 0.5 * (v[nb[:, 0]] + v[nb[:, 1]]), axis=1)

        # Rough: 14-17 mm (a triangle row); clean: 4 mm (the offset along varying normals).
        assert np.percentile(wiggle(clean), 95) < 0.35 * np.percentile(wiggle(rough), 95)
        assert np.percentile(wiggle(clean), 95) < 0.005, name
    # Smoothing moves edge vertices in their tangent plane only.
    v = np.array([[0, 0, 0], [1, 0.3, 0], [2, 0, 0], [1, -1, 0.0]])
    f = np.array([[0, 3, 1], [1, 3, 2]])
    out = smooth_boundary(v, np.tile([0, 0, 1.0], (4, 1)), f, iterations=1)
    assert np.allclose(out[:, 2], 0) and out[1, 1] < 0.3


def test_a_reaching_person_is_covered_by_a_hanging_top(body):
    """The reaching pose (an arm up, the torso turned) in a jumper: every body vertex of its
    region (two rings off the cut edge, not in a crease) has its normal ray cross the jumper
    (this pose and draw used to leave 2 of ~2,000 torso vertices uncovered)."""
    surface = _surface(body, "reaching", 3)
    r = surface.regions
    params = gm.sample_garment(np.random.default_rng(1), "jumper")
    parts, _ = gm.dress([params], surface, True, garment_support(surface, False))
    idx = np.flatnonzero(_interior(r, gm.cloth_region(params.cloth, r)))
    idx = idx[~_in_crease(surface, idx)]
    bad = _missed(surface, idx, _garment_mesh(params, parts), reach=0.15)
    assert len(bad) == 0, (f"reaching/jumper: {len(bad)} of {len(idx)} poke out "
                           f"({', '.join(sorted(set(r.segment[bad])))})")


def test_collars_and_lapels_are_wound_like_their_garment(dressed):
    """No two faces of a coat or an open jacket run an edge the same way (the mesh has one
    outward side): collar and lapel strips were wound by vertex index, flipped every few
    segments along the edge, and rendered as dark pleats."""
    for family in FAMILIES:
        for name in ("coat", "open_jacket"):
            for seed in range(2):
                params, parts = dressed[family, name, seed]
                if params.cloth.collar is None:
                    continue
                part = next(p for p in parts if p.name == name)
                f = part.faces.astype(np.int64)
                runs = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
                key = runs[:, 0] * len(part.vertices) + runs[:, 1]
                twice = len(key) - len(np.unique(key))
                assert twice == 0, f"{family}/{name}#{seed}: {twice} edges run the same way twice"


def test_cached_topology_builds_what_a_fresh_build_does(surfaces):
    """The faces-keyed caches of datagen/people/shells.py (neighbour means, corners, edges)
    give the meshes a fresh build gives, whatever was built before."""
    from datagen.people import shells

    surface = surfaces["walking"]
    support = garment_support(surface, False)
    outfit = [gm.sample_garment(np.random.default_rng(4), name)
              for name in ("tshirt", "shoes", "coat")]
    shells._BY_FACES.clear()
    fresh, _ = gm.dress(outfit, surface, True, support)
    gm.dress(outfit[::-1], surface, True, support)  # other garments first: a warm cache
    cached, _ = gm.dress(outfit, surface, True, support)
    assert len(shells._BY_FACES) > 0
    for x, y in zip(fresh, cached, strict=True):
        np.testing.assert_array_equal(x.vertices, y.vertices)
        np.testing.assert_array_equal(x.faces, y.faces)


def test_kept_witnesses_only_keep_lines_that_still_cross(surfaces):
    """shells.Witnesses casts again only the lines whose witness face moved: it finds what a
    fresh :func:`uncovered` finds on an unmoved shell, and after a move it reports no line
    covered that the fresh check reports uncovered, only (at most) fewer uncovered."""
    from datagen.people.shells import Witnesses, uncovered

    surface = surfaces["standing"]
    params = gm.sample_garment(np.random.default_rng(2), "tshirt")
    part = gm.build_shell(params.shell, params.material, surface)
    r = surface.regions
    used = np.unique(r.faces[r.faces_within(gm.coverage_mask(r, params.shell.cut))])
    base = np.asarray(surface.vertices, dtype=float)[used]
    normals = np.asarray(surface.normals, dtype=float)[used]
    shell_v = part.vertices.astype(float)
    faces = part.faces.astype(np.int64)
    centres = np.arange(len(base))
    witnesses = Witnesses(faces, len(base))
    first = witnesses.uncovered(base, normals, shell_v, centres, 0.01)
    np.testing.assert_array_equal(first, uncovered(base, normals, shell_v, faces, centres, 0.01))
    # Sink a patch of the shell onto the skin: its lines lose their witnesses.
    sunk = shell_v.copy()
    patch = np.linalg.norm(base - base[len(base) // 2], axis=1) < 0.05
    sunk[patch] = base[patch] - 0.002 * normals[patch]
    kept = witnesses.uncovered(base, normals, sunk, centres, 0.01)
    fresh = uncovered(base, normals, sunk, faces, centres, 0.01)
    assert fresh[patch].any() and kept[patch].any()
    assert not (kept & ~fresh).any()
    np.testing.assert_array_equal(kept[patch], fresh[patch])
