"""STAC's per-call divergence (Agia et al.): MMD^2 between the unexecuted tail of the
previous batch of sampled chunks and the head of the new batch, on the overlapping steps."""

from __future__ import annotations

import numpy as np

# the units STAC compares chunks in: "env" (what the robot executes; the authors' choice) or
# "normalized" (the policy's [-1, 1] action space); params scores.STAC.units
STAC_UNITS = ("env", "normalized")


def rbf_mmd2(x: np.ndarray, y: np.ndarray) -> float:
    """Biased (V-statistic) MMD^2 with an RBF kernel k(a, b) = exp(-|a-b|^2 / beta), where
    beta = 2 median(d)^2 and d are the pairwise distances of the pooled samples off the
    diagonal (the authors' median trick). x: [n, ...], y: [m, ...]; trailing dims are flattened."""
    x = np.asarray(x, dtype=np.float64).reshape(len(x), -1)
    y = np.asarray(y, dtype=np.float64).reshape(len(y), -1)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"sample dims differ: {x.shape[1]} vs {y.shape[1]}")
    z = np.concatenate([x, y])
    sq = np.maximum(((z[:, None, :] - z[None, :, :]) ** 2).sum(-1), 0.0)
    off = np.sqrt(sq[~np.eye(len(z), dtype=bool)])
    beta = 2.0 * float(np.median(off)) ** 2 if off.size else 1.0
    if beta <= 0:
        beta = 1.0
    k = np.exp(-sq / beta)
    n = len(x)
    return float(k[:n, :n].mean() + k[n:, n:].mean() - 2 * k[:n, n:].mean())


def stac_divergence(prev_batch: np.ndarray | None, new_batch: np.ndarray, executed: int) -> float:
    """prev/new: [B, H, Da]. The previous call's steps executed..H-1 overlap the new call's
    steps 0..H-executed-1. The first call of an episode has no previous batch: 0."""
    if prev_batch is None:
        return 0.0
    horizon = new_batch.shape[1]
    if not 0 < executed < horizon:
        raise ValueError(f"executed steps must be in (0, {horizon}), got {executed}")
    return rbf_mmd2(prev_batch[:, executed:], new_batch[:, : horizon - executed])
