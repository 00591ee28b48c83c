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
                                          prefix (``module.``, ``encoder.``, ``backbone.``, ``teacher.``,
                                          ``student.`` ... stripped); chunked ``blocks.{c}.{i}.`` keys
                                          (``block_chunks > 0``) are flattened to ``blocks.{i}.``
``decoder_embed.*``                       MASt3R ``decoder_embed.*`` (loads only when the encoder
                                          widths agree: MASt3R's ViT-L gives 768 x 1024, our ViT-B 768 x 768)
``dec_blocks.{i}.*``, ``dec_blocks2.*``   MASt3R ``dec_blocks.{i}.*``, ``dec_blocks2.{i}.*`` (CroCo
                                          ``DecoderBlock``: ``norm1``, ``attn.qkv``, ``attn.proj``,
                                          ``cross_attn.proj{q,k,v}``, ``cross_attn.proj``, ``norm2``,
                                          ``norm3``, ``norm_y``, ``mlp.fc1``, ``mlp.fc2``)
``dec_norm.*``                            MASt3R ``dec_norm.*``
``downstream_head{1,2}.head_local_features.*``  MASt3R ``downstream_head{1,2}.head_local_features.*``
                                          (shapes agree only for the same encoder width and patch)
``downstream_head{1,2}.proj.*``           DUSt3R linear head ``downstream_head{1,2}.proj.*``
========================================  =================================================

MASt3R's DPT head (``downstream_head*.dpt.*``), its ViT-L encoder (``enc_blocks``,
``patch_embed``, ``enc_norm``) and our DensePose / instance heads have no counterpart and stay
as initialised. Every tensor whose shape differs is skipped and reported, never silently reshaped
(except ``pos_embed``, resampled to our grid as DINOv2 does at run time).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import torch
import torch.nn.functional as F

from training.model.hamst3r import HAMSt3R

ENCODER_PREFIXES = ("module.", "model.", "teacher.", "student.", "backbone.", "encoder.", "image_encoder.")
DECODER_PREFIXES = ("decoder_embed.", "dec_blocks.", "dec_blocks2.", "dec_norm.",
                    "downstream_head1.proj.", "downstream_head2.proj.",
                    "downstream_head1.head_local_features.", "downstream_head2.head_local_features.")


class WeightsError(ValueError):
    """A pretrained state dict that cannot be used; the message names what is wrong."""


@dataclasses.dataclass
class LoadReport:
    """What a load did: ``loaded`` our parameter names, ``skipped`` ``(published name, reason)``,
    ``missing`` our names in scope that got nothing."""

    loaded: list[str]
    skipped: list[tuple[str, str]]
    missing: list[str]


def read_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """A checkpoint file's tensors (``torch.load(weights_only=True)``), unwrapping a ``model`` /
    ``state_dict`` / ``teacher`` entry when the file holds one."""
    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for bad bytes / unsafe pickles
        raise WeightsError(f"{path}: not a readable weights file ({type(exc).__name__}: {exc})") from exc
    for key in ("model", "state_dict", "teacher", "student"):
        if isinstance(state, dict) and isinstance(state.get(key), dict):
            state = state[key]
            break
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise WeightsError(f"{path}: holds no state dict of tensors")
    return state


def _strip_prefix(state: dict[str, torch.Tensor], anchor: str) -> dict[str, torch.Tensor]:
    """Remove repeated wrapper prefixes until ``anchor`` is a key."""
    for _ in range(4):
        if anchor in state:
            return state
        for p in ENCODER_PREFIXES:
            if any(k.startswith(p) for k in state):
                state = {k[len(p):]: v for k, v in state.items() if k.startswith(p)}
                break
        else:
            break
    if anchor not in state:
        raise WeightsError(f"no {anchor!r} (after stripping wrapper prefixes): not a DINOv2/DUNE ViT state dict")
    return state


def dinov2_to_ours(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """A DINOv2 / DUNE encoder state dict -> names of :class:`~training.model.encoder.DinoViT`."""
    state = _strip_prefix(dict(state), "patch_embed.proj.weight")
    out = {}
    for k, v in state.items():
        m = re.match(r"blocks\.(\d+)\.(\d+)\.(.*)", k)  # chunked blocks: blocks.{chunk}.{i}.*
        out[f"blocks.{m.group(2)}.{m.group(3)}" if m else k] = v
    return out


def _load_matching(module: torch.nn.Module, state: dict[str, torch.Tensor], prefix: str,
                   special=None) -> LoadReport:
    own = module.state_dict()
    loaded, skipped, take = [], [], {}
    for k, v in state.items():
        if k not in own:
            skipped.append((k, "no such parameter here"))
            continue
        if special is not None:
            v = special(k, v, own[k])
        if tuple(v.shape) != tuple(own[k].shape):
            skipped.append((k, f"shape {tuple(v.shape)} != ours {tuple(own[k].shape)}"))
            continue
        take[k] = v.to(own[k].dtype)
        loaded.append(prefix + k)
    module.load_state_dict(take, strict=False)
    missing = [prefix + k for k in own if k not in take]
    return LoadReport(loaded, skipped, missing)


def load_encoder_weights(model: HAMSt3R, state: dict[str, torch.Tensor]) -> LoadReport:
    """Load a DINOv2 / DUNE ViT/14 state dict into ``model.encoder`` (see the module table)."""
    enc = model.encoder

    def resample_pos(k: str, v: torch.Tensor, ours: torch.Tensor) -> torch.Tensor:
        if k != "pos_embed" or v.shape == ours.shape or v.ndim != 3 or v.shape[-1] != ours.shape[-1]:
            return v
        g_in, g_out = round((v.shape[1] - 1) ** 0.5), enc.pos_grid
        grid = v[:, 1:].reshape(1, g_in, g_in, -1).permute(0, 3, 1, 2).float()
        grid = F.interpolate(grid, size=(g_out, g_out), mode="bicubic", align_corners=False)
        return torch.cat([v[:, :1], grid.permute(0, 2, 3, 1).reshape(1, g_out * g_out, -1)], dim=1)

    return _load_matching(enc, dinov2_to_ours(state), "encoder.", resample_pos)


def load_mast3r_weights(model: HAMSt3R, state: dict[str, torch.Tensor]) -> LoadReport:
    """Load the decoder (and linear-head) part of a MASt3R / DUSt3R state dict (module table);
    everything else in it is skipped with its reason."""
    state = {k.removeprefix("module."): v for k, v in state.items()}
    scoped = {k: v for k, v in state.items() if k.startswith(DECODER_PREFIXES)}
    if not any(k.startswith("dec_blocks.") for k in scoped):
        raise WeightsError("no 'dec_blocks.*' keys: not a MASt3R / DUSt3R state dict")
    report = _load_matching(model, scoped, "")
    report.skipped += [(k, "no counterpart (encoder, DPT head, ...)") for k in state if k not in scoped]
    report.missing = [k for k in report.missing if k.startswith(DECODER_PREFIXES)]
    return report
