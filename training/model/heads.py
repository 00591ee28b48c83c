"""Prediction heads on the decoder tokens.

Notation: B batch, gh x gw token grid, N = gh*gw, p patch, H = gh*p, W = gw*p, Dd decoder
width, De encoder width, Q instance queries.

- :class:`PointDescHead` (names as DUSt3R's ``LinearPts3d`` ``proj`` and MASt3R's
  ``head_local_features``): pointmap + confidence from the decoder tokens through a linear
  layer, 24-d descriptors + descriptor confidence from the concatenated encoder and decoder
  tokens through an MLP, both unfolded to pixels by a pixel shuffle.
- :class:`DensePoseHead`: a linear layer to 4 channels per pixel (3 template coordinates,
  body-mask logit), as the paper's DensePose head.
- :class:`InstanceHead`: Mask2Former-style transformer decoder whose Q queries attend to the
  decoder tokens of *both* views; per query a class (human / no-object) and one mask per view.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from training.model.encoder import Mlp


def unfold_tokens(feat: torch.Tensor, grid: tuple[int, int], scale: int) -> torch.Tensor:
    """B x N x (C*scale*scale) token features -> B x C x gh*scale x gw*scale (pixel shuffle)."""
    b = feat.shape[0]
    gh, gw = grid
    return F.pixel_shuffle(feat.transpose(1, 2).reshape(b, -1, gh, gw), scale)


def reg_dense_depth(xyz: torch.Tensor) -> torch.Tensor:
    """DUSt3R depth_mode 'exp': ``xyz / |xyz| * expm1(|xyz|)``; ... x 3 -> ... x 3."""
    d = xyz.norm(dim=-1, keepdim=True).clamp(min=1e-8)
    return xyz / d * torch.expm1(d)


DESC_CONF_MODES: dict[str, float] = {"1+exp": 1.0, "exp": 0.0}
"""Descriptor-confidence activations by name -> ``vmin`` of DUSt3R's ``('exp', vmin, inf)``:
``1+exp`` is MASt3R's default (its ``conf_mode``), ``exp`` what its metric checkpoint was
trained with (``desc_conf_mode=('exp', 0, inf)``)."""


def reg_dense_conf(x: torch.Tensor, vmin: float = 1.0) -> torch.Tensor:
    """DUSt3R conf_mode ``('exp', vmin, inf)``: ``vmin + exp(x)`` (> vmin); same shape as ``x``."""
    return vmin + x.exp()


def check_desc_conf_mode(mode: str) -> str:
    """``mode`` if it names a :data:`DESC_CONF_MODES` entry, else a ValueError naming it."""
    if mode not in DESC_CONF_MODES:
        raise ValueError(f"unknown descriptor-confidence mode {mode!r}; choose one of {', '.join(DESC_CONF_MODES)}")
    return mode


class PointDescHead(nn.Module):
    """Decoder tokens (B x N x Dd) and encoder tokens (B x N x De) -> ``pts3d`` B x H x W x 3,
    ``conf`` B x H x W (``1 + exp``), ``desc`` B x H x W x desc_dim (unit norm), ``desc_conf``
    B x H x W (activation ``desc_conf_mode``, a :data:`DESC_CONF_MODES` name)."""

    def __init__(self, enc_dim: int, dec_dim: int, patch: int, desc_dim: int, hidden_factor: float,
                 desc_conf_mode: str = "1+exp") -> None:
        super().__init__()
        self.patch, self.desc_dim = patch, desc_dim
        self.desc_conf_mode = check_desc_conf_mode(desc_conf_mode)
        self.proj = nn.Linear(dec_dim, 4 * patch * patch)
        idim = enc_dim + dec_dim
        self.head_local_features = Mlp(idim, int(hidden_factor * idim), (desc_dim + 1) * patch * patch)

    def forward(self, enc: torch.Tensor, dec: torch.Tensor, grid: tuple[int, int]) -> dict[str, torch.Tensor]:
        pts = unfold_tokens(self.proj(dec), grid, self.patch).permute(0, 2, 3, 1)  # B H W 4
        local = self.head_local_features(torch.cat([enc, dec], dim=-1))
        local = unfold_tokens(local, grid, self.patch).permute(0, 2, 3, 1)  # B H W desc+1
        pts, local = pts.float(), local.float()
        desc = F.normalize(local[..., : self.desc_dim], dim=-1)
        return {"pts3d": reg_dense_depth(pts[..., :3]), "conf": reg_dense_conf(pts[..., 3]),
                "desc": desc, "desc_conf": reg_dense_conf(local[..., self.desc_dim], DESC_CONF_MODES[self.desc_conf_mode])}


class DensePoseHead(nn.Module):
    """Decoder tokens B x N x Dd -> ``densepose`` B x H x W x 3 in [0, 1] (sigmoid) and
    ``body_logit`` B x H x W."""

    def __init__(self, dec_dim: int, patch: int) -> None:
        super().__init__()
        self.patch = patch
        self.proj = nn.Linear(dec_dim, 4 * patch * patch)

    def forward(self, dec: torch.Tensor, grid: tuple[int, int]) -> dict[str, torch.Tensor]:
        out = unfold_tokens(self.proj(dec), grid, self.patch).permute(0, 2, 3, 1).float()
        return {"densepose": torch.sigmoid(out[..., :3]), "body_logit": out[..., 3]}


def sincos_2d(pos: torch.Tensor, dim: int) -> torch.Tensor:
    """Fixed sine-cosine embedding of (row, col) positions N x 2 -> N x dim (dim % 4 == 0)."""
    quarter = dim // 4
    omega = 1.0 / (10000 ** (torch.arange(quarter, device=pos.device, dtype=torch.float32) / quarter))
    r = pos[:, :1].float() * omega
    c = pos[:, 1:].float() * omega
    return torch.cat([r.sin(), r.cos(), c.sin(), c.cos()], dim=-1)


class QueryLayer(nn.Module):
    """One Mask2Former decoder layer (post-norm): cross-attention of the queries to the memory,
    self-attention among queries, FFN. Queries B x Q x d, memory B x M x d."""

    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.cross_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.norm_cross = nn.LayerNorm(dim)
        self.self_attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.norm_self = nn.LayerNorm(dim)
        self.ffn = Mlp(dim, 4 * dim)
        self.norm_ffn = nn.LayerNorm(dim)

    def forward(self, q: torch.Tensor, qpos: torch.Tensor, mem: torch.Tensor, mpos: torch.Tensor) -> torch.Tensor:
        q = self.norm_cross(q + self.cross_attn(q + qpos, mem + mpos, mem, need_weights=False)[0])
        q = self.norm_self(q + self.self_attn(q + qpos, q + qpos, q, need_weights=False)[0])
        return self.norm_ffn(q + self.ffn(q))


class InstanceHead(nn.Module):
    """Mask2Former-style instance head over both views.

    Memory: the decoder tokens of view 1 and view 2 (B x N x Dd each), projected to width d,
    plus a 2D sine-cosine position and a learned per-view embedding, concatenated (B x 2N x d).
    Per-pixel mask features: a linear layer per token to ``mask_dim * s * s`` channels unfolded
    to an (H/p*s) x (W/p*s) map (s = p // subpatch), per view. Q learned queries go through
    ``layers`` :class:`QueryLayer`\\ s; after the initial queries and after each layer, a
    prediction is made: class logits B x Q x 2 (0 = human, 1 = no-object) and mask logits
    B x Q x 2 x H x W (dot products of per-query mask embeddings with the mask features,
    bilinearly upsampled to the image). Returns ``inst_logits``, ``inst_masks`` (last layer)
    and ``aux``: the earlier predictions, oldest first."""

    def __init__(self, dec_dim: int, patch: int, *, queries: int, dim: int, layers: int, heads: int,
                 mask_dim: int, subpatch: int) -> None:
        super().__init__()
        if patch % subpatch:
            raise ValueError(f"patch {patch} is not divisible by subpatch {subpatch}")
        self.patch, self.scale = patch, patch // subpatch
        self.dim = dim
        self.mem_proj = nn.Linear(dec_dim, dim)
        self.view_embed = nn.Embedding(2, dim)
        self.pixel_proj = nn.Linear(dec_dim, mask_dim * self.scale * self.scale)
        self.query_feat = nn.Embedding(queries, dim)
        self.query_pos = nn.Embedding(queries, dim)
        self.layers = nn.ModuleList(QueryLayer(dim, heads) for _ in range(layers))
        self.decoder_norm = nn.LayerNorm(dim)
        self.class_embed = nn.Linear(dim, 2)
        self.mask_embed = nn.Sequential(nn.Linear(dim, dim), nn.ReLU(), nn.Linear(dim, dim), nn.ReLU(),
                                        nn.Linear(dim, mask_dim))

    def predict(self, q: torch.Tensor, pix: torch.Tensor, size: tuple[int, int]) -> dict[str, torch.Tensor]:
        """Queries B x Q x d, mask features B x 2 x C x h x w -> class logits and mask logits."""
        q = self.decoder_norm(q)
        logits = self.class_embed(q)
        masks = torch.einsum("bqc,bvchw->bqvhw", self.mask_embed(q), pix)
        b, nq, v, h, w = masks.shape
        if (h, w) != size:
            masks = F.interpolate(masks.reshape(b, nq * v, h, w), size=size, mode="bilinear",
                                  align_corners=False).reshape(b, nq, v, *size)
        return {"inst_logits": logits.float(), "inst_masks": masks.float()}

    def forward(self, dec1: torch.Tensor, dec2: torch.Tensor, grid: tuple[int, int]) -> dict:
        b = dec1.shape[0]
        gh, gw = grid
        size = (gh * self.patch, gw * self.patch)
        pos = sincos_2d(torch.stack(torch.meshgrid(torch.arange(gh, device=dec1.device),
                                                   torch.arange(gw, device=dec1.device), indexing="ij"),
                                    dim=-1).reshape(-1, 2), self.dim).to(dec1.dtype)
        mem = torch.cat([self.mem_proj(dec1), self.mem_proj(dec2)], dim=1)
        mpos = torch.cat([pos + self.view_embed.weight[0], pos + self.view_embed.weight[1]], dim=0)[None]
        pix = torch.stack([unfold_tokens(self.pixel_proj(d), grid, self.scale) for d in (dec1, dec2)], dim=1)
        q = self.query_feat.weight[None].expand(b, -1, -1).to(dec1.dtype)
        qpos = self.query_pos.weight[None].expand(b, -1, -1).to(dec1.dtype)
        preds = [self.predict(q, pix, size)]
        for layer in self.layers:
            q = layer(q, qpos, mem, mpos.to(q.dtype))
            preds.append(self.predict(q, pix, size))
        return {**preds[-1], "aux": preds[:-1]}


def init_weights(m: nn.Module) -> None:
    """Truncated-normal linear layers, unit LayerNorms, Xavier patch convolutions (as CroCo)."""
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


__all__ = ["DESC_CONF_MODES", "DensePoseHead", "InstanceHead", "PointDescHead", "init_weights"]
