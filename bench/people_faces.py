"""Close-ups of faces and hands (docs/people.md), rendered with the recipe's default preset.

    python bench/people_faces.py faces --count 6 --out docs/people-faces.png
    python bench/people_faces.py hands --count 6 --out docs/people-hands.png
    python bench/people_faces.py cost

``faces`` / ``hands``: each tile one random person (recipe priors, standing or waving) alone in a
grey studio, 518 x 392, the camera 0.7 m from the face or 0.6 m from one hand, showing each
expression family / hand pose in turn (every other hand with a watch), labelled with them. ``cost``: one person built and rendered (RGB, default preset) with
and without the faces-and-hands features (expression, finger pose, watch, eye and region
shading), side by side in one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np
from sheets import caption, to_image, write_sheet

WIDTH, HEIGHT = 518, 392


def _studio():
    from datagen.scene import box_room
    from datagen.spec import Material

    grey = Material((0.55, 0.55, 0.56), (0.5, 0.5, 0.52), 0.3, 0.8)
    return box_room((6.0, 6.0, 3.0), grey, grey, grey, 260.0, (1.0, 0.97, 0.92))


def _camera(target: np.ndarray, facing: np.ndarray, distance: float, hfov: float):
    from datagen.spec import CameraSpec, intrinsics, look_at_cam2world

    eye = target + facing * distance + np.array([0.0, 0.0, 0.05])
    return CameraSpec("v00", WIDTH, HEIGHT, intrinsics(WIDTH, HEIGHT, hfov),
                      look_at_cam2world(eye, target))


def _person(i: int, seed: int, family: str, plain: bool = False, edit=None):
    from datagen.humans import body_model
    from datagen.people.person import library_person, sample_look
    from datagen.recipe import Recipe
    from datagen.seeds import Seeds

    body = body_model()
    seeds = Seeds(seed).child("tile", i).child("person", 1)
    look = sample_look(seeds, body, Recipe().persons)
    if plain:  # the person as before faces and hands: no expression, rest fingers, no watch
        look = dataclasses.replace(look, expression=dataclasses.replace(
            look.expression, name="neutral", weights={}), hands=None, watch=None)
    if edit is not None:
        look = edit(look)
    local = library_person(body, look, family, seeds.rng("pose"))
    person = local.placed(1, (0.0, 0.3), -np.pi / 2)
    if plain:  # and the plain skin shader: no iris colour, no eye coordinates
        person.meshes = [dataclasses.replace(m, material=look.skin, eye=None)
                         if m.role == "body" else m for m in person.meshes]
    return person, look


# The sheets show every expression family / hand pose in turn (the people are random).
FACE_SHOWN = ("smile", "talking", "neutral", "surprised", "grin", "frown", "sad", "blink")
HAND_SHOWN = ("relaxed", "fist", "holding", "pointing", "open", "relaxed")


def _showing(what: str, i: int):
    from datagen.people import face as fc
    from datagen.people import hands as hd

    rng = np.random.default_rng(i)
    if what == "faces":
        expression = fc.sample_expression(rng, FACE_SHOWN[i % len(FACE_SHOWN)])
        return lambda look: dataclasses.replace(look, expression=expression)
    name = HAND_SHOWN[i % len(HAND_SHOWN)]
    hands = hd.HandPose(name, name, name, hd.hands_axis_angle(name, name, rng))
    watch = None
    while i % 2 == 0 and watch is None:  # every other tile wears a watch
        watch = hd.sample_watch(rng, "elder")
    return lambda look: dataclasses.replace(look, hands=hands, watch=watch)


def tiles(what: str, count: int, seed: int):
    from datagen.spec import SceneSpec

    out = []
    for i in range(count):
        family = "waving" if what == "hands" and i % 3 == 2 else "standing"
        person, look = _person(i, seed, family, edit=_showing(what, i))
        joints = dict(zip(_joint_names(), person.joints3d))
        facing = np.array([0.0, -1.0, 0.0])  # the person faces -Y (yaw -pi/2)
        if what == "faces":
            target = 0.5 * (joints["left_eye"] + joints["right_eye"])
            target = target + np.array([0.0, 0.0, -0.03])
            cam = _camera(target, facing, 0.7, 28.0)
            label = f"{look.expression.name}, eyes {look.eyes[0]}"
        else:
            side = "left" if look.watch is not None and look.watch.side == "L" else "right"
            if family == "waving":  # the waving arm
                side = "left" if person.joints3d[9][2] > person.joints3d[10][2] else "right"
            wrist, elbow = joints[f"{side}_wrist"], joints[f"{side}_elbow"]
            target = wrist + 0.04 * (wrist - elbow) / np.linalg.norm(wrist - elbow)
            sideways = np.array([1.0 if side == "left" else -1.0, 0.0, 0.0])
            view = facing * 0.8 + sideways * 0.6
            cam = _camera(target, view / np.linalg.norm(view), 0.6, 28.0)
            label = f"{side} hand: {person.hand_pose or 'rest'}" + \
                (", watch" if "watch" in person.accessories else "")
        out.append((SceneSpec(index=i, seed=seed, room=_studio(), persons=[person],
                              cameras=[cam]), label))
    return out


def _joint_names():
    from datagen.humans import body_model

    return body_model().joint_names


def cost(seed: int) -> None:
    """Build and RGB seconds of one person with and without the faces-and-hands features."""
    from datagen.blender.renderer import BlenderRenderer, RenderTimings, render_settings
    from datagen.recipe import RenderRecipe
    from datagen.spec import SceneSpec

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    _person(0, seed, "standing")  # Anny and its caches loaded outside the timings
    for rep in range(2):
        for plain in (True, False):
            t0 = time.process_time()
            person, _ = _person(0, seed, "standing", plain=plain)
            build = time.process_time() - t0
            joints = dict(zip(_joint_names(), person.joints3d))
            cam = _camera(joints["nose"] + np.array([0.0, 0.0, -0.45]),
                          np.array([0.0, -1.0, 0.0]), 2.2, 50.0)
            spec = SceneSpec(index=0, seed=seed, room=_studio(), persons=[person], cameras=[cam])
            renderer.timings = RenderTimings()
            renderer.render(spec)
            t = renderer.timings
            print(f"{'before' if plain else 'with faces+hands'} (run {rep}): person build "
                  f"{build:.3f} CPU-s, Blender build {t.build_s:.2f} s, RGB {t.rgb_s:.2f} s "
                  f"({t.rgb_cpu_s:.2f} CPU-s) per view (load {os.getloadavg()[0]:.1f})",
                  flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("faces", "hands", "cost"))
    ap.add_argument("--count", type=int, default=6)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--cols", type=int, default=3)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    if args.what == "cost":
        cost(args.seed)
        return

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    images = []
    for spec, label in tiles(args.what, args.count, args.seed):
        t0 = time.perf_counter()
        view = renderer.render(spec)[0]
        print(f"{label}: {time.perf_counter() - t0:.1f} s", flush=True)
        images.append(caption(to_image(view.rgb), label, at=(6, 4)))
    write_sheet(images, args.cols, args.out)
    print(f"wrote {args.out} ({len(images)} tiles)")


if __name__ == "__main__":
    main()
