"""The room shell has no coincident surfaces (bpy-free): where two of its faces lie in one plane
and overlap, a ray hits either, so the beauty render flickers between them (z-fighting) and a
depth or ID pass may report either. Faces that touch back to back (two solids resting on each
other, like a skirting board on the floor) are hidden inside the solids and allowed; window
frames and panes may not even touch a wall or each other in a plane."""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
import pytest
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from datagen.recipe import RoomRecipe
from datagen.rooms.layout import sample_plan
from datagen.rooms.shell import ShellMaterials, shell_meshes
from datagen.seeds import Seeds
from datagen.spec import StaticMesh
from tests.synthetic import grey_material

PLANE_TOL_M = 1e-5
MIN_OVERLAP_M2 = 1e-7
SEEDS = 16  # plans per recipe variant
WINDOW_CATEGORIES = ("window", "glass")


def _materials(plan) -> ShellMaterials:
    m = grey_material(0.5)
    return ShellMaterials(floors=[m] * len(plan.rooms), walls=[m] * len(plan.rooms), ceiling=m,
                          frame=m, door=m, glass=m, handle=m, skirting=m, ground=m)


def _shell(seed: int, **recipe) -> list[StaticMesh]:
    cfg = dataclasses.replace(RoomRecipe(), **recipe)
    plan = sample_plan(Seeds(seed).rng("layout"), dict(cfg.types), dict(cfg.area_m2), cfg.height,
                       cfg.apartment_prob, cfg.apartment_rooms, cfg.l_shape_prob)
    return shell_meshes(plan, _materials(plan))


def _part_of_face(mesh: StaticMesh) -> np.ndarray:
    """(F,) the connected part (one box, one panel) each face belongs to."""
    f = np.asarray(mesh.faces)
    n = len(mesh.vertices)
    rows, cols = np.concatenate([f[:, 0], f[:, 1]]), np.concatenate([f[:, 1], f[:, 2]])
    _, label = connected_components(coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)),
                                    directed=False)
    return label[f[:, 0]]


def _inside(tri: np.ndarray, box: StaticMesh) -> np.ndarray:
    """(F,) whether each triangle of ``tri`` (F, 3, 3) lies strictly inside ``box``'s bounds."""
    lo, hi = box.bounds()
    return ((tri > lo + 1e-6) & (tri < hi - 1e-6)).all(axis=(1, 2))


def coplanar_overlaps(meshes: list[StaticMesh], solids: tuple[str, ...] = ()) -> list[tuple[str, str, bool, float]]:
    """(mesh a, mesh b, same_facing, area m^2) for every two parts (connected pieces) with
    faces in one plane overlapping by more than MIN_OVERLAP_M2; ``same_facing`` when their
    normals agree. Hidden faces do not count: those strictly inside one of the box meshes named
    in ``solids``, and the part of a same-facing overlap that a third part's face covers back
    to back (inside the solid wall they all belong to)."""
    boxes = [m for m in meshes if m.name in solids]
    planes: dict[tuple, list] = collections.defaultdict(list)
    for mi, mesh in enumerate(meshes):
        tri = np.asarray(mesh.vertices, float)[np.asarray(mesh.faces)]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        area = np.linalg.norm(normal, axis=1)
        normal = normal / np.maximum(area, 1e-30)[:, None]
        parts = _part_of_face(mesh)
        visible = area > 1e-12
        for box in boxes:
            if box is not mesh:
                visible &= ~_inside(tri, box)
        for t in np.nonzero(visible)[0]:
            axis = int(np.argmax(np.abs(normal[t])))
            sign = 1.0 if normal[t, axis] > 0 else -1.0
            # One key for a plane whichever way its faces point.
            key = (tuple(np.round(normal[t] * sign, 4)), round(float(normal[t] @ tri[t, 0]) * sign / PLANE_TOL_M))
            flat = np.delete(tri[t], axis, axis=1)
            planes[key].append(((mi, parts[t], sign), shapely.Polygon(flat)))
    found = []
    for faces in planes.values():
        by_part = collections.defaultdict(list)
        for part, poly in faces:
            by_part[part].append(poly)
        if len({p[:2] for p in by_part}) < 2:
            continue
        regions = {p: shapely.union_all(polys) for p, polys in by_part.items()}
        keys = list(regions)
        for i, a in enumerate(keys):
            for b in keys[i + 1:]:
                if a[:2] == b[:2]:
                    continue
                overlap = regions[a].intersection(regions[b])
                if a[2] == b[2]:
                    behind = [regions[c] for c in keys if c[2] != a[2] and c[:2] not in (a[:2], b[:2])]
                    if behind:
                        overlap = overlap.difference(shapely.union_all(behind))
                if overlap.area > MIN_OVERLAP_M2:
                    found.append((meshes[a[0]].name, meshes[b[0]].name, a[2] == b[2], overlap.area))
    return found


def test_the_checker_finds_coincident_faces():
    from datagen.rooms.geometry import MeshBuilder

    def box_mesh(name, lo, hi):
        b = MeshBuilder()
        b.box(lo, hi)
        v, f, _ = b.arrays()
        return StaticMesh(name, "x", v, f, [grey_material(0.5)])

    wall = box_mesh("wall", (0, 0, 0), (2, 0.2, 2.5))
    flush_frame = box_mesh("frame", (0.5, 0.0, 1.0), (1.0, 0.05, 1.5))  # front face in the wall's
    resting = box_mesh("box", (0.5, 0.0, 2.5), (1.0, 0.1, 2.7))  # standing on the wall
    apart = box_mesh("apart", (3, 0, 0), (4, 0.2, 1))
    slab = box_mesh("slab", (-1, -1, 2.4), (5, 1, 2.6))  # the wall's top face is inside it
    same = coplanar_overlaps([wall, flush_frame])
    assert [(a, b, s) for a, b, s, _ in same] == [("wall", "frame", True)]
    assert same[0][3] == pytest.approx(0.25)
    touching = coplanar_overlaps([wall, resting])
    assert [(a, b, s) for a, b, s, _ in touching] == [("wall", "box", False)]
    assert coplanar_overlaps([wall, apart]) == []
    twin = box_mesh("twin", (1, 0, 0), (3, 0.2, 2.5))  # overlaps the wall's volume
    assert {(a, b, s) for a, b, s, _ in coplanar_overlaps([wall, twin, slab], solids=("slab",))} \
        == {("wall", "twin", True)}  # their fronts and backs; their tops are in the slab
    # Pressed between two more boxes and two slabs, the overlap is inside solids all round.
    front = box_mesh("front", (0, -0.3, 0), (3, 0.0, 2.5))
    back = box_mesh("back", (0, 0.2, 0), (3, 0.5, 2.5))
    floor = box_mesh("floor", (-1, -1, -0.1), (5, 1, 0.1))
    found = coplanar_overlaps([wall, twin, front, back, slab, floor], solids=("slab", "floor"))
    assert found and not any(s for _, _, s, _ in found)


@pytest.mark.parametrize("recipe", [{}, {"apartment_prob": 1.0}, {"apartment_prob": 0.0, "l_shape_prob": 1.0}],
                         ids=["default", "apartments", "l-shapes"])
def test_no_two_shell_surfaces_coincide(recipe):
    windows = 0
    for seed in range(SEEDS):
        meshes = _shell(seed, **recipe)
        category = {m.name: m.category for m in meshes}
        windows += sum(m.category == "window" for m in meshes)
        for a, b, same_facing, area in coplanar_overlaps(meshes, solids=("ceiling", "subfloor")):
            assert not same_facing, f"seed {seed}: {a} and {b} share {area:.2e} m^2 of a plane, facing alike"
            near_window = category[a] in WINDOW_CATEGORIES or category[b] in WINDOW_CATEGORIES
            # A frame's own rails and stiles butt against each other; nothing else may.
            assert not (near_window and a != b), \
                f"seed {seed}: {a} touches {b} in a plane ({area:.2e} m^2)"
    assert windows >= SEEDS, "the plans should have windows to check"
