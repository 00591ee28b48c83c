"""A small two-view pointmap network in the DUSt3R / MASt3R spirit.

Both images go through one shared (siamese) ViT encoder; two decoders (one per view) run in
lockstep, each block doing self-attention on its own tokens then cross-attention to the other
view's tokens (from the previous layer); a linear head per view maps each token to a
``patch x patch x 4`` block (pts3d xyz + confidence), unfolded to pixels with a pixel shuffle.
Post-processing as DUSt3R: depth_mode ``exp`` (``xyz = d/|d| * expm1(|d|)``) and conf_mode
``exp`` (``1 + exp(c)``). Both pointmaps are expressed in view 1's camera frame.

Notation: B batch, H x W image (multiples of the patch size p), N = (H/p)(W/p) tokens.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn


@dataclasses.dataclass(frozen=True)
class ModelConfig:
    patch_size: int = 14
    enc_dim: int = 128
    enc_depth: int = 3
    enc_heads: int = 4
    dec_dim: int = 96
    dec_depth: int = 2
    dec_heads: int = 4
    mlp_ratio: float = 4.0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


CONFIGS: dict[str, ModelConfig] = {
    "tiny": ModelConfig(),
    "small": ModelConfig(enc_dim=384, enc_depth=12, enc_heads=6, dec_dim=256, dec_depth=8, dec_heads=8),
    "base": ModelConfig(enc_dim=768, enc_depth=12, enc_heads=12, dec_dim=512, dec_depth=12, dec_heads=16),
}


def get_config(size: str) -> ModelConfig:
    try:
        return CONFIGS[size]
    except KeyError:
        raise ValueError(f"unknown model size {size!r}; choose one of {', '.join(CONFIGS)}") from None


def sincos_pos_embed_2d(gh: int, gw: int, dim: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """Fixed 2D sine-cosine position embedding for a ``gh x gw`` token grid: (gh*gw, dim), rows
    first (token index = row * gw + col). Half the channels encode the row, half the column."""
    if dim % 4:
        raise ValueError(f"embedding dim {dim} must be a multiple of 4")
    quarter = dim // 4
    omega = 1.0 / (10000 ** (torch.arange(quarter, device=device, dtype=torch.float64) / quarter))
    rows = torch.arange(gh, device=device, dtype=torch.float64)[:, None] * omega  # gh x q
    cols = torch.arange(gw, device=device, dtype=torch.float64)[:, None] * omega  # gw x q
    er = torch.cat([rows.sin(), rows.cos()], dim=1)[:, None, :].expand(gh, gw, 2 * quarter)
    ec = torch.cat([cols.sin(), cols.cos()], dim=1)[None, :, :].expand(gh, gw, 2 * quarter)
    return torch.cat([er, ec], dim=-1).reshape(gh * gw, dim).to(dtype)


class PatchEmbed(nn.Module):
    """B x 3 x H x W -> B x N x dim (a stride-p convolution), plus the grid size (H/p, W/p)."""

    def __init__(self, patch: int, dim: int) -> None:
        super().__init__()
        self.patch = patch
        self.proj = nn.Conv2d(3, dim, kernel_size=patch, stride=patch)

    def forward(self, img: torch.Tensor) -> tuple[torch.Tensor, tuple[int, int]]:
        _, _, h, w = img.shape
        if h % self.patch or w % self.patch:
            raise ValueError(f"image {h}x{w} is not a multiple of the patch size {self.patch}")
        x = self.proj(img)  # B x dim x gh x gw
        return x.flatten(2).transpose(1, 2), (h // self.patch, w // self.patch)


class Attention(nn.Module):
    """Multi-head attention: queries from ``x`` (B x Nq x dim), keys/values from ``y``
    (B x Nk x dim; ``y = x`` for self-attention). Returns B x Nq x dim."""

    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        if dim % heads:
            raise ValueError(f"dim {dim} not divisible by {heads} heads")
        self.heads = heads
        self.q = nn.Linear(dim, dim)
        self.kv = nn.Linear(dim, 2 * dim)
        self.out = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor, y: torch.Tensor | None = None) -> torch.Tensor:
        y = x if y is None else y
        b, nq, d = x.shape
        nk = y.shape[1]
        q = self.q(x).view(b, nq, self.heads, d // self.heads).transpose(1, 2)
        k, v = self.kv(y).view(b, nk, 2, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        o = F.scaled_dot_product_attention(q, k, v)  # B x heads x Nq x d/heads
        return self.out(o.transpose(1, 2).reshape(b, nq, d))


def mlp(dim: int, ratio: float) -> nn.Sequential:
    hidden = int(dim * ratio)
    return nn.Sequential(nn.Linear(dim, hidden), nn.GELU(), nn.Linear(hidden, dim))


class EncoderBlock(nn.Module):
    """Pre-norm ViT block: B x N x dim -> B x N x dim."""

    def __init__(self, dim: int, heads: int, mlp_ratio: float) -> None:
        super().__init__()
        self.norm1, self.attn = nn.LayerNorm(dim), Attention(dim, heads)
        self.norm2, self.mlp = nn.LayerNorm(dim), mlp(dim, mlp_ratio)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class DecoderBlock(nn.Module):
    """Self-attention, then cross-attention to the other view, then MLP (as CroCo/DUSt3R).
    ``x``: B x N1 x dim (this view), ``y``: B x N2 x dim (other view) -> B x N1 x dim."""

    def __init__(self, dim: int, heads: int, mlp_ratio: float) -> None:
        super().__init__()
        self.norm1, self.self_attn = nn.LayerNorm(dim), Attention(dim, heads)
        self.norm_q, self.norm_y, self.cross_attn = nn.LayerNorm(dim), nn.LayerNorm(dim), Attention(dim, heads)
        self.norm2, self.mlp = nn.LayerNorm(dim), mlp(dim, mlp_ratio)

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        x = x + self.self_attn(self.norm1(x))
        x = x + self.cross_attn(self.norm_q(x), self.norm_y(y))
        return x + self.mlp(self.norm2(x))


class LinearPts3dHead(nn.Module):
    """Tokens B x N x dim on a ``gh x gw`` grid -> raw B x 4 x H x W (H = gh*p, W = gw*p) via a
    linear layer to ``4 * p * p`` channels per token and a pixel shuffle."""

    def __init__(self, dim: int, patch: int, out_channels: int = 4) -> None:
        super().__init__()
        self.patch = patch
        self.proj = nn.Linear(dim, out_channels * patch * patch)

    def forward(self, tokens: torch.Tensor, grid: tuple[int, int]) -> torch.Tensor:
        b, n, _ = tokens.shape
        gh, gw = grid
        feat = self.proj(tokens).transpose(1, 2).reshape(b, -1, gh, gw)
        return F.pixel_shuffle(feat, self.patch)


def postprocess(raw: torch.Tensor) -> dict[str, torch.Tensor]:
    """Raw head output B x 4 x H x W -> ``pts3d`` B x H x W x 3 (depth_mode 'exp':
    ``d/|d| * expm1(|d|)``) and ``conf`` B x H x W (conf_mode 'exp': ``1 + exp(c)``)."""
    fmap = raw.permute(0, 2, 3, 1)
    xyz = fmap[..., :3]
    d = xyz.norm(dim=-1, keepdim=True).clamp(min=1e-8)
    pts = xyz / d * torch.expm1(d)
    conf = 1.0 + fmap[..., 3].exp()
    return {"pts3d": pts, "conf": conf}


class PairNet(nn.Module):
    """Two-view pointmap regressor. ``forward(img1, img2)`` with images B x 3 x H x W in [-1, 1]
    (same size) returns ``(res1, res2)``: ``res1["pts3d"]`` B x H x W x 3 (view 1's points, view 1's
    frame), ``res2["pts3d_in_other_view"]`` B x H x W x 3 (view 2's points, also view 1's frame),
    and ``conf`` B x H x W (> 1) for each."""

    def __init__(self, config: ModelConfig) -> None:
        super().__init__()
        c = self.config = config
        self.patch_embed = PatchEmbed(c.patch_size, c.enc_dim)
        self.enc_blocks = nn.ModuleList(EncoderBlock(c.enc_dim, c.enc_heads, c.mlp_ratio) for _ in range(c.enc_depth))
        self.enc_norm = nn.LayerNorm(c.enc_dim)
        self.dec_embed = nn.Linear(c.enc_dim, c.dec_dim)
        self.dec_blocks1 = nn.ModuleList(DecoderBlock(c.dec_dim, c.dec_heads, c.mlp_ratio) for _ in range(c.dec_depth))
        self.dec_blocks2 = nn.ModuleList(DecoderBlock(c.dec_dim, c.dec_heads, c.mlp_ratio) for _ in range(c.dec_depth))
        self.dec_norm = nn.LayerNorm(c.dec_dim)
        self.head1 = LinearPts3dHead(c.dec_dim, c.patch_size)
        self.head2 = LinearPts3dHead(c.dec_dim, c.patch_size)
        self.apply(_init_weights)

    def encode(self, img: torch.Tensor) -> tuple[torch.Tensor, tuple[int, int]]:
        """B x 3 x H x W -> tokens B x N x enc_dim and the grid (H/p, W/p)."""
        x, grid = self.patch_embed(img)
        x = x + sincos_pos_embed_2d(*grid, x.shape[-1], device=x.device, dtype=x.dtype)
        for blk in self.enc_blocks:
            x = blk(x)
        return self.enc_norm(x), grid

    def decode(self, f1: torch.Tensor, f2: torch.Tensor, grid: tuple[int, int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Encoder tokens of both views (B x N x enc_dim) -> decoder tokens (B x N x dec_dim)."""
        pos = sincos_pos_embed_2d(*grid, self.config.dec_dim, device=f1.device, dtype=f1.dtype)
        x1, x2 = self.dec_embed(f1) + pos, self.dec_embed(f2) + pos
        for blk1, blk2 in zip(self.dec_blocks1, self.dec_blocks2):
            x1, x2 = blk1(x1, x2), blk2(x2, x1)
        return self.dec_norm(x1), self.dec_norm(x2)

    def forward(self, img1: torch.Tensor, img2: torch.Tensor) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        if img1.shape != img2.shape:
            raise ValueError(f"both views must have one shape, got {tuple(img1.shape)} and {tuple(img2.shape)}")
        b = img1.shape[0]
        feats, grid = self.encode(torch.cat([img1, img2], dim=0))  # siamese: one pass for both
        d1, d2 = self.decode(feats[:b], feats[b:], grid)
        res1 = postprocess(self.head1(d1, grid))
        res2 = postprocess(self.head2(d2, grid))
        return res1, {"pts3d_in_other_view": res2["pts3d"], "conf": res2["conf"]}


def _init_weights(m: nn.Module) -> None:
    if isinstance(m, nn.Linear):
        nn.init.trunc_normal_(m.weight, std=0.02)
        if m.bias is not None:
            nn.init.zeros_(m.bias)
    elif isinstance(m, nn.LayerNorm):
        nn.init.ones_(m.weight)
        nn.init.zeros_(m.bias)
    elif isinstance(m, nn.Conv2d):
        w = m.weight.data
        nn.init.xavier_uniform_(w.view(w.shape[0], -1))
        if m.bias is not None:
            nn.init.zeros_(m.bias)


def build_model(size: str | ModelConfig = "tiny", seed: int = 0) -> PairNet:
    """A freshly initialised :class:`PairNet`, its weights a function of ``seed`` only (the
    global torch RNG is forked, so the caller's RNG state is left unchanged)."""
    config = size if isinstance(size, ModelConfig) else get_config(size)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        return PairNet(config)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


__all__ = ["CONFIGS", "ModelConfig", "PairNet", "build_model", "count_parameters", "get_config",
           "postprocess", "sincos_pos_embed_2d"]
