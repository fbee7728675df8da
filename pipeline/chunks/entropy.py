"""Action-chunk entropy (ACE), as FIPER's released code computes it: how spread the B chunks
that a generative policy samples at one call are, measured on the end effector's path.

For each of the B chunks, the end effector's positions along the chunk: the cumulative sum of
the position deltas (delta actions) or the positions themselves (absolute actions), over the
task's position dims (pipeline/sim/tasks.py). At each chunk step h the B positions fall into
a grid of cells whose size per dim is `fraction` (FIPER: 0.03) times that dim's range over
the pooled reference paths (a dim of zero range takes the largest range); the grid starts
1 % of the call's own range below its minimum. ACE is the Shannon entropy of the cell counts
in bits, averaged over the H steps: 0 when all B chunks share every cell, log2 B at most.

Pure functions: arrays in, numbers out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

GRID_MARGIN = 0.01  # the grid starts this share of the call's range below its minimum


def position_paths(chunks: np.ndarray, dims: Sequence[int], delta: bool) -> np.ndarray:
    """[..., H, Da] chunks in env units -> [..., H, P] end-effector positions along each chunk,
    relative to where it starts for delta actions."""
    x = np.asarray(chunks, dtype=np.float64)[..., list(dims)]
    return np.cumsum(x, axis=-2) if delta else x


def path_ranges(paths: np.ndarray) -> np.ndarray:
    """Per position dim, max - min over every chunk and step of `paths` [..., H, P]."""
    x = np.asarray(paths, dtype=np.float64)
    flat = x.reshape(-1, x.shape[-1])
    return flat.max(0) - flat.min(0)


def cell_sizes(ranges: Sequence[float], fraction: float) -> np.ndarray:
    """The grid's cell size per dim: `fraction` x the dim's range; a dim of zero range takes the
    largest range (and 1 if every range is zero: then every path is one point)."""
    if not 0 < fraction:
        raise ValueError(f"the ACE cell fraction must be > 0, got {fraction}")
    r = np.asarray(ranges, dtype=np.float64)
    largest = float(r.max()) if r.size else 0.0
    r = np.where(r > 0, r, largest if largest > 0 else 1.0)
    return fraction * r


def binned_entropy(paths: np.ndarray, cells: np.ndarray) -> float:
    """ACE in bits of one call's B paths [B, H, P] on a grid of cell sizes `cells` [P]."""
    x = np.asarray(paths, dtype=np.float64)
    cells = np.asarray(cells, dtype=np.float64)
    if x.ndim != 3 or len(x) < 2:
        raise ValueError(f"ACE needs B >= 2 sampled paths [B, H, P], got shape {x.shape}")
    if cells.shape != (x.shape[-1],) or not (cells > 0).all():
        raise ValueError(f"ACE needs one positive cell size per position dim ({x.shape[-1]}), got {cells}")
    low = x.min(axis=(0, 1))
    origin = low - GRID_MARGIN * (x.max(axis=(0, 1)) - low)
    index = np.floor((x - origin) / cells).astype(np.int64)  # [B, H, P]
    bits = []
    for h in range(x.shape[1]):
        _, counts = np.unique(index[:, h], axis=0, return_counts=True)
        p = counts / len(x)
        bits.append(float(-(p * np.log2(p)).sum()))
    return float(np.mean(bits))


def path_reference(chunks: np.ndarray, dims: Sequence[int], delta: bool) -> dict:
    """What ACE's grid is sized from, JSON-able: the position dims, whether they are deltas, and
    each dim's range over the paths of reference chunks [N, H, Da] in env units (the policy's
    demo action windows: train-policy saves it with the policy)."""
    ranges = path_ranges(position_paths(chunks, dims, delta))
    return {"dims": [int(d) for d in dims], "delta": bool(delta), "range": [float(r) for r in ranges]}


@dataclass(frozen=True)
class PathGrid:
    """What ACE bins a call's chunks on: the position dims, whether they are deltas, and the
    cell size per dim."""

    dims: tuple[int, ...]
    delta: bool
    cells: tuple[float, ...]

    @classmethod
    def sized(cls, reference: dict, fraction: float) -> PathGrid:
        """The grid of `fraction` x each dim's range in `reference` (`path_reference`)."""
        cells = cell_sizes(reference["range"], fraction)
        return cls(tuple(int(d) for d in reference["dims"]), bool(reference["delta"]), tuple(map(float, cells)))

    def entropy(self, chunks: np.ndarray) -> float:
        """ACE in bits of one call's B chunks [B, H, Da] in env units."""
        return binned_entropy(position_paths(chunks, self.dims, self.delta), np.asarray(self.cells))
