"""Per-stage runtime of ``hamtrain infer`` on one held-out scene (the paper's supplementary
runtime table: a 4-view, 3-person scene). Prints a Markdown table and the load average.

    .venv/bin/python bench/infer_runtime.py --data /work/data/heldout [--ckpt CKPT] [--scene K]

Without ``--ckpt`` the network is a freshly initialised tiny model (its runtime is the same as a
trained one's). ``--downstream oracle`` times the network as usual but feeds alignment, fusion and
fitting with ground-truth pair predictions (``training.fusion.oracle``), so that exactly the
scene's persons are fitted (a weak network finds spurious ones, which changes the fitting time).
"""

from __future__ import annotations

import argparse
import os
import time

import torch

from training.evaluate import iter_scenes, oracle_for
from training.fitting import AnnyFitter
from training.infer import model_resolution, reconstruct


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="hamgen dataset directory")
    ap.add_argument("--ckpt", help="checkpoint (default: an untrained tiny model)")
    ap.add_argument("--scene", type=int, default=0, help="scene position in the dataset (default 0)")
    ap.add_argument("--threads", type=int, default=2, help="torch threads for the network (default 2)")
    ap.add_argument("--align-iters", type=int, default=300)
    ap.add_argument("--downstream", choices=("model", "oracle"), default="model",
                    help="what feeds alignment/fusion/fitting (default: the network's predictions)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    if args.ckpt:
        from training.engine import load_model

        model, config = load_model(args.ckpt)
        resolution = model_resolution(config)
    else:
        from training.model.hamst3r import build_model

        model, resolution = build_model("tiny").eval(), (224, 168)
    gt = list(iter_scenes(args.data, resolution, max_scenes=args.scene + 1))[-1]
    t0 = time.perf_counter()
    fitter = AnnyFitter()
    t_fitter = time.perf_counter() - t0
    load_before = os.getloadavg()
    rec = reconstruct(model, gt["rgb"], gt["names"], fitter=fitter, align_iters=args.align_iters)
    if args.downstream == "oracle":
        net_seconds = rec.timings["pairs"]
        rec = reconstruct(oracle_for(gt), gt["rgb"], gt["names"], fitter=fitter, align_iters=args.align_iters)
        rec.timings["total"] += net_seconds - rec.timings["pairs"]
        rec.timings["pairs"] = net_seconds
    load_after = os.getloadavg()
    n_persons = len(gt["joints"])
    print(f"scene {gt['key']}: {len(gt['names'])} views, {n_persons} true persons, "
          f"{len(rec.pairs)} ordered pairs, {resolution[0]}x{resolution[1]}, "
          f"{len(rec.persons)} persons fitted ({rec.skipped_persons or 'none skipped'})")
    print("| stage | seconds |\n|---|---|")
    labels = {"pairs": "pairwise inference (network)", "alignment": f"global alignment ({args.align_iters} steps)",
              "fusion": "ID association + semantic fusion", "fitting": "Anny fitting (all persons)",
              "total": "total"}
    for key, label in labels.items():
        print(f"| {label} | {rec.timings[key]:.1f} |")
    print(f"| (once per process) Anny model + fitter set-up | {t_fitter:.1f} |")
    print(f"load average before {tuple(round(x, 2) for x in load_before)}, after {tuple(round(x, 2) for x in load_after)}; "
          f"torch threads {args.threads}; checkpoint {args.ckpt or 'untrained tiny'}; downstream {args.downstream}")


if __name__ == "__main__":
    main()
