"""HAMSt3R-style two-view network: DINOv2/DUNE ViT/14 encoder, MASt3R decoders, human heads.

Both images go through one shared (siamese) :class:`~training.model.encoder.DinoViT` (frozen by
default, as the paper freezes DUNE); under ``enc_norm: pre_decoder`` (DUNE+MASt3R's layout) its
un-normalised tokens go through a trainable ``pre_decoder_norm`` instead of the ViT's own final
``norm``; ``decoder_embed`` maps its tokens to the decoder width; two
CroCo decoders ``dec_blocks`` (view 1) and ``dec_blocks2`` (view 2) run in lockstep, each block
cross-attending to the other view's previous-layer tokens (RoPE2D positions); ``dec_norm``
normalises the last layer. Heads per view (``downstream_head1/2``: pointmap, confidence,
descriptors; ``densepose_head1/2``) and one shared :class:`~training.model.heads.InstanceHead`.

Output contract (kept stable for fusion / fitting / metrics code)
-----------------------------------------------------------------
``model(view1, view2)`` with dust3r view dicts (only ``img``, B x 3 x H x W in [-1, 1], is
read; both views one size, sides multiples of the patch) returns ``(pred1, pred2)``:

- ``pred1["pts3d"]`` B x H x W x 3: view 1's points in view 1's camera frame;
  ``pred2["pts3d_in_other_view"]`` B x H x W x 3: view 2's points, also in view 1's frame
  (DUSt3R depth mode 'exp'). Scale: normalised ('avg_dis') unless trained metric.
- each pred: ``conf`` B x H x W (>= 1, ``1 + exp``), ``desc`` B x H x W x 24 (unit L2 norm),
  ``desc_conf`` B x H x W (``1 + exp``, >= 1; ``exp``, > 0, under ``desc_conf_mode: exp``), ``densepose`` B x H x W x 3 in [0, 1] (template coordinates),
  ``body_logit`` B x H x W.
- pred1 only: ``inst_logits`` B x Q x 2 (index 0 = human, 1 = no-object), ``inst_masks``
  B x Q x 2 x H x W (mask logits for view 1 at ``[:, :, 0]``, view 2 at ``[:, :, 1]``; a person is
  one query in both views), ``aux``: list of ``{"inst_logits", "inst_masks"}`` of the earlier
  instance-decoder layers (deep supervision).

Tensors come out float32 (also under bf16 autocast). Notation: B batch, Q queries.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import torch
from torch import nn

from training.model.decoder import DecoderBlock, RoPE2D, token_positions
from training.model.encoder import DinoViT, check_pos_interp
from training.model.heads import (
    DensePoseHead,
    InstanceHead,
    PointDescHead,
    check_desc_conf_mode,
    init_weights,
)


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    """Hyper-parameters of :class:`HAMSt3R` (plain data; stored in checkpoints)."""

    patch_size: int = 14
    enc_dim: int = 768
    enc_depth: int = 12
    enc_heads: int = 12
    enc_registers: int = 4
    enc_pos_grid: int = 37  # DINOv2 pretraining grid: 518 px / 14; an encoder file sets its own
    enc_layerscale: float = 1e-5
    # position-embedding resampling rule (encoder.POS_INTERP); "auto": the encoder weights file's
    # (recorded here once loaded), "plain" when none says
    enc_pos_interp: Literal["auto", "plain", "dinov2_reg", "dinov2", "dune"] = "auto"
    # which LayerNorm ends the encoder: "final" the ViT's own ``norm`` (DINOv2, DUNE), "pre_decoder"
    # a trainable ``pre_decoder_norm`` after the ViT's un-normalised blocks (DUNE+MASt3R's
    # ``norm``); "auto": "pre_decoder" once a DUNE+MASt3R decoder file is loaded, else "final"
    enc_norm: Literal["auto", "final", "pre_decoder"] = "auto"
    dec_dim: int = 768
    dec_depth: int = 12
    dec_heads: int = 12
    mlp_ratio: float = 4.0
    rope_base: float = 100.0
    desc_dim: int = 24
    desc_hidden_factor: float = 4.0
    # descriptor-confidence activation (heads.DESC_CONF_MODES); "auto": the decoder weights file's
    # (MASt3R's desc_conf_mode, recorded here once loaded), "1+exp" when none says
    desc_conf_mode: Literal["auto", "exp", "1+exp"] = "auto"
    inst_queries: int = 20
    inst_dim: int = 256
    inst_layers: int = 6
    inst_heads: int = 8
    inst_mask_dim: int = 256
    inst_subpatch: int = 2
    freeze_encoder: bool = True

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ModelConfig:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown model config keys: {', '.join(unknown)}")
        return cls(**d)


CONFIGS: dict[str, ModelConfig] = {
    # CPU tests and the demo: a few hundred thousand parameters per part
    "tiny": ModelConfig(enc_dim=128, enc_depth=3, enc_heads=4, enc_pos_grid=16, dec_dim=96, dec_depth=2,
                        dec_heads=4, desc_hidden_factor=1.0, inst_queries=8, inst_dim=64, inst_layers=2,
                        inst_heads=4, inst_mask_dim=32),
    # ViT-S/14 encoder (loads dinov2_vits14_reg4), a 6-layer decoder
    "small": ModelConfig(enc_dim=384, enc_depth=12, enc_heads=6, dec_dim=384, dec_depth=6, dec_heads=6,
                         desc_hidden_factor=2.0, inst_queries=16, inst_dim=128, inst_layers=3, inst_heads=4,
                         inst_mask_dim=64),
    # the paper: ViT-B/14 DUNE encoder 768/12/12 + 4 registers, ViT-B decoder 768/12/12
    "base": ModelConfig(),
}


def get_config(size: str) -> ModelConfig:
    try:
        return CONFIGS[size]
    except KeyError:
        raise ValueError(f"unknown model size {size!r}; choose one of {', '.join(CONFIGS)}") from None


class HAMSt3R(nn.Module):
    """See the module docstring for the output contract. Parameter names: ``encoder.*`` are
    DINOv2's, ``decoder_embed``/``dec_blocks``/``dec_blocks2``/``dec_norm`` and
    ``downstream_head{1,2}.{proj,head_local_features}`` are MASt3R's (:mod:`training.model.weights`)."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        c = self.config = config
        pos_interp = "plain" if c.enc_pos_interp == "auto" else check_pos_interp(c.enc_pos_interp)
        if c.enc_norm not in ("auto", "final", "pre_decoder"):
            raise ValueError(f"unknown enc_norm {c.enc_norm!r}; choose one of auto, final, pre_decoder")
        self.encoder = DinoViT(patch=c.patch_size, dim=c.enc_dim, depth=c.enc_depth, heads=c.enc_heads,
                               registers=c.enc_registers, pos_grid=c.enc_pos_grid, mlp_ratio=c.mlp_ratio,
                               layerscale=c.enc_layerscale, pos_interp=pos_interp)
        self.pre_decoder_norm: nn.LayerNorm | None = None
        rope = RoPE2D(c.rope_base)
        self.decoder_embed = nn.Linear(c.enc_dim, c.dec_dim)
        self.dec_blocks = nn.ModuleList(DecoderBlock(c.dec_dim, c.dec_heads, c.mlp_ratio, rope) for _ in range(c.dec_depth))
        self.dec_blocks2 = nn.ModuleList(DecoderBlock(c.dec_dim, c.dec_heads, c.mlp_ratio, rope) for _ in range(c.dec_depth))
        self.dec_norm = nn.LayerNorm(c.dec_dim, eps=1e-6)
        desc_conf_mode = "1+exp" if c.desc_conf_mode == "auto" else check_desc_conf_mode(c.desc_conf_mode)
        self.downstream_head1 = PointDescHead(c.enc_dim, c.dec_dim, c.patch_size, c.desc_dim, c.desc_hidden_factor,
                                              desc_conf_mode)
        self.downstream_head2 = PointDescHead(c.enc_dim, c.dec_dim, c.patch_size, c.desc_dim, c.desc_hidden_factor,
                                              desc_conf_mode)
        self.densepose_head1 = DensePoseHead(c.dec_dim, c.patch_size)
        self.densepose_head2 = DensePoseHead(c.dec_dim, c.patch_size)
        self.instance_head = InstanceHead(c.dec_dim, c.patch_size, queries=c.inst_queries, dim=c.inst_dim,
                                          layers=c.inst_layers, heads=c.inst_heads, mask_dim=c.inst_mask_dim,
                                          subpatch=c.inst_subpatch)
        for name, module in self.named_children():
            if name != "encoder":
                module.apply(init_weights)
        self.encoder.patch_embed.apply(init_weights)
        if c.enc_norm == "pre_decoder":
            self._add_pre_decoder_norm()
        self.set_encoder_frozen(c.freeze_encoder)

    def _add_pre_decoder_norm(self) -> None:
        # DUNE+MASt3R's ``norm``: torch's default LayerNorm (eps 1e-5), trained with the decoder
        self.pre_decoder_norm = nn.LayerNorm(self.config.enc_dim)
        self.encoder.final_norm = False

    def set_encoder_norm(self, mode: str) -> None:
        """End the encoder with ``mode`` (``final`` / ``pre_decoder``, :class:`ModelConfig`
        ``enc_norm``) and record it in ``config``. ``pre_decoder`` adds a fresh trainable
        ``pre_decoder_norm`` (call before the optimiser is built) and leaves the ViT's ``norm``
        in the state dict, unused and frozen, as the reference's DUNE backbone keeps it."""
        if mode not in ("final", "pre_decoder"):
            raise ValueError(f"unknown encoder norm {mode!r}; choose final or pre_decoder")
        if mode == "pre_decoder" and self.pre_decoder_norm is None:
            self._add_pre_decoder_norm()
        elif mode == "final" and self.pre_decoder_norm is not None:
            self.pre_decoder_norm, self.encoder.final_norm = None, True
        self.config = dataclasses.replace(self.config, enc_norm=mode)
        self.set_encoder_frozen(self.encoder_frozen)

    def set_encoder_positions(self, grid: int, rule: str) -> None:
        """Give the encoder a ``grid x grid`` ``pos_embed`` (a weights file's own grid, loaded
        unresampled) resampled at run time by ``rule`` (:data:`~training.model.encoder.POS_INTERP`);
        both recorded in ``config``. Call before the optimiser is built."""
        self.encoder.pos_interp = check_pos_interp(rule)
        self.encoder.set_pos_grid(grid)
        self.config = dataclasses.replace(self.config, enc_pos_grid=grid, enc_pos_interp=rule)

    def set_desc_conf_mode(self, mode: str) -> None:
        """Use descriptor-confidence activation ``mode`` (``exp`` / ``1+exp``) in both heads and
        record it in ``config`` (so checkpoints rebuild the same model)."""
        check_desc_conf_mode(mode)
        self.downstream_head1.desc_conf_mode = self.downstream_head2.desc_conf_mode = mode
        self.config = dataclasses.replace(self.config, desc_conf_mode=mode)

    def set_encoder_frozen(self, frozen: bool) -> None:
        """Freeze (no gradients, eval mode) or unfreeze the encoder."""
        self.encoder_frozen = bool(frozen)
        self.encoder.requires_grad_(not frozen)
        if not self.encoder.final_norm:  # unused (pre_decoder_norm replaces it): never trained
            self.encoder.norm.requires_grad_(False)
        if frozen:
            self.encoder.eval()

    def train(self, mode: bool = True) -> HAMSt3R:
        super().train(mode)
        if getattr(self, "encoder_frozen", False):
            self.encoder.eval()
        return self

    def encode(self, img: torch.Tensor) -> tuple[torch.Tensor, tuple[int, int]]:
        """B x 3 x H x W -> encoder patch tokens B x N x De and the grid (gh, gw); under
        ``enc_norm: pre_decoder`` not yet normalised (:meth:`forward` applies ``pre_decoder_norm``)."""
        if self.encoder_frozen:
            with torch.no_grad():
                return self.encoder(img)
        return self.encoder(img)

    def decode(self, f1: torch.Tensor, f2: torch.Tensor, grid: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Encoder tokens of both views (B x N x De) -> final decoder tokens (B x N x Dd)."""
        rope = self.dec_blocks[0].attn.rope if len(self.dec_blocks) else None
        pos = token_positions(*grid, device=f1.device)
        if rope is not None:  # the rotation tables once for all blocks
            pos = rope.tables(pos, self.config.dec_dim // self.config.dec_heads)
        x1, x2 = self.decoder_embed(f1), self.decoder_embed(f2)
        for blk1, blk2 in zip(self.dec_blocks, self.dec_blocks2):
            x1, x2 = blk1(x1, x2, pos, pos), blk2(x2, x1, pos, pos)
        return self.dec_norm(x1), self.dec_norm(x2)

    def forward(self, view1: dict | torch.Tensor, view2: dict | torch.Tensor) -> tuple[dict, dict]:
        img1 = view1["img"] if isinstance(view1, dict) else view1
        img2 = view2["img"] if isinstance(view2, dict) else view2
        if img1.shape != img2.shape:
            raise ValueError(f"both views must have one shape, got {tuple(img1.shape)} and {tuple(img2.shape)}")
        b = img1.shape[0]
        feats, grid = self.encode(torch.cat([img1, img2], dim=0))  # siamese: one pass for both
        if self.pre_decoder_norm is not None:
            feats = self.pre_decoder_norm(feats)
        e1, e2 = feats[:b], feats[b:]
        d1, d2 = self.decode(e1, e2, grid)
        pred1 = {**self.downstream_head1(e1, d1, grid), **self.densepose_head1(d1, grid)}
        res2 = {**self.downstream_head2(e2, d2, grid), **self.densepose_head2(d2, grid)}
        pred1.update(self.instance_head(d1, d2, grid))
        pred2 = {"pts3d_in_other_view": res2.pop("pts3d"), **res2}
        return pred1, pred2


def build_model(size: str | ModelConfig | dict = "tiny", seed: int = 0, **overrides: Any) -> HAMSt3R:
    """A freshly initialised :class:`HAMSt3R`, its weights a function of ``seed`` only (the global
    torch RNG is forked, so the caller's RNG state is untouched). ``overrides`` replace config fields."""
    if isinstance(size, dict):
        config = ModelConfig.from_dict(size)
    elif isinstance(size, ModelConfig):
        config = size
    else:
        config = get_config(size)
    if overrides:
        config = dataclasses.replace(config, **overrides)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return HAMSt3R(config)


def count_parameters(model: nn.Module, trainable_only: bool = False) -> int:
    return sum(p.numel() for p in model.parameters() if p.requires_grad or not trainable_only)
