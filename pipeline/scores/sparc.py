"""SPARC (Balasubramanian et al.): spectral arc length of the speed profile of the action
chunk; smoother motion has a shorter arc (SPARC closer to 0). Post-hoc, no training.
Score = -SPARC, so jerkier chunks score higher."""

from __future__ import annotations

import numpy as np

from pipeline.scores.base import ScoreMethod


def sparc(speed: np.ndarray, fs: float = 20.0, pad_level: int = 4, fc: float = 10.0, amp_th: float = 0.05) -> np.ndarray:
    """SPARC of each row of `speed` [N, T] (T samples at `fs` Hz). Returns [N] (<= 0)."""
    speed = np.atleast_2d(np.asarray(speed, dtype=np.float64))
    n_fft = int(2 ** (np.ceil(np.log2(speed.shape[1])) + pad_level))
    freqs = np.arange(n_fft) * fs / n_fft
    mag = np.abs(np.fft.fft(speed, n_fft, axis=1))
    mag = mag / np.maximum(mag.max(axis=1, keepdims=True), 1e-12)
    keep = freqs <= fc
    f, m = freqs[keep], mag[:, keep]
    out = np.empty(len(speed))
    for i, row in enumerate(m):
        above = np.nonzero(row >= amp_th)[0]
        last = above[-1] + 1 if above.size else 2
        fi, mi = f[:last], row[:last]
        out[i] = -np.sum(np.sqrt((np.diff(fi) / (fi[-1] - fi[0] if fi[-1] > fi[0] else 1.0)) ** 2 + np.diff(mi) ** 2))
    return out


class SPARC(ScoreMethod):
    name = "SPARC"
    uses = "action"

    def _fit(self, obs, actions) -> None:
        self.state["fit_samples"] = len(obs)  # post-hoc: nothing to learn

    def _score(self, obs, actions, **_):
        dims = self.hp("dims", [0, 1, 2])  # translational command dims: the speed profile
        speed = np.linalg.norm(actions[:, :, dims], axis=-1)
        return -sparc(speed, fs=self.hp("fs", 20.0))
