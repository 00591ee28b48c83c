"""Close-ups of people (docs/people.md), rendered at 518x392 with the recipe's default preset.

    python bench/people_closeups.py --what hair --out docs/people-hair.png

``hair``: one tile per hair style (``--styles``, default six of them), a person alone in a grey
studio, the camera 1 m from the head and aimed at it, from the front-left, the side or the back
in turn (``--front``: standing straight, without a bag, seen from 20 degrees either side of the
front; ``--group``: people of one age group). ``headwear``: the same with each hat and glasses (datagen.people.headwear).
``garments``: sitters in wide trousers and dresses, people in coats and jackets bending
(``GARMENT_TILES``), the camera 1.9 m away aimed at the hips, from the front-left (a sitter sits
on nothing: the studio has no chair). ``torso``: close-ups of a dress, a coat, a jacket and a
t-shirt at 1.2 m aimed at the chest, a crouching coat and a sitter in a dress
(``TORSO_TILES``). ``--only K ...`` renders those tiles alone. Prints per tile what it shows, its build and render
seconds and the load average.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np
from sheets import caption, to_image, write_sheet

TILE = (518, 392)
DISTANCE_M = 1.0
HAIR_STYLES = ("long", "curly", "afro", "ponytail", "bun", "braids")
# Camera azimuths round the head, degrees from the face's direction, cycled over the tiles.
AZIMUTHS = (-35.0, 60.0, 20.0, 150.0, 120.0, 180.0)


def _studio():
    from datagen.scene import box_room
    from datagen.spec import Material

    grey = Material((0.55, 0.55, 0.56), (0.5, 0.5, 0.52), 0.3, 0.8)
    return box_room((6.0, 6.0, 3.0), grey, grey, grey, 260.0, (1.0, 0.97, 0.92))


def head_camera(head: np.ndarray, facing: float, azimuth_deg: float, width: int, height: int):
    """A camera ``DISTANCE_M`` from ``head`` (3,), ``azimuth_deg`` round it from the direction
    the person faces (``facing``, radians about +Z), 5 cm above it, aimed at it."""
    from datagen.spec import CameraSpec, intrinsics, look_at_cam2world

    a = facing + np.deg2rad(azimuth_deg)
    eye = head + np.array([DISTANCE_M * np.cos(a), DISTANCE_M * np.sin(a), 0.05])
    return CameraSpec("v00", width, height, intrinsics(width, height, 40.0),
                      look_at_cam2world(eye, head))


HEADWEAR = (("cap", None, "short"), ("beanie", "glasses", "long"), ("sunhat", None, "bob"),
            (None, "glasses", "short"), (None, "sunglasses", "ponytail"), ("cap", "glasses", "braids"))


def hair_tiles(styles: tuple[str, ...], seed: int, tile: tuple[int, int] = TILE,
               headwear: tuple | None = None, group: str | None = None,
               azimuths: tuple[float, ...] = AZIMUTHS, straight: bool = False):
    from datagen.humans import body_model
    from datagen.people import garments as gm
    from datagen.people.headwear import headwear_of
    from datagen.people.person import build_local_person, look_of, sample_look
    from datagen.people.poses import angles_motion, empty_angles, library_pose
    from datagen.recipe import PersonsRecipe
    from datagen.seeds import Seeds
    from datagen.spec import SceneSpec

    body = body_model()
    names = body.joint_names
    for k, style in enumerate(styles):
        seeds = Seeds(seed).child("closeup", k)
        recipe = PersonsRecipe(age_mix={group: 1.0}) if group else PersonsRecipe()
        phenotype = sample_look(seeds, body, recipe).phenotype
        look = look_of(seeds, phenotype, gm.Outfit("tshirt", "trousers", False, True), style)
        hat, glasses = headwear[k][:2] if headwear is not None else (None, None)
        look = dataclasses.replace(look, headwear=headwear_of(seeds.rng("headwear"),
                                                              phenotype.group, hat, glasses))
        t0 = time.process_time()
        motion = angles_motion("standing", empty_angles(), 0.0, 1, 30.0) if straight else \
            library_pose("standing", seeds.rng("pose"))
        if straight:  # bags are placed for a pose's arms, not the rest pose's
            look = dataclasses.replace(look, bag=None)
        local = build_local_person(body, look, motion)
        build_s = time.process_time() - t0
        facing = -np.pi / 2
        person = local.placed(1, (0.0, 0.3), facing)
        joints = np.asarray(person.joints3d)
        head = 0.5 * (joints[names.index("left_ear")] + joints[names.index("right_ear")])
        head = head + np.array([0.0, 0.0, 0.03])
        cam = head_camera(head, facing, azimuths[k % len(azimuths)], *tile)
        strands = sum(m.strand_count for m in person.meshes)
        label = (f"{'+'.join(person.accessories) + ', ' if person.accessories else ''}"
                 f"{style}: {strands} strands, {person.hair_look.get('length_m', 0):.2f} m, "
                 f"{phenotype.group} {phenotype.years:.0f}y")
        yield SceneSpec(index=k, seed=seed, room=_studio(), persons=[person], cameras=[cam]), \
            label, build_s


# (pose family, outfit, camera azimuth in degrees): creases that garments must cover.
GARMENT_TILES = (
    ("sitting", ("tshirt", "wide_trousers"), -30.0),
    ("sitting", ("dress",), -30.0),
    ("sitting", ("dress", "coat"), 40.0),
    ("crouching", ("tshirt", "trousers", "coat"), -30.0),
    ("reaching", ("long_sleeve", "wide_trousers", "open_jacket"), 30.0),
    ("walking", ("tshirt", "skirt", "coat"), -40.0),
)
GARMENT_DISTANCE_M = 1.9
# Torso close-ups (``--what torso``): (pose family, outfit, azimuth, aimed at "chest" or
# "hips", metres away): bodices and tops with their ease, collars and lapels, elbows.
TORSO_TILES = (
    ("standing", ("dress",), -25.0, "chest", 1.2),
    ("standing", ("tshirt", "trousers", "coat"), -30.0, "chest", 1.2),
    ("standing", ("long_sleeve", "trousers", "open_jacket"), 30.0, "chest", 1.2),
    ("standing", ("tshirt", "trousers"), -20.0, "chest", 1.2),
    ("crouching", ("tshirt", "trousers", "coat"), -30.0, "hips", 1.9),
    ("sitting", ("dress",), -30.0, "hips", 1.9),
)


def garment_tiles(seed: int, tile: tuple[int, int] = TILE, tiles: tuple = GARMENT_TILES):
    from datagen.humans import body_model
    from datagen.people import garments as gm
    from datagen.people.catalogue import pose_family
    from datagen.people.person import build_local_person, look_of, sample_look
    from datagen.people.poses import library_pose
    from datagen.recipe import PersonsRecipe
    from datagen.seeds import Seeds
    from datagen.spec import CameraSpec, SceneSpec, intrinsics, look_at_cam2world

    body = body_model()
    names = body.joint_names
    for k, (family, names_worn, azimuth, *aim) in enumerate(tiles):
        target, distance = aim or ("hips", GARMENT_DISTANCE_M)
        seeds = Seeds(seed).child("closeup", k)
        phenotype = sample_look(seeds, body, PersonsRecipe()).phenotype
        top = next((n for n in names_worn if n in gm.ALL_TOPS), None)
        bottom = next((n for n in names_worn if n in gm.ALL_BOTTOMS), None)
        outer = next((n for n in names_worn if n in gm.OUTERS), None)
        outfit = gm.Outfit(top, bottom, "dress" in names_worn, True, outer)
        look = look_of(seeds, phenotype, outfit, "short")
        t0 = time.process_time()
        local = build_local_person(body, look, library_pose(family, seeds.rng("pose")),
                                   loose_ok=pose_family(family).upright)
        build_s = time.process_time() - t0
        facing = -np.pi / 2
        person = local.placed(1, (0.0, 0.3), facing)
        joints = np.asarray(person.joints3d)
        aim_at = 0.5 * (joints[names.index("left_hip")] + joints[names.index("right_hip")])
        if target == "chest":
            shoulders = 0.5 * (joints[names.index("left_shoulder")]
                               + joints[names.index("right_shoulder")])
            aim_at = 0.4 * aim_at + 0.6 * shoulders
        a = facing + np.deg2rad(azimuth)
        eye = aim_at + np.array([distance * np.cos(a), distance * np.sin(a), 0.25])
        cam = CameraSpec("v00", *tile, intrinsics(*tile, 40.0), look_at_cam2world(eye, aim_at))
        label = f"{family}: {'+'.join(outfit.names())}"
        yield SceneSpec(index=k, seed=seed, room=_studio(), persons=[person], cameras=[cam]), \
            label, build_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--what", choices=("hair", "headwear", "garments", "torso"), default="hair")
    ap.add_argument("--only", type=int, nargs="+", help="render these tiles only (indices)")
    ap.add_argument("--styles", nargs="+", default=list(HAIR_STYLES))
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--group", choices=("child", "adult", "elder"),
                    help="hair: people of this age group only")
    ap.add_argument("--front", action="store_true",
                    help="hair: standing straight, the camera in front (-20 and 20 degrees)")
    ap.add_argument("--cols", type=int, default=3)
    ap.add_argument("--size", type=int, nargs=2, default=list(TILE), help="tile width height")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()

    from datagen.blender.renderer import BlenderRenderer, render_settings
    from datagen.recipe import RenderRecipe

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    images = []
    if args.what in ("garments", "torso"):
        tiles = garment_tiles(args.seed, tuple(args.size),
                              TORSO_TILES if args.what == "torso" else GARMENT_TILES)
    elif args.what == "headwear":
        tiles = hair_tiles(tuple(h[2] for h in HEADWEAR), args.seed, tuple(args.size), HEADWEAR)
    else:
        tiles = hair_tiles(tuple(args.styles), args.seed, tuple(args.size), group=args.group,
                           azimuths=(-20.0, 20.0) if args.front else AZIMUTHS,
                           straight=args.front)
    for k, (spec, label, build_s) in enumerate(tiles):
        if args.only and k not in args.only:
            continue
        t0 = time.perf_counter()
        view = renderer.render(spec)[0]
        print(f"{label}: build {build_s:.2f} CPU-s, render {time.perf_counter() - t0:.1f} s "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)
        images.append(caption(to_image(view.rgb), label, at=(6, 5)))
    write_sheet(images, args.cols, args.out)
    print(f"wrote {args.out} ({len(images)} tiles)")


if __name__ == "__main__":
    main()
