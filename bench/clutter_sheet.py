"""Render every clutter category into one contact sheet (docs/rooms.md, "Clutter").

All categories stand in one scene on a neutral floor, each as a row of ``--variants`` draws
(sampler seeds 0..n-1) with ``--spacing`` metres between categories; wall items hang on a
panel, chair items on a rail at their hang height. One camera per category looks at its row
from the front (+y) and above, at 518x392 with the default render preset, no nearer than
``--min-distance`` metres. Prints per category the triangles per item and the build time.

    .venv/bin/python bench/clutter_sheet.py --out docs/clutter-sheet.png
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np
from PIL import Image
from sheets import label, to_image, write_sheet

from datagen.recipe import RenderRecipe
from datagen.rooms.clutter import CLUTTER
from datagen.rooms.furniture import Style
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

WIDTH, HEIGHT = 518, 392
FOV_DEG = 55.0
FLOOR = Material((0.42, 0.41, 0.39), (0.36, 0.35, 0.33), 0.2, 0.8, kind="plaster")
PANEL = Material((0.55, 0.54, 0.52), (0.5, 0.49, 0.47), 0.2, 0.85, kind="plaster")
RAIL = Material((0.3, 0.18, 0.08), (0.2, 0.12, 0.05), 0.04, 0.5, kind="wood", pattern="grain")


def box_mesh(name: str, lo, hi, material: Material) -> StaticMesh:
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], np.float32)
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [2, 3, 7], [2, 7, 6],
                  [1, 2, 6], [1, 6, 5], [3, 0, 4], [3, 4, 7]], np.int64)
    return StaticMesh(name, "stand", v, f, [material])


def category_row(name: str, variants: int, style: Style, origin: np.ndarray):
    """Meshes of ``variants`` draws of category ``name`` side by side about ``origin`` (3,), and
    (row width, row height, triangles per item, build seconds per item)."""
    kind = CLUTTER[name]
    params = [kind.sample(np.random.default_rng([seed, 7]), style) for seed in range(variants)]
    gap = 0.06 + 0.15 * max(p.size[0] for p in params)
    width = sum(p.size[0] for p in params) + gap * (variants - 1)
    x = origin[0] - width / 2
    meshes, tris = [], []
    t0 = time.perf_counter()
    lift = 0.0
    hang = [getattr(p, "hang_height", None) for p in params]
    for k, p in enumerate(params):
        piece = p.build()
        v, f, s = piece.mesh.arrays()
        tris.append(len(f))
        w, d, _ = p.size
        z = origin[2]
        if "wall" in kind.supports and kind.supports <= {"wall"}:
            z = origin[2] + 0.6
        elif hang[k] is not None:  # a chair-back stand-in, its top where the fold rests
            z = origin[2] + 0.9 - hang[k]
            rail_y = origin[1] + p.hang_y
            meshes.append(box_mesh(f"{name}_rail{k}", (x - 0.02, rail_y - p.rail / 2, origin[2]),
                                   (x + w + 0.02, rail_y + p.rail / 2, origin[2] + 0.9), RAIL))
        world = v + np.array([x + w / 2, origin[1] + (d / 2 if kind.supports <= {"wall"} else 0.0), z])
        lift = max(lift, z - origin[2])
        used = int(s.max()) + 1
        meshes.append(StaticMesh(f"{name}_{k}", name, world.astype(np.float32), f, piece.materials[:used],
                                 face_material=s if used > 1 else None))
        x += w + gap
    build_s = (time.perf_counter() - t0) / variants
    if kind.supports <= {"wall"}:
        meshes.append(box_mesh(f"{name}_panel", (origin[0] - width / 2 - 0.2, origin[1] - 0.05, 0.0),
                               (origin[0] + width / 2 + 0.2, origin[1], origin[2] + 1.6), PANEL))
    height = max(p.size[2] for p in params) + lift
    return meshes, width, height, float(np.mean(tris)), build_s


def camera_for(name: str, origin: np.ndarray, width: float, height: float, min_distance: float) -> CameraSpec:
    """A camera in front of (+y) and above the row, framing it."""
    half = np.tan(np.radians(FOV_DEG) / 2)
    extent = max(width * 1.15, height * 1.3 * WIDTH / HEIGHT)
    distance = max(min_distance, extent / (2 * half) + 0.15)
    elevation = np.radians(28.0 if height < 0.6 else 15.0)
    target = origin + np.array([0.0, 0.0, height * 0.45])
    eye = target + distance * np.array([0.0, np.cos(elevation), np.sin(elevation)])
    return CameraSpec(name, WIDTH, HEIGHT, intrinsics(WIDTH, HEIGHT, FOV_DEG), look_at_cam2world(eye, target))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/clutter-sheet.png"))
    parser.add_argument("--variants", type=int, default=3)
    parser.add_argument("--spacing", type=float, default=5.0)
    parser.add_argument("--columns", type=int, default=8)
    parser.add_argument("--min-distance", type=float, default=0.8)
    parser.add_argument("--only", nargs="*", help="categories to render (default all)")
    parser.add_argument("--scale", type=float, default=0.5, help="tile scale in the sheet")
    args = parser.parse_args()

    from datagen.blender.renderer import BlenderRenderer, render_settings

    names = args.only or list(CLUTTER)
    style = Style.sample(np.random.default_rng(5))
    meshes, cameras, labels = [], [], []
    side = int(np.ceil(np.sqrt(len(names))))
    for k, name in enumerate(names):
        origin = np.array([(k % side) * args.spacing, (k // side) * args.spacing, 0.0])
        row, width, height, tris, build_s = category_row(name, args.variants, style, origin)
        meshes += row
        cameras.append(camera_for(f"v{k:02d}", origin, width, height, args.min_distance))
        labels.append(f"{name}  {tris:.0f} tris")
        print(f"{name:16s} {tris:6.0f} tris/item  build {1e3 * build_s:6.1f} ms/item", flush=True)
    span = side * args.spacing
    meshes.append(box_mesh("floor", (-args.spacing, -args.spacing, -0.05), (span, span, 0.0), FLOOR))
    outline = np.array([[-args.spacing, -args.spacing], [span, -args.spacing], [span, span], [-args.spacing, span]])
    sun = LightSpec("sun", "SUN", (0.0, 0.0, 10.0), tuple(-np.array([0.4, -0.5, 1.0]) / np.linalg.norm([0.4, -0.5, 1.0])),
                    2.2, (1.0, 0.96, 0.9), size=0.05)
    room = RoomSpec("living", outline, 3.0, meshes, [sun], FloorGrid((0.0, 0.0), 1.0, np.zeros((1, 1), bool)),
                    world_color=(0.55, 0.58, 0.62), world_strength=0.55)
    renderer = BlenderRenderer(render_settings(RenderRecipe()))
    t0 = time.perf_counter()
    views = renderer.render(SceneSpec(index=0, seed=0, room=room, persons=[], cameras=cameras))
    print(f"rendered {len(views)} views in {time.perf_counter() - t0:.1f} s", flush=True)
    tw, th = int(WIDTH * args.scale), int(HEIGHT * args.scale)
    tiles = [label(to_image(view.rgb).resize((tw, th), Image.LANCZOS), text, height=12)
             for view, text in zip(views, labels, strict=True)]
    write_sheet(tiles, args.columns, args.out)
    print(f"wrote {args.out} ({len(views)} categories); load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
