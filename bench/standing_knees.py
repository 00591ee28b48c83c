"""How far balanced standing people bend their knees: the prior's standing draws as placement
takes them (``motions.prior_motion(..., "standing")``: drawn, feet levelled by
``prior.level_feet``, leaned to balance), and the same draws stood up as a partner is
(``standing.upright``, leaned again).

    .venv/bin/python bench/standing_knees.py [--draws 120] [--seed 3]

Prints, over the draws that balance, the median of the more bent knee (the angle between thigh
and shin from the COCO-23 hip, knee and ankle keypoints; 0 = straight), the shares over 35, 45
and 70 degrees, and per stance (``meta["stance"]``) the count, the median and the most. A
standing person's knees rarely bend past ~35 degrees in real life; the stances themselves
flex a knee by at most ~48 (prior._stance), so more than that is the levelling's bend.
One mid phenotype (every phenotype value 0.5).
"""

from __future__ import annotations

from datagen.pipeline.threads import use_single_thread

use_single_thread()  # before numpy loads

import argparse
from collections import defaultdict

import numpy as np

from datagen.humans import body_model
from datagen.people import motions
from datagen.people.pose_stats import more_bent_knee_deg
from datagen.people.standing import upright


def _line(label: str, knees: list[float]) -> str:
    k = np.asarray(knees)
    return (f"{label:28s} n {len(k):4d}  median {np.median(k):5.1f}  "
            f">35 {np.mean(k > 35):4.0%}  >45 {np.mean(k > 45):4.0%}  >70 {np.mean(k > 70):4.0%}"
            f"  max {k.max():5.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--draws", type=int, default=120)
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()

    body = body_model()
    poser = motions.BodyPoser(body, {k: 0.5 for k in body.phenotype_labels})
    rng = np.random.default_rng(args.seed)
    standing, partner = [], []
    by_stance: dict[str, list[float]] = defaultdict(list)
    for _ in range(args.draws):
        motion = motions.prior_motion(rng, poser, "standing")
        if motion is None:
            continue
        knee = more_bent_knee_deg(poser.joints(motion))
        standing.append(knee)
        by_stance[str(motion.meta.get("stance"))].append(knee)
        partner.append(more_bent_knee_deg(poser.joints(upright(motion, poser, relean=True))))
    if not standing:
        raise SystemExit("no standing draw balanced")
    print("the more bent knee (degrees between thigh and shin) of balanced standing draws:")
    print(_line("standing", standing))
    print(_line("stood up as a partner", partner))
    for stance, knees in sorted(by_stance.items()):
        print(_line(f"  stance {stance}", knees))


if __name__ == "__main__":
    main()
