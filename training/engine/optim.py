"""Optimiser and schedule: AdamW without weight decay on norms, biases, tokens and position
embeddings; linear warmup then cosine decay to ``min_lr_ratio``."""

from __future__ import annotations

import math

import torch

from training.config import OptimConfig

NO_DECAY_NAMES = ("cls_token", "register_tokens", "mask_token", "pos_embed", "query_feat", "query_pos",
                  "view_embed", "gamma")


def param_groups(model: torch.nn.Module, weight_decay: float) -> list[dict]:
    """Two AdamW groups of the trainable parameters: decayed (weight matrices, convolutions)
    and not decayed (1-d tensors: biases, norm weights, layer scales; tokens and embeddings)."""
    decay, no_decay = [], []
    for name, p in model.named_parameters():
        if not p.requires_grad:
            continue
        if p.ndim <= 1 or name.endswith(".bias") or any(n in name for n in NO_DECAY_NAMES):
            no_decay.append(p)
        else:
            decay.append(p)
    return [{"params": decay, "weight_decay": weight_decay}, {"params": no_decay, "weight_decay": 0.0}]


def lr_factor(step: int, *, warmup: int, total: int, min_ratio: float) -> float:
    """Multiplier of the base LR at optimiser step ``step`` (0-based): ``(step+1)/warmup`` during
    warmup, then cosine from 1 to ``min_ratio`` at ``total``."""
    if warmup > 0 and step < warmup:
        return (step + 1) / warmup
    span = max(1, total - warmup)
    t = min(1.0, (step - warmup) / span)
    return min_ratio + (1 - min_ratio) * 0.5 * (1 + math.cos(math.pi * t))


def build_optimizer(model: torch.nn.Module, optim: OptimConfig, total_steps: int):
    """``(AdamW, LambdaLR)`` of ``model``'s trainable parameters from the ``optim`` config section;
    the schedule reaches ``min_lr_ratio`` at ``total_steps``."""
    opt = torch.optim.AdamW(param_groups(model, optim.weight_decay), lr=optim.lr, betas=optim.betas)
    warmup, ratio = optim.warmup_steps, optim.min_lr_ratio
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: lr_factor(s, warmup=warmup, total=total_steps, min_ratio=ratio))
    return opt, sched
