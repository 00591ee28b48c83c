"""How deep garment vertices go inside their wearer's bare body in default-recipe scenes (issue
16: no garment vertex more than 2 mm inside the body), per person and garment, with the COCO
joint nearest each offending vertex (where on the body it happens).

    .venv/bin/python bench/garment_depth.py [--scenes 8] [--start 1] [--limit-mm 2]

Builds the scene specs (bpy-free) one after the other and measures the signed distance of every
vertex of every ``garment`` mesh to the person's ``body`` mesh
(:class:`~datagen.people.surface_distance.SurfaceDistance`); prints each garment with a vertex
deeper than the limit, then how many people and garments that is.
"""

from __future__ import annotations

import argparse
import collections

import numpy as np

from datagen.people.surface_distance import SurfaceDistance
from datagen.recipe import Recipe
from datagen.scene import build_scene

COCO_17 = ("nose", "left_eye", "right_eye", "left_ear", "right_ear", "left_shoulder",
           "right_shoulder", "left_elbow", "right_elbow", "left_wrist", "right_wrist", "left_hip",
           "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle")


def garment_depths(person, limit: float) -> list[tuple[str, int, float, dict[str, int]]]:
    """Per garment of ``person`` deeper than ``limit`` metres inside the body: its name, how
    many vertices, the deepest (metres) and the nearest COCO joint of each such vertex."""
    body = next(m for m in person.meshes if m.role == "body")
    surface = SurfaceDistance(np.asarray(body.vertices, float), np.asarray(body.faces))
    joints = np.asarray(person.joints3d, float)[:len(COCO_17)]
    out = []
    for mesh in person.meshes:
        if mesh.role != "garment":
            continue
        v = np.asarray(mesh.vertices, float)
        depth = -surface.signed(v)[0]
        deep = depth > limit
        if deep.any():
            near = collections.Counter(
                COCO_17[int(np.argmin(np.linalg.norm(joints - q, axis=1)))] for q in v[deep])
            out.append((mesh.name, int(deep.sum()), float(depth.max()), dict(near)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=8)
    parser.add_argument("--start", type=int, default=1)
    parser.add_argument("--limit-mm", type=float, default=2.0)
    args = parser.parse_args()
    recipe, people, garments, offenders = Recipe(), 0, 0, set()
    for index in range(args.start, args.start + args.scenes):
        for person in build_scene(recipe, index).persons:
            people += 1
            for name, count, deepest, near in garment_depths(person, args.limit_mm / 1000):
                garments += 1
                offenders.add((index, person.id))
                print(f"scene {index} person {person.id} ({person.activity}) {name}: {count} "
                      f"vertices, deepest {deepest * 1000:.1f} mm, near {near}", flush=True)
    print(f"{people} people in {args.scenes} scenes: {len(offenders)} with a garment vertex more "
          f"than {args.limit_mm:g} mm inside the body ({garments} garments)")


if __name__ == "__main__":
    main()
