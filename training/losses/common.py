"""Shared helpers of the losses. Notation: B batch, H x W pixels."""

from __future__ import annotations

import torch


def transform_points(T: torch.Tensor, pts: torch.Tensor) -> torch.Tensor:
    """Apply B x 4 x 4 rigid transforms to B x H x W x 3 (or B x N x 3) points."""
    R, t = T[:, :3, :3], T[:, :3, 3]
    shape = pts.shape
    flat = pts.reshape(shape[0], -1, 3)
    return (torch.einsum("bij,bnj->bni", R, flat) + t[:, None, :]).reshape(shape)


def invert_pose(T: torch.Tensor) -> torch.Tensor:
    """Inverse of B x 4 x 4 rigid transforms ``[R t; 0 1]`` -> ``[R^T -R^T t; 0 1]``."""
    R, t = T[:, :3, :3], T[:, :3, 3:]
    out = torch.zeros_like(T)
    out[:, :3, :3] = R.transpose(1, 2)
    out[:, :3, 3:] = -R.transpose(1, 2) @ t
    out[:, 3, 3] = 1.0
    return out


def masked_mean_per_sample(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Per-sample mean of ``x`` (B x ...) over ``mask`` (same shape): B; 0 where a sample has no
    valid element (the graph is kept, so such a sample simply contributes no gradient)."""
    m = mask.flatten(1)
    s = torch.where(m, x.flatten(1), torch.zeros_like(x.flatten(1))).sum(1)
    return s / m.sum(1).clamp(min=1)


def view_sums(x: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-sample sum of ``x`` (B x ...) over ``mask`` (same shape) and the count of masked
    elements: ``(sum B, count B)``, the two halves of a mean that can be taken per sample or
    pooled over the batch (:func:`reduce_parts`)."""
    m = mask.flatten(1)
    s = torch.where(m, x.flatten(1), torch.zeros_like(x.flatten(1))).sum(1)
    return s, m.sum(1).to(s.dtype)


REDUCTIONS = ("per_sample", "pooled")


def reduce_parts(sums: torch.Tensor, counts: torch.Tensor, mode: str,
                 flags: torch.Tensor | None = None) -> torch.Tensor:
    """Means of a term made of ``G`` groups (e.g. the two views), from per-sample ``sums`` and
    ``counts`` (G x B each).

    - ``per_sample``: B, the sum over the groups of each sample's own mean (0 where a sample has
      no element in a group);
    - ``pooled``: a scalar, the sum over the groups of the mean over every element of the
      samples with ``flags`` (B, default all): the references' ``mean()`` over all valid pixels
      or matches of the batch."""
    if mode == "per_sample":
        return (sums / counts.clamp(min=1)).sum(0)
    if mode != "pooled":
        raise ValueError(f"unknown reduction {mode!r} ({', '.join(REDUCTIONS)})")
    f = torch.ones(sums.shape[1], device=sums.device) if flags is None else flags.to(sums.device, sums.dtype)
    return ((sums * f).sum(1) / (counts * f).sum(1).clamp(min=1)).sum()


def sample_flags(view: dict, key: str, batch: int, device) -> torch.Tensor:
    """The per-sample supervision flag ``view["supervise"][key]`` as a B float tensor (all ones
    when the batch carries no flags)."""
    flags = view.get("supervise", {}).get(key) if isinstance(view.get("supervise"), dict) else None
    if flags is None:
        return torch.ones(batch, device=device)
    return torch.as_tensor(flags, device=device).float().reshape(batch)


def sample_generator(view: dict, b: int, salt: int) -> torch.Generator:
    """A CPU torch generator for sample ``b``'s random choices inside a loss, seeded by the
    loader's per-sample ``rng_seed`` (so the choices do not depend on how the batch is split over
    processes) and a per-loss ``salt``."""
    seeds = view.get("rng_seed")
    base = int(seeds[b]) if seeds is not None else b
    g = torch.Generator()
    g.manual_seed((base * 1_000_003 + salt) % (2**63 - 1))
    return g
