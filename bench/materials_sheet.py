"""Render close-ups of every material kind and pattern into a contact sheet (docs/rendering.md).

Each tile is one material (drawn by datagen.rooms.palettes with a fixed seed) on a box and a
sphere standing on a neutral floor before a neutral wall, lit by a soft key light and a fill,
seen from 0.9 m with the default render preset. Prints per tile the material, its shader node
count and the tile's render seconds (the shader cost).

    .venv/bin/python bench/materials_sheet.py --out docs/materials-sheet.png
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np
from sheets import label as label_band
from sheets import to_image, write_sheet

from datagen.recipe import RenderRecipe
from datagen.rooms import palettes as pal
from datagen.rooms.geometry import MeshBuilder
from datagen.spec import (
    CameraSpec,
    FloorGrid,
    LightSpec,
    Material,
    RoomSpec,
    SceneSpec,
    StaticMesh,
    intrinsics,
    look_at_cam2world,
)

WIDTH, HEIGHT = 388, 294


def swatches(seed: int) -> list[tuple[str, Material]]:
    """(label, material) for every kind and pattern the palettes draw."""
    rng = np.random.default_rng(seed)
    out = [("plaster (paint)", pal.paint(rng)),
           ("wood planks (floor)", dataclasses.replace(pal.wood(rng, "floor"), pattern="planks")),
           ("wood herringbone", dataclasses.replace(pal.wood(rng, "floor", tones=("oak", "walnut")), pattern="herringbone",
                                                    noise_scale_m=0.07, params={"plank_length": 0.35})),
           ("wood grain", pal.wood(rng, tones=("oak",))),
           ("tiles square", dataclasses.replace(pal.tiles(rng), pattern="square", params={
               "grout": 0.5, "grout_width": 0.004, "aspect": 1.0})),
           ("tiles brick (wall)", dataclasses.replace(pal.tiles(rng, "wall"), pattern="brick", params={
               "grout": 0.6, "grout_width": 0.003, "aspect": 2.0})),
           ("carpet", pal.carpet(rng)),
           ("marble", pal.marble(rng))]
    out += [(f"fabric {p}", pal.fabric(rng, p)) for p in pal.FABRIC_PATTERNS[1:]]
    out += [("leather", pal.leather(rng)),
            ("metal", pal.metal(rng)),
            ("plastic", pal.plastic(rng)),
            ("ceramic", pal.ceramic(rng)),
            ("paper", pal.paper(rng)),
            ("paper print", pal.paper(rng, "print")),
            ("paper spines (books)", pal.book_spines(rng)),
            ("foliage", pal.foliage(rng)),
            ("emission (screen)", pal.screen(rng, True)),
            ("glass", pal.glass(rng))]
    return out


def _mesh(name: str, builder: MeshBuilder, material: Material, category: str = "swatch") -> StaticMesh:
    v, f, _ = builder.arrays()
    return StaticMesh(name, category, v.astype(np.float32), f, [material])


def swatch_scene(material: Material, index: int) -> SceneSpec:
    """A box (0.4 x 0.3 x 0.25 m) and a sphere (r 0.12 m) of ``material`` on a grey floor."""
    backdrop = pal.paint(np.random.default_rng(0))
    backdrop = dataclasses.replace(backdrop, base_color=(0.45, 0.45, 0.44), noise_color=(0.42, 0.42, 0.41))
    floor, wall, box, ball = MeshBuilder(), MeshBuilder(), MeshBuilder(), MeshBuilder()
    floor.box((-2, -2, -0.02), (2, 2, 0.0))
    wall.box((-2, 0.6, 0.0), (2, 0.62, 2.0))
    box.box((-0.42, -0.15, 0.0), (-0.02, 0.15, 0.25))
    ball.ellipsoid((0.2, 0.0, 0.12), (0.12, 0.12, 0.12), subdivisions=4)
    meshes = [_mesh("floor", floor, backdrop, "floor"), _mesh("wall", wall, backdrop, "wall"),
              _mesh("box", box, material), _mesh("ball", ball, material)]
    lights = [LightSpec("key", "AREA", (-0.8, -1.0, 1.6), tuple(np.array([0.8, 1.0, -1.4]) / np.linalg.norm([0.8, 1.0, -1.4])),
                        25.0, (1.0, 0.97, 0.92), 0.6, 0.6),
              LightSpec("fill", "AREA", (1.2, -0.8, 0.8), tuple(np.array([-1.2, 0.8, -0.6]) / np.linalg.norm([-1.2, 0.8, -0.6])),
                        8.0, (0.9, 0.95, 1.0), 1.0, 1.0)]
    room = RoomSpec("swatch", np.array([[-2, -2], [2, -2], [2, 2], [-2, 2]], float), 2.0, meshes, lights,
                    FloorGrid((-2.0, -2.0), 0.5, np.ones((8, 8), bool)), world_color=(0.3, 0.3, 0.32),
                    world_strength=0.3)
    eye = np.array([0.0, -0.75, 0.55])
    cam = CameraSpec("v00", WIDTH, HEIGHT, intrinsics(WIDTH, HEIGHT, 55.0),
                     look_at_cam2world(eye, np.array([-0.05, 0.0, 0.12])))
    return SceneSpec(index=index, seed=0, room=room, persons=[], cameras=[cam])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--out", type=Path, default=Path("docs/materials-sheet.png"))
    parser.add_argument("--columns", type=int, default=5)
    parser.add_argument("--only", default="", help="comma-separated: render only the swatches whose "
                                                   "label contains one of these")
    args = parser.parse_args()

    from datagen.blender.bpy_helpers import material_node_count
    from datagen.blender.renderer import BlenderRenderer, render_settings

    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    tiles = []
    for k, (label, material) in enumerate(swatches(args.seed)):
        if args.only and not any(part in label for part in args.only.split(",")):
            continue
        spec = swatch_scene(material, k)
        t0 = time.perf_counter()
        built = renderer.build(spec)
        nodes = material_node_count("box")
        view = renderer.render_built(built, spec)[0]
        seconds = time.perf_counter() - t0
        print(f"{label:26s} nodes {nodes:3d} render {seconds:5.2f} s", flush=True)
        tiles.append(label_band(to_image(view.rgb), label))
    write_sheet(tiles, args.columns, args.out)
    print(f"wrote {args.out} ({len(tiles)} materials); load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
