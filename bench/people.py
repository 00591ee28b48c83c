"""Seconds to build one dressed, posed person (spec + Blender objects), and per scene of 5;
and, with ``look``, how people render against the baseline look.

    python bench/people.py [--persons 10] [--scenes 5]
    python bench/people.py look [--scenes 6] [--views 3] [--builds 40] [--per-person]
                                [--rgb-scenes N]
    python bench/people.py ratio [--scenes 8] [--views 3] [--simple]

``look`` renders the same scenes of the default recipe (518 x 392, default preset) twice, side by
side, with the default look and with ``persons.simple_look: true`` (tight shells and shell hair:
the baseline), and prints per look: per-person body px / instance px (mean and distribution over
every person with a visible body), the share of people wearing a garment whose hanging pieces lie
a mean >= 3 cm from the body, hair styles, the shares with a finger pose and with an expression,
the median CPU seconds to build one person (pose, garments with their drape, hair, face: one
``build_local_person``) over ``--builds`` people, and RGB CPU seconds per view. Prints the CPU
load average next to the numbers (the machine may be shared). The ratio is printed twice: body
px / instance px as the masks count them, and counting only the body px inside the person's own
instance (the body mask ignores everyone's garments and hair, so a body hidden behind another
person's coat still counts in the first, which then exceeds 1). ``--per-person`` adds one row
per person (see ``ratio``); ``--rgb-scenes N`` renders RGB in the first N scenes only (the
ratios need the exact passes alone; RGB of a loaded 2-core machine is minutes per view).

``ratio`` renders only the exact passes (no RGB: seconds, not minutes) of the same scenes with one
look (the default, or the baseline with ``--simple``) and prints one row per person: pose family,
hair style, garments with their fit and layer, and body px / instance px per view; then the mean.
It finds the people whose silhouette is nearly all body.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

HANGING_GAP = 0.03  # metres: a garment this far from the body (mean) hangs


def garment_gaps(person) -> dict[str, float]:
    """Mean distance (m) to the nearest body vertex of each garment's hanging pieces: its meshes
    grouped by name (a "coat" and its "coat_skirt"; a dress's fitted "dress_top" left out)."""
    import numpy as np
    from scipy.spatial import cKDTree

    body = next(m for m in person.meshes if m.role == "body")
    tree = cKDTree(body.vertices)
    points: dict[str, list] = {}
    for m in person.meshes:
        if m.role != "garment" or m.name.endswith("_top"):
            continue
        points.setdefault(m.name.removesuffix("_skirt") or m.name, []).append(m.vertices)
    return {name: float(tree.query(np.concatenate(v))[0].mean()) for name, v in points.items()}


def person_row(person, views) -> tuple[str, list[float], list[float]]:
    """One person's row (pose family, hair, garments as type/fit[/outer][/open]) and, in each of
    ``views`` where its body shows (>= 50 px), body px / instance px, and the same counting only
    the body px inside its own instance. The body mask ignores every person's garments and hair,
    so behind someone else's coat a body shows that its instance does not: the first ratio can
    exceed 1 for a person half hidden by another; the second is the share of what is seen of the
    person that is bare body."""
    wear = " ".join(c["type"] + "/" + c["fit"] + ("/outer" if c.get("layer") == "outer" else "")
                    + ("/open" if c.get("open") else "") for c in person.clothing)
    ratios, own = [], []
    for view in views:
        body = view.body == person.id
        inst = view.inst == person.id
        body_px, inst_px = int(body.sum()), int(inst.sum())
        if body_px >= 50 and inst_px > 0:
            ratios.append(body_px / inst_px)
            own.append(int((body & inst).sum()) / inst_px)
    family = person.pose.get("family", "?") if person.pose else "?"
    return f"{family:9s} {person.hair:8s} {wear}", ratios, own


def _row_text(ratios: list[float], own: list[float]) -> str:
    return " ".join(f"{r:.2f}({o:.2f})" for r, o in zip(ratios, own)) or "-"


def _ratio_summary(label: str, r) -> str:
    import numpy as np

    pct = np.percentile(r, [10, 25, 50, 75, 90]) if len(r) else [np.nan] * 5
    hist = np.histogram(r, bins=[0, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0001, np.inf])[0]
    return (f"{label} over {len(r)} rendered people (person-views): mean "
            f"{np.mean(r) if len(r) else np.nan:.3f}; p10/25/50/75/90 "
            + "/".join(f"{v:.2f}" for v in pct)
            + "; counts in <0.5,0.5-0.6,0.6-0.7,0.7-0.8,0.8-0.9,0.9-1,>1: "
            + ",".join(str(int(h)) for h in hist))


def ratio_bench(scenes: int, views: int, simple: bool) -> None:
    import numpy as np

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.scene import build_scene

    recipe = _look_recipes(scenes, views)[1 if simple else 0]
    renderer = BlenderRenderer(render_settings(recipe.render, rgb=False))
    all_ratios, all_own = [], []
    for i in range(scenes):
        spec = build_scene(recipe, i)
        rendered = renderer.render(spec)
        for person in spec.persons:
            row, ratios, own = person_row(person, rendered)
            all_ratios += ratios
            all_own += own
            print(f"  scene {i} person {person.id}: {_row_text(ratios, own)} | {row}",
                  flush=True)
    name = "simple_look" if simple else "default"
    print(_ratio_summary(f"[{name}] body px / instance px", np.array(all_ratios)))
    print(_ratio_summary(f"[{name}] body px in its own instance / instance px",
                         np.array(all_own)))


def _look_recipes(scenes: int, views: int):
    from datagen.recipe import recipe_from_dict

    base = {"name": "people-look", "seed": 11, "scenes": scenes,
            # No video rig: its 8-16 frames would swamp the per-view counts.
            "cameras": {"views": views, "width": 518, "height": 392,
                        "rigs": {"arc": 0.4, "ring": 0.2, "free": 0.4}}}
    return (recipe_from_dict(base),
            recipe_from_dict({**base, "persons": {"simple_look": True}}))


def _build_seconds(recipe, count: int) -> list[float]:
    """CPU seconds of one ``build_local_person`` (posing, garments and drape, hair, face) for
    ``count`` people of ``recipe``'s priors, sitting in its share, else its pose families."""
    import numpy as np

    from datagen.humans import body_model
    from datagen.people.person import library_person, sample_look
    from datagen.seeds import Seeds

    body = body_model()
    cfg = recipe.persons
    families = list(cfg.pose_families)
    weights = np.array([cfg.pose_families[f] for f in families], dtype=float)
    out = []
    for i in range(count):
        seeds = Seeds(500).child("person", i)
        look = sample_look(seeds, body, cfg)
        rng = seeds.rng("pose")
        family = "sitting" if rng.random() < cfg.sitting_prob else families[
            int(rng.choice(len(families), p=weights / weights.sum()))]
        c0 = time.process_time()
        library_person(body, look, family, rng)
        out.append(time.process_time() - c0)
    return out


def look_bench(scenes: int, views: int, builds: int, per_person: bool = False,
               rgb_scenes: int | None = None) -> None:
    """``rgb_scenes``: render RGB (and time it) in only the first that many scenes; the others
    get the exact passes alone (the ratios need no RGB). None: every scene."""
    import numpy as np

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.scene import build_scene

    recipes = _look_recipes(scenes, views)
    names = ("default", "simple_look")
    stats = {n: {"ratio": [], "own": [], "hanging": [], "people": 0, "hair": {}, "hands": 0,
                 "faces": 0, "rgb_cpu": [], "rgb_wall": []} for n in names}
    renderers = {(n, rgb): BlenderRenderer(render_settings(r.render, rgb=rgb))
                 for n, r in zip(names, recipes) for rgb in (True, False)}
    rgb_scenes = scenes if rgb_scenes is None else rgb_scenes
    for i in range(scenes):
        for name, recipe in zip(names, recipes):
            st, renderer = stats[name], renderers[name, i < rgb_scenes]
            spec = build_scene(recipe, i)
            cpu0, wall0 = renderer.timings.rgb_cpu_s, renderer.timings.rgb_s
            rendered = renderer.render(spec)
            if i < rgb_scenes:
                st["rgb_cpu"].append((renderer.timings.rgb_cpu_s - cpu0) / len(rendered))
                st["rgb_wall"].append((renderer.timings.rgb_s - wall0) / len(rendered))
            for person in spec.persons:
                st["people"] += 1
                st["hair"][person.hair] = st["hair"].get(person.hair, 0) + 1
                st["hands"] += bool(person.hand_pose)
                st["faces"] += (person.expression or {}).get("name", "neutral") != "neutral"
                gaps = garment_gaps(person)
                st["hanging"].append(max(gaps.values(), default=0.0) >= HANGING_GAP)
                row, ratios, own = person_row(person, rendered)
                st["ratio"] += ratios
                st["own"] += own
                if per_person:
                    print(f"    {name} person {person.id}: {_row_text(ratios, own)} | {row}")
            rgb = f"RGB {st['rgb_cpu'][-1]:.1f} CPU-s per view" if i < rgb_scenes else "no RGB"
            print(f"  scene {i} {name}: {len(spec.persons)} people, {rgb} "
                  f"(load {os.getloadavg()[0]:.1f})", flush=True)
    for name, recipe in zip(names, recipes):
        st = stats[name]
        st["build"] = _build_seconds(recipe, builds)
    load = os.getloadavg()
    print(f"\nlook bench: {scenes} scenes x {views} views at 518x392, default preset "
          f"(load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")
    for name in names:
        st = stats[name]
        print(_ratio_summary(f"[{name}] body px / instance px", np.array(st["ratio"])))
        print(_ratio_summary(f"[{name}] body px in its own instance / instance px",
                             np.array(st["own"])))
        n = max(st["people"], 1)
        print(f"[{name}] {st['people']} people: {100 * np.mean(st['hanging']):.0f} % wear a "
              f"garment hanging >= {HANGING_GAP * 100:.0f} cm from the body; finger pose "
              f"{100 * st['hands'] / n:.0f} %, expression {100 * st['faces'] / n:.0f} %; hair "
              + ", ".join(f"{k} {v}" for k, v in sorted(st["hair"].items())))
        b = np.array(st["build"])
        print(f"[{name}] build one person: median {np.median(b):.2f} CPU-s, p90 "
              f"{np.percentile(b, 90):.2f} (over {len(b)}); RGB per view: median "
              f"{np.median(st['rgb_cpu']):.1f} CPU-s ({np.median(st['rgb_wall']):.1f} s wall; "
              f"{len(st['rgb_cpu'])} scenes)")
    ratio = np.median(stats["default"]["rgb_cpu"]) / np.median(stats["simple_look"]["rgb_cpu"])
    print(f"RGB per view, default / simple_look: {ratio:.2f}x")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", nargs="?", choices=("speed", "look", "ratio"), default="speed")
    ap.add_argument("--persons", type=int, default=10)
    ap.add_argument("--scenes", type=int, default=5)
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--builds", type=int, default=40)
    ap.add_argument("--per-person", action="store_true", help="look: one row per person")
    ap.add_argument("--rgb-scenes", type=int, default=None,
                    help="look: RGB in only the first N scenes (default: all)")
    ap.add_argument("--simple", action="store_true", help="ratio: the baseline look")
    args = ap.parse_args()
    if args.mode == "look":
        look_bench(args.scenes, args.views, args.builds, args.per_person, args.rgb_scenes)
        return
    if args.mode == "ratio":
        ratio_bench(args.scenes, args.views, args.simple)
        return

    from datagen.blender import bpy_helpers as bh
    from datagen.blender.person_builder import person_objects
    from datagen.humans import body_model
    from datagen.people.catalogue import STANDING_FAMILIES
    from datagen.people.person import height_table, library_person, sample_look
    from datagen.people.placement import place_persons
    from datagen.recipe import Recipe
    from datagen.scene import _sample_room
    from datagen.seeds import Seeds

    t0 = time.perf_counter()
    body = body_model()
    height_table(body)
    print(f"load: body model + height table {time.perf_counter() - t0:.2f} s")
    recipe = Recipe()
    people = Seeds(0)
    spec_s, blender_s = [], []
    scene = bh.reset_scene()
    for i in range(args.persons):
        t0 = time.perf_counter()
        seeds = people.child("person", i)
        look = sample_look(seeds, body, recipe.persons)
        family = STANDING_FAMILIES[i % len(STANDING_FAMILIES)]
        person = library_person(body, look, family, seeds.rng("pose")).placed(1, (0, 0), 0)
        t1 = time.perf_counter()
        for obj in person_objects(person):
            bh.link(obj, scene)
        t2 = time.perf_counter()
        spec_s.append(t1 - t0)
        blender_s.append(t2 - t1)
    load = os.getloadavg()
    print(f"one dressed, posed person: {statistics.mean(spec_s):.3f} s spec "
          f"+ {statistics.mean(blender_s):.3f} s Blender objects "
          f"= {statistics.mean(spec_s) + statistics.mean(blender_s):.3f} s "
          f"(mean of {args.persons}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")

    place_s, build_s = [], []
    for i in range(args.scenes):
        seeds = Seeds(100 + i)
        room = _sample_room(recipe, seeds.child("room"))
        t0 = time.perf_counter()
        persons = place_persons(recipe, room, seeds.child("persons"), body, count=5)
        t1 = time.perf_counter()
        scene = bh.reset_scene()
        for person in persons:
            for obj in person_objects(person):
                bh.link(obj, scene)
        t2 = time.perf_counter()
        place_s.append(t1 - t0)
        build_s.append(t2 - t1)
        print(f"  scene {i}: {room.room_type}, {len(persons)} people, "
              f"{sum(p.seat is not None for p in persons)} sitting: placement {t1 - t0:.2f} s, "
              f"Blender {t2 - t1:.2f} s")
    load = os.getloadavg()
    print(f"scene of 5 people: {statistics.mean(place_s):.2f} s placement (build + collision "
          f"checks) + {statistics.mean(build_s):.2f} s Blender objects "
          f"(mean of {args.scenes}; load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")


if __name__ == "__main__":
    main()
