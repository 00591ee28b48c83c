"""Global alignment of pairwise pointmaps into one world frame (DUSt3R's ``PointCloudOptimizer``).

Input: for every ordered image pair ``e = (i, j)`` the network's two pointmaps, both in the frame
of image ``i``'s camera (up to the pair's unknown scale), with confidences. Unknowns: per image a
planar depth map ``D_n`` (H, W), a camera pose ``cam2world_n`` and a focal length ``f_n`` (fixed
when intrinsics are known); per pair a similarity ``(s_e, R_e, t_e)`` from the pair frame to the
world. Loss (DUSt3R eq. 5, confidence-weighted L2 distances):

    sum_e sum_{n in e} mean_pixels  log(C_{e,n}) * || X_n - (s_e R_e P_{e,n} + t_e) ||

with ``X_n = R_n (D_n * rays(K_n)) + t_n`` and the gauge fixed by ``mean_e log s_e = 0`` (so the
result keeps the scale the network predicted). Initialisation as DUSt3R: a maximum spanning tree
of pair confidences places pointmaps one by one with Umeyama similarities; each image's focal
length, principal point and pose then come from the pair where it is the first view (its own
camera frame); the principal point then stays fixed while the focal length is optimised.

The world frame of the result is image 0's camera (``cam2world[0] = I``).
Notation: N images, H x W pixels, E ordered pairs.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import roma
import torch
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

from training.fusion.geometry import (
    apply_sim,
    intrinsics_from_pointmap,
    invert_rigid,
    pixel_rays,
    sim_to_matrix,
    transform,
    umeyama,
)
from training.fusion.pairs import is_connected


@dataclasses.dataclass
class PairPrediction:
    """One ordered pair's pointmaps, both in image ``i``'s camera frame.

    ``pts_i``, ``pts_j``: (H, W, 3) float; ``conf_i``, ``conf_j``: (H, W) >= 1.
    """

    i: int
    j: int
    pts_i: np.ndarray
    pts_j: np.ndarray
    conf_i: np.ndarray
    conf_j: np.ndarray


@dataclasses.dataclass
class Alignment:
    """Result of :func:`global_align` (world = image 0's camera frame).

    ``cam2world`` (N, 4, 4); ``K`` (N, 3, 3); ``depth`` (N, H, W) planar depth; ``pts3d`` (N, H, W, 3)
    world points; ``conf`` (N, H, W) the best pair confidence of each pixel; ``pair_scale`` (E,)
    the pairs' scales ``s_e``; ``loss`` the per-iteration losses.
    """

    cam2world: np.ndarray
    K: np.ndarray
    depth: np.ndarray
    pts3d: np.ndarray
    conf: np.ndarray
    pair_scale: np.ndarray
    loss: list[float]


def _check(preds: list[PairPrediction], n_images: int) -> tuple[int, int]:
    if not preds:
        raise ValueError("global_align: no pair predictions")
    h, w = preds[0].pts_i.shape[:2]
    for p in preds:
        # Non-finite network outputs get no weight (and harmless coordinates).
        for pts, conf in ((p.pts_i, p.conf_i), (p.pts_j, p.conf_j)):
            bad = ~np.isfinite(pts).all(axis=-1) | ~np.isfinite(conf)
            if bad.any():
                pts[bad] = 0.0
                conf[bad] = 1.0
        if not (0 <= p.i < n_images and 0 <= p.j < n_images):
            raise ValueError(f"global_align: pair ({p.i}, {p.j}) outside 0..{n_images - 1}")
        for a in (p.pts_i, p.pts_j):
            if a.shape != (h, w, 3):
                raise ValueError(f"global_align: pair ({p.i}, {p.j}) pointmap {a.shape}, expected {(h, w, 3)}")
    if not is_connected(n_images, [(p.i, p.j) for p in preds]):
        raise ValueError("global_align: the pairs do not connect all images")
    return h, w


def _weights(conf: np.ndarray) -> np.ndarray:
    """Per-pixel weight from a confidence >= 1 (DUSt3R's ``conf_trf='log'``)."""
    return np.log(np.maximum(np.asarray(conf, dtype=np.float64), 1.0))


def initialise(preds: list[PairPrediction], n_images: int,
               known_K: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Spanning-tree initialisation. Returns ``cam2world`` (N,4,4), ``K`` (N,3,3), ``depth`` (N,H,W)
    and per-pair similarities ``pair_sim`` (E, 4, 4) (``s R`` in the upper-left block)."""
    h, w = _check(preds, n_images)
    # Best prediction per unordered edge, scored by mean confidence of both maps (DUSt3R).
    score = np.zeros((n_images, n_images))
    best: dict[tuple[int, int], PairPrediction] = {}
    for p in preds:
        if p.i == p.j:
            continue
        s = float(np.mean(p.conf_i) * np.mean(p.conf_j))
        key = (min(p.i, p.j), max(p.i, p.j))
        if s > score[key]:
            score[key], best[key] = s, p
    world: dict[int, np.ndarray] = {}
    if n_images == 1:
        world[0] = preds[0].pts_i.astype(np.float64)
    else:
        # Maximum spanning tree = minimum spanning tree of (max + 1 - score) on existing edges.
        cost = np.where(score > 0, score.max() + 1.0 - score, 0.0)
        tree = minimum_spanning_tree(csr_matrix(cost)).toarray()
        tree = ((tree + tree.T) > 0).astype(float)
        root_edge = max(best, key=lambda k: score[k])
        p0 = best[root_edge]
        world[p0.i], world[p0.j] = p0.pts_i.astype(np.float64), p0.pts_j.astype(np.float64)
        order, parent = breadth_first_order(csr_matrix(tree), p0.i, directed=False)
        for n in order:
            if n in world:
                continue
            m = int(parent[n])  # already placed: BFS visits parents first
            p = best[(min(n, m), max(n, m))]
            own_m, own_n = (p.pts_i, p.pts_j) if p.i == m else (p.pts_j, p.pts_i)
            conf_m = p.conf_i if p.i == m else p.conf_j
            s, R, t = umeyama(own_m.reshape(-1, 3), world[m].reshape(-1, 3), _weights(conf_m).ravel() + 1e-6)
            world[n] = apply_sim(s, R, t, own_n)
    K = np.zeros((n_images, 3, 3))
    cam2world = np.zeros((n_images, 4, 4))
    depth = np.zeros((n_images, h, w))
    for n in range(n_images):
        own = [p for p in preds if p.i == n]
        if not own:
            raise ValueError(f"global_align: image {n} is never the first view of a pair")
        p = max(own, key=lambda q: float(np.mean(q.conf_i)))
        wts = _weights(p.conf_i) + 1e-6
        if known_K is not None:
            K[n] = np.asarray(known_K[n], dtype=np.float64)
        else:
            centre = ((w - 1) / 2.0, (h - 1) / 2.0)
            try:
                f, cx, cy = intrinsics_from_pointmap(p.pts_i.astype(np.float64), wts)
            except (ValueError, np.linalg.LinAlgError):  # (almost) no point in front of the camera
                f, cx, cy = float("nan"), *centre
            # A poor network can imply a negative or absurd focal length or a principal point off
            # the image: keep f in a sane range (horizontal field of view ~3..137 degrees; NaN ->
            # 60 degrees) and the principal point within the middle half of the image.
            f = float(np.clip(f, 0.2 * w, 20.0 * w)) if np.isfinite(f) else w / (2 * np.tan(np.radians(30)))
            if not (np.isfinite(cx) and np.isfinite(cy) and abs(cx - centre[0]) < w / 4 and abs(cy - centre[1]) < h / 4):
                cx, cy = centre
            K[n] = [[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]]
        s, R, t = umeyama(p.pts_i.reshape(-1, 3), world[n].reshape(-1, 3), wts.ravel())
        cam2world[n] = sim_to_matrix(1.0, R, t)
        depth[n] = np.maximum(s * p.pts_i[..., 2], 1e-3)
    pair_sim = np.zeros((len(preds), 4, 4))
    for e, p in enumerate(preds):
        src = np.concatenate([p.pts_i.reshape(-1, 3), p.pts_j.reshape(-1, 3)])
        dst = np.concatenate([world[p.i].reshape(-1, 3), world[p.j].reshape(-1, 3)])
        wts = np.concatenate([_weights(p.conf_i).ravel(), _weights(p.conf_j).ravel()]) + 1e-6
        pair_sim[e] = sim_to_matrix(*umeyama(src, dst, wts))
    # Fix the gauge: rescale the world so that the pair scales have mean log 0.
    g = float(np.exp(-np.mean(np.log(np.cbrt(np.linalg.det(pair_sim[:, :3, :3]))))))
    pair_sim[:, :3, :] *= g
    cam2world[:, :3, 3] *= g
    depth *= g
    return {"cam2world": cam2world, "K": K, "depth": depth, "pair_sim": pair_sim}


def global_align(preds: list[PairPrediction], n_images: int, known_K: np.ndarray | None = None,
                 iters: int = 300, lr: float = 0.01, num_threads: int | None = 1) -> Alignment:
    """Align all pair predictions into one frame; ``known_K`` (N, 3, 3) fixes the intrinsics.
    Runs ``iters`` Adam steps (cosine learning-rate decay from ``lr``) after :func:`initialise`.

    ``num_threads``: torch intra-op threads while optimising (restored afterwards; None leaves
    the setting alone). The per-step tensors are small, and on a shared CPU the threads' hand-offs
    cost more than they gain (10x slower with 2 threads under load, measured)."""
    previous = torch.get_num_threads()
    if num_threads is not None:
        torch.set_num_threads(num_threads)
    try:
        return _global_align(preds, n_images, known_K, iters, lr)
    finally:
        torch.set_num_threads(previous)


def _global_align(preds: list[PairPrediction], n_images: int, known_K: np.ndarray | None,
                  iters: int, lr: float) -> Alignment:
    h, w = _check(preds, n_images)
    init = initialise(preds, n_images, known_K)
    dt = torch.float32
    rays0 = torch.from_numpy(np.stack([pixel_rays(np.eye(3), h, w)]).astype(np.float32))[0]  # u, v, 1
    pp = torch.tensor(init["K"][:, :2, 2], dtype=dt)  # N x 2
    uv = rays0[..., :2]  # H x W x 2 pixel coordinates

    log_depth = torch.tensor(np.log(init["depth"]), dtype=dt, requires_grad=True)
    # One focal length per image (fx = fy) when unknown; the given fx, fy when known.
    log_focal = torch.tensor(np.log(init["K"][:, :1, 0]), dtype=dt, requires_grad=known_K is None)
    known_focal = torch.tensor(init["K"][:, [0, 1], [0, 1]], dtype=dt)
    R0 = torch.tensor(init["cam2world"][:, :3, :3], dtype=dt)
    cam_rot = torch.zeros(n_images, 3, dtype=dt, requires_grad=True)
    cam_t = torch.tensor(init["cam2world"][:, :3, 3], dtype=dt, requires_grad=True)
    sR = init["pair_sim"][:, :3, :3]
    s0 = np.cbrt(np.linalg.det(sR))
    Re0 = torch.tensor(sR / s0[:, None, None], dtype=dt)
    pair_rot = torch.zeros(len(preds), 3, dtype=dt, requires_grad=True)
    pair_t = torch.tensor(init["pair_sim"][:, :3, 3], dtype=dt, requires_grad=True)
    pair_logs = torch.tensor(np.log(s0), dtype=dt, requires_grad=True)

    P_i = torch.tensor(np.stack([p.pts_i for p in preds]), dtype=dt)
    P_j = torch.tensor(np.stack([p.pts_j for p in preds]), dtype=dt)
    W_i = torch.tensor(np.stack([_weights(p.conf_i) for p in preds]), dtype=dt)
    W_j = torch.tensor(np.stack([_weights(p.conf_j) for p in preds]), dtype=dt)
    ii = torch.tensor([p.i for p in preds])
    jj = torch.tensor([p.j for p in preds])
    ncons = 2.0 * len(preds) * h * w

    def world_points() -> torch.Tensor:
        f = known_focal if known_K is not None else log_focal.exp().expand(-1, 2)  # N x 2
        rays = torch.cat([(uv[None] - pp[:, None, None]) / f[:, None, None], torch.ones(n_images, h, w, 1)], dim=-1)
        cam = log_depth.exp()[..., None] * rays  # N x H x W x 3
        R = R0 @ roma.rotvec_to_rotmat(cam_rot)
        return torch.einsum("nij,nhwj->nhwi", R, cam) + cam_t[:, None, None]

    def loss_fn() -> torch.Tensor:
        X = world_points()
        logs = pair_logs - pair_logs.mean()
        Re = Re0 @ roma.rotvec_to_rotmat(pair_rot)
        sRe = logs.exp()[:, None, None] * Re
        A_i = torch.einsum("eij,ehwj->ehwi", sRe, P_i) + pair_t[:, None, None]
        A_j = torch.einsum("eij,ehwj->ehwi", sRe, P_j) + pair_t[:, None, None]
        d_i = (X[ii] - A_i).norm(dim=-1)
        d_j = (X[jj] - A_j).norm(dim=-1)
        return ((W_i * d_i).sum() + (W_j * d_j).sum()) / ncons

    params = [log_depth, cam_rot, cam_t, pair_rot, pair_t, pair_logs] + ([log_focal] if known_K is None else [])
    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(iters, 1), eta_min=lr * 0.01)
    losses = []
    for _ in range(iters):
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss.detach()))
    with torch.no_grad():
        R = (R0 @ roma.rotvec_to_rotmat(cam_rot)).double().numpy()
        t = cam_t.double().numpy()
        f = log_focal.exp().double().numpy()
        logs = (pair_logs - pair_logs.mean()).exp().double().numpy()
        depth = log_depth.exp().double().numpy()
    cam2world = np.tile(np.eye(4), (n_images, 1, 1))
    cam2world[:, :3, :3], cam2world[:, :3, 3] = R, t
    # Re-express everything in image 0's camera frame.
    to_ref = invert_rigid(cam2world[0])
    cam2world = np.einsum("ij,njk->nik", to_ref, cam2world)
    K = init["K"].copy()
    if known_K is None:
        K[:, 0, 0] = K[:, 1, 1] = f[:, 0]
    pts = np.stack([transform(cam2world[n], depth[n][..., None] * pixel_rays(K[n], h, w)) for n in range(n_images)])
    conf = np.ones((n_images, h, w))
    for p in preds:
        conf[p.i] = np.maximum(conf[p.i], p.conf_i)
        conf[p.j] = np.maximum(conf[p.j], p.conf_j)
    return Alignment(cam2world=cam2world, K=K, depth=depth, pts3d=pts, conf=conf, pair_scale=logs, loss=losses)
