"""Person IDs made consistent across pairs (the paper's "ID correspondences using 2D overlap").

The instance head segments people per *pair*: query ``q`` of pair ``(i, j)`` is one person in both
images, but query numbers mean nothing across pairs. :func:`associate` walks the pairs, matching
each pair's detections to the scene's persons so far by the Hungarian algorithm on mask IoU in the
images they share, then fuses every person's soft masks per image by score-weighted averaging;
each pixel takes the person whose fused mask is highest (if above 0.5).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclasses.dataclass
class PairInstances:
    """Detections of one ordered pair ``(i, j)``: ``scores`` (K,) human probability, ``masks_i``
    and ``masks_j`` (K, H, W) mask probabilities in [0, 1] in image i and image j."""

    i: int
    j: int
    scores: np.ndarray
    masks_i: np.ndarray
    masks_j: np.ndarray


def from_logits(i: int, j: int, inst_logits: np.ndarray, inst_masks: np.ndarray,
                min_score: float = 0.5) -> PairInstances:
    """Model outputs of one pair -> detections: ``inst_logits`` (Q, 2) (0 = human, 1 = no-object),
    ``inst_masks`` (Q, 2, H, W) mask logits; keeps queries whose human probability >= ``min_score``."""
    logits = np.asarray(inst_logits, dtype=np.float64)
    z = logits - logits.max(axis=1, keepdims=True)
    p_human = np.exp(z[:, 0]) / np.exp(z).sum(axis=1)
    keep = p_human >= min_score
    masks = 1.0 / (1.0 + np.exp(-np.asarray(inst_masks, dtype=np.float64)[keep]))
    return PairInstances(i, j, p_human[keep], masks[:, 0], masks[:, 1])


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """IoU of two boolean masks (0 when both are empty)."""
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 0.0


@dataclasses.dataclass
class Association:
    """``labels`` (N, H, W) uint16 person IDs 1..P (0 = nobody) per image; ``assignment[e][k]`` the
    person ID given to detection k of pair e (0 if it was dropped); ``prob`` (P, N, H, W) fused
    mask probabilities."""

    labels: np.ndarray
    assignment: list[list[int]]
    prob: np.ndarray


def associate(pairs: list[PairInstances], n_images: int, image_size: tuple[int, int],
              min_iou: float = 0.3, min_pixels: int = 4) -> Association:
    """Consistent person IDs over all pairs. ``image_size`` = (H, W). A detection joins the person
    it overlaps best (IoU pooled over the images both are seen in, Hungarian per pair) when that is
    at least ``min_iou``, else starts a new person. Persons whose final masks have fewer than
    ``min_pixels`` pixels in every image are dropped; IDs are numbered by total area, largest 1."""
    h, w = image_size
    acc: list[np.ndarray] = []  # per person: N x H x W score-weighted mask sums
    wsum: list[np.ndarray] = []  # per person: N score sums
    raw_assign: list[list[int]] = []
    order = sorted(range(len(pairs)), key=lambda e: -float(np.sum(pairs[e].scores)))
    raw_assign = [[] for _ in pairs]
    for e in order:
        p = pairs[e]
        k_n = len(p.scores)
        if k_n == 0:
            continue
        views = [(p.i, p.masks_i)] if p.i == p.j else [(p.i, p.masks_i), (p.j, p.masks_j)]
        sim = np.zeros((k_n, len(acc)))
        for g in range(len(acc)):
            shared = [(m, acc[g][v] / wsum[g][v] > 0.5) for v, m in views if wsum[g][v] > 0]
            for k in range(k_n):
                # IoU pooled over the shared images (intersections and unions summed), so an
                # image where the person is absent adds only its stray pixels to the union.
                inter = sum(np.logical_and(m[k] > 0.5, gm).sum() for m, gm in shared)
                union = sum(np.logical_or(m[k] > 0.5, gm).sum() for m, gm in shared)
                sim[k, g] = inter / union if union else 0.0
        ids = [-1] * k_n
        if acc:
            rows, cols = linear_sum_assignment(-sim)
            for r, c in zip(rows, cols):
                if sim[r, c] >= min_iou:
                    ids[r] = c
        for k in range(k_n):
            if ids[k] < 0:
                acc.append(np.zeros((n_images, h, w)))
                wsum.append(np.zeros(n_images))
                ids[k] = len(acc) - 1
            for v, m in views:
                acc[ids[k]][v] += p.scores[k] * m[k]
                wsum[ids[k]][v] += p.scores[k]
        raw_assign[e] = ids
    acc, wsum, raw_assign = _merge_persons(acc, wsum, raw_assign, min_iou)
    if not acc:
        return Association(np.zeros((n_images, h, w), np.uint16), [[0] * len(p.scores) for p in pairs],
                           np.zeros((0, n_images, h, w)))
    prob = np.stack([a / np.maximum(ws, 1e-12)[:, None, None] for a, ws in zip(acc, wsum)])  # P x N x H x W
    best = prob.argmax(axis=0)
    on = prob.max(axis=0) > 0.5
    area = np.array([((best == g) & on).sum() for g in range(len(acc))])
    per_image = np.array([[((best[v] == g) & on[v]).sum() for v in range(n_images)] for g in range(len(acc))])
    kept = [g for g in np.argsort(-area, kind="stable") if per_image[g].max() >= min_pixels]
    new_id = {int(g): n + 1 for n, g in enumerate(kept)}
    labels = np.zeros((n_images, h, w), np.uint16)
    for g, pid in new_id.items():
        labels[(best == g) & on] = pid
    assignment = [[new_id.get(int(g), 0) for g in ids] for ids in raw_assign]
    return Association(labels, assignment, prob[kept] if kept else np.zeros((0, n_images, h, w)))


def _merge_persons(acc: list[np.ndarray], wsum: list[np.ndarray], assign: list[list[int]],
                   min_iou: float) -> tuple[list[np.ndarray], list[np.ndarray], list[list[int]]]:
    """Merge persons that overlap (pooled IoU >= ``min_iou`` over the images where both have a
    non-empty fused mask) and were never detected together in one pair. Needed because a person
    can first appear in two pairs that share only an image where the person is not visible."""
    together = {(a, b) for ids in assign for a in ids for b in ids if a != b}
    while True:
        masks = [a / np.maximum(w, 1e-12)[:, None, None] > 0.5 for a, w in zip(acc, wsum)]
        best, pair = min_iou, None
        for g in range(len(acc)):
            for h in range(g + 1, len(acc)):
                if (g, h) in together:
                    continue
                shared = [v for v in range(len(wsum[g])) if masks[g][v].any() and masks[h][v].any()]
                if not shared:
                    continue
                inter = sum(np.logical_and(masks[g][v], masks[h][v]).sum() for v in shared)
                union = sum(np.logical_or(masks[g][v], masks[h][v]).sum() for v in shared)
                if union and inter / union >= best:
                    best, pair = inter / union, (g, h)
        if pair is None:
            return acc, wsum, assign
        g, h = pair
        acc[g], wsum[g] = acc[g] + acc[h], wsum[g] + wsum[h]
        del acc[h], wsum[h]
        remap = {k: (g if k == h else k - (k > h)) for k in range(len(acc) + 1)}
        assign = [[remap[k] for k in ids] for ids in assign]
        together = {(remap[a], remap[b]) for a, b in together}
