"""Contact sheets of people (docs/people.md), rendered with the recipe's default preset.

    python bench/people_sheet.py persons --count 24 --out docs/people-contact-sheet.png
    python bench/people_sheet.py rooms --count 6 --out docs/people-rooms.png
    python bench/people_sheet.py sitting --count 1 --out docs/people-sitting.png

``persons``: each tile one random person (recipe priors; posed as the recipe poses a standing
person, one tile in 8 seated on a stool) alone in a grey studio, framed by a camera in front. ``rooms``: each tile the first view of
a generated scene (rooms engine + 4-6 people + the camera rig). Prints per tile what it shows and
its seconds, with the load average. ``sitting``: two people on a bench in a grey studio at
518 x 392, in skirts, dresses and coats (the first seeds whose sitters wear them).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from sheets import write_sheet

# One tile in SIT_EVERY sits on a stool; the others stand in a pose drawn as the recipe draws a
# standing person's (its motion sources: the prior, the library families, AMASS if set).
SIT_EVERY = 8
LABEL_CHARS = 34  # what fits a 200 px tile's line


def _studio(with_stool: bool):
    import trimesh

    from datagen.scene import box_room
    from datagen.spec import Material, Seat, StaticMesh

    grey = Material((0.55, 0.55, 0.56), (0.5, 0.5, 0.52), 0.3, 0.8)
    room = box_room((6.0, 6.0, 3.0), grey, grey, grey, 260.0, (1.0, 0.97, 0.92))
    if not with_stool:
        return room
    stool = trimesh.creation.box(bounds=[[-0.25, -0.2, 0.0], [0.25, 0.25, 0.45]])
    room.meshes.append(StaticMesh("stool", "bench", stool.vertices.astype(np.float32),
                                  stool.faces.astype(np.int32),
                                  [Material((0.3, 0.2, 0.12), (0.2, 0.13, 0.08), 0.05, 0.5,
                                            kind="wood")]))
    room.seats = [Seat("stool", "bench", (0.0, 0.0, 0.45), -np.pi / 2, 0.5, 0.45)]
    return room


def _frame_camera(points, width, height, room):
    """A camera on the -Y side of ``points`` (N, 3) framing them; raises ``ValueError`` when it
    would stand outside ``room`` (it would see the back of a wall: a dark tile)."""
    from datagen.spec import CameraSpec, intrinsics, look_at_cam2world

    lo, hi = points.min(axis=0), points.max(axis=0)
    centre = (lo + hi) / 2
    size = max(hi[2] - lo[2], (hi[0] - lo[0]) * height / width, 0.6)
    hfov = 40.0
    dist = 0.62 * size / np.tan(np.deg2rad(hfov / 2) * height / width) + (hi[1] - lo[1]) / 2
    eye = centre + np.array([0.0, -dist, 0.15 * size])
    if not room.contains(eye[None, :2], margin=0.05)[0]:
        raise ValueError(f"people_sheet: the camera at {np.round(eye, 2).tolist()} framing "
                         f"points around {np.round(centre, 2).tolist()} is outside the studio")
    return CameraSpec("v00", width, height, intrinsics(width, height, hfov),
                      look_at_cam2world(eye, centre))


SIT_TRIES = 8


def _sitter(recipe, body, seeds):
    """One person seated on the studio's stool: the first of :data:`SIT_TRIES` draws whose sit
    fits (a failed sit stands the person elsewhere in the studio, away from the camera), else
    None."""
    from datagen.people.placement import place_persons

    sit = dataclasses.replace(recipe, persons=dataclasses.replace(recipe.persons,
                                                                  sitting_prob=1.0,
                                                                  lying_prob=0.0))
    for attempt in range(SIT_TRIES):
        person = place_persons(sit, _studio(True), seeds.child("sit", attempt), body, count=1)[0]
        if person.seat is not None:
            return person
    return None


def _wrapped(words: list[str], sep: str, width: int = LABEL_CHARS) -> list[str]:
    """``words`` joined by ``sep`` into lines of at most ``width`` characters (a word longer
    than that gets a line of its own)."""
    lines = [""]
    for word in words:
        joined = lines[-1] + sep + word if lines[-1] else word
        if len(joined) <= width or not lines[-1]:
            lines[-1] = joined
        else:
            lines[-1] += sep
            lines.append(word)
    return lines


def persons_sheet(count: int, seed: int, tile: tuple[int, int]):
    from datagen.humans import body_model
    from datagen.people.person import dress_body, sample_look
    from datagen.people.standing import standing_body
    from datagen.recipe import Recipe
    from datagen.seeds import Seeds
    from datagen.spec import SceneSpec

    body = body_model()
    recipe = Recipe()
    tiles = []
    for i in range(count):
        seeds = Seeds(seed).child("tile", i)
        sits = i % SIT_EVERY == 2
        person = _sitter(recipe, body, seeds) if sits else None
        if sits and person is None:
            print(f"tile {i}: no sitter fits the stool in {SIT_TRIES} draws: it stands",
                  flush=True)
        room = _studio(person is not None)
        if person is None:
            person_seeds = seeds.child("person", 1)
            look = sample_look(person_seeds, body, recipe.persons)
            local = dress_body(body, standing_body(person_seeds.rng("pose"), body, look,
                                                   recipe.persons))
            yaw = -np.pi / 2 + person_seeds.rng("placement").uniform(-0.5, 0.5)
            person = local.placed(1, (0.0, 0.3), yaw)
            doing = local.motion.meta.get("activity") or local.motion.meta.get("family", "?")
            source = local.motion.source
        else:
            doing, source = "sitting", "library"
        pts = np.concatenate([m.vertices for m in person.meshes])
        cam = _frame_camera(pts, *tile, room)
        spec = SceneSpec(index=i, seed=seed, room=room, persons=[person], cameras=[cam])
        b = person.body
        worn = [c["type"] for c in person.clothing] or ["no clothes"]
        head = f"{b['group']} {b['age_years']:.0f}y {b['stature_m']:.2f}m {doing} ({source})"
        label = "\n".join([head,
                            *_wrapped([*worn[:-1], f"{worn[-1]}, {person.hair}"], "+")])
        tiles.append((spec, label))
    return tiles


def _bench_studio(length: float):
    """The grey studio with a bench ``length`` metres long (seat 45 cm high) facing -Y."""
    import trimesh

    from datagen.spec import Material, Seat, StaticMesh

    room = _studio(False)
    wood = [Material((0.3, 0.2, 0.12), (0.2, 0.13, 0.08), 0.05, 0.5, kind="wood")]
    seat = trimesh.creation.box(bounds=[[-length / 2, 0.0, 0.0], [length / 2, 0.5, 0.45]])
    back = trimesh.creation.box(bounds=[[-length / 2, 0.5, 0.0], [length / 2, 0.6, 0.9]])
    for name, box in (("bench", seat), ("bench_back", back)):
        room.meshes.append(StaticMesh(name, "sofa", box.vertices.astype(np.float32),
                                      box.faces.astype(np.int32), wood))
    room.seats = [Seat("bench", "sofa", (0.0, 0.25, 0.45), -np.pi / 2, length, 0.5)]
    return room


def sitting_sheet(count: int, seed: int, tile: tuple[int, int]):
    """``count`` tiles, each two people on a bench in skirts, dresses and coats: the first
    seeds from ``seed`` on whose sitters wear at least one skirt or dress and one coat."""
    from datagen.humans import body_model
    from datagen.people.placement import place_persons
    from datagen.recipe import recipe_from_dict
    from datagen.seeds import Seeds
    from datagen.spec import CameraSpec, SceneSpec, intrinsics, look_at_cam2world

    body = body_model()
    recipe = recipe_from_dict({"name": "sitting", "seed": seed, "scenes": 1, "persons": {
        "sitting_prob": 1.0, "spacing": 0.08,
        "garments": {"skirt": 6.0, "dress": 3.0, "coat": 3.0, "wide_trousers": 2.0}}})
    tiles = []
    for k in range(200):
        room = _bench_studio(2.2)
        persons = place_persons(recipe, room, Seeds(seed + k).child("persons"), body, count=2)
        worn = {c["type"] for p in persons for c in p.clothing}
        if len(persons) < 2 or not ({"skirt", "dress"} & worn and "coat" in worn):
            continue
        eye = np.array([0.0, -2.85, 1.1])
        cam = CameraSpec("v00", *tile, intrinsics(*tile, 64.0),
                         look_at_cam2world(eye, np.array([0.0, 0.2, 0.7])))
        spec = SceneSpec(index=k, seed=seed, room=room, persons=persons, cameras=[cam])
        label = " | ".join("+".join(c["type"] for c in p.clothing if c["type"] != "shoes")
                           for p in persons)
        tiles.append((spec, label))
        if len(tiles) == count:
            break
    return tiles


def rooms_sheet(count: int, seed: int, tile: tuple[int, int]):
    from datagen.recipe import recipe_from_dict
    from datagen.scene import build_scene

    recipe = recipe_from_dict({"name": "sheet", "seed": seed, "scenes": count,
                               "persons": {"count": [4, 6]},
                               "cameras": {"views": 1, "width": tile[0], "height": tile[1]}})
    tiles = []
    for i in range(count):
        spec = build_scene(recipe, i)
        sitting = sum(p.seat is not None for p in spec.persons)
        tiles.append((spec, (f"{spec.room.room_type}: {len(spec.persons)} people, "
                            f"{sitting} sitting")))
    return tiles


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("kind", choices=("persons", "rooms", "sitting"))
    ap.add_argument("--count", type=int, default=24)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--cols", type=int, default=0)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe

    tile = {"persons": (200, 300), "rooms": (432, 324), "sitting": (518, 392)}[args.kind]
    make = {"persons": persons_sheet, "rooms": rooms_sheet, "sitting": sitting_sheet}[args.kind]
    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    images = []
    for spec, label in make(args.count, args.seed, tile):
        t0 = time.perf_counter()
        view = renderer.render(spec)[0]
        print(f"{label.replace(chr(10), ' | ')}: {time.perf_counter() - t0:.1f} s "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)
        img = Image.fromarray(view.rgb)
        draw = ImageDraw.Draw(img)
        for k, line in enumerate(label.split("\n")):
            draw.text((5, 4 + 12 * k), line, fill=(255, 255, 255), stroke_width=2,
                      stroke_fill=(0, 0, 0))
        images.append(img)
    cols = args.cols or {"persons": 8, "rooms": 3, "sitting": 1}[args.kind]
    write_sheet(images, cols, args.out)
    print(f"wrote {args.out} ({len(images)} tiles)")


if __name__ == "__main__":
    main()
