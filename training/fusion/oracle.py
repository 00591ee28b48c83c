"""A stand-in for the two-view network that answers from the ground truth, in the model output
contract of ``docs/training.md``. It measures what the multi-view pipeline itself (alignment,
ID association, fusion, body fitting) loses when the pairwise predictions are perfect: the
"oracle" column of the evaluation, and the fixture of the pipeline tests.

Images are identified by the view dicts' ``instance`` names. Pixels without ground-truth depth
get confidence 1 (weight 0 in the alignment). Instance queries come in a pair-dependent order
(a seeded permutation) with rejected no-object queries in between, as a real head's would.
"""

from __future__ import annotations

import numpy as np
import torch

from training.fusion.geometry import invert_rigid, transform, unproject


class OracleModel(torch.nn.Module):
    """Ground truth per image (N images, H x W): ``depth`` (N,H,W) planar, ``K`` (N,3,3),
    ``cam2world`` (N,4,4), ``inst`` (N,H,W) person IDs, ``body`` (N,H,W) bool, ``dp`` (N,H,W,3)
    template coordinates; ``queries`` instance queries per pair (>= persons in any pair)."""

    def __init__(self, names: list[str], depth: np.ndarray, K: np.ndarray, cam2world: np.ndarray,
                 inst: np.ndarray, body: np.ndarray, dp: np.ndarray, queries: int = 8, conf: float = 5.0) -> None:
        super().__init__()
        self.index = {n: k for k, n in enumerate(names)}
        self.depth, self.K, self.cam2world = np.asarray(depth), np.asarray(K), np.asarray(cam2world)
        self.inst, self.body, self.dp = np.asarray(inst), np.asarray(body, bool), np.asarray(dp)
        self.queries, self.conf = queries, conf

    def _conf(self, k: int) -> np.ndarray:
        return np.where(self.depth[k] > 0, self.conf, 1.0)

    def forward(self, view1: dict, view2: dict) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        p1 = {k: [] for k in ("pts3d", "conf", "densepose", "body_logit", "inst_logits", "inst_masks")}
        p2 = {k: [] for k in ("pts3d_in_other_view", "conf", "densepose", "body_logit")}
        h, w = self.depth.shape[1:]
        for a, b in zip(view1["instance"], view2["instance"]):
            i, j = self.index[a], self.index[b]
            to_i = invert_rigid(self.cam2world[i]) @ self.cam2world[j]
            p1["pts3d"].append(unproject(self.depth[i], self.K[i]))
            p2["pts3d_in_other_view"].append(transform(to_i, unproject(self.depth[j], self.K[j])))
            for out, k in ((p1, i), (p2, j)):
                out["conf"].append(self._conf(k))
                out["densepose"].append(np.where(self.body[k][..., None], self.dp[k], 0.0))
                out["body_logit"].append(np.where(self.body[k], 8.0, -8.0))
            pids = sorted((set(np.unique(self.inst[i]).tolist()) | set(np.unique(self.inst[j]).tolist())) - {0})
            if len(pids) > self.queries:
                raise ValueError(f"OracleModel: {len(pids)} persons in a pair but {self.queries} queries")
            slots = np.random.default_rng([i, j]).permutation(self.queries)
            logits = np.tile([-8.0, 8.0], (self.queries, 1))
            masks = np.full((self.queries, 2, h, w), -8.0)
            for slot, pid in zip(slots, pids):
                logits[slot] = [8.0, -8.0]
                masks[slot, 0] = np.where(self.inst[i] == pid, 8.0, -8.0)
                masks[slot, 1] = np.where(self.inst[j] == pid, 8.0, -8.0)
            p1["inst_logits"].append(logits)
            p1["inst_masks"].append(masks)
        return ({k: torch.tensor(np.stack(v), dtype=torch.float32) for k, v in p1.items()},
                {k: torch.tensor(np.stack(v), dtype=torch.float32) for k, v in p2.items()})
