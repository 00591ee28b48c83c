"""CPU seconds to build one default-recipe scene spec (room, people, cameras; no bpy), the
issue-17 goal being a median of at most 2 s, and where the time goes.

    .venv/bin/python bench/scene_build.py [--scenes 20] [--start 0] [--seed 7] [--profile 25]

Builds scenes ``start .. start + scenes - 1`` of ``{"name": "p", "seed": SEED}`` one after the
other in this process, with one BLAS thread as generation workers build them (the Anny model is
loaded first and not counted), and prints per scene the CPU seconds (``time.process_time()``),
people, the redraw that met the constraints and the split by stage (room, people, cameras,
video animation, each timed round the scene module's call of it), then median / p90 / max and
each stage's median. ``--profile N`` runs the scenes under cProfile and adds the split
by stage (room, people placement, and within it posing bodies, dressing and hair) and cProfile's
top N functions by cumulative time over all scenes, and how many dressings
(``person.dress_body``) each placed person cost.
"""

from __future__ import annotations

from datagen.pipeline.threads import use_single_thread

use_single_thread()  # as every generation worker builds scenes: before numpy loads

import argparse
import collections
import cProfile
import io
import pstats
import time
from collections.abc import Callable

import numpy as np

from datagen import scene as scene_module
from datagen.humans import body_model
from datagen.recipe import recipe_from_dict

# Where the time goes, read from cProfile's cumulative seconds of these functions.
STAGES = {
    "room": ("datagen/scene.py", "_sample_room"),
    "people placement": ("datagen/scene.py", "_place_persons"),
    "  posing bodies": ("datagen/humans.py", "pose"),
    "  dressing": ("datagen/people/garments.py", "dress"),
    "  hair": ("datagen/people/hair.py", "build_hair"),
    "  obstacles": ("datagen/people/collide.py", "furniture_obstacles"),
}
# Dressing is most of a person's cost: how often it runs per placed person says how much of it
# the placement searches throw away.
DRESSING = ("datagen/people/person.py", "dress_body")


# The scene module's stages, timed without cProfile (its overhead falls unevenly on them).
TIMED = {"room": "_sample_room", "people": "_place_persons", "cameras": "place_cameras",
         "video": "animate_persons"}


def timed_stages() -> dict[str, float]:
    """CPU seconds per :data:`TIMED` stage since the last clear of the returned dict: each
    stage of :mod:`datagen.scene` is wrapped (in this bench process only) to add to it."""
    seconds: dict[str, float] = collections.defaultdict(float)

    def wrapped(stage: str, fn: Callable) -> Callable:
        def run(*args, **kwargs):
            start = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                seconds[stage] += time.process_time() - start
        return run

    for stage, name in TIMED.items():
        setattr(scene_module, name, wrapped(stage, getattr(scene_module, name)))
    return seconds


def call_count(stats: pstats.Stats, tail: str, name: str) -> int:
    """How many times the function ``name`` of the file ending ``tail`` was called."""
    return sum(ncalls for (path, _, func), (_, ncalls, _, _, _) in stats.stats.items()
               if func == name and path.endswith(tail))


def stage_seconds(stats: pstats.Stats) -> dict[str, float]:
    """Cumulative CPU seconds of each :data:`STAGES` function in ``stats``."""
    out = dict.fromkeys(STAGES, 0.0)
    for (path, _, func), (_, _, _, cumtime, _) in stats.stats.items():
        for stage, (tail, name) in STAGES.items():
            if func == name and path.endswith(tail):
                out[stage] += cumtime
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--profile", type=int, default=0, help="cProfile top N (0: off)")
    args = parser.parse_args()

    body_model()
    recipe = recipe_from_dict({"name": "p", "seed": args.seed})
    # CPU time, not cProfile's default wall clock: on a loaded machine the wall clock charges
    # every function for the others' work.
    profiler = cProfile.Profile(time.process_time) if args.profile else None
    totals, people = [], []
    seconds = timed_stages()
    split: dict[str, list[float]] = {stage: [] for stage in TIMED}
    for index in range(args.start, args.start + args.scenes):
        seconds.clear()
        start = time.process_time()
        if profiler is not None:
            profiler.enable()
        spec = scene_module.build_scene(recipe, index)
        if profiler is not None:
            profiler.disable()
        totals.append(time.process_time() - start)
        people.append(len(spec.persons))
        for stage in TIMED:
            split[stage].append(seconds.get(stage, 0.0))
        stages = "  ".join(f"{stage} {seconds.get(stage, 0.0):.2f}" for stage in TIMED)
        print(f"scene {index:4d}: {totals[-1]:7.2f} CPU-s  {people[-1]} people  "
              f"attempt {spec.attempt}  rig {spec.rig:5s}  ({stages})", flush=True)

    t = np.array(totals)
    print(f"\n{len(t)} scenes, {sum(people)} people: CPU-s per scene median {np.median(t):.2f}  "
          f"p90 {np.percentile(t, 90):.2f}  max {t.max():.2f}  (goal: median <= 2.0)")
    print("  stage medians: " + "  ".join(f"{stage} {np.median(v):.2f}"
                                          for stage, v in split.items()))
    if profiler is not None:
        out = io.StringIO()
        stats = pstats.Stats(profiler, stream=out)
        print("split (CPU-s under cProfile, whose overhead inflates these):")
        for stage, seconds in stage_seconds(stats).items():
            print(f"  {stage:18s} {seconds / len(t):7.2f} CPU-s per scene")
        dressings = call_count(stats, *DRESSING)
        print(f"  dressings: {dressings} for {sum(people)} people "
              f"({dressings / max(sum(people), 1):.2f} per placed person)")
        stats.sort_stats("cumulative").print_stats(args.profile)
        print(out.getvalue())


if __name__ == "__main__":
    main()
