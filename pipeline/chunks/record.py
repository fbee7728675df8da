"""The one place a call's chunk statistics are computed: STAC's divergence against the
previous call and the call's ACE, from the B chunks in env units. The rollouts, the external
source and the streaming scores all use these float operations, so an online score equals the
recorded one bit for bit."""

from __future__ import annotations

import numpy as np

from pipeline.chunks.entropy import PathGrid
from pipeline.chunks.mmd import STAC_UNITS, stac_divergence


def to_normalized(env_chunks: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Env-unit chunks in the policy's [-1, 1] action space: the float32 operations of the
    policy's min-max normalizer ((x - centre) / half-range)."""
    low, high = np.asarray(low, np.float32), np.asarray(high, np.float32)
    return ((np.asarray(env_chunks, np.float32) - (high + low) / 2) / ((high - low) / 2)).astype(np.float32)


class ChunkStats:
    """STAC's divergence and ACE of each call of one episode, in call order."""

    def __init__(self, units: str, executed: int, grid: PathGrid, low: np.ndarray, high: np.ndarray):
        if units not in STAC_UNITS:
            raise ValueError(f"STAC units must be one of {STAC_UNITS}, got {units!r}")
        self.units, self.executed, self.grid = units, executed, grid
        self.low, self.high = np.asarray(low, np.float32), np.asarray(high, np.float32)
        self.prev: np.ndarray | None = None

    def step(self, env_batch: np.ndarray) -> tuple[np.float32, np.float32]:
        """(STAC divergence, ACE) of a call's B chunks [B, H, Da] in env units."""
        env_batch = np.asarray(env_batch, np.float32)
        compared = env_batch if self.units == "env" else to_normalized(env_batch, self.low, self.high)
        stac = np.float32(stac_divergence(self.prev, compared, self.executed))
        self.prev = compared
        return stac, np.float32(self.grid.entropy(env_batch))
