"""Issue 16's rule on whole default scenes: no garment vertex of anybody more than 2 mm inside
its wearer's bare body, whatever the pose and placement did (sitters' feet touching, a sitter's
or floor sitter's hip crease, a shoulder). The garment tests check the library families one
garment at a time; these scenes are where the rule used to break (bench/garment_depth.py)."""

import numpy as np
import pytest
import trimesh

from datagen.people.shells import DEPTH_LIMIT
from datagen.people.surface_distance import SurfaceDistance
from datagen.recipe import Recipe
from datagen.scene import build_scene

# Default-recipe scenes with sitters that had garment vertices deep inside their wearer: scene 1
# a sitter's right sole 16 mm into the left foot, scene 6 a floor sitter's trousers 6 mm into
# the hip crease.
SCENES = (1, 6)
RAYS = np.array([[0.3, 0.5, 0.81], [-0.7, 0.2, -0.68], [0.1, -0.9, 0.42]])


def _deep_vertices(person) -> list[tuple[str, int, float]]:
    """(garment name, vertex, mm inside) of ``person``'s garment vertices more than the limit
    inside the body: by the exact distance to the body's triangles, confirmed by ray parity
    (two of three rays cross the body an odd number of times), which does not trust a closest
    face's side at a crease."""
    body = next(m for m in person.meshes if m.role == "body")
    bv, bf = np.asarray(body.vertices, float), np.asarray(body.faces)
    distance = SurfaceDistance(bv, bf)
    mesh = trimesh.Trimesh(bv, bf, process=False)
    dirs = RAYS / np.linalg.norm(RAYS, axis=1, keepdims=True)
    out = []
    for part in person.meshes:
        if part.role != "garment":
            continue
        v = np.asarray(part.vertices, float)
        depth = -distance.signed(v)[0]
        deep = np.flatnonzero(depth > DEPTH_LIMIT)
        if not len(deep):
            continue
        _, ray, _ = mesh.ray.intersects_location(np.repeat(v[deep], 3, axis=0),
                                                 np.tile(dirs, (len(deep), 1)),
                                                 multiple_hits=True)
        odd = (np.bincount(ray, minlength=3 * len(deep)) % 2).reshape(-1, 3).sum(axis=1) >= 2
        out += [(part.name, int(i), round(1000 * float(depth[i]), 1)) for i in deep[odd]]
    return out


@pytest.mark.parametrize("index", SCENES)
def test_no_garment_vertex_more_than_2mm_inside_its_wearer(index):
    spec = build_scene(Recipe(), index)
    assert any(p.seat is not None or "sit" in p.activity for p in spec.persons)
    deep = {p.id: _deep_vertices(p) for p in spec.persons}
    assert not any(deep.values()), {pid: d for pid, d in deep.items() if d}
