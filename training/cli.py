"""``hamtrain``: train the HAMSt3R-style network on hamgen shards.

Usage: ``hamtrain fit --data DIR --out DIR [--steps N] [--minutes M] ...`` or
``hamtrain fit --config training/configs/demo.yaml --out DIR [key.sub=value ...]`` (overrides
anywhere among the options)
(or ``python -m training.cli ...``). Subcommands register a parser builder and a runner in
:data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

from datagen.dataset.shards import ShardFormatError
from training.config import ConfigError, build_config
from training.evaluate import add_eval_parser, run_eval
from training.infer import add_infer_parser, run_infer
from training.model.hamst3r import CONFIGS


def parse_resolution(text: str) -> list[int]:
    """``"224x168"`` -> ``[224, 168]`` (width, height)."""
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"resolution must look like 224x168, got {text!r}") from None
    if w <= 0 or h <= 0 or w % 14 or h % 14 or max(w, h) > 518:
        raise argparse.ArgumentTypeError(f"resolution {w}x{h}: sides must be positive multiples of 14, at most 518")
    return [w, h]


def add_fit_parser(sub) -> None:
    f = sub.add_parser(
        "fit", help="train (resuming from OUT/checkpoint.pt when present)",
        description="Train on hamgen shards; writes OUT/checkpoint.pt, OUT/log.jsonl, OUT/tb/ (TensorBoard), "
                    "OUT/previews/*.png and OUT/summary.json. Settings: defaults <- --config YAML <- flags <- "
                    "key.sub=value overrides, anywhere among the options (values parsed as YAML; a later "
                    "one wins). Stops at --steps (a total) or after --minutes, whichever comes first.")
    f.add_argument("overrides", nargs="*", metavar="key.sub=value", help="config overrides, e.g. optim.lr=3e-4")
    f.add_argument("--config", metavar="YAML", help="training config (see training/configs/)")
    f.add_argument("--data", action="append", metavar="DIR",
                   help="hamgen dataset directory (repeat for several, equal weights); replaces data.sources")
    f.add_argument("--heldout", metavar="DIR", help="held-out hamgen dataset evaluated at start and end")
    f.add_argument("--out", required=True, metavar="DIR", help="output directory")
    f.add_argument("--steps", type=int, metavar="N", help="train until this total step count")
    f.add_argument("--minutes", type=float, metavar="M", help="wall-clock limit in minutes")
    f.add_argument("--size", choices=sorted(CONFIGS), help="model size")
    f.add_argument("--batch-size", type=int, metavar="B", help="pairs per micro-batch per process")
    f.add_argument("--lr", type=float, help="AdamW learning rate")
    f.add_argument("--resolution", type=parse_resolution, metavar="WxH", action="append",
                   help="training resolution (repeat for several aspect ratios, one per batch)")
    f.add_argument("--seed", type=int, help="seed for init, data order and sampling")
    f.add_argument("--workers", type=int, help="DataLoader worker processes")
    f.add_argument("--threads", type=int, help="torch threads")
    f.add_argument("--checkpoint-every", type=int, metavar="N", help="steps between checkpoints")
    f.add_argument("--previews", type=int, metavar="N", help="preview pairs to render at the end")
    f.add_argument("--no-resume", action="store_true", help="start afresh even if OUT/checkpoint.pt exists")
    f.add_argument("--resume", action="store_true", help="resume from OUT/checkpoint.pt (the default)")


def fit_flags(args: argparse.Namespace) -> dict[str, Any]:
    """The flags given, as a nested config dict (absent flags leave the config alone)."""
    flags: dict[str, Any] = {"data": {}, "model": {}, "optim": {}, "train": {}}
    if args.data:
        flags["data"]["sources"] = [{"path": d} for d in args.data]
    if args.heldout:
        flags["data"]["heldout"] = args.heldout
    if args.resolution:
        flags["data"]["resolutions"] = args.resolution
    if args.size:
        flags["model"]["size"] = args.size
    if args.lr is not None:
        flags["optim"]["lr"] = args.lr
    for name, key in (("steps", "steps"), ("minutes", "minutes"), ("batch_size", "batch_size"), ("seed", "seed"),
                      ("workers", "workers"), ("threads", "threads"), ("checkpoint_every", "checkpoint_every"),
                      ("previews", "previews")):
        if getattr(args, name) is not None:
            flags["train"][key] = getattr(args, name)
    if args.steps is not None or args.minutes is not None:  # a limit given here replaces the config's
        flags["train"].setdefault("steps", None)
        flags["train"].setdefault("minutes", None)
    if args.no_resume:
        flags["train"]["resume"] = False
    return {k: v for k, v in flags.items() if v}


def run_fit(args: argparse.Namespace) -> int:
    from training.engine import CheckpointError, NonFiniteLoss, fit
    from training.model.weights import WeightsError
    try:
        config = build_config(args.config, fit_flags(args), args.overrides)
        fit(config, args.out)
    except (ConfigError, CheckpointError, ShardFormatError, WeightsError, NonFiniteLoss) as exc:
        print(f"hamtrain fit: error: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"hamtrain fit: error: {exc}", file=sys.stderr)
        return 1
    return 0


# name -> (add the subparser, run the parsed arguments -> exit code)
COMMANDS: dict[str, tuple[Callable, Callable[[argparse.Namespace], int]]] = {
    "fit": (add_fit_parser, run_fit),
    "infer": (add_infer_parser, run_infer),  # issue 8: training/infer.py
    "eval": (add_eval_parser, run_eval),  # issue 8: training/evaluate.py
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hamtrain", description="Train and use a HAMSt3R-style two-view network on hamgen shards.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add, _run in COMMANDS.values():
        add(sub)
    return parser


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The parsed command line. ``fit``'s overrides may stand anywhere among its options:
    argparse takes one run of positionals, so the words of later runs come back unparsed and
    join ``overrides`` here, in command-line order (a word that is no ``key=value`` is then the
    config's error); an unknown option is the usual error."""
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    unknown = [a for a in rest if args.command != "fit" or a.startswith("-")]
    if unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    if rest:
        args.overrides = [*args.overrides, *rest]
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    return COMMANDS[args.command][1](args)


if __name__ == "__main__":
    sys.exit(main())
