"""Merge columns of ``hamtrain eval`` results into one Markdown table (for docs/evaluation.md).

    .venv/bin/python bench/infer_eval_table.py trained=out/eval/eval.json#trained \
        untrained=u.json oracle=o.json [--scenes N]

A column is ``NAME=FILE`` (a file holding one ``evaluate_model`` result: ``{"scenes", "mean"}``)
or ``NAME=FILE#KEY`` (the result under ``KEY``, as in ``eval.json``). ``--scenes N`` recomputes
every column's means over its first N scenes, so columns evaluated on different numbers of scenes
can be compared on the same ones.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from training.evaluate import markdown_table, nanmean


def load_column(spec: str) -> tuple[str, dict]:
    name, _, where = spec.partition("=")
    path, _, key = where.partition("#")
    data = json.loads(Path(path).read_text())
    return name, data[key] if key else data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("columns", nargs="+", metavar="NAME=FILE[#KEY]")
    ap.add_argument("--scenes", type=int, default=None, help="use only each column's first N scenes")
    args = ap.parse_args()
    results = dict(load_column(c) for c in args.columns)
    for name, res in results.items():
        scenes = res["scenes"][:args.scenes] if args.scenes else res["scenes"]
        res["mean"] = {k: nanmean([s["metrics"][k] for s in scenes]) for k in scenes[0]["metrics"]}
        print(f"{name}: {len(scenes)} scenes ({', '.join(s['scene'] for s in scenes)})")
    print()
    print(markdown_table(results))


if __name__ == "__main__":
    main()
