"""What hair strands cost: build CPU-s per person and RGB render s per view, with strands and with
the baseline's shell hair, side by side on the same people and the same scene.

    python bench/hair_cost.py --people 12 --scene 0 --repeats 2

Build: per person (default recipe looks, standing), ``build_hair`` + ``build_brows`` +
``build_headwear`` against ``build_shell_hair`` on the same posed body, the fastest of
``--build-repeats`` runs. Render: scene ``--scene``
of the default recipe rendered with the default preset, once as built (strands) and once with
every hair part cut to its mesh (cap, bun core, ties: the shell-like baseline), alternating
``--repeats`` times so machine load hits both alike. Prints medians and the load average.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np


def build_costs(people: int, repeats: int = 3) -> tuple[list[float], list[float]]:
    from datagen.humans import body_model
    from datagen.people import hair as hr
    from datagen.people import headwear as hw
    from datagen.people.person import sample_look
    from datagen.people.poses import library_pose
    from datagen.people.regions import BodySurface, body_regions, vertex_normals
    from datagen.people.retarget import anny_world_rotations
    from datagen.recipe import PersonsRecipe
    from datagen.seeds import Seeds

    body = body_model()
    strands_s, shell_s = [], []
    for k in range(people):
        seeds = Seeds(5).child("person", k)
        look = sample_look(seeds, body, PersonsRecipe())
        rest = body.rest(look.phenotype.values)
        motion = library_pose("standing", seeds.rng("pose"))
        posed = body.pose(rest, anny_world_rotations(motion, body.bone_labels, body.bone_parents,
                                                     rest.bone_poses), motion.trans[:1] * 0)
        v = posed.vertices[0]
        head = body.bone_labels.index("head")
        surface = BodySurface(v, vertex_normals(v, body.faces), body_regions(body), body.face_uv,
                              rest.vertices, posed.bone_poses[0, head] @ np.linalg.inv(
                                  rest.bone_poses[head]))
        best = [np.inf, np.inf]
        for _ in range(repeats):  # the fastest of a few runs: machine load only adds time
            t0 = time.process_time()
            hw.build_headwear(look.headwear, surface, hr.build_hair(look.hair, surface))
            hr.build_brows(look.hair, surface)
            t1 = time.process_time()
            hr.build_hair(look.hair, surface, simple=True)
            t2 = time.process_time()
            best = [min(best[0], t1 - t0), min(best[1], t2 - t1)]
        strands_s.append(best[0])
        shell_s.append(best[1])
        print(f"  person {k}: {look.hair.style:9s} strands {best[0]:.3f} CPU-s, "
              f"shell {best[1]:.3f} CPU-s", flush=True)
    return strands_s, shell_s


def without_strands(spec):
    """``spec`` with every hair part cut to its mesh (no strands) and no brows."""
    persons = []
    for p in spec.persons:
        meshes = []
        for m in p.meshes:
            if m.role == "facial_hair":
                continue
            if m.strand_count:
                m = dataclasses.replace(m, vertices=m.vertices[:m.surface_vertex_count()],
                                        strand_count=0, curve_points=0, curve_radius=None)
            meshes.append(m)
        persons.append(dataclasses.replace(p, meshes=meshes))
    return dataclasses.replace(spec, persons=persons)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--people", type=int, default=12)
    ap.add_argument("--scene", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--build-repeats", type=int, default=3,
                    help="builds per person, the fastest counted")
    ap.add_argument("--build-only", action="store_true", help="measure the build, render nothing")
    args = ap.parse_args()

    print(f"build (load {os.getloadavg()[0]:.1f}):")
    strands_s, shell_s = build_costs(args.people, args.build_repeats)
    print(f"build per person, median: strands + brows + headwear {np.median(strands_s):.3f} "
          f"CPU-s, shell hair {np.median(shell_s):.3f} CPU-s; total {np.sum(strands_s):.3f} "
          f"CPU-s for {len(strands_s)} people")
    if args.build_only:
        return

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import Recipe
    from datagen.scene import build_scene

    recipe = Recipe()
    spec = build_scene(recipe, args.scene)
    bare = without_strands(spec)
    strands = sum(m.strand_count for p in spec.persons for m in p.meshes)
    print(f"scene {args.scene}: {len(spec.persons)} people, {strands} strands, "
          f"{len(spec.cameras)} views of {spec.cameras[0].width}x{spec.cameras[0].height}")
    renderer = BlenderRenderer(render_settings(recipe.render))
    times: dict[str, list[tuple[float, float, float]]] = {"strands": [], "shells": []}
    for _ in range(args.repeats):
        for name, s in (("strands", spec), ("shells", bare)):
            renderer.timings = type(renderer.timings)()
            renderer.render(s)
            t, n = renderer.timings, len(s.cameras)
            times[name].append((t.rgb_s / n, t.rgb_cpu_s / n, t.data_s / n))
            print(f"  {name}: RGB {t.rgb_s / n:.2f} s ({t.rgb_cpu_s / n:.2f} CPU-s) per view, "
                  f"data {t.data_s / n:.2f} s, build {t.build_s:.2f} s "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
    a, b = np.median(times["strands"], axis=0), np.median(times["shells"], axis=0)
    print(f"per view, median: RGB strands {a[0]:.2f} s / {a[1]:.2f} CPU-s, shells {b[0]:.2f} s / "
          f"{b[1]:.2f} CPU-s (ratio {a[0] / b[0]:.2f} wall, {a[1] / b[1]:.2f} CPU); data passes "
          f"{a[2]:.2f} s vs {b[2]:.2f} s")

if __name__ == "__main__":
    main()
