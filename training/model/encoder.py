"""A DINOv2-style ViT/14 image encoder whose parameter names are DINOv2's.

Names and shapes follow ``facebookresearch/dinov2`` ``DinoVisionTransformer`` with
``block_chunks=0`` (the published hub checkpoints, e.g. ``dinov2_vitb14_reg4_pretrain.pth``), so a
DINOv2 or DUNE ViT-B/14 encoder state dict loads with ``encoder.load_state_dict`` once a wrapper
prefix is stripped (:mod:`training.model.weights`):

- ``cls_token`` (1,1,D), ``register_tokens`` (1,R,D), ``mask_token`` (1,D),
  ``pos_embed`` (1, 1 + G*G, D) for a G x G pretraining grid (G = 37: 518 px / 14)
- ``patch_embed.proj.{weight,bias}`` Conv2d(3, D, 14, stride 14)
- ``blocks.{i}.norm1``, ``.attn.qkv`` (3D x D, bias), ``.attn.proj``, ``.ls1.gamma`` (D),
  ``.norm2``, ``.mlp.fc1`` (4D x D), ``.mlp.fc2``, ``.ls2.gamma``
- ``norm`` (LayerNorm, eps 1e-6)

Position embeddings are resampled from the file's own grid to each input's grid at run time, by
the rule of the code the weights came from (:data:`POS_INTERP`): the references differ in
antialiasing and in DINOv2's historical ``interpolate_offset``, and features only agree when the
rule does.

Notation: B batch, H x W image (multiples of the patch p), gh x gw = H/p x W/p patch grid,
N = gh*gw patch tokens, D width.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

POS_INTERP: dict[str, tuple[bool, float]] = {
    "plain": (False, 0.0),
    "dinov2_reg": (True, 0.0),
    "dinov2": (False, 0.1),
    "dune": (False, 0.1),
}
"""Position-embedding resampling rules by name -> ``(interpolate_antialias, interpolate_offset)``
of DINOv2's ``DinoVisionTransformer``: ``dinov2_reg`` the DINOv2 register models
(``dinov2_vit*14_reg``: antialias, resampled to the grid size), ``dinov2`` DINOv2 without
registers and ``dune`` DUNE (both the constructor default: no antialias, ``scale_factor`` of
``(g + 0.1) / G``), ``plain`` bicubic to the grid size without either (models trained here from
scratch, and every checkpoint made before the rule was a setting)."""


def check_pos_interp(rule: str) -> str:
    """``rule`` if it names a :data:`POS_INTERP` entry, else a ValueError naming it."""
    if rule not in POS_INTERP:
        raise ValueError(f"unknown position-embedding rule {rule!r}; choose one of {', '.join(POS_INTERP)}")
    return rule


class Mlp(nn.Module):
    """``fc1`` -> GELU -> ``fc2`` (timm / CroCo / DINOv2 names)."""

    def __init__(self, dim: int, hidden: int, out: int | None = None) -> None:
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.act = nn.GELU()
        self.fc2 = nn.Linear(hidden, out or dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(self.act(self.fc1(x)))


class LayerScale(nn.Module):
    """Per-channel residual scale ``gamma`` (D) as in DINOv2 / CaiT."""

    def __init__(self, dim: int, init: float) -> None:
        super().__init__()
        self.gamma = nn.Parameter(torch.full((dim,), float(init)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.gamma


class SelfAttention(nn.Module):
    """Multi-head self-attention with a fused ``qkv`` projection and ``proj`` output:
    B x N x D -> B x N x D. ``rope`` (optional) rotates queries and keys by token positions."""

    def __init__(self, dim: int, heads: int, rope: nn.Module | None = None) -> None:
        super().__init__()
        if dim % heads:
            raise ValueError(f"dim {dim} is not divisible by {heads} heads")
        self.heads = heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)
        self.rope = rope

    def forward(self, x: torch.Tensor, pos: torch.Tensor | None = None) -> torch.Tensor:
        b, n, d = x.shape
        q, k, v = self.qkv(x).view(b, n, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        if self.rope is not None and pos is not None:
            q, k = self.rope(q, pos), self.rope(k, pos)
        o = F.scaled_dot_product_attention(q, k, v)  # B x heads x N x d/heads
        return self.proj(o.transpose(1, 2).reshape(b, n, d))


class DinoBlock(nn.Module):
    """Pre-norm ViT block with layer scale: B x N x D -> B x N x D."""

    def __init__(self, dim: int, heads: int, mlp_ratio: float, layerscale: float) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=1e-6)
        self.attn = SelfAttention(dim, heads)
        self.ls1 = LayerScale(dim, layerscale)
        self.norm2 = nn.LayerNorm(dim, eps=1e-6)
        self.mlp = Mlp(dim, int(dim * mlp_ratio))
        self.ls2 = LayerScale(dim, layerscale)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.ls1(self.attn(self.norm1(x)))
        return x + self.ls2(self.mlp(self.norm2(x)))


class PatchEmbed(nn.Module):
    """B x 3 x H x W -> B x N x D by a stride-p convolution ``proj``; also returns (gh, gw)."""

    def __init__(self, patch: int, dim: int) -> None:
        super().__init__()
        self.patch = patch
        self.proj = nn.Conv2d(3, dim, kernel_size=patch, stride=patch)

    def forward(self, img: torch.Tensor) -> tuple[torch.Tensor, tuple[int, int]]:
        _, _, h, w = img.shape
        if h % self.patch or w % self.patch:
            raise ValueError(f"image {h}x{w} is not a multiple of the patch size {self.patch}")
        return self.proj(img).flatten(2).transpose(1, 2), (h // self.patch, w // self.patch)


class DinoViT(nn.Module):
    """DINOv2-style ViT. ``forward(img)`` with B x 3 x H x W returns the *patch* tokens B x N x D
    (class and register tokens dropped), normalised by ``norm`` unless ``final_norm`` is off
    (DUNE+MASt3R normalises outside the encoder), and the grid (gh, gw).

    The learned ``pos_embed`` is defined on a ``pos_grid x pos_grid`` grid (the weights file's)
    and resampled bicubically to each input's grid by the rule ``pos_interp``
    (:data:`POS_INTERP`), as the reference does at run time, so any multiple-of-14 size works.
    Images are expected in [-1, 1] (the loader's convention) and mapped to DINOv2's ImageNet
    normalisation inside (``imagenet_input=True``), so pretrained weights see what they expect.
    """

    IMAGENET_MEAN = (0.485, 0.456, 0.406)
    IMAGENET_STD = (0.229, 0.224, 0.225)

    def __init__(self, *, patch: int, dim: int, depth: int, heads: int, registers: int,
                 pos_grid: int, mlp_ratio: float = 4.0, layerscale: float = 1e-5,
                 imagenet_input: bool = True, pos_interp: str = "plain", final_norm: bool = True) -> None:
        super().__init__()
        self.patch, self.dim, self.pos_grid = patch, dim, pos_grid
        self.pos_interp = check_pos_interp(pos_interp)
        self.imagenet_input = imagenet_input
        self.patch_embed = PatchEmbed(patch, dim)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, dim))
        self.register_tokens = nn.Parameter(torch.zeros(1, registers, dim)) if registers else None
        # DINOv2's masked-image-modelling token: unused here, so a buffer (same state-dict key, so
        # checkpoints load strictly, and no parameter without gradient to stall DDP's reducer)
        self.register_buffer("mask_token", torch.zeros(1, dim))
        self.pos_embed = nn.Parameter(torch.zeros(1, 1 + pos_grid * pos_grid, dim))
        self.blocks = nn.ModuleList(DinoBlock(dim, heads, mlp_ratio, layerscale) for _ in range(depth))
        self.norm = nn.LayerNorm(dim, eps=1e-6)
        self.final_norm = final_norm
        nn.init.trunc_normal_(self.pos_embed, std=0.02)
        nn.init.normal_(self.cls_token, std=1e-6)
        if self.register_tokens is not None:
            nn.init.normal_(self.register_tokens, std=1e-6)
        mean = torch.tensor(self.IMAGENET_MEAN).view(1, 3, 1, 1)
        std = torch.tensor(self.IMAGENET_STD).view(1, 3, 1, 1)
        self.register_buffer("input_mean", mean, persistent=False)
        self.register_buffer("input_std", std, persistent=False)

    def set_pos_grid(self, grid: int) -> None:
        """Make ``pos_embed`` a ``grid x grid`` table (1 x (1 + grid*grid) x D, zeros, same
        trainability), for weights pretrained on that grid: they load as they are, unresampled."""
        if grid == self.pos_grid:
            return
        old = self.pos_embed
        self.pos_embed = nn.Parameter(old.new_zeros(1, 1 + grid * grid, self.dim), requires_grad=old.requires_grad)
        self.pos_grid = grid

    def patch_pos_embed(self, gh: int, gw: int, dtype: torch.dtype) -> torch.Tensor:
        """The patch part of ``pos_embed`` resampled to gh x gw by the rule ``pos_interp``, in
        float32 and then cast to ``dtype`` (DINOv2's ``interpolate_pos_encoding``): 1 x N x D."""
        g = self.pos_grid
        grid = self.pos_embed[:, 1:].float().reshape(1, g, g, self.dim).permute(0, 3, 1, 2)
        if (gh, gw) != (g, g):
            antialias, offset = POS_INTERP[self.pos_interp]
            if offset:  # DINOv2's kludge: the scale factor, not the size, sets the sampling positions
                size = {"scale_factor": ((gh + offset) / g, (gw + offset) / g)}
            else:
                size = {"size": (gh, gw)}
            grid = F.interpolate(grid, mode="bicubic", antialias=antialias, **size)
            if grid.shape[-2:] != (gh, gw):
                raise ValueError(f"position embeddings resampled to {tuple(grid.shape[-2:])}, not {(gh, gw)}")
        return grid.permute(0, 2, 3, 1).reshape(1, gh * gw, self.dim).to(dtype)

    def forward(self, img: torch.Tensor) -> tuple[torch.Tensor, tuple[int, int]]:
        if self.imagenet_input:  # the references' arithmetic: img * 0.5 + 0.5, then (x - mean) / std
            img = (img * 0.5 + 0.5 - self.input_mean.to(img.dtype)) / self.input_std.to(img.dtype)
        x, grid = self.patch_embed(img)
        b = x.shape[0]
        x = x + self.patch_pos_embed(*grid, x.dtype)
        cls = self.cls_token.expand(b, -1, -1) + self.pos_embed[:, :1].float().to(x.dtype)
        extra = [cls.to(x.dtype)]
        if self.register_tokens is not None:
            extra.append(self.register_tokens.expand(b, -1, -1).to(x.dtype))
        x = torch.cat(extra + [x], dim=1)
        for blk in self.blocks:
            x = blk(x)
        if self.final_norm:
            x = self.norm(x)
        n_extra = sum(t.shape[1] for t in extra)  # class token + registers
        return x[:, n_extra:], grid
