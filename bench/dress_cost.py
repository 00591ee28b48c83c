"""CPU seconds of one ``person.dress_body`` call and a fingerprint of what it builds, on a fixed
set of posed bodies: a speed change to the garments must keep the fingerprint.

    .venv/bin/python bench/dress_cost.py [--people 30] [--seed 11] [--save F.npz] [--compare F.npz]

Poses ``--people`` default-recipe looks (one BLAS thread, as generation workers run), cycling
through the library families standing, walking, sitting, crouching, reaching, lying, leaning
and waving; every fifth person a child. Each body is posed once (not counted), then dressed once
under ``time.process_time()``. Prints per person the CPU-s and per garment and hair mesh (strands,
brows, lashes) its fingerprint:
vertex count, mean gap to the body (mean signed distance of its vertices to the posed body's
triangles, mm) and the deepest vertex inside the body (mm, 0 when none is inside); then median
and p90 CPU-s. ``--save`` writes every such mesh's vertices to an npz; ``--compare`` reads one and
prints, per mesh, the largest vertex move (mm) against it and the change of the mean gap.
"""

from __future__ import annotations

from datagen.pipeline.threads import use_single_thread

use_single_thread()  # as every generation worker dresses people: before numpy loads

import argparse
import time

import numpy as np

from datagen.humans import body_model
from datagen.people.person import dress_body, library_body, sample_look
from datagen.people.surface_distance import SurfaceDistance
from datagen.recipe import PersonsRecipe
from datagen.seeds import Seeds

DRESSED = ("garment", "hair", "facial_hair")  # the meshes fingerprinted (the dressing's output)
FAMILIES = ("standing", "walking", "sitting", "crouching", "reaching", "lying", "leaning",
            "waving")


def bodies(count: int, seed: int):
    """``count`` (label, bare body) pairs: default looks, the families in turn, every fifth
    person the first child look of its seed stream."""
    body = body_model()
    cfg = PersonsRecipe()
    out = []
    k = 0
    for i in range(count):
        want_child = i % 5 == 4
        while True:
            seeds = Seeds(seed).child("person", k)
            k += 1
            look = sample_look(seeds, body, cfg)
            if (look.phenotype.group == "child") == want_child:
                break
        family = FAMILIES[i % len(FAMILIES)]
        bare = library_body(body, look, family, seeds.rng("pose"))
        out.append((f"{i:2d} {family:9s} {look.phenotype.group:6s}", bare))
    return body, out


def fingerprint(person, posed_vertices: np.ndarray, faces: np.ndarray) -> list[tuple]:
    """Per garment or hair mesh of ``person`` (a LocalPerson, body first): (name, vertex count, mean
    signed gap m, deepest inside m, vertices (N, 3) in the posed body's frame)."""
    body_mesh = person.meshes[0]
    shift = body_mesh.vertices.astype(float)[0] - posed_vertices[0]
    distance = SurfaceDistance(posed_vertices, faces)
    out = []
    for m in person.meshes:
        if m.role not in DRESSED:
            continue
        v = m.vertices.astype(float) - shift
        sd = distance.signed(v)[0]
        out.append((m.name, len(v), float(sd.mean()), float(max(0.0, -sd.min())), v))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--people", type=int, default=30)
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--save", help="write every garment and hair mesh's vertices to this npz")
    parser.add_argument("--compare", help="an npz of --save to compare against")
    args = parser.parse_args()

    body, people = bodies(args.people, args.seed)
    dress_body(body, people[0][1])  # warm-up: first-use imports and caches not counted
    reference = dict(np.load(args.compare, allow_pickle=False)) if args.compare else {}
    saved: dict[str, np.ndarray] = {}
    seconds, worst_move, worst_gap, new_depth = [], 0.0, 0.0, 0.0
    same = compared = 0
    for label, bare in people:
        start = time.process_time()
        person = dress_body(body, bare)
        seconds.append(time.process_time() - start)
        print(f"{label} {seconds[-1]:6.3f} CPU-s", flush=True)
        for j, (name, n, gap, deep, v) in enumerate(fingerprint(person, bare.posed.vertices[0],
                                                                 body.faces)):
            key = f"{label.split()[0]}/{j}/{name}"
            saved[key] = v.astype(np.float32)
            line = f"    {name:20s} {n:6d} v  gap {1000 * gap:7.2f} mm  inside {1000 * deep:5.2f} mm"
            if key in reference:
                ref = reference[key].astype(float)
                if ref.shape != v.shape:
                    line += f"  SHAPE {ref.shape} -> {v.shape}"
                    worst_move = np.inf
                else:
                    move = float(np.linalg.norm(v - ref, axis=1).max())
                    compared += 1
                    same += int(np.array_equal(v.astype(np.float32), reference[key]))
                    ref_sd = SurfaceDistance(bare.posed.vertices[0], body.faces).signed(ref)[0]
                    d_gap = gap - float(ref_sd.mean())
                    worst_move, worst_gap = max(worst_move, move), max(worst_gap, abs(d_gap))
                    new_depth = max(new_depth, deep - float(max(0.0, -ref_sd.min())))
                    line += f"  moved <= {1000 * move:6.2f} mm  gap {1000 * d_gap:+6.2f} mm"
            elif reference:
                line += "  NEW"
            print(line)
    t = np.array(seconds)
    print(f"\n{len(t)} dress_body calls: CPU-s median {np.median(t):.3f}  "
          f"p90 {np.percentile(t, 90):.3f}  mean {t.mean():.3f}  (goal: median <= 0.3)")
    if reference:
        missing = sorted(set(reference) - set(saved))
        print(f"against {args.compare}: largest vertex move {1000 * worst_move:.2f} mm, largest "
              f"mean-gap change {1000 * worst_gap:.2f} mm, new depth inside "
              f"{1000 * max(new_depth, 0.0):.2f} mm, meshes missing {len(missing)}, "
              f"bit-identical {same} of {compared}")
    if args.save:
        np.savez_compressed(args.save, **saved)


if __name__ == "__main__":
    main()
