"""The training configuration: a typed schema of frozen dataclasses, one per section.

``data`` (:class:`DataConfig`: sources, held-out set and the loader's
:class:`~training.data.StreamConfig` settings at the same level), ``model``
(:class:`ModelSetup`), ``loss`` (:class:`~training.losses.LossConfig`), ``optim``
(:class:`OptimConfig`: AdamW and the LR schedule), ``train`` (:class:`RunConfig`: length, batch,
checkpoints, logging, device).

Layers, later wins: the dataclass defaults <- a YAML file <- command-line flags (a nested dict)
<- ``key.sub=value`` overrides. YAML and override values are read by PyYAML's safe loader, which
also takes YAML 1.2 floats such as ``3e-4`` as numbers (nothing is evaluated); the merged data is
coerced once by :func:`datagen.schema.build`, the recipe's coercer, so an unknown key, a value of
the wrong type or out of range is one :class:`ConfigError` naming the key path.

The plain-data form (:meth:`TrainingConfig.to_dict`: dicts, lists, numbers, strings) has the
same layout as the YAML files; checkpoints store it (plus ``model.resolved``, every
:class:`~training.model.ModelConfig` field the run's model was built with).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any, Literal

import yaml

from datagen.schema import (
    INLINE,
    SchemaError,
    Subset,
    build,
    overlay,
    parse_yaml,
    read_yaml_file,
    to_data,
)
from training.data.sources import SOURCE_KINDS
from training.data.stream import SourceSpec, StreamConfig
from training.losses.terms import TERMS
from training.losses.total import LossConfig
from training.model.hamst3r import CONFIGS, ModelConfig, get_config


class ConfigError(SchemaError):
    """A bad training config; the message names the key path."""


@dataclasses.dataclass(frozen=True)
class DataConfig:
    """What is trained on: ``sources`` (the mixture), ``heldout`` (a hamgen dataset evaluated at
    the start, every ``train.eval_every`` steps and at the end: its first ``heldout_pairs``
    pairs) and the loader settings (``resolutions``, ``pairs_per_scene``, ...: ``stream``,
    whose keys sit in ``data`` itself)."""

    sources: tuple[SourceSpec, ...] = ()
    heldout: str | None = None
    heldout_pairs: int = 24
    stream: StreamConfig = dataclasses.field(default_factory=StreamConfig, metadata=INLINE)

    def check(self, path: str) -> None:
        for i, source in enumerate(self.sources):
            where = f"{path}.sources[{i}]"
            if source.kind not in SOURCE_KINDS:
                raise ConfigError(f"{where}.kind: must be one of {', '.join(SOURCE_KINDS)}, got {source.kind!r}")
            if source.weight < 0:
                raise ConfigError(f"{where}.weight: must be >= 0, got {source.weight}")
            bad = sorted(set(source.supervise or ()) - set(TERMS))
            if bad:
                raise ConfigError(f"{where}.supervise: unknown terms {', '.join(bad)} (known: {', '.join(TERMS)})")
            if source.mask_sky and source.kind == "hamgen":
                raise ConfigError(f"{where}.mask_sky: only for dust3r sources (hamgen data marks its sky: depth 0)")
        if self.sources and sum(s.weight for s in self.sources) <= 0:
            raise ConfigError(f"{path}.sources: at least one weight must be > 0")
        if self.heldout_pairs < 0:
            raise ConfigError(f"{path}.heldout_pairs: must be >= 0, got {self.heldout_pairs}")
        s = self.stream
        if not s.resolutions:
            raise ConfigError(f"{path}.resolutions: give at least one [width, height]")
        for i, (w, h) in enumerate(s.resolutions):
            if w <= 0 or h <= 0:
                raise ConfigError(f"{path}.resolutions[{i}]: sides must be positive, got {[w, h]}")
        if s.pairs_per_scene < 1:
            raise ConfigError(f"{path}.pairs_per_scene: must be >= 1, got {s.pairs_per_scene}")
        if s.shuffle_buffer < 0:
            raise ConfigError(f"{path}.shuffle_buffer: must be >= 0, got {s.shuffle_buffer}")
        if s.zoom_max < 1.0:
            raise ConfigError(f"{path}.zoom_max: must be >= 1, got {s.zoom_max}")
        if s.max_failures < 1:
            raise ConfigError(f"{path}.max_failures: must be >= 1, got {s.max_failures}")


@dataclasses.dataclass(frozen=True)
class ModelSetup:
    """Which model is trained and how it starts: ``size`` (a :data:`~training.model.CONFIGS`
    name), ``overrides`` (some :class:`~training.model.ModelConfig` fields, e.g.
    ``{inst_queries: 16}``), pretrained weights (a DINOv2 / DUNE ViT/14 state dict for the
    encoder, a MASt3R checkpoint for the decoder and linear heads), ``freeze_encoder``
    (``auto``: frozen iff encoder weights are given). What the files decide unless an override
    says otherwise: the encoder's position-embedding grid and resampling rule
    (``overrides.enc_pos_interp``: ``auto`` = the encoder file's), the encoder's end
    (``overrides.enc_norm``: ``auto`` = ``pre_decoder`` with a DUNE+MASt3R decoder file) and
    the descriptor confidence (``overrides.desc_conf_mode``); checkpoints record what was used
    (``model.resolved``)."""

    size: str = "tiny"
    overrides: Subset[ModelConfig] = dataclasses.field(default_factory=dict)
    encoder_weights: str | None = None
    decoder_weights: str | None = None
    freeze_encoder: bool | Literal["auto"] = "auto"

    def check(self, path: str) -> None:
        if self.size not in CONFIGS:
            raise ConfigError(f"{path}.size: must be one of {', '.join(CONFIGS)}, got {self.size!r}")

    @property
    def frozen_encoder(self) -> bool:
        if self.freeze_encoder == "auto":
            return self.encoder_weights is not None
        return bool(self.freeze_encoder)

    def model_config(self) -> ModelConfig:
        """The hyper-parameters of the model to build: the size's, the overrides, the freezing."""
        return dataclasses.replace(get_config(self.size), **{**self.overrides, "freeze_encoder": self.frozen_encoder})


@dataclasses.dataclass(frozen=True)
class OptimConfig:
    """AdamW (no weight decay on norms, biases, tokens, position embeddings) and its schedule:
    ``warmup_steps`` of linear warmup, then cosine decay to ``lr * min_lr_ratio`` at
    ``train.steps``; ``grad_clip`` the max global gradient norm (0 = off); ``accum_steps``
    micro-batches per optimiser step."""

    lr: float = 1e-4
    weight_decay: float = 0.05
    betas: tuple[float, float] = (0.9, 0.95)
    warmup_steps: int = 20
    min_lr_ratio: float = 0.01
    grad_clip: float = 1.0
    accum_steps: int = 1

    def check(self, path: str) -> None:
        if self.lr <= 0:
            raise ConfigError(f"{path}.lr: must be > 0, got {self.lr}")
        if self.weight_decay < 0:
            raise ConfigError(f"{path}.weight_decay: must be >= 0, got {self.weight_decay}")
        if not all(0.0 <= b < 1.0 for b in self.betas):
            raise ConfigError(f"{path}.betas: each must be in [0, 1), got {list(self.betas)}")
        if self.warmup_steps < 0:
            raise ConfigError(f"{path}.warmup_steps: must be >= 0, got {self.warmup_steps}")
        if not 0.0 <= self.min_lr_ratio <= 1.0:
            raise ConfigError(f"{path}.min_lr_ratio: must be in [0, 1], got {self.min_lr_ratio}")
        if self.grad_clip < 0:
            raise ConfigError(f"{path}.grad_clip: must be >= 0 (0 = off), got {self.grad_clip}")
        if self.accum_steps < 1:
            raise ConfigError(f"{path}.accum_steps: must be >= 1, got {self.accum_steps}")


_DEVICE = re.compile(r"^(auto|cpu|cuda(:\d+)?)$")


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """The run: ``steps`` (a total: a resumed run continues up to it) and/or ``minutes`` of this
    run's wall time, whichever comes first; ``batch_size`` pairs per micro-batch per process;
    loader ``workers``; ``seed`` (init, data order, sampling); a checkpoint every
    ``checkpoint_every`` steps and at the end; TensorBoard scalars every ``log_every`` steps and
    image panels every ``image_every`` (0 = off); held-out evaluation every ``eval_every`` (0 =
    only at the start and the end); ``previews`` pairs rendered at the end; torch ``threads`` (None
    or 0: torch's default); ``amp`` (bf16 autocast on GPU when auto/true, fp32 on CPU); ``device`` (auto | cpu | cuda);
    ``resume`` from OUT/checkpoint.pt when it exists."""

    steps: int | None = 1000
    minutes: float | None = None
    batch_size: int = 2
    workers: int = 0
    seed: int = 0
    checkpoint_every: int = 50
    log_every: int = 10
    image_every: int = 100
    eval_every: int = 0
    previews: int = 4
    threads: int | None = None
    amp: bool | Literal["auto"] = "auto"
    device: str = "auto"
    tensorboard: bool = True
    progress: bool = True
    resume: bool = True

    def check(self, path: str) -> None:
        if self.steps is None and self.minutes is None:
            raise ConfigError(f"{path}.steps / {path}.minutes: give at least one")
        for key in ("steps", "minutes", "workers", "seed", "checkpoint_every", "log_every", "image_every",
                    "eval_every", "previews", "threads"):
            value = getattr(self, key)
            if value is not None and value < 0:
                raise ConfigError(f"{path}.{key}: must be >= 0, got {value}")
        if self.batch_size < 1:
            raise ConfigError(f"{path}.batch_size: must be >= 1, got {self.batch_size}")
        if not _DEVICE.match(self.device):
            raise ConfigError(f"{path}.device: must be auto, cpu, cuda or cuda:N, got {self.device!r}")


@dataclasses.dataclass(frozen=True)
class TrainingConfig:
    """The whole training config (module docstring)."""

    data: DataConfig = dataclasses.field(default_factory=DataConfig)
    model: ModelSetup = dataclasses.field(default_factory=ModelSetup)
    loss: LossConfig = dataclasses.field(default_factory=LossConfig)
    optim: OptimConfig = dataclasses.field(default_factory=OptimConfig)
    train: RunConfig = dataclasses.field(default_factory=RunConfig)

    def to_dict(self) -> dict[str, Any]:
        """Plain data in the YAML layout (every default filled in)."""
        return to_data(self)


class _SafeLoader(yaml.SafeLoader):
    """PyYAML's safe loader that also reads YAML 1.2 floats without a dot (``3e-4``) as floats
    (PyYAML follows YAML 1.1, where they are strings)."""


_SafeLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$"), list("-+0123456789."))


def _yaml_value(text: str) -> Any:
    return parse_yaml(text, loader=_SafeLoader)


def parse_override(text: str) -> dict[str, Any]:
    """``"optim.lr=3e-4"`` -> ``{"optim": {"lr": 0.0003}}`` (the value read as YAML)."""
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected key.sub=value")
    key, raw = text.split("=", 1)
    parts = key.strip().split(".")
    if not all(parts):
        raise ConfigError(f"override {text!r}: empty key part")
    try:
        value = _yaml_value(raw) if raw.strip() else None
    except yaml.YAMLError as exc:
        raise ConfigError(f"override {key}: value {raw!r} is not valid YAML ({exc})") from None
    out: Any = value
    for p in reversed(parts):
        out = {p: out}
    return out


def load_yaml(path: str | Path) -> dict[str, Any]:
    """A training config file's plain data (not yet checked): unreadable, not UTF-8, empty,
    not YAML or with a key given twice is one :class:`ConfigError` naming the file."""
    data = read_yaml_file(path, ConfigError, "training config", loader=_SafeLoader)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a mapping")
    return data


def config_from_dict(data: dict[str, Any]) -> TrainingConfig:
    """A :class:`TrainingConfig` from plain data in the YAML layout (a checkpoint's stored config
    too: its ``model.resolved`` record is left out)."""
    if isinstance(data, dict) and isinstance(data.get("model"), dict) and "resolved" in data["model"]:
        data = {**data, "model": {k: v for k, v in data["model"].items() if k != "resolved"}}
    return build(TrainingConfig, data, "", ConfigError)


def build_config(path: str | Path | None = None, flags: dict[str, Any] | None = None,
                 overrides: list[str] = ()) -> TrainingConfig:
    """Defaults <- YAML at ``path`` <- ``flags`` (a nested dict) <- ``overrides``; checked."""
    data: dict[str, Any] = {}
    if path is not None:
        data = overlay(TrainingConfig, data, load_yaml(path))
    if flags:
        data = overlay(TrainingConfig, data, flags)
    for text in overrides:
        data = overlay(TrainingConfig, data, parse_override(text))
    return build(TrainingConfig, data, "", ConfigError)
