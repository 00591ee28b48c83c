"""People: phenotype priors, skin, garments and hair meshes, the pose library."""


import numpy as np
import pytest
import trimesh

from datagen.humans import body_model
from datagen.people import garments as gm
from datagen.people import hair as hr
from datagen.people.catalogue import SHELL_KINDS
from datagen.people.person import build_local_person, height_table, look_of, sample_look
from datagen.people.phenotypes import (
    AGE_YEARS,
    age_value,
    age_years,
    sample_phenotype,
    sample_skin,
)
from datagen.people.poses import (
    FAMILIES,
    JOINT_LIMITS,
    library_motion,
    library_pose,
    sample_angles,
)
from datagen.people.regions import body_regions, vertex_normals
from datagen.people.retarget import anny_world_rotations
from datagen.people.shells import drape, shell
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds


@pytest.fixture(scope="module")
def body():
    return body_model()


def test_age_mapping_follows_annys_anchors():
    assert age_years(0.0) == 1.0 and age_years(1 / 3) == pytest.approx(11.0)
    assert age_years(2 / 3) == pytest.approx(25.0) and age_years(1.0) == 90.0
    for years in (3.0, 17.0, 40.0, 85.0):
        assert age_years(age_value(years)) == pytest.approx(years)


def test_phenotype_priors_give_realistic_people(body):
    rng = np.random.default_rng(0)
    table = height_table(body)
    draws = [sample_phenotype(rng, table) for _ in range(400)]
    groups = np.array([d.group for d in draws])
    assert 0.06 < (groups == "child").mean() < 0.2 and 0.65 < (groups == "adult").mean() < 0.85
    for d in draws:
        assert all(0.0 <= v <= 1.0 for v in d.values.values())
        lo, hi = AGE_YEARS[d.group]
        assert lo <= d.years <= hi
    adults = [d for d in draws if d.group == "adult"]
    men = [d.stature_m for d in adults if d.values["gender"] < 0.2]
    women = [d.stature_m for d in adults if d.values["gender"] > 0.8]
    assert 1.70 < np.mean(men) < 1.80 and 1.57 < np.mean(women) < 1.67
    assert 1.45 < min(men + women) and max(men + women) < 2.0
    # The inverted Anny height value really gives the drawn stature (rest mesh, measured).
    for d in draws[:12]:
        measured = np.ptp(body.rest(d.values).vertices[:, 2])
        if 0.0 < d.values["height"] < 1.0:
            assert abs(measured - d.stature_m) < 0.03, (d, measured)


def test_skin_varies_over_a_realistic_range():
    rng = np.random.default_rng(1)
    skins = [sample_skin(rng) for _ in range(200)]
    lum = np.array([np.dot(s.base_color, [0.2126, 0.7152, 0.0722]) for s in skins])
    assert lum.min() < 0.1 and lum.max() > 0.4  # very dark to very light skin
    assert all(s.kind == "skin" and 0.35 <= s.roughness <= 0.6 for s in skins)
    sss = np.array([s.params["subsurface"] for s in skins])
    assert 0.05 <= sss.min() and sss.max() <= 0.25 and sss.std() > 0.03
    assert all(s.base_color[0] > s.base_color[1] > s.base_color[2] for s in skins)


def _posed(body, family, seed, phenotype=None):
    rng = np.random.default_rng(seed)
    ph = phenotype or {k: float(rng.uniform(0.3, 0.7)) for k in body.phenotype_labels}
    rest = body.rest(ph)
    rot = anny_world_rotations(library_pose(family, rng), body.bone_labels, body.bone_parents,
                               rest.bone_poses)
    v = body.pose(rest, rot).vertices[0]
    return v, vertex_normals(v, body.faces)


def _uncovered(v, normals, idx, part, start=0.005, reach=0.05):
    """Which body vertices ``idx`` are not under the garment: a ray from 5 mm inside the body
    along the outward normal must cross the garment within 5 cm. A body point sticking out of
    the garment by more than 5 mm starts that ray outside it and misses."""
    mesh = trimesh.Trimesh(part.vertices.astype(float), part.faces, process=False)
    origins = v[idx] - start * normals[idx]
    hit_loc, ray, _ = mesh.ray.intersects_location(origins, normals[idx], multiple_hits=True)
    hit = np.zeros(len(idx), bool)
    d = np.einsum("ij,ij->i", hit_loc - origins[ray], normals[idx][ray])
    hit[ray[(d > 0) & (d < reach)]] = True
    return idx[~hit]


def _interior(regions, mask):
    """Vertices of the mask whose every incident face is inside it (not on the cut edge)."""
    faces = regions.faces
    bad = np.zeros(len(mask), bool)
    bad[faces[~mask[faces].all(axis=1)].ravel()] = True
    return mask & ~bad


def _where(regions, idx):
    segments, counts = np.unique(regions.segment[idx], return_counts=True)
    return ", ".join(f"{s} {c}" for s, c in zip(segments, counts))


@pytest.mark.parametrize("family", FAMILIES)
def test_no_body_vertex_pokes_through_its_garment(body, family):
    regions = body_regions(body)
    v, n = _posed(body, family, seed=len(family))
    rng = np.random.default_rng(len(family))
    # Every tight piece of the catalogue (tops, bottoms, shoes, a dress's top, the fitted skirt)
    # at its thickest: the thickest offsets fold most in creases (armpits, inner elbows, crotch,
    # toes). Every covered vertex off the cut edge; none may poke out.
    assert len(SHELL_KINDS) == 9
    for kind in SHELL_KINDS:
        cut = gm.sample_cut(rng, kind.coverage)
        mask = gm.coverage_mask(regions, cut)
        part = shell(kind.name, v, n, regions, body.face_uv, mask, kind.thickness[1],
                     gm.fabric(rng), kind.smoothing)
        idx = np.flatnonzero(_interior(regions, mask))
        bad = _uncovered(v, n, idx, part)
        assert len(bad) == 0, (f"{family}/{kind.name}: {len(bad)} of {len(idx)} body vertices "
                               f"poke out ({_where(regions, bad)})")
    # Hair as build_hair grows it (no normal smoothing), at its thickest: the scalp shell of the
    # short styles, and long hair's scalp + nape.
    scalp = hr.scalp_mask(regions, 0.045)
    nape = hr.nape_mask(regions, rng.uniform(*hr.NAPE_DROP), rng.uniform(*hr.NAPE_HALF_WIDTH))
    thickest = hr.THICKNESS[1]
    fuller = 0.008  # what the shell baseline adds for voluminous cuts (hr.build_shell_hair)
    for name, mask, thick in (("hair", scalp, thickest),
                              ("hair_long", scalp | nape, thickest + fuller)):
        part = shell(name, v, n, regions, body.face_uv, mask, thick, gm.fabric(rng))
        idx = np.flatnonzero(_interior(regions, mask))
        bad = _uncovered(v, n, idx, part)
        assert len(bad) == 0, (f"{family}/{name}: {len(bad)} of {len(idx)} body vertices poke "
                               f"out ({_where(regions, bad)})")
    if family in ("standing", "walking", "leaning"):
        part = drape("skirt", v, regions, hem_s=0.5, thickness=0.006, flare=0.05,
                     material=gm.fabric(rng))
        lm = regions.landmarks
        covered = ((regions.segment == "torso") & (regions.pos[:, 2] <= lm["waist_z"])) | (
            ~np.isnan(regions.leg_s) & (regions.leg_s <= 0.5))
        z = v[:, 2]
        covered &= (z < part.vertices[:, 2].max() - 0.08) & (z > part.vertices[:, 2].min() + 0.12)
        # Sideways-facing surface only: a steep ray leaves through the open waist or hem.
        covered &= np.abs(n[:, 2]) < 0.5
        idx = rng.choice(np.flatnonzero(covered), 200, replace=False)
        bad = _uncovered(v, n, idx, part, reach=0.5)
        assert len(bad) == 0, f"{family}/drape: {len(bad)} body vertices outside the skirt"


def test_garments_and_hair_are_separate_meshes_with_uv_and_material(body):
    rng = np.random.default_rng(3)
    seen_garments, seen_hair = set(), set()
    cfg = PersonsRecipe()
    people = Seeds(3)
    for i in range(30):
        look = sample_look(people.child("person", i), body, cfg)
        seen_garments |= set(look.outfit.names())
        seen_hair.add(look.hair.style)
    assert {"trousers", "shoes"} <= seen_garments and len(seen_garments) >= 7
    assert len(seen_hair) >= 4
    for k, style in enumerate(("short", "long", "ponytail", "bun", "bald")):
        seeds = people.child("styled", k)
        look = look_of(seeds, sample_look(seeds, body, cfg).phenotype,
                       gm.Outfit("tshirt", "skirt", False, True), style)
        person = build_local_person(body, look, library_pose("standing", rng))
        roles = [m.role for m in person.meshes]
        assert roles[0] == "body" and roles.count("body") == 1
        assert ("hair" in roles) == (style != "bald")
        for m in person.meshes[1:]:
            assert m.material is not None
            if len(m.faces) == 0:  # strands only (lashes): curves, no surface to map
                assert m.strand_count > 0 and m.uv is None
                continue
            assert m.uv.shape == (len(m.faces), 3, 2)
            assert m.faces.max() < len(m.vertices)
        low = min(float(m.vertices[:, 2].min()) for m in person.meshes)
        assert abs(low) < 1e-6, "the lowest point (a shoe sole) is on z = 0"
        if style in ("ponytail", "bun"):
            assert [m.name for m in person.meshes if m.role == "hair"][-1] == style


@pytest.mark.parametrize("family", FAMILIES)
def test_pose_library_families_respect_joint_limits(body, family):
    from datagen.people import skeleton as sk

    for seed in range(5):
        rng = np.random.default_rng(seed)
        angles = sample_angles(family, rng, noise_deg=40.0)
        assert set(angles) == set(sk.BODY_JOINTS[1:])
        for name, xyz in angles.items():
            key = name.split("_", 1)[1] if name.startswith(("left_", "right_")) else name
            lim = np.array(JOINT_LIMITS.get(key, ((-15, 15),) * 3))
            if name.startswith("right_"):
                xyz = xyz * [1, -1, -1]  # limits are written for the left side
            assert (xyz >= lim[:, 0] - 1e-9).all() and (xyz <= lim[:, 1] + 1e-9).all(), (name, xyz)
        assert library_pose(family, rng).body.shape == (1, 21, 3)


def test_pose_families_look_like_their_names(body):
    def heights(family, seed=0):
        v, _ = _posed(body, family, seed, {k: 0.5 for k in body.phenotype_labels})
        return np.ptp(v[:, 2]), v
    standing, _ = heights("standing")
    sitting, _ = heights("sitting")
    crouching, _ = heights("crouching")
    lying, v = heights("lying")
    assert standing > 1.55 and sitting < 0.85 * standing and crouching < 0.75 * standing
    assert lying < 0.6 and np.ptp(v[:, :2], axis=0).max() > 1.3


def test_motions_are_smooth_and_move(body):
    rest = body.rest({k: 0.5 for k in body.phenotype_labels})
    for family in ("walking", "waving", "standing"):
        m = library_motion(family, np.random.default_rng(4), frames=12, fps=30.0)
        rot = anny_world_rotations(m, body.bone_labels, body.bone_parents, rest.bone_poses)
        v = body.pose(rest, rot).vertices
        step = np.linalg.norm(np.diff(v, axis=0), axis=-1).max(axis=1)
        assert step.max() < 0.1, f"{family}: a vertex jumps {step.max():.3f} m between frames"
        if family != "standing":
            assert np.linalg.norm(v[-1] - v[0], axis=-1).max() > 0.03, f"{family} does not move"
    a = library_motion("walking", np.random.default_rng(5), frames=3)
    b = library_motion("walking", np.random.default_rng(5), frames=3)
    np.testing.assert_array_equal(a.body, b.body)
