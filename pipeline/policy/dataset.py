"""Sliding windows over a demo store: T_O observation frames ending at t and the H actions
starting at t, padded at episode edges by repeating the first / last step."""

from __future__ import annotations

import numpy as np
import torch

from pipeline.stores.episodes import EpisodeStore


def window_indices(episode_ends: np.ndarray, obs_horizon: int, pred_horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices: obs [N, T_O] (t-T_O+1 .. t) and actions [N, H] (t .. t+H-1), clamped to
    each step's own episode."""
    ends = np.asarray(episode_ends, dtype=np.int64)
    starts = np.concatenate([[0], ends[:-1]])
    lengths = ends - starts
    t = np.arange(int(ends[-1]) if len(ends) else 0)
    ep_start = np.repeat(starts, lengths)
    ep_last = np.repeat(ends - 1, lengths)
    obs = np.maximum(t[:, None] + np.arange(-obs_horizon + 1, 1)[None], ep_start[:, None])
    act = np.minimum(t[:, None] + np.arange(pred_horizon)[None], ep_last[:, None])
    return obs, act


class DemoWindows:
    """All demo steps in memory as tensors; `batch(idx)` gathers windows."""

    def __init__(self, store: EpisodeStore, cameras: list[str], obs_horizon: int, pred_horizon: int):
        self.cameras = cameras
        self.images = {c: torch.from_numpy(store.read(f"{c}_image")) for c in cameras}
        self.proprio = torch.from_numpy(np.asarray(store.read("proprio"), dtype=np.float32))
        self.actions = np.asarray(store.read("action"), dtype=np.float32)
        obs, act = window_indices(store.episode_ends, obs_horizon, pred_horizon)
        self.obs_idx, self.act_idx = torch.from_numpy(obs), torch.from_numpy(act)

    def __len__(self) -> int:
        return len(self.obs_idx)

    def to(self, device: torch.device) -> DemoWindows:
        """Move the windows to `device` once (uint8 frames: the paper's 200 demos of a task take
        a few GB), so that batches are gathered there and no host copy stalls a GPU step."""
        self.images = {c: v.to(device) for c, v in self.images.items()}
        self.proprio, self.obs_idx, self.act_idx = (t.to(device) for t in (self.proprio, self.obs_idx, self.act_idx))
        return self

    def batch(self, idx: torch.Tensor, actions_norm: torch.Tensor):
        idx = idx.to(self.obs_idx.device)
        o = self.obs_idx[idx]
        images = {c: self.images[c][o] for c in self.cameras}
        return images, self.proprio[o], actions_norm[self.act_idx[idx]]
