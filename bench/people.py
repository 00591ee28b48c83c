"""Seconds to build one dressed, posed person (spec + Blender objects), and per scene of 5.

    python bench/people.py [--persons 10] [--scenes 5]

Prints the CPU load average next to the numbers (the machine may be shared).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--persons", type=int, default=10)
    ap.add_argument("--scenes", type=int, default=5)
    args = ap.parse_args()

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
