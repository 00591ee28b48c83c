"""Training configuration: nested plain data (dicts, lists, numbers, strings, bools, None).

Layers, later wins: :data:`DEFAULTS` <- a YAML file (``yaml.safe_load``) <- command-line flags
<- ``key.sub=value`` overrides, whose values are parsed with ``yaml.safe_load`` (so ``3``,
``1e-4``, ``true``, ``[224, 168]``, ``null`` get their types; nothing is evaluated). An unknown
key anywhere is an error naming its dotted path; a value of the wrong type too.

Sections: ``data`` (sources, held-out set, loader settings: :class:`training.data.StreamConfig`),
``model`` (size, field overrides of :class:`training.model.ModelConfig`, pretrained weights),
``loss`` (:class:`training.losses.LossConfig`), ``optim``, ``train``.
"""

from __future__ import annotations

import copy
import dataclasses
import re
from pathlib import Path
from typing import Any

import yaml

from training.data.stream import StreamConfig
from training.losses.total import LossConfig
from training.model.hamst3r import ModelConfig


class ConfigError(ValueError):
    """A bad training config; the message names the key path."""


def _dataclass_defaults(cls) -> dict[str, Any]:
    out = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            v = f.default
        else:
            v = f.default_factory()  # type: ignore[misc]
        out[f.name] = [list(x) for x in v] if isinstance(v, tuple) and v and isinstance(v[0], tuple) else v
    return out


_stream = _dataclass_defaults(StreamConfig)
_stream.pop("extras")

DEFAULTS: dict[str, Any] = {
    "data": {
        "sources": [],          # [{path, kind: hamgen|dust3r, weight, generic, supervise, metric}]
        "heldout": None,        # a hamgen dataset evaluated every train.eval_every steps and at the end
        "heldout_pairs": 24,
        **_stream,
    },
    "model": {
        "size": "tiny",
        "overrides": {},        # ModelConfig fields, e.g. {inst_queries: 16}
        "encoder_weights": None,  # DINOv2 / DUNE ViT/14 state dict file
        "decoder_weights": None,  # MASt3R checkpoint (decoder + linear heads)
        "freeze_encoder": "auto",  # true | false | auto (= frozen iff encoder_weights given)
    },
    "loss": dataclasses.asdict(LossConfig()),
    "optim": {
        "lr": 1e-4,
        "weight_decay": 0.05,   # not on norms, biases, tokens, position embeddings
        "betas": [0.9, 0.95],
        "warmup_steps": 20,
        "min_lr_ratio": 0.01,   # cosine decays to lr * min_lr_ratio at train.steps
        "grad_clip": 1.0,       # max global grad norm (0 = off)
        "accum_steps": 1,       # micro-batches per optimiser step
    },
    "train": {
        "steps": 1000,
        "minutes": None,
        "batch_size": 2,        # pairs per micro-batch per process
        "workers": 0,
        "seed": 0,
        "checkpoint_every": 50,
        "log_every": 10,
        "image_every": 100,     # TensorBoard image panels (0 = off)
        "eval_every": 0,        # held-out evaluation (0 = only at the end)
        "previews": 4,
        "threads": None,        # torch.set_num_threads
        "amp": "auto",          # bf16 autocast on GPU ("auto"/true), fp32 on CPU
        "device": "auto",       # auto | cpu | cuda
        "tensorboard": True,
        "progress": True,
        "resume": True,         # continue from OUT/checkpoint.pt when it exists
    },
}

MODEL_FIELDS = {f.name for f in dataclasses.fields(ModelConfig)}


def _merge(base: dict[str, Any], new: dict[str, Any], path: str, open_keys: set[str]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in new.items():
        where = f"{path}{k}"
        if k not in out and path.rstrip(".") not in open_keys:
            raise ConfigError(f"{where}: unknown config key")
        if isinstance(out.get(k), dict) and isinstance(v, dict) and where not in open_keys:
            out[k] = _merge(out[k], v, where + ".", open_keys)
        else:
            out[k] = copy.deepcopy(v)
    return out


OPEN_KEYS = {"model.overrides"}  # free-form dicts (checked elsewhere)


def merge(base: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """``new`` laid over ``base``; unknown keys raise :class:`ConfigError`."""
    if not isinstance(new, dict):
        raise ConfigError(f"config must be a mapping, got {type(new).__name__}")
    return _merge(base, new, "", OPEN_KEYS)


_SCI = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)[eE][+-]?\d+$")


def fix_numbers(node: Any) -> Any:
    """YAML 1.1 (PyYAML) reads ``3e-4`` (no dot) as a string; turn such strings into floats."""
    if isinstance(node, dict):
        return {k: fix_numbers(v) for k, v in node.items()}
    if isinstance(node, list):
        return [fix_numbers(v) for v in node]
    if isinstance(node, str) and _SCI.match(node):
        return float(node)
    return node


def parse_override(text: str) -> dict[str, Any]:
    """``"optim.lr=3e-4"`` -> ``{"optim": {"lr": 0.0003}}`` (value via ``yaml.safe_load``)."""
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected key.sub=value")
    key, raw = text.split("=", 1)
    parts = [p for p in key.strip().split(".")]
    if not all(parts):
        raise ConfigError(f"override {text!r}: empty key part")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {key}: value {raw!r} is not valid YAML ({exc})") from None
    out: dict[str, Any] = fix_numbers(value)
    for p in reversed(parts):
        out = {p: out}
    return out


def load_yaml(path: str | Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return fix_numbers(data)


def _check_type(path: str, value: Any, default: Any) -> None:
    if default is None or value is None:
        return
    if isinstance(default, bool):
        ok = isinstance(value, bool) or (path.endswith("freeze_encoder") and value == "auto")
    elif isinstance(default, (int, float)) and not isinstance(default, bool):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if isinstance(default, int) and not isinstance(default, bool) and isinstance(value, float) \
                and not path.endswith(("lr", "weight_decay", "minutes")):
            ok = value.is_integer()
    elif isinstance(default, str):
        ok = isinstance(value, (str, bool)) if path.endswith(("amp", "freeze_encoder")) else isinstance(value, str)
    elif isinstance(default, list):
        ok = isinstance(value, list)
    elif isinstance(default, dict):
        ok = isinstance(value, dict)
    else:
        ok = True
    if not ok:
        raise ConfigError(f"{path}: expected {type(default).__name__}, got {value!r}")


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """Type-check every leaf against :data:`DEFAULTS`, check sources and model overrides;
    returns the config with ``train.steps``/``minutes`` etc. as given."""
    def walk(node: dict, ref: dict, path: str) -> None:
        for k, v in node.items():
            p = f"{path}{k}"
            if isinstance(ref.get(k), dict) and p not in OPEN_KEYS and isinstance(v, dict):
                walk(v, ref[k], p + ".")
            elif k in ref:
                _check_type(p, v, ref[k])
    walk(config, DEFAULTS, "")
    bad = sorted(set(config["model"]["overrides"]) - MODEL_FIELDS)
    if bad:
        raise ConfigError(f"model.overrides: unknown model fields {', '.join(bad)}")
    source_keys = {"path", "kind", "weight", "generic", "supervise", "metric"}
    for i, s in enumerate(config["data"]["sources"]):
        if not isinstance(s, dict) or "path" not in s:
            raise ConfigError(f"data.sources[{i}]: needs a mapping with a path")
        unknown = sorted(set(s) - source_keys)
        if unknown:
            raise ConfigError(f"data.sources[{i}].{unknown[0]}: unknown config key")
    t = config["train"]
    if t["steps"] is None and t["minutes"] is None:
        raise ConfigError("train.steps / train.minutes: give at least one")
    for key in ("steps", "minutes", "batch_size", "workers", "checkpoint_every", "log_every"):
        if t[key] is not None and t[key] < 0:
            raise ConfigError(f"train.{key}: must be >= 0")
    if t["batch_size"] < 1:
        raise ConfigError("train.batch_size: must be >= 1")
    if config["optim"]["accum_steps"] < 1:
        raise ConfigError("optim.accum_steps: must be >= 1")
    return config


def build_config(path: str | Path | None = None, flags: dict[str, Any] | None = None,
                 overrides: list[str] = ()) -> dict[str, Any]:
    """DEFAULTS <- YAML at ``path`` <- ``flags`` (a nested dict) <- ``overrides``; validated."""
    config = copy.deepcopy(DEFAULTS)
    if path is not None:
        config = merge(config, load_yaml(path))
    if flags:
        config = merge(config, flags)
    for text in overrides:
        config = merge(config, parse_override(text))
    return validate(config)
