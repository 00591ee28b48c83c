"""``hamgen``: generate, validate and preview human-centric multi-view datasets."""

from __future__ import annotations

import argparse
import sys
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

    val = sub.add_parser("validate", help="check a dataset's shards against the format",
                         description="Verify checksums, members, decodability and conventions "
                                     "(IDs, body within instance mask, dp zero off-body, depth "
                                     "finite and >= 0, K and cam2world sane). Exit 1 on problems.")
    val.add_argument("dataset", type=Path, help="folder holding dataset.json")

    prev = sub.add_parser("preview", help="write a contact sheet PNG of a dataset")
    prev.add_argument("dataset", type=Path)
    prev.add_argument("--out", type=Path, required=True, help="PNG path")
    prev.add_argument("--scenes", type=int, default=3)
    prev.add_argument("--views", type=int, default=4)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "generate":
        from datagen.generate import GenerateError, generate

        try:
            recipe = load_recipe(args.recipe)
            manifest = generate(recipe, args.out, force=args.force, rgb=not args.no_rgb,
                                shards=args.shards)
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
        from datagen.validate import validate_dataset

        report = validate_dataset(args.dataset)
        print(report.text())
        return 0 if report.ok else 1
    if args.command == "preview":
        from datagen.preview import write_contact_sheet
        from datagen.shards import ShardFormatError

        try:
            path = write_contact_sheet(args.dataset, args.out, max_scenes=args.scenes,
                                       max_views=args.views)
        except (ShardFormatError, ValueError) as exc:
            print(f"hamgen preview: error: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {path}")
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
