"""Faces: a facial expression from Anny's 52 face units, and the colour of the eyes.

An expression is a named family (smile, talking, surprised, ...) whose face units get weights
drawn from ranges, plus a small gaze (the ``eyeLook*`` units move the eyeballs); the weights go
through :meth:`datagen.humans.BodyModel.with_expression` onto the rest mesh before posing, so
the face moves and the rig, the rest of the body and the DensePose template do not.

The eyes are Anny's own eyeballs, part of the body mesh (body mask and DensePose head parts);
:func:`sample_eyes` draws the iris colour the skin shader paints on them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

# name -> {face unit (both sides where it ends in "*"): (lowest, highest) weight}.
EXPRESSIONS: dict[str, dict[str, tuple[float, float]]] = {
    "neutral": {},
    "smile": {"mouthSmile*": (0.35, 0.75), "cheekSquint*": (0.15, 0.45),
              "eyeSquint*": (0.05, 0.25)},
    "grin": {"mouthSmile*": (0.6, 1.0), "jawOpen": (0.08, 0.2), "mouthUpperUp*": (0.15, 0.35),
             "cheekSquint*": (0.35, 0.7), "eyeSquint*": (0.15, 0.35)},
    "talking": {"jawOpen": (0.08, 0.28), "mouthLowerDown*": (0.05, 0.3),
                "mouthFunnel": (0.0, 0.25), "browInnerUp": (0.0, 0.25)},
    "surprised": {"browInnerUp": (0.5, 0.9), "browOuterUp*": (0.4, 0.8),
                  "eyeWide*": (0.3, 0.7), "jawOpen": (0.12, 0.3)},
    "frown": {"browDown*": (0.3, 0.7), "mouthFrown*": (0.25, 0.55), "mouthPress*": (0.1, 0.4),
              "noseSneer*": (0.0, 0.2)},
    "sad": {"browInnerUp": (0.35, 0.7), "mouthFrown*": (0.3, 0.6),
            "mouthShrugLower": (0.1, 0.4)},
    "pursed": {"mouthPucker": (0.2, 0.5), "mouthRollLower": (0.0, 0.2),
               "browDownLeft": (0.0, 0.3)},
    "blink": {"eyeBlink*": (0.85, 1.0)},
}
# How often each expression is drawn (neutral faces are common in photos of rooms).
EXPRESSION_PRIOR: dict[str, float] = {
    "neutral": 0.3, "smile": 0.22, "grin": 0.07, "talking": 0.15, "surprised": 0.04,
    "frown": 0.06, "sad": 0.04, "pursed": 0.04, "blink": 0.08,
}
# Largest gaze weight: eyeLook 1.0 turns the eyes ~25 degrees; people mostly look ahead.
MAX_GAZE = 0.4

# Iris colours (linear RGB) and how common they are, light eyes only on light skin tones.
IRIS_COLOURS: dict[str, tuple[float, float, float]] = {
    "dark_brown": (0.035, 0.018, 0.009), "brown": (0.09, 0.045, 0.018),
    "hazel": (0.16, 0.11, 0.04), "green": (0.09, 0.14, 0.06), "blue": (0.1, 0.17, 0.3),
    "grey": (0.17, 0.19, 0.21),
}
_IRIS_PRIOR_DARK = {"dark_brown": 0.7, "brown": 0.3}
_IRIS_PRIOR_LIGHT = {"dark_brown": 0.15, "brown": 0.3, "hazel": 0.15, "green": 0.1,
                     "blue": 0.22, "grey": 0.08}


@dataclasses.dataclass(frozen=True)
class Expression:
    """A facial expression: its family name and face-unit weights (label -> weight in [0, 1])."""

    name: str
    weights: dict[str, float]

    def to_json(self) -> dict:
        return {"name": self.name,
                "weights": {k: round(float(v), 4) for k, v in sorted(self.weights.items())}}


NEUTRAL = Expression("neutral", {})


def _units(pattern: str) -> list[str]:
    return [pattern[:-1] + "Left", pattern[:-1] + "Right"] if pattern.endswith("*") else [pattern]


def expression_weights(name: str, rng: np.random.Generator) -> dict[str, float]:
    """Face-unit weights of the expression family ``name`` drawn from ``rng``: each unit of the
    family within its range (left and right within 0.1 of each other), plus a gaze."""
    if name not in EXPRESSIONS:
        raise ValueError(f"unknown expression {name!r}; the expressions are "
                         f"{', '.join(EXPRESSIONS)}")
    weights: dict[str, float] = {}
    for pattern, (lo, hi) in EXPRESSIONS[name].items():
        level = rng.uniform(lo, hi)
        for unit in _units(pattern):
            weights[unit] = float(np.clip(level + rng.uniform(-0.05, 0.05), 0.0, 1.0))
    # A gaze: both eyes turn the same way (left eye "out" = right eye "in").
    sideways, vertical = rng.uniform(-MAX_GAZE, MAX_GAZE, 2) * rng.uniform(0.0, 1.0)
    if sideways > 0:  # towards the person's left
        weights.update(eyeLookOutLeft=float(sideways), eyeLookInRight=float(sideways))
    elif sideways < 0:
        weights.update(eyeLookInLeft=float(-sideways), eyeLookOutRight=float(-sideways))
    key = "Up" if vertical > 0 else "Down"
    if vertical != 0 and name != "blink":
        weights.update({f"eyeLook{key}Left": float(abs(vertical)),
                        f"eyeLook{key}Right": float(abs(vertical))})
    return weights


def sample_expression(rng: np.random.Generator, name: str | None = None) -> Expression:
    """An expression from the "expression" stream: the family from :data:`EXPRESSION_PRIOR`
    (or ``name``), then its weights (:func:`expression_weights`)."""
    if name is None:
        names = list(EXPRESSION_PRIOR)
        prior = np.array([EXPRESSION_PRIOR[n] for n in names])
        name = names[int(rng.choice(len(names), p=prior / prior.sum()))]
    return Expression(name, expression_weights(name, rng))


def sample_eyes(rng: np.random.Generator, skin_tone: float) -> tuple[str, tuple[float, float, float]]:
    """The iris colour name and linear RGB from the "eyes" stream; ``skin_tone`` is the skin's
    Fitzpatrick-like position 0 (I) .. 5 (VI): light eyes only below tone 2.5."""
    prior = _IRIS_PRIOR_LIGHT if skin_tone < 2.5 else _IRIS_PRIOR_DARK
    names = list(prior)
    p = np.array([prior[n] for n in names])
    name = names[int(rng.choice(len(names), p=p / p.sum()))]
    colour = np.clip(np.array(IRIS_COLOURS[name]) * rng.uniform(0.8, 1.25, 3), 0.005, 0.6)
    return name, tuple(float(c) for c in colour)
