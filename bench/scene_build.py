"""CPU seconds to build one default-recipe scene spec (room, people, cameras; no bpy), the
issue-17 goal being a median of at most 2 s, and where the time goes.

    .venv/bin/python bench/scene_build.py [--scenes 20] [--start 0] [--seed 7] [--profile 25]

Builds scenes ``start .. start + scenes - 1`` of ``{"name": "p", "seed": SEED}`` one after the
other in this process, with one BLAS thread as generation workers build them (the Anny model is
loaded first and not counted), and prints per scene the CPU seconds (``time.process_time()``) and
people, then median / p90 / max, and the split by stage: room, people placement (with the share
spent posing bodies, dressing them and building hair) and cameras with animation. ``--profile N``
adds cProfile's top N functions by cumulative time over all scenes.
"""

from __future__ import annotations

from datagen.pipeline.threads import use_single_thread

use_single_thread()  # as every generation worker builds scenes: before numpy loads

import argparse
import cProfile
import io
import pstats
import time

import numpy as np

from datagen import scene as scene_module
from datagen.humans import BodyModel, body_model
from datagen.people import garments, hair
from datagen.recipe import recipe_from_dict

STAGES = ("room", "persons", "cameras+animation")


class StageClock:
    """CPU seconds per stage of :func:`datagen.scene.build_scene`, read around the two stage
    functions it calls (everything after the people counts as cameras and animation)."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(STAGES, 0.0)
        self.pose_s = 0.0
        self.dress_s = 0.0
        self.hair_s = 0.0

    def wrap(self, owner, name: str, stage: str) -> None:
        original = getattr(owner, name)

        def timed(*args, **kwargs):
            start = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[stage] += time.process_time() - start

        setattr(owner, name, timed)

    def wrap_counter(self, owner, name: str, attr: str) -> None:
        original = getattr(owner, name)

        def timed(*args, **kwargs):
            start = time.process_time()
            try:
                return original(*args, **kwargs)
            finally:
                setattr(self, attr, getattr(self, attr) + time.process_time() - start)

        setattr(owner, name, timed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--profile", type=int, default=0, help="cProfile top N (0: off)")
    args = parser.parse_args()

    body_model()
    recipe = recipe_from_dict({"name": "p", "seed": args.seed})
    clock = StageClock()
    # A bench may instrument the code it measures; the library stays untouched.
    clock.wrap(scene_module, "_sample_room", "room")
    clock.wrap(scene_module, "_place_persons", "persons")
    clock.wrap_counter(BodyModel, "pose", "pose_s")
    clock.wrap_counter(garments, "dress", "dress_s")
    clock.wrap_counter(hair, "build_hair", "hair_s")

    profiler = cProfile.Profile() if args.profile else None
    totals, people = [], []
    for index in range(args.start, args.start + args.scenes):
        start = time.process_time()
        if profiler is not None:
            profiler.enable()
        spec = scene_module.build_scene(recipe, index)
        if profiler is not None:
            profiler.disable()
        totals.append(time.process_time() - start)
        people.append(len(spec.persons))
        print(f"scene {index:4d}: {totals[-1]:7.2f} CPU-s  {people[-1]} people  "
              f"attempt {spec.attempt}", flush=True)

    t = np.array(totals)
    print(f"\n{len(t)} scenes, {sum(people)} people: CPU-s per scene median {np.median(t):.2f}  "
          f"p90 {np.percentile(t, 90):.2f}  max {t.max():.2f}  (goal: median <= 2.0)")
    clock.seconds["cameras+animation"] = t.sum() - clock.seconds["room"] - clock.seconds["persons"]
    for stage in STAGES:
        print(f"  {stage:18s} {clock.seconds[stage] / len(t):7.2f} CPU-s per scene")
    print(f"  of which BodyModel.pose {clock.pose_s / len(t):.2f}, garments.dress "
          f"{clock.dress_s / len(t):.2f}, hair.build_hair {clock.hair_s / len(t):.2f} CPU-s "
          "per scene")
    if profiler is not None:
        out = io.StringIO()
        pstats.Stats(profiler, stream=out).sort_stats("cumulative").print_stats(args.profile)
        print(out.getvalue())


if __name__ == "__main__":
    main()
