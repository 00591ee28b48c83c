"""Loading published pretrained weights into :class:`~training.model.hamst3r.HAMSt3R`.

Name mapping (ours <- published):

========================================  =================================================
ours                                      published
========================================  =================================================
``encoder.<name>``                        DINOv2 ``DinoVisionTransformer`` ``<name>`` (hub files
                                          ``dinov2_vit{s,b}14_reg4_pretrain.pth``: ``cls_token``,
                                          ``register_tokens``, ``mask_token``, ``pos_embed``,
                                          ``patch_embed.proj.*``, ``blocks.{i}.{norm1,attn.qkv,attn.proj,
                                          ls1.gamma,norm2,mlp.fc1,mlp.fc2,ls2.gamma}.*``, ``norm.*``);
                                          a DUNE encoder is the same ViT: its keys after the wrapper
                                          prefix (``module.``, ``_orig_mod.``, ``model.``, ``encoder.``,
                                          ``backbone.``, ``teacher.``, ``student.``, ``image_encoder.``
                                          stripped); chunked ``blocks.{c}.{i}.`` keys
                                          (``block_chunks > 0``) are flattened to ``blocks.{i}.``
``decoder_embed.*``                       MASt3R ``decoder_embed.*`` (loads only when the encoder
                                          widths agree: MASt3R's ViT-L gives 768 x 1024, our ViT-B 768 x 768)
``dec_blocks.{i}.*``, ``dec_blocks2.*``   MASt3R ``dec_blocks.{i}.*``, ``dec_blocks2.{i}.*`` (CroCo
                                          ``DecoderBlock``: ``norm1``, ``attn.qkv``, ``attn.proj``,
                                          ``cross_attn.proj{q,k,v}``, ``cross_attn.proj``, ``norm2``,
                                          ``norm3``, ``norm_y``, ``mlp.fc1``, ``mlp.fc2``)
``dec_norm.*``                            MASt3R ``dec_norm.*``
``pre_decoder_norm.*``                    DUNE+MASt3R's top-level ``norm.*`` (its LayerNorm between
                                          the DUNE encoder and ``mast3r.decoder_embed``)
(the decoder rows)                        the same names under ``module.``, ``_orig_mod.``, ``model.``
                                          or ``mast3r.`` (DUNE+MASt3R's ``AsymmetricMASt3RWithDUNEBackbone``)
``downstream_head{1,2}.head_local_features.*``  MASt3R ``downstream_head{1,2}.head_local_features.*``
                                          (shapes agree only for the same encoder width and patch)
``downstream_head{1,2}.proj.*``           DUSt3R linear head ``downstream_head{1,2}.proj.*``
========================================  =================================================

MASt3R's DPT head (``downstream_head*.dpt.*``), its ViT-L encoder (``enc_blocks``,
``patch_embed``, ``enc_norm``) and our DensePose / instance heads have no counterpart and stay
as initialised. A layer (the tensors of one leaf module: a Linear's ``weight`` and ``bias``)
loads whole or not at all: one tensor absent from the file or of another shape skips the whole
layer, and the report names it and why; nothing is reshaped.

Position embeddings (:func:`load_encoder_weights`): the encoder takes the file's own
``pos_embed`` grid (DUNE-448: 32 x 32, DINOv2: 37 x 37) unresampled and resamples it once per
input at run time by the rule of the code that trained it (``ModelConfig.enc_pos_interp``, the
file's by default: :func:`encoder_pos_interp`); both are recorded in the model's config, so a
checkpoint rebuilds the same encoder.

DUNE+MASt3R (``AsymmetricMASt3RWithDUNEBackbone``): its decoder saw the DUNE ViT's tokens *before*
the ViT's final norm, through a LayerNorm of its own (top-level ``norm.*``, torch's default eps
1e-5). Loading such a decoder file (:func:`load_mast3r_weights`) switches the model to
``enc_norm: pre_decoder`` and loads ``norm.*`` into ``pre_decoder_norm`` (unless the config says
``enc_norm: final``); the DUNE encoder itself comes from the DUNE file its ``dune_backbone_name``
names, loaded as encoder weights.

Files (:func:`read_weights_file`): a bare state dict, or the references' ``torch.save({'model':
state_dict, 'args': argparse.Namespace(...), ...})`` (MASt3R, DUNE), or DUNE+MASt3R's ``{'model',
'dune_backbone_name', 'mast3r_model_str'}``. They are read with ``torch.load(weights_only=True)``
allowing exactly one global beyond tensors and plain containers, ``argparse.Namespace``; anything
else in a file (a reducer that would call a function) refuses the whole file. Of ``args`` only the
MASt3R model text (``args.model`` / ``mast3r_model_str``) is used, parsed as text for its
descriptor-confidence mode, never run. Wrapper prefixes before the names above (``module.``,
``_orig_mod.``, ``model.``, DUNE's ``encoder.``, DUNE+MASt3R's ``mast3r.`` ...) are stripped;
tensors outside the wrapper (DUNE's projectors) are reported.
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import re
from pathlib import Path
from typing import Any

import torch

from training.model.encoder import POS_INTERP
from training.model.hamst3r import HAMSt3R
from training.model.heads import DESC_CONF_MODES

ENCODER_WRAPPERS = ("module", "_orig_mod", "model", "teacher", "student", "backbone", "encoder", "image_encoder")
DECODER_WRAPPERS = ("module", "_orig_mod", "model", "mast3r")
DECODER_PREFIXES = ("decoder_embed.", "dec_blocks.", "dec_blocks2.", "dec_norm.",
                    "downstream_head1.proj.", "downstream_head2.proj.",
                    "downstream_head1.head_local_features.", "downstream_head2.head_local_features.")
STATE_KEYS = ("model", "state_dict", "teacher", "student")  # entries a checkpoint keeps its state dict in
DUNE_MARKS = ("projectors.", "teacher_norms.")  # DUNE's distillation heads beside its encoder
DUNE_ARGS = ("enc_args", "teachers")  # fields of DUNE's training args


class WeightsError(ValueError):
    """A pretrained state dict that cannot be used; the message names what is wrong."""


@dataclasses.dataclass
class LoadReport:
    """What a load did: ``loaded`` our parameter names, ``skipped`` ``(published name, reason)``
    per tensor, ``skipped_modules`` ``(our layer, reason)`` per layer not loaded although the file
    has tensors for it, ``missing`` our names in scope that got nothing, ``desc_conf_mode`` the
    descriptor-confidence mode the model uses after the load (decoder loads only),
    ``pos_grid`` / ``pos_interp`` the encoder's position-embedding grid side and resampling rule
    after the load (encoder loads only), ``enc_norm`` the encoder's end after loading a
    DUNE+MASt3R decoder file."""

    loaded: list[str]
    skipped: list[tuple[str, str]]
    missing: list[str]
    skipped_modules: list[tuple[str, str]] = dataclasses.field(default_factory=list)
    desc_conf_mode: str | None = None
    pos_grid: int | None = None
    pos_interp: str | None = None
    enc_norm: str | None = None

    def summary(self) -> str:
        """One line for logs: counts, then each skipped layer and its reason, then the settings
        the load chose."""
        text = f"{len(self.loaded)} tensors loaded, {len(self.skipped)} skipped, {len(self.missing)} missing"
        if self.skipped_modules:
            text += "; layers not loaded: " + "; ".join(f"{m} ({why})" for m, why in self.skipped_modules)
        if self.pos_grid is not None:
            text += f"; pos_embed grid {self.pos_grid}x{self.pos_grid}, resampled by the {self.pos_interp!r} rule"
        if self.desc_conf_mode is not None:
            text += f"; desc_conf_mode {self.desc_conf_mode}"
        if self.enc_norm is not None:
            text += f"; enc_norm {self.enc_norm}"
        return text


@dataclasses.dataclass(frozen=True)
class WeightsFile:
    """A weights file's contents: ``state`` (name -> tensor), ``args`` (the fields of the file's
    ``args`` Namespace as plain data, ``{}`` without one), ``model_text`` (the reference's model
    constructor text, MASt3R's ``args.model`` or DUNE+MASt3R's ``mast3r_model_str``; text only)."""

    path: Path
    state: dict[str, torch.Tensor]
    args: dict[str, Any]
    model_text: str | None

    @property
    def desc_conf_mode(self) -> str | None:
        """The descriptor-confidence mode the file was trained with (:func:`mast3r_desc_conf_mode`)."""
        try:
            return mast3r_desc_conf_mode(self.model_text)
        except WeightsError as exc:
            raise WeightsError(f"{self.path}: {exc}") from None


def _refused_global(exc: Exception) -> str | None:
    """The Python global a weights-only unpickler refused, from its message."""
    m = re.search(r"GLOBAL ([\w.]+)", str(exc))
    return m.group(1) if m else None


def read_weights_file(path: str | Path) -> WeightsFile:
    """Read a checkpoint with ``torch.load(weights_only=True)``, allowing ``argparse.Namespace``
    (the references' ``args``) and nothing else; unwrap its ``model`` / ``state_dict`` / ``teacher``
    / ``student`` entry when it holds one."""
    path = Path(path)
    try:
        with torch.serialization.safe_globals([argparse.Namespace]):
            data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        name = _refused_global(exc)
        if name is not None:
            raise WeightsError(f"{path}: refused: loading it needs the Python global {name}; only tensors, "
                               "plain containers and argparse.Namespace are allowed") from None
        # torch's text advises weights_only=False: keep only the lines that say what is wrong
        lines = [t.strip() for t in str(exc).splitlines() if t.strip() and "weights_only" not in t
                 and "documentation" not in t and "trust" not in t]
        raise WeightsError(f"{path}: refused, not a plain weights file ({' '.join(lines) or 'UnpicklingError'})") from None
    except Exception as exc:  # torch raises many types for bad bytes
        raise WeightsError(f"{path}: not a readable weights file ({type(exc).__name__}: {exc})") from exc
    state, args, model_text = data, {}, None
    if isinstance(data, dict):
        for key in STATE_KEYS:
            if isinstance(data.get(key), dict):
                state = data[key]
                break
        if isinstance(data.get("args"), argparse.Namespace):
            args = vars(data["args"])
        for text in (args.get("model"), data.get("mast3r_model_str")):
            if isinstance(text, str):
                model_text = text
                break
    if not isinstance(state, dict) or not state or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise WeightsError(f"{path}: holds no state dict of tensors")
    return WeightsFile(path, state, args, model_text)


def read_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """A checkpoint file's tensors (:func:`read_weights_file`'s ``state``)."""
    return read_weights_file(path).state


def _conf_mode_in(text: str, name: str) -> tuple[str, float, float] | None:
    m = re.search(name + r"""\s*=\s*\(\s*['"](\w+)['"]\s*,\s*([-+\w.]+)\s*,\s*([-+\w.]+)\s*\)""", text)
    if m is None:
        return None
    try:
        return m.group(1), float(m.group(2)), float(m.group(3))
    except ValueError:
        raise WeightsError(f"{name}={m.group(0).split('=', 1)[1]} in the model text is not (mode, number, number)") from None


def mast3r_desc_conf_mode(model_text: str | None) -> str | None:
    """The :data:`~training.model.heads.DESC_CONF_MODES` name of a MASt3R model text's
    descriptor confidence: its ``desc_conf_mode``, else its ``conf_mode`` (MASt3R's rule), else
    DUSt3R's default ``('exp', 1, inf)``; None without a text. Read with a pattern, never run."""
    if model_text is None:
        return None
    found = _conf_mode_in(model_text, "desc_conf_mode") or _conf_mode_in(model_text, r"(?<!desc_)conf_mode")
    kind, vmin, vmax = found or ("exp", 1.0, float("inf"))
    for name, ours in DESC_CONF_MODES.items():
        if kind == "exp" and vmin == ours and vmax == float("inf"):
            return name
    raise WeightsError(f"descriptor confidence ({kind!r}, {vmin}, {vmax}) has no counterpart here "
                       f"(ours: {', '.join(DESC_CONF_MODES)})")


def _unwrap(state: dict[str, torch.Tensor], anchor: str, wrappers: tuple[str, ...],
            what: str) -> tuple[dict[str, torch.Tensor], str]:
    """``state``'s tensors under the wrapper prefix of the shortest key holding ``anchor`` (a
    name that starts at a key or after a dot), that prefix removed; the prefix (``""``: none)."""
    prefixes = sorted({k[: k.index(anchor)] for k in state if k.startswith(anchor) or f".{anchor}" in k}, key=len)
    if not prefixes:
        raise WeightsError(f"no {anchor!r} key: not a {what} state dict")
    prefix = prefixes[0]
    if any(part not in wrappers for part in prefix.split(".")[:-1]):
        raise WeightsError(f"{anchor!r} sits under an unknown prefix {prefix!r}: not a {what} state dict "
                           f"(wrapper prefixes understood: {', '.join(w + '.' for w in wrappers)})")
    return {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}, prefix


def _outside(state: dict[str, torch.Tensor], prefix: str, why: str) -> list[tuple[str, str]]:
    return [(k, f"outside the {prefix!r} wrapper: {why}") for k in state if not k.startswith(prefix)]


def encoder_pos_interp(state: dict[str, torch.Tensor], args: dict[str, Any] | None = None) -> str:
    """The :data:`~training.model.encoder.POS_INTERP` rule an encoder file was trained with:
    DUNE's (its training ``args`` carry ``enc_args`` / ``teachers``, or its state dict DUNE's
    ``projectors.`` / ``teacher_norms.``; ``enc_args`` may name ``interpolate_antialias`` /
    ``interpolate_offset`` itself), else DINOv2's register models' with ``register_tokens``,
    else DINOv2's constructor default (the hub's models without registers)."""
    args = args or {}
    if any(k in args for k in DUNE_ARGS) or any(m in k for k in state for m in DUNE_MARKS):
        enc_args = args.get("enc_args") if isinstance(args.get("enc_args"), dict) else {}
        pair = (bool(enc_args.get("interpolate_antialias", False)), float(enc_args.get("interpolate_offset", 0.1)))
        for name in ("dune", "dinov2_reg", "plain"):
            if POS_INTERP[name] == pair:
                return name
        raise WeightsError(f"DUNE enc_args interpolate_antialias={pair[0]}, interpolate_offset={pair[1]} "
                           "has no counterpart here")
    if any(k.endswith("register_tokens") for k in state):
        return "dinov2_reg"
    return "dinov2"


def _pos_grid_of(pos_embed: torch.Tensor, dim: int) -> int:
    """The side G of a DINOv2 ``pos_embed`` 1 x (1 + G*G) x D; a WeightsError when it is not one."""
    if pos_embed.ndim != 3 or pos_embed.shape[0] != 1 or pos_embed.shape[-1] != dim:
        raise WeightsError(f"pos_embed shape {tuple(pos_embed.shape)} is not 1 x (1 + G*G) x {dim}")
    grid = round((pos_embed.shape[1] - 1) ** 0.5)
    if grid < 1 or grid * grid + 1 != pos_embed.shape[1]:
        raise WeightsError(f"pos_embed has {pos_embed.shape[1] - 1} patch positions: not a square grid")
    return grid


def _is_pre_decoder_norm(key: str, prefix: str) -> bool:
    """DUNE+MASt3R's ``norm.*`` beside its ``mast3r.`` wrapper."""
    return prefix.endswith("mast3r.") and key.startswith(prefix.removesuffix("mast3r.") + "norm.")


def dinov2_to_ours(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A DINOv2 / DUNE encoder state dict -> names of :class:`~training.model.encoder.DinoViT`."""
    state, _ = _unwrap(dict(state), "patch_embed.proj.weight", ENCODER_WRAPPERS, "DINOv2/DUNE ViT")
    out = {}
    for k, v in state.items():
        m = re.match(r"blocks\.(\d+)\.(\d+)\.(.*)", k)  # chunked blocks: blocks.{chunk}.{i}.*
        out[f"blocks.{m.group(2)}.{m.group(3)}" if m else k] = v
    return out


def _load_units(module: torch.nn.Module) -> dict[str, list[str]]:
    """``module``'s state-dict names grouped into what loads together: the tensors of one leaf
    module (a Linear's weight and bias); a tensor held by a module with children (the ViT's
    ``cls_token``, ``pos_embed``) is a unit of its own."""
    leaves = {name for name, m in module.named_modules() if next(m.children(), None) is None}
    units: dict[str, list[str]] = {}
    for k in module.state_dict():
        owner = k.rpartition(".")[0]
        units.setdefault(owner if owner in leaves else k, []).append(k)
    return units


def _load_matching(module: torch.nn.Module, state: dict[str, torch.Tensor], prefix: str,
                   special=None) -> LoadReport:
    own = module.state_dict()
    skipped = [(k, "no such parameter here") for k in state if k not in own]
    skipped_modules, take = [], {}
    for unit, names in _load_units(module).items():
        given = [k for k in names if k in state]
        if not given:
            continue
        values = {k: special(k, state[k], own[k]) if special is not None else state[k] for k in given}
        absent = [k.rpartition(".")[2] for k in names if k not in state]
        wrong = [f"{k.rpartition('.')[2]} shape {tuple(v.shape)} != ours {tuple(own[k].shape)}"
                 for k, v in values.items() if tuple(v.shape) != tuple(own[k].shape)]
        if absent or wrong:
            why = "; ".join(wrong + ([f"{', '.join(absent)} not in the file"] if absent else []))
            skipped_modules.append((prefix + unit, why))
            skipped += [(k, f"layer {prefix + unit} not loaded: {why}") for k in given]
            continue
        take.update({k: v.to(own[k].dtype) for k, v in values.items()})
    module.load_state_dict(take, strict=False)
    return LoadReport([prefix + k for k in take], skipped, [prefix + k for k in own if k not in take],
                      skipped_modules)


def load_encoder_weights(model: HAMSt3R, state: dict[str, torch.Tensor], *,
                         pos_interp: str | None = None) -> LoadReport:
    """Load a DINOv2 / DUNE ViT/14 state dict into ``model.encoder`` (see the module table).
    ``pos_embed`` keeps the file's grid (the model's encoder takes it: :meth:`HAMSt3R.set_encoder_positions`);
    its run-time rule is the model's ``enc_pos_interp`` when set, else ``pos_interp`` (the
    file's), else :func:`encoder_pos_interp` of ``state``."""
    enc = model.encoder
    inner, prefix = _unwrap(dict(state), "patch_embed.proj.weight", ENCODER_WRAPPERS, "DINOv2/DUNE ViT")
    ours = dinov2_to_ours(inner)
    configured = model.config.enc_pos_interp
    rule = configured if configured != "auto" else (pos_interp or encoder_pos_interp(state))
    grid = _pos_grid_of(ours["pos_embed"], enc.dim) if "pos_embed" in ours else enc.pos_grid
    model.set_encoder_positions(grid, rule)
    report = _load_matching(enc, ours, "encoder.")
    report.skipped += _outside(state, prefix, "not part of the ViT (DUNE's projectors, teacher norms, ...)")
    report.pos_grid, report.pos_interp = enc.pos_grid, enc.pos_interp
    return report


def load_mast3r_weights(model: HAMSt3R, state: dict[str, torch.Tensor], *,
                        desc_conf_mode: str | None = None) -> LoadReport:
    """Load the decoder (and linear-head) part of a MASt3R / DUSt3R / DUNE+MASt3R state dict
    (module table); everything else in it is skipped with its reason. ``desc_conf_mode``: the
    file's (:attr:`WeightsFile.desc_conf_mode`); it becomes the model's when the model's config
    says ``auto``, and an explicitly configured mode is kept."""
    inner, prefix = _unwrap(state, "dec_blocks.", DECODER_WRAPPERS, "MASt3R / DUSt3R")
    scoped = {k: v for k, v in inner.items() if k.startswith(DECODER_PREFIXES)}
    norm = {k[len(prefix.removesuffix("mast3r.")):]: v for k, v in state.items() if _is_pre_decoder_norm(k, prefix)}
    if norm and model.config.enc_norm != "final":
        model.set_encoder_norm("pre_decoder")
        scoped.update({"pre_decoder_norm." + k.removeprefix("norm."): v for k, v in norm.items()})
    scope = DECODER_PREFIXES + (("pre_decoder_norm.",) if model.pre_decoder_norm is not None else ())
    report = _load_matching(model, scoped, "")
    report.skipped += [(k, "no counterpart (encoder, DPT head, ...)") for k in inner if k not in scoped]
    for k in state:
        if k.startswith(prefix):
            continue
        if _is_pre_decoder_norm(k, prefix) and model.pre_decoder_norm is None:
            why = ("DUNE+MASt3R's LayerNorm between the DUNE encoder and the decoder: not loaded, "
                   "the model's enc_norm is 'final' (configured)")
            report.skipped.append((k, why))
        elif not _is_pre_decoder_norm(k, prefix):
            report.skipped.append((k, f"outside the {prefix!r} wrapper: no counterpart"))
    report.missing = [k for k in report.missing if k.startswith(scope)]
    report.enc_norm = model.config.enc_norm if norm else None
    if desc_conf_mode is not None and model.config.desc_conf_mode == "auto":
        model.set_desc_conf_mode(desc_conf_mode)
    report.desc_conf_mode = model.downstream_head1.desc_conf_mode
    return report


def load_encoder_file(model: HAMSt3R, path: str | Path) -> LoadReport:
    """:func:`load_encoder_weights` from a weights file, with the file's position-embedding rule
    (:func:`encoder_pos_interp` of its tensors and ``args``); errors name the file."""
    file = read_weights_file(path)
    try:
        return load_encoder_weights(model, file.state, pos_interp=encoder_pos_interp(file.state, file.args))
    except WeightsError as exc:
        raise WeightsError(f"{file.path}: {exc}") from None


def load_decoder_file(model: HAMSt3R, path: str | Path) -> LoadReport:
    """:func:`load_mast3r_weights` from a weights file, with the file's descriptor-confidence
    mode; errors name the file."""
    file = read_weights_file(path)
    try:
        return load_mast3r_weights(model, file.state, desc_conf_mode=file.desc_conf_mode)
    except WeightsError as exc:
        raise WeightsError(f"{file.path}: {exc}") from None
