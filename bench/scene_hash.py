"""Whether a speed change leaves scene specs bit-identical: a hash of every field of each scene
(every array's bytes, every number's repr) and, with ``--save``/``--against``, the largest
difference of any array between two runs (for changes meant to stay within a tolerance).

    .venv/bin/python bench/scene_hash.py [--scenes 6] [--start 0] [--seed 7]
        [--save runs/a.npz] [--against runs/b.npz]

Run it on two trees (``PYTHONPATH=<other tree>``) and compare the printed hashes; ``--save``
writes every array of the scenes, keyed by its field path, and ``--against`` prints, per scene,
the arrays whose shape or values differ from a saved run and the largest absolute difference.
"""

from __future__ import annotations

from datagen.pipeline.threads import use_single_thread

use_single_thread()  # as every generation worker builds scenes: before numpy loads

import argparse
import dataclasses
import hashlib
from typing import Any

import numpy as np

from datagen.humans import body_model
from datagen.recipe import recipe_from_dict
from datagen.scene import build_scene


def flatten(value: Any, path: str, out: dict[str, Any]) -> None:
    """Every leaf of ``value`` (dataclasses, mappings, sequences, arrays, scalars) into ``out``
    keyed by its field path."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for field in dataclasses.fields(value):
            flatten(getattr(value, field.name), f"{path}.{field.name}", out)
    elif isinstance(value, dict):
        for key in sorted(value, key=str):
            flatten(value[key], f"{path}[{key!r}]", out)
    elif isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            flatten(item, f"{path}[{i}]", out)
    elif isinstance(value, np.ndarray):
        out[path] = value
    else:
        out[path] = repr(value)


def digest(leaves: dict[str, Any]) -> str:
    """A hash of the leaves' paths, array dtypes, shapes and bytes, and scalar reprs."""
    h = hashlib.sha256()
    for path, leaf in leaves.items():
        h.update(path.encode())
        if isinstance(leaf, np.ndarray):
            h.update(f"{leaf.dtype.str}{leaf.shape}".encode())
            h.update(np.ascontiguousarray(leaf).tobytes())
        else:
            h.update(leaf.encode())
    return h.hexdigest()[:16]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=6)
    parser.add_argument("--start", type=int, default=0)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--save", help="write the scenes' arrays to this .npz")
    parser.add_argument("--against", help="compare with the arrays of this .npz")
    parser.add_argument("--list", action="store_true", help="name every array that differs")
    args = parser.parse_args()

    body_model()
    recipe = recipe_from_dict({"name": "p", "seed": args.seed})
    saved: dict[str, np.ndarray] = {}
    other = np.load(args.against, allow_pickle=False) if args.against else None
    for index in range(args.start, args.start + args.scenes):
        leaves: dict[str, Any] = {}
        flatten(build_scene(recipe, index), f"s{index}", leaves)
        line = f"scene {index:4d}: {digest(leaves)}  ({len(leaves)} leaves)"
        arrays = {k: v for k, v in leaves.items() if isinstance(v, np.ndarray)
                  and v.dtype.kind in "biuf"}
        saved.update(arrays)
        if other is not None:
            differ, worst, names = 0, 0.0, []
            for key, value in arrays.items():
                if key not in other or other[key].shape != value.shape:
                    differ, worst = differ + 1, float("inf")
                    names.append(f"{key} (shape)")
                elif not np.array_equal(other[key], value):
                    diff = float(np.abs(other[key].astype(float) - value.astype(float)).max())
                    differ, worst = differ + 1, max(worst, diff)
                    names.append(f"{key} ({diff:.3g})")
            line += f"  vs saved: {differ} arrays differ, max |diff| {worst:.3g}"
        print(line, flush=True)
        if other is not None and args.list:
            print("".join(f"    {name}\n" for name in names), end="", flush=True)
    if args.save:
        np.savez_compressed(args.save, **saved)


if __name__ == "__main__":
    main()
