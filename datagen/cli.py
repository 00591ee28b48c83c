"""``hamgen``: generate, validate, preview and summarise human-centric multi-view datasets."""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from datagen.recipe import RecipeError, load_recipe


def _parse_slice(text: str) -> range:
    a, sep, b = text.partition(":")
    try:
        if not sep:
            return range(int(a), int(a) + 1)
        return range(int(a), int(b))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--shards wants A:B or N, got {text!r}") from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hamgen",
        description="Render procedural rooms with posed Anny people into webdataset shards "
                    "(RGB, planar depth, instance IDs, body masks, DensePose maps); see "
                    "docs/dataset-format.md.")
    sub = parser.add_subparsers(dest="command", required=True)

    gen = sub.add_parser("generate", help="render a recipe into shards + dataset.json",
                         description="Render every shard of RECIPE into --out. Rerunning skips "
                                     "complete shards (checksum-verified), so an interrupted "
                                     "run resumes.")
    gen.add_argument("recipe", type=Path, help="recipe YAML (e.g. manifests/demo.yaml)")
    gen.add_argument("--out", type=Path, required=True, help="output folder")
    gen.add_argument("--force", action="store_true",
                     help="discard shards of a different recipe found in --out")
    gen.add_argument("--no-rgb", action="store_true",
                     help="render only the exact passes (RGB left black)")
    gen.add_argument("--shards", type=_parse_slice, default=None, metavar="A:B",
                     help="render only shards A..B-1 (e.g. for SLURM arrays)")
    gen.add_argument("--workers", type=int, default=1, metavar="N",
                     help="Blender worker processes (local) or CPUs of the local Ray instance; "
                          "0 = render in this process (default 1)")
    gen.add_argument("--executor", choices=("local", "ray"), default="local",
                     help="local: a pool of worker processes (default); ray: one Ray task per "
                          "shard (pip install '.[ray]')")
    gen.add_argument("--ray-address", default=None, metavar="ADDR",
                     help="Ray cluster to submit to (e.g. auto, ray://head:10001); default: "
                          "start a local instance")
    gen.add_argument("--scene", type=int, default=None, metavar="N",
                     help="render scene N alone, in this process, into OUT/scenes/ (to "
                          "reproduce a failure the report names)")

    val = sub.add_parser("validate", help="check a dataset's shards against the format",
                         description="Verify checksums, members, decodability and conventions "
                                     "(IDs, body within instance mask, dp zero off-body, depth "
                                     "finite and >= 0, K and cam2world sane). Exit 1 on problems.")
    val.add_argument("dataset", type=Path, help="folder holding dataset.json")

    prev = sub.add_parser(
        "preview", help="contact sheets and point clouds of a dataset",
        description="--out X.png: one overview sheet (a row per view of the first scenes). "
                    "--out FOLDER: per scene, scene-NNNNNNN.png (RGB, depth, instance overlay, "
                    "body mask, template coords, parts, 2D keypoints) and scene-NNNNNNN.ply (the "
                    "point cloud from depth + cameras).")
    prev.add_argument("dataset", type=Path)
    prev.add_argument("--out", type=Path, required=True, help="PNG path, or a folder")
    prev.add_argument("--scene", type=int, action="append", default=None, metavar="N",
                      help="scene to preview (repeatable; folder output); default the first "
                           "--scenes")
    prev.add_argument("--scenes", type=int, default=3, help="how many scenes (default 3)")
    prev.add_argument("--views", type=int, default=4, help="views per scene (default 4)")
    prev.add_argument("--color", choices=("rgb", "person"), default="rgb",
                      help="point cloud colours: the render, or one colour per person")

    st = sub.add_parser("stats", help="what a dataset holds: table and plot",
                        description="Scenes, views, persons per scene, visible person pixels, "
                                    "depth range, camera baselines, co-visibility.")
    st.add_argument("dataset", type=Path)
    st.add_argument("--plot", type=Path, default=None, help="write histograms to this PNG")
    st.add_argument("--json", type=Path, default=None, help="write the summary as JSON")
    st.add_argument("--max-scenes", type=int, default=None, help="read at most this many scenes")

    usd = sub.add_parser("export-usd", help="write scenes of a recipe as USD stages",
                         description="Rebuild scenes of RECIPE (room, furniture, people, "
                                     "cameras) and write each as OUT/scene-NNNNNNN.usdc, "
                                     "openable in usdview or Blender.")
    usd.add_argument("recipe", type=Path)
    usd.add_argument("--out", type=Path, required=True, help="output folder")
    usd.add_argument("--scenes", type=_parse_slice, default=None, metavar="A:B",
                     help="scene indices A..B-1 (default: all)")
    usd.add_argument("--ascii", action="store_true", help="write text .usda instead of .usdc")

    coco = sub.add_parser(
        "export-coco", help="write datasets as COCO annotations (instances, keypoints, DensePose)",
        description="Per DATASET (a split, named after its folder): OUT/annotations/SPLIT.json "
                    "with person instances (RLE of the instance mask), COCO-17 keypoints and "
                    "DensePose points and masks, and OUT/images/SPLIT/ with the RGB views; "
                    "see docs/coco.md.")
    coco.add_argument("datasets", type=Path, nargs="+", metavar="DATASET",
                      help="folder holding dataset.json (several: one JSON per split)")
    coco.add_argument("--out", type=Path, required=True, help="output folder")
    coco.add_argument("--views", nargs="+", default=None, metavar="VIEW",
                      help="views to export, by name (v00) or index (default: all)")
    coco.add_argument("--images", choices=("copy", "link"), default="copy",
                      help="copy: write the PNGs (default); link: write none, each image names "
                           "its shard and tar member")
    coco.add_argument("--min-pixels", type=int, default=100, metavar="N",
                      help="persons with fewer instance pixels are small (default 100)")
    coco.add_argument("--small", choices=("crowd", "skip"), default="crowd",
                      help="small persons: iscrowd 1, ignored by COCOeval (default), or left out")
    coco.add_argument("--dp-points", type=int, default=100, metavar="N",
                      help="DensePose points per person (default 100; 0: no DensePose)")
    coco.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "generate":
        if args.scene is not None or args.workers == 0:
            # Rendering in this process: build scenes with the workers' thread settings, so the
            # scene JSON is the same bit for bit (effective as numpy and torch are not loaded yet).
            from datagen.pipeline.threads import use_single_thread

            use_single_thread()
        from datagen.pipeline.errors import GenerateError, SceneFailure
        from datagen.pipeline.generate import generate
        from datagen.pipeline.work import render_one_scene

        try:
            recipe = load_recipe(args.recipe)
            if args.scene is not None:
                try:
                    path = render_one_scene(recipe, args.out, args.scene, rgb=not args.no_rgb)
                except SceneFailure as exc:  # reproducing a failure: show where it happened
                    traceback.print_exception(exc.__cause__ or exc)
                    raise
                print(f"wrote scene {args.scene} to {path}")
                return 0
            manifest = generate(recipe, args.out, force=args.force, rgb=not args.no_rgb,
                                shards=args.shards, workers=args.workers,
                                executor=args.executor, ray_address=args.ray_address)
        except (RecipeError, GenerateError) as exc:
            print(f"hamgen generate: error: {exc}", file=sys.stderr)
            return 2
        if manifest is None:
            print(f"wrote shards {args.shards.start}..{args.shards.stop - 1}; dataset.json "
                  "follows once every shard exists", file=sys.stderr)
        else:
            print(f"wrote {manifest['scenes']} scenes, {manifest['views']} views in "
                  f"{len(manifest['shards'])} shard(s) to {args.out}")
        return 0
    if args.command == "validate":
        from datagen.dataset.validate import validate_dataset

        report = validate_dataset(args.dataset)
        print(report.text())
        return 0 if report.ok else 1
    if args.command == "preview":
        from datagen.dataset.preview import write_contact_sheet, write_scene_previews
        from datagen.dataset.shards import ShardFormatError

        try:
            if args.out.suffix.lower() == ".png":
                paths = [write_contact_sheet(args.dataset, args.out, max_scenes=args.scenes,
                                             max_views=args.views)]
            else:
                paths = write_scene_previews(args.dataset, args.out, args.scene, args.scenes,
                                             args.views, args.color)
        except (ShardFormatError, ValueError) as exc:
            print(f"hamgen preview: error: {exc}", file=sys.stderr)
            return 2
        for path in paths:
            print(f"wrote {path}")
        return 0
    if args.command == "stats":
        from datagen.dataset.shards import ShardFormatError
        from datagen.dataset.stats import write_stats

        try:
            stats = write_stats(args.dataset, args.plot, args.json, args.max_scenes)
        except ShardFormatError as exc:
            print(f"hamgen stats: error: {exc}", file=sys.stderr)
            return 2
        print(stats.table())
        for path in (args.plot, args.json):
            if path is not None:
                print(f"wrote {path}")
        return 0
    if args.command == "export-usd":
        from datagen.export.usd import export_recipe

        try:
            paths = export_recipe(load_recipe(args.recipe), args.out, args.scenes, args.ascii)
        except (RecipeError, ValueError) as exc:
            print(f"hamgen export-usd: error: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {len(paths)} USD stage(s) to {args.out}")
        return 0
    if args.command == "export-coco":
        from datagen.dataset.shards import ShardFormatError
        from datagen.export.coco import CocoExportError, export_coco

        try:
            summaries = export_coco(args.datasets, args.out, views=args.views, images=args.images,
                                    min_pixels=args.min_pixels, small=args.small,
                                    dp_points=args.dp_points, progress=not args.no_progress)
        except (CocoExportError, ShardFormatError, OSError) as exc:
            print(f"hamgen export-coco: error: {exc}", file=sys.stderr)
            return 2
        for summary in summaries:
            print(summary.text())
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
