"""MASt3R / CroCo-style two-view decoder with RoPE2D, parameter names as CroCo's.

Names and shapes follow ``naver/croco`` ``models/blocks.py`` ``DecoderBlock`` (used by DUSt3R and
MASt3R with ``qkv_bias=True``) so MASt3R decoder weights load (:mod:`training.model.weights`):

- ``{i}.norm1``, ``{i}.attn.qkv`` (3D x D, bias), ``{i}.attn.proj``
- ``{i}.cross_attn.projq``, ``.projk``, ``.projv`` (D x D, bias), ``.proj``
- ``{i}.norm2``, ``{i}.norm_y``, ``{i}.norm3``, ``{i}.mlp.fc1`` (4D x D), ``{i}.mlp.fc2``

Positions are RoPE2D (CroCo's ``RoPE2D``, base frequency 100): half of each head's channels are
rotated by the token's row, half by its column, in self- and cross-attention.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from training.model.encoder import Mlp, SelfAttention


def token_positions(gh: int, gw: int, device=None) -> torch.Tensor:
    """(row, col) of each token of a gh x gw grid, rows first: N x 2 int64."""
    rows = torch.arange(gh, device=device).repeat_interleave(gw)
    cols = torch.arange(gw, device=device).repeat(gh)
    return torch.stack([rows, cols], dim=-1)


class RoPE2D(nn.Module):
    """2D rotary position embedding. ``forward(x, pos)``: x B x heads x N x d (d divisible by 4),
    ``pos`` N x 2 (row, col) positions, or the tables :meth:`tables` made from them (computed once
    per forward and shared by all blocks) -> x rotated. The first d/2 channels encode the row, the
    rest the column; within each half, channel pairs (j, j + d/4) rotate at ``base^(-4j/d)``."""

    def __init__(self, base: float = 100.0) -> None:
        super().__init__()
        self.base = float(base)

    def tables(self, pos: torch.Tensor, d: int, dtype=torch.float32) -> tuple[torch.Tensor, ...]:
        """(cos_row, sin_row, cos_col, sin_col), each N x d/2, for head dim ``d``."""
        if d % 4:
            raise ValueError(f"RoPE2D needs a head dim divisible by 4, got {d}")
        half = d // 2
        inv = 1.0 / (self.base ** (torch.arange(0, half, 2, device=pos.device, dtype=torch.float32) / half))
        out = []
        for axis in (0, 1):
            angle = pos[:, axis].to(torch.float32)[:, None] * inv[None, :]
            angle = torch.cat([angle, angle], dim=-1)  # N x d/2
            out += [angle.cos().to(dtype), angle.sin().to(dtype)]
        return tuple(out)

    @staticmethod
    def _rotate(x: torch.Tensor, cos: torch.Tensor, sin: torch.Tensor) -> torch.Tensor:
        h = x.shape[-1] // 2
        return x * cos + torch.cat([-x[..., h:], x[..., :h]], dim=-1) * sin

    def forward(self, x: torch.Tensor, pos) -> torch.Tensor:
        d = x.shape[-1]
        tabs = self.tables(pos, d, x.dtype) if torch.is_tensor(pos) else pos
        cy, sy, cx, sx = (t.to(x.dtype) for t in tabs)
        return torch.cat([self._rotate(x[..., : d // 2], cy, sy), self._rotate(x[..., d // 2:], cx, sx)], dim=-1)


class CrossAttention(nn.Module):
    """Queries from ``x`` (B x Nq x D), keys/values from ``y`` (B x Nk x D) with separate
    ``projq``/``projk``/``projv`` and output ``proj``; RoPE2D on queries and keys."""

    def __init__(self, dim: int, heads: int, rope: RoPE2D | None) -> None:
        super().__init__()
        if dim % heads:
            raise ValueError(f"dim {dim} is not divisible by {heads} heads")
        self.heads = heads
        self.projq, self.projk, self.projv = nn.Linear(dim, dim), nn.Linear(dim, dim), nn.Linear(dim, dim)
        self.proj = nn.Linear(dim, dim)
        self.rope = rope

    def forward(self, x: torch.Tensor, y: torch.Tensor, xpos: torch.Tensor, ypos: torch.Tensor) -> torch.Tensor:
        b, nq, d = x.shape
        nk = y.shape[1]
        h = self.heads
        q = self.projq(x).view(b, nq, h, d // h).transpose(1, 2)
        k = self.projk(y).view(b, nk, h, d // h).transpose(1, 2)
        v = self.projv(y).view(b, nk, h, d // h).transpose(1, 2)
        if self.rope is not None:
            q, k = self.rope(q, xpos), self.rope(k, ypos)
        o = F.scaled_dot_product_attention(q, k, v)
        return self.proj(o.transpose(1, 2).reshape(b, nq, d))


class DecoderBlock(nn.Module):
    """CroCo decoder block: self-attention, cross-attention to the other view, MLP (pre-norm).
    ``x`` B x N1 x D (this view), ``y`` B x N2 x D (other view) -> B x N1 x D."""

    def __init__(self, dim: int, heads: int, mlp_ratio: float, rope: RoPE2D | None) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, eps=1e-6)
        self.attn = SelfAttention(dim, heads, rope=rope)
        self.cross_attn = CrossAttention(dim, heads, rope)
        self.norm2 = nn.LayerNorm(dim, eps=1e-6)
        self.norm3 = nn.LayerNorm(dim, eps=1e-6)
        self.norm_y = nn.LayerNorm(dim, eps=1e-6)
        self.mlp = Mlp(dim, int(dim * mlp_ratio))

    def forward(self, x: torch.Tensor, y: torch.Tensor, xpos: torch.Tensor, ypos: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.norm1(x), xpos)
        x = x + self.cross_attn(self.norm2(x), self.norm_y(y), xpos, ypos)
        return x + self.mlp(self.norm3(x))
