"""Hair strands, brows and headwear without Blender: styles, volume, hairline, clearance from the
body, hats pressing the hair, glasses clear of the face, the scene JSON record."""

import dataclasses
import itertools

import numpy as np
import pytest
from scipy.spatial import cKDTree

from datagen.humans import body_model
from datagen.people import garments as gm
from datagen.people import hair as hr
from datagen.people import headwear as hw
from datagen.people.person import build_local_person, look_of, sample_look
from datagen.people.poses import angles_motion, empty_angles, library_pose
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds

OUTFIT = gm.Outfit("tshirt", "trousers", False, True)


@pytest.fixture(scope="module")
def body():
    return body_model()


def _person(body, style, k=0, headwear=None, family="standing", motion=None):
    seeds = Seeds(21).child("person", k)
    look = look_of(seeds, sample_look(seeds, body, PersonsRecipe()).phenotype, OUTFIT, style)
    look = dataclasses.replace(look, headwear=headwear or hw.HeadwearParams())
    return build_local_person(body, look, motion or library_pose(family, np.random.default_rng(k)))


def _off_body(person, points):
    """Signed distance (N,) of ``points`` (N, 3) from the body: along the nearest body vertex's
    normal (negative inside)."""
    from datagen.people.regions import vertex_normals

    b = person.meshes[0]
    normals = vertex_normals(b.vertices.astype(float), b.faces)
    _, idx = cKDTree(b.vertices).query(points)
    return np.einsum("ij,ij->i", points - b.vertices[idx], normals[idx])


def test_the_catalogue_has_the_issue_styles():
    assert {"long", "curly", "afro", "ponytail", "bun", "braids", "buzz", "bald"} <= set(
        hr.HAIR_STYLES)
    assert len(hr.HAIR_STYLES) >= 8
    with pytest.raises(ValueError, match="unknown hair style 'mohawk'"):
        hr.hair_cut("mohawk")


@pytest.mark.parametrize("style", [s for s in hr.HAIR_STYLES if s != "bald"])
def test_strands_stay_off_the_body_and_have_a_reasonable_count(body, style):
    # A standing pose whose head turns towards a shoulder (the braids' scalp strands, combed to
    # ties low behind the ears, once dipped 1.9 mm into it).
    person = _person(body, style, motion=library_pose("standing", np.random.default_rng(0)))
    hair = [m for m in person.meshes if m.role == "hair"]
    assert hair and all(m.strand_count > 0 for m in hair)
    total = sum(m.strand_count for m in hair)
    assert 1000 <= total <= 20000, total
    for m in hair:
        st = m.strands()
        assert st.shape == (m.strand_count, m.curve_points, 3) and np.isfinite(st).all()
        assert m.curve_radius.shape == (m.curve_points,) and (m.curve_radius > 0).all()
        assert len(m.faces) and m.faces.max() < m.surface_vertex_count()
        # Roots on the skin; every other point outside it (1 mm of slack for the nearest-vertex
        # normal this measures with).
        off = _off_body(person, st[:, 1:].reshape(-1, 3).astype(float))
        assert off.min() > -0.001, f"{m.name}: {(off <= -0.001).sum()} points, {off.min()}"


@pytest.mark.parametrize("style", ["afro", "curly"])
def test_voluminous_styles_stand_at_least_2_cm_off_the_scalp(body, style):
    person = _person(body, style)
    st = person.meshes[[m.role for m in person.meshes].index("hair")].strands()
    off = _off_body(person, st.reshape(-1, 3).astype(float))
    assert np.percentile(off, 90) >= 0.02, np.percentile(off, [50, 90])


def test_the_hairline_is_a_smooth_feathered_curve_not_the_mesh_edges(body):
    """Roots are sampled inside the faces up to a continuous hairline: practically none sits on
    a vertex, and across the forehead the hairline's height (the low 5 % of the roots in 8 mm
    wide bins) follows a smooth curve within 4 mm, not the staircase of whole faces."""
    # Upright, head straight (library poses turn and tilt the head): heights compare across it.
    person = _person(body, "short", motion=angles_motion("standing", empty_angles(), 0.0, 1, 30.0))
    st = person.meshes[[m.role for m in person.meshes].index("hair")].strands()
    roots = st[:, 0].astype(float)
    d, _ = cKDTree(person.meshes[0].vertices).query(roots)
    assert (d < 1e-5).mean() < 0.01
    joints = dict(zip(body.joint_names, person.joints))
    # The head's own frame: poses may turn the head, so "forward" is from the ears to the nose.
    forward = joints["nose"] - 0.5 * (joints["left_ear"] + joints["right_ear"])
    forward[2] = 0.0
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    rel = roots - joints["nose"]
    front = roots[rel @ forward > -0.04]
    x = (front - joints["nose"]) @ right
    edges = np.arange(-0.04, 0.0401, 0.008)
    heights = [np.percentile(front[(x >= lo) & (x < hi), 2], 5)
               for lo, hi in itertools.pairwise(edges)]
    mids = 0.5 * (edges[:-1] + edges[1:])
    residual = heights - np.polyval(np.polyfit(mids, heights, 2), mids)
    assert np.abs(residual).max() < 0.004, np.round(heights, 4)


def test_building_hair_is_deterministic_and_leaves_the_global_rng_alone(body):
    state = np.random.get_state()[1].copy()
    a, b = _person(body, "braids", 3), _person(body, "braids", 3)
    for x, y in zip(a.meshes, b.meshes, strict=True):
        np.testing.assert_array_equal(x.vertices, y.vertices)
    assert np.array_equal(np.random.get_state()[1], state)


def test_brows_for_everyone_and_the_scene_json_hair_record(body):
    for style in ("bald", "long"):
        person = _person(body, style)
        brows = [m for m in person.meshes if m.role == "facial_hair" and m.name == "brows"]
        assert len(brows) == 1 and brows[0].strand_count >= 100
        record = person.placed(1, (0.0, 0.0), 0.0).to_json()["hair"]
        assert record["style"] == style
        assert len(record["colour"]) == 3
        if style == "long":
            assert 0.25 <= record["length_m"] <= 0.5 and record["volume_m"] > 0


def _lashes_and_eyes(body, person):
    """The lash part and, per eye (left, right), the eyeball's posed centre (3,) and radius."""
    lashes = [m for m in person.meshes if m.name == "lashes"]
    assert len(lashes) == 1 and lashes[0].role == "facial_hair" and not len(lashes[0].faces)
    skin = person.meshes[0].vertices.astype(float)
    eye = body.eye_coordinates[:, 2] > 0
    balls = []
    for side in (1.0, -1.0):
        ball = skin[eye & (np.sign(body.template_rest[:, 0]) == side)]
        centre = ball.mean(axis=0)
        balls.append((centre, np.linalg.norm(ball - centre, axis=1).mean()))
    return lashes[0], balls


@pytest.mark.parametrize("expression", ["neutral", "blink"])
def test_lashes_grow_from_both_lid_margins_and_stay_off_the_eyeballs(body, expression):
    from datagen.people.face import sample_expression

    seeds = Seeds(21).child("person", 1)
    look = look_of(seeds, sample_look(seeds, body, PersonsRecipe()).phenotype, OUTFIT, "long")
    look = dataclasses.replace(look, expression=sample_expression(np.random.default_rng(1),
                                                                  expression))
    person = build_local_person(body, look, library_pose("standing", np.random.default_rng(1)))
    lashes, balls = _lashes_and_eyes(body, person)
    st = lashes.strands().astype(float)
    assert 160 <= lashes.strand_count <= 240 and st.shape[1] >= 4
    # Roots within 3 mm of the posed lid margin (the chains of margin vertices, densely
    # resampled so the distance is to the margin line, not its vertices).
    skin = person.meshes[0].vertices.astype(float)
    line = []
    for upper, lower in hr.lid_margins(body.template_rest.astype(float), body.eye_coordinates):
        for chain in (upper, lower):
            p = skin[chain]
            t = np.linspace(0, 1, 20)[:, None, None]
            line.append((p[:-1] * (1 - t) + p[1:] * t).reshape(-1, 3))
    d, _ = cKDTree(np.concatenate(line)).query(st[:, 0])
    assert d.max() < 0.003, d.max()
    # Both eyes get lashes; every point past the root is outside its eyeball.
    for centre, radius in balls:
        mine = np.linalg.norm(st[:, 0] - centre, axis=1) < 0.03
        assert mine.sum() >= 80
        assert (np.linalg.norm(st[mine, 1:] - centre, axis=-1) > radius).all()
    # Length 4-10 mm, upper lashes (above the eye centre) longer than the lower ones.
    length = np.linalg.norm(np.diff(st, axis=1), axis=-1).sum(axis=1)
    assert length.min() > 0.0025 and length.max() < 0.011, (length.min(), length.max())
    if expression == "neutral":
        # Upper lashes (on the brow's side of the eyeball's centre) outnumber and outgrow the
        # lower ones on each eye.
        brow = next(m for m in person.meshes if m.name == "brows").strands()[:, 0].astype(float)
        for centre, _ in balls:
            mine = np.linalg.norm(st[:, 0] - centre, axis=1) < 0.03
            up = brow[np.linalg.norm(brow - centre, axis=1) < 0.04].mean(axis=0) - centre
            ahead = st[mine, 0].mean(axis=0) - centre
            ahead /= np.linalg.norm(ahead)
            up -= (up @ ahead) * ahead
            above = (st[mine, 0] - centre) @ up > 0
            assert 0.6 < above.mean() < 0.8, above.mean()
            assert length[mine][above].mean() > length[mine][~above].mean() + 0.002


def test_simple_people_have_no_lashes_and_lashes_are_deterministic(body):
    a, b = _person(body, "short", 4), _person(body, "short", 4)
    la, lb = (_lashes_and_eyes(body, p)[0] for p in (a, b))
    np.testing.assert_array_equal(la.vertices, lb.vertices)
    seeds = Seeds(21).child("person", 4)
    look = look_of(seeds, sample_look(seeds, body, PersonsRecipe()).phenotype, OUTFIT, "short",
                   simple=True)
    person = build_local_person(body, look, library_pose("standing", np.random.default_rng(4)))
    assert not [m for m in person.meshes if m.role == "facial_hair"]


def test_a_hat_presses_the_hair_under_it_and_glasses_clear_the_face(body):
    rng = np.random.default_rng(0)
    for k, (hat, style) in enumerate((("beanie", "long"), ("cap", "short"), ("sunhat", "bob"))):
        params = hw.headwear_of(rng, "adult", hat, "glasses")
        person = _person(body, style, k, params)
        spec = person.placed(1, (0.0, 0.0), 0.0)
        assert {hat, "glasses"} <= set(spec.accessories)
        names = {m.name: m for m in person.meshes if m.role == "accessory"}
        assert {hat, "glasses", "glasses_lenses"} <= set(names)
        # Every hair point inside the dome where the dome is above it (a ray straight up
        # from a hair point under the hat meets the hat before leaving it).
        import trimesh

        dome = trimesh.Trimesh(names[hat].vertices, names[hat].faces, process=False)
        hair = np.concatenate([m.vertices for m in person.meshes if m.role == "hair"])
        head = hr.head_frame(_surface(body, person))
        up = np.tile(head.axes[:, 2], (len(hair), 1))
        q = head.local(hair.astype(float))
        crown = q[:, 2] > 0.6 * head.radii[2]
        hits = dome.ray.intersects_any(hair[crown], up[crown])
        assert hits.mean() >= 0.99, f"{hat}: {(~hits).sum()} crown hair points above the hat"
        # Glasses: 1 mm or more from the skin everywhere.
        for part in ("glasses", "glasses_lenses"):
            off = _off_body(person, names[part].vertices.astype(float))
            assert off.min() > 0.001, (part, off.min())


def _surface(body, person):
    """The posed body surface of ``person`` (local frame), as the builders saw it."""
    from datagen.people.regions import BodySurface, body_regions, vertex_normals

    rest = body.rest(person.look.phenotype.values)
    b = person.meshes[0]
    v = b.vertices.astype(float)
    # The head moved rigidly from rest to here: recover its transform from the head vertices.
    head = body_regions(body).segment == "head"
    src, dst = rest.vertices[head], v[head]
    sc, dc = src.mean(0), dst.mean(0)
    u, _, vt = np.linalg.svd((src - sc).T @ (dst - dc))
    rot = (u @ vt).T
    if np.linalg.det(rot) < 0:
        vt[-1] *= -1
        rot = (u @ vt).T
    transform = np.eye(4)
    transform[:3, :3], transform[:3, 3] = rot, dc - rot @ sc
    return BodySurface(v, vertex_normals(v, b.faces), body_regions(body), body.face_uv,
                       rest.vertices, transform)


def test_sampled_headwear_respects_the_hair_and_records_names():
    rng = np.random.default_rng(1)
    drawn = [hw.sample_headwear(rng, "elder", "afro") for _ in range(300)]
    assert all(d.hat is None for d in drawn), "no hat on an afro"
    assert 0.35 < np.mean([d.glasses is not None for d in drawn]) < 0.75
    drawn = [hw.sample_headwear(rng, "adult", "short") for _ in range(400)]
    assert {d.hat for d in drawn} >= {None, *hw.HATS}
    with pytest.raises(ValueError, match="unknown headwear"):
        hw.headwear_of(rng, "adult", "crown", None)


@pytest.mark.parametrize("group", ["child", "adult"])
def test_no_hair_lies_in_front_of_the_face_of_an_upright_person(body, group):
    """Seen from the front, head straight: no hair point of any style (strands, caps, buns,
    braids, ties) lies in front of the ears (1.5 cm ahead of the ear joint: sideburns may reach
    there) within the face from the brows' height down to the chin and between the brows'
    outer ends, on a young child's head and on an adult's."""
    from datagen.people.regions import body_regions

    recipe = PersonsRecipe(age_mix={group: 1.0})
    k = next(k for k in range(50) if group != "child" or sample_look(
        Seeds(21).child("person", k), body, recipe).phenotype.years < 8)
    seeds = Seeds(21).child("person", k)
    phenotype = sample_look(seeds, body, recipe).phenotype
    look = look_of(seeds, phenotype, OUTFIT, "bald")
    person = build_local_person(body, look, angles_motion("standing", empty_angles(), 0.0, 1,
                                                          30.0))
    surface = _surface(body, person)
    joints = dict(zip(body.joint_names, person.joints))
    assert joints["nose"][1] < joints["left_ear"][1] - 0.05  # facing -y, upright
    brows = next(m for m in person.meshes if m.name == "brows").strands()[:, 0].astype(float)
    top, half_width = brows[:, 2].mean(), np.abs(brows[:, 0] - joints["nose"][0]).max()
    regions = body_regions(body)
    midline = (regions.segment == "head") & (np.abs(regions.pos[:, 0]) < 0.015) & (
        regions.pos[:, 1] < regions.landmarks["ear_y"] - 0.04)
    chin = person.meshes[0].vertices[midline, 2].min()
    assert 0.08 < top - chin < 0.16, (top, chin)
    rng = np.random.default_rng(0)
    for style in (s for s in hr.HAIR_STYLES if s != "bald"):
        params = hr.sample_hair(rng, style, group, phenotype.years)
        points = np.concatenate([m.vertices for m in hr.build_hair(params, surface)]).astype(float)
        ahead = (points[:, 2] < top) & (points[:, 2] > chin) & (
            np.abs(points[:, 0] - joints["nose"][0]) < half_width) & (
            points[:, 1] < joints["left_ear"][1] - 0.015)
        assert not ahead.any(), f"{style}: {ahead.sum()} hair points over the face"


def test_the_head_s_nearest_body_vertex_is_the_whole_body_s(body):
    """Strands are pushed off the body by the nearest vertex within 6 cm; the head frame's
    grid gives the same answer as a KD tree over the whole body, near the scalp, down long
    hair's reach and far from the head (over 35 cm from its centre) alike."""
    person = _person(body, "long")
    head = hr.head_frame(_surface(body, person))
    rng = np.random.default_rng(0)
    points = head.centre + rng.normal(0.0, 1.0, (4000, 3)) * [0.12, 0.12, 0.25]
    d, idx = head.nearest(points)
    want_d, want_idx = cKDTree(head.points).query(points, distance_upper_bound=hr.BODY_SEARCH)
    assert np.isfinite(d).sum() > 1000 and (~np.isfinite(d)).sum() > 100
    assert (np.linalg.norm(points - head.centre, axis=1) > 0.35).sum() > 100
    np.testing.assert_array_equal(idx, want_idx)
    np.testing.assert_array_equal(d, want_d)


def test_glasses_on_a_bowed_head_rest_on_the_nose_bridge_in_front_of_the_eyes(body):
    """A head bowed 40 degrees: the frame's bridge lies on the nose's bridge (within 5 mm of its
    skin) and the lenses stand 8-20 mm in front of the eyeballs, not out past the nose tip."""
    angles = empty_angles()
    angles["neck"], angles["head"] = np.array([25.0, 0.0, 0.0]), np.array([15.0, 0.0, 0.0])
    motion = angles_motion("standing", angles, 0.0, 1, 30.0)
    params = hw.headwear_of(np.random.default_rng(2), "adult", None, "glasses")
    person = _person(body, "short", 3, params, motion=motion)
    joints = dict(zip(body.joint_names, person.joints))
    ears = 0.5 * (joints["left_ear"] + joints["right_ear"])
    assert joints["nose"][2] < ears[2] - 0.03  # bowed
    head = hr.head_frame(_surface(body, person))
    names = {m.name: m for m in person.meshes}
    skin = head.local(names["body"].vertices.astype(float))
    frame = head.local(names["glasses"].vertices.astype(float))
    lenses = head.local(names["glasses_lenses"].vertices.astype(float))
    cornea = skin[body.eye_coordinates[:, 2] > 0, 1].min()
    ahead = cornea - lenses[:, 1].max()
    assert 0.008 < ahead < 0.02, ahead
    bridge = frame[np.abs(frame[:, 0]) < 0.003]
    nose = skin[(np.abs(skin[:, 0]) < 0.003) & (np.abs(skin[:, 2] - bridge[:, 2].mean()) < 0.004)]
    assert len(bridge) and len(nose)
    gap = nose[:, 1].min() - bridge[:, 1].max()
    assert 0.0 < gap < 0.005, gap


def test_an_afro_covers_the_temples_beside_the_brows(body):
    """A 13-year-old's afro: strand roots on both temples (beside the brows' outer ends, in
    front of the ears, from just above the eyes), where other styles' hairline has risen."""
    from datagen.people.regions import body_regions

    regions = body_regions(body)
    lm, pos = regions.landmarks, regions.pos
    temples = (regions.segment == "head") & (np.abs(pos[:, 0]) > 0.062) & (
        pos[:, 1] < lm["ear_y"] - 0.015) & (pos[:, 2] > lm["eye_z"] + 0.018) & (
        pos[:, 2] < lm["eye_z"] + 0.03)
    assert temples.sum() > 4
    assert not (hr.scalp_mask(regions, 0.03) & temples).any()
    recipe = PersonsRecipe(age_mix={"child": 1.0})
    seeds = next(s for s in (Seeds(21).child("person", k) for k in range(60))
                 if sample_look(s, body, recipe).phenotype.years > 11)
    look = look_of(seeds, sample_look(seeds, body, recipe).phenotype, OUTFIT, "afro")
    person = build_local_person(body, look, angles_motion("standing", empty_angles(), 0.0, 1,
                                                          30.0))
    hair = next(m for m in person.meshes if m.role == "hair")
    roots = hair.strands()[:, 0].astype(float)
    skin = person.meshes[0].vertices.astype(float)
    for side in (1.0, -1.0):
        near = cKDTree(skin[temples & (np.sign(pos[:, 0]) == side)]).query(roots)[0] < 0.006
        assert near.sum() >= 5, (side, near.sum())


def test_short_hair_lies_on_the_scalp_combed_from_the_crown(body):
    """Short hair follows the scalp within about a centimetre (a straight strand leaving it along
    a tangent stood off the crown like a bristle) and is combed from the crown's whorl: forward
    on top in front of the ears, down at the back."""
    person = _person(body, "short", motion=angles_motion("standing", empty_angles(), 0.0, 1,
                                                         30.0))
    st = next(m for m in person.meshes if m.role == "hair").strands().astype(float)
    off = _off_body(person, st[:, 1:].reshape(-1, 3))
    assert np.percentile(off, 99) < 0.01, np.percentile(off, [50, 90, 99])
    joints = dict(zip(body.joint_names, person.joints))
    ears = 0.5 * (joints["left_ear"] + joints["right_ear"])
    forward = joints["nose"] - ears
    forward[2] = 0.0
    forward /= np.linalg.norm(forward)
    rel, chord = st[:, 0] - ears, st[:, -1] - st[:, 0]
    top = (rel[:, 2] > 0.07) & (rel @ forward > 0.0)
    back = (rel @ forward < -0.06) & (rel[:, 2] < 0.05)
    assert top.sum() > 100 and back.sum() > 100
    assert (chord[top] @ forward > 0).mean() > 0.8
    assert (chord[back][:, 2] < 0).mean() > 0.9
