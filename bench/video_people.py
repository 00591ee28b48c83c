"""People who move over video frames: the cost of animating and rendering them, and a sheet.

Builds scenes of the default recipe with the ``video`` rig only (``--frames`` frames), prints
per scene the CPU seconds of the whole scene build and of ``animate_persons`` alone (per frame
and person too) and each person's clip, then renders the first scene's annotation passes for
every frame twice (people moving, and the same spec with everyone still: the cost of one render
call per frame) and its first, middle and last frame at 518x392 with the default preset into a
sheet (RGB with each person's id at their head).

    .venv/bin/python bench/video_people.py --scenes 2 --frames 8 --out out/video-people.png
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from sheets import label, to_image, write_sheet

from datagen.humans import body_model
from datagen.people.animation import animate_persons
from datagen.recipe import recipe_from_dict
from datagen.scene import build_scene
from datagen.seeds import Seeds


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenes", type=int, default=2)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--frames", type=int, default=8)
    ap.add_argument("--out", type=Path, default=Path("out/video-people.png"))
    args = ap.parse_args()
    recipe = recipe_from_dict({"cameras": {"rigs": {"video": 1.0}, "width": 518, "height": 392,
                                           "video_frames": [args.frames, args.frames]}})
    body = body_model()
    specs = []
    for index in range(args.first, args.first + args.scenes):
        c0 = time.process_time()
        spec = build_scene(recipe, index)
        total = time.process_time() - c0
        # The animation again on the same placed people: its own cost.
        seeds = Seeds(spec.seed) if spec.attempt == 0 else Seeds(spec.seed).child(
            "attempt", spec.attempt)
        placed = [dataclasses.replace(p, frames=[], clip={}) for p in spec.persons]
        c0 = time.process_time()
        animate_persons(recipe, spec.room, placed, spec.cameras, seeds.child("persons"), body)
        anim = time.process_time() - c0
        n = len(spec.persons)
        print(f"scene {index}: build {total:.1f} s cpu, animate {anim:.2f} s "
              f"({anim / max(n * (args.frames - 1), 1) * 1000:.0f} ms per person-frame), "
              f"{n} persons: " + ", ".join(
                  f"{p.id}:{p.activity}/{p.clip.get('kind')}" + (
                      f"[{p.clip.get('moving_frames')}]" if p.frames else
                      f"({p.clip.get('reason', '')})") for p in spec.persons), flush=True)
        specs.append(spec)
    from datagen.blender.renderer import BlenderRenderer, RenderSettings

    spec = specs[0]
    still = dataclasses.replace(spec, persons=[dataclasses.replace(p, frames=[])
                                               for p in spec.persons])
    data = BlenderRenderer(RenderSettings(rgb=False))
    for name, s in (("moving", spec), ("still", still)):
        data.timings = type(data.timings)()
        data.render(s)
        print(f"annotation passes, {len(s.cameras)} frames, people {name}: "
              f"{data.timings.data_s:.2f} s wall, build {data.timings.build_s:.2f} s", flush=True)
    picks = sorted({0, len(spec.cameras) // 2, len(spec.cameras) - 1})
    shown = dataclasses.replace(spec, cameras=[spec.cameras[k] for k in picks])
    renderer = BlenderRenderer(RenderSettings())
    views = renderer.render(shown)
    print(f"beauty: {renderer.timings.rgb_s / len(views):.1f} s per view", flush=True)
    tiles = [label(to_image(v.rgb), f"scene {spec.index} frame {c.frame}")
             for v, c in zip(views, shown.cameras)]
    print(write_sheet(tiles, len(tiles), args.out))


if __name__ == "__main__":
    main()
