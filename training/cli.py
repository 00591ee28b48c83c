"""``hamtrain``: train the two-view pointmap network on a ``hamgen-shards/1`` dataset.

Usage: ``hamtrain fit --data DIR --out DIR [--steps N] [--minutes M] ...`` (or
``python -m training.cli fit ...``).
"""

from __future__ import annotations

import argparse
import sys

from datagen.shards import ShardFormatError
from training.model.net import CONFIGS
from training.train import CheckpointError, fit


def parse_resolution(text: str) -> tuple[int, int]:
    """``"224x168"`` -> ``(224, 168)`` (width, height)."""
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"resolution must look like 224x168, got {text!r}") from None
    if w <= 0 or h <= 0 or w % 14 or h % 14:
        raise argparse.ArgumentTypeError(f"resolution {w}x{h}: both sides must be positive multiples of 14")
    return w, h


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hamtrain", description="Train a DUSt3R-style two-view pointmap network on hamgen shards.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    f = sub.add_parser(
        "fit", help="train (or resume training) and write log, checkpoint, previews, summary",
        description="Train on DIR's shards; writes OUT/log.jsonl, OUT/checkpoint.pt, OUT/previews/*.png "
                    "and OUT/summary.json. Stops at --steps (a total step count, so a resumed run "
                    "continues up to it) or after --minutes, whichever comes first.")
    f.add_argument("--data", required=True, metavar="DIR", help="dataset directory (dataset.json + shard-*.tar)")
    f.add_argument("--out", required=True, metavar="DIR", help="output directory")
    f.add_argument("--steps", type=int, default=None, metavar="N", help="train until this total step count")
    f.add_argument("--minutes", type=float, default=None, metavar="M", help="wall-clock limit in minutes")
    f.add_argument("--size", choices=sorted(CONFIGS), default="tiny", help="model size (default: tiny)")
    f.add_argument("--batch-size", type=int, default=2, metavar="B", help="pairs per step (default: 2)")
    f.add_argument("--lr", type=float, default=1e-4, help="AdamW learning rate (default: 1e-4)")
    f.add_argument("--resolution", type=parse_resolution, default=(224, 168), metavar="WxH",
                   help="training resolution, sides multiples of 14 (default: 224x168)")
    f.add_argument("--seed", type=int, default=0, help="seed for init, data order and pair sampling (default: 0)")
    f.add_argument("--pairs-per-scene", type=int, default=2, metavar="K",
                   help="view pairs drawn per scene, each used in both orders (default: 2)")
    f.add_argument("--workers", type=int, default=0, help="DataLoader worker processes (default: 0)")
    f.add_argument("--checkpoint-every", type=int, default=50, metavar="N", help="steps between checkpoints (default: 50)")
    f.add_argument("--previews", type=int, default=4, metavar="N", help="preview pairs to render at the end (default: 4)")
    f.add_argument("--resume", nargs="?", const=True, default=False, metavar="CKPT",
                   help="resume from OUT/checkpoint.pt (or from CKPT if given)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "fit":
        if args.steps is None and args.minutes is None:
            print("hamtrain fit: give --steps and/or --minutes", file=sys.stderr)
            return 2
        try:
            fit(args.data, args.out, steps=args.steps, minutes=args.minutes, size=args.size,
                batch_size=args.batch_size, lr=args.lr, resolution=args.resolution, seed=args.seed,
                resume=args.resume, pairs_per_scene=args.pairs_per_scene, num_workers=args.workers,
                checkpoint_every=args.checkpoint_every, previews=args.previews)
        except (CheckpointError, ShardFormatError) as exc:
            print(f"hamtrain fit: error: {exc}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
