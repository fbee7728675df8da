"""Action-chunk entropy (ACE, after FIPER): how spread the B chunks that a generative policy
samples at one call are. A policy sure of what to do draws nearly the same chunk B times; a
confused one draws chunks that disagree, or fall into several modes.

The estimate is a kernel (resubstitution) entropy per chunk step, averaged over the H steps:

    ACE = -(1/H) sum_h (1/B) sum_i log( (1/B) sum_j exp(-|a_h^i - a_h^j|^2 / (2 Da sigma^2)) )

with |.|^2 / Da the mean squared difference over the Da action dims, in the policy's
normalized [-1, 1] action space, and sigma the kernel bandwidth per dim (scores.ACE.bandwidth).
The kernel's normalizing constant is dropped, so ACE lies in [0, log B]: 0 when all B chunks
are identical, log B when every pair is far apart compared with sigma. A fixed bandwidth (not
a median rule such as STAC's) keeps the score absolute: a median rule would rescale every
batch to the same spread. FIPER's own estimator may differ in detail (docs/DESIGN.md)."""

from __future__ import annotations

import numpy as np


def chunk_entropy(samples: np.ndarray, bandwidth: float) -> float:
    """ACE of one call's B sampled chunks [B, H, Da] (normalized units)."""
    x = np.asarray(samples, dtype=np.float64)
    if x.ndim != 3 or len(x) < 2:
        raise ValueError(f"ACE needs B >= 2 sampled chunks [B, H, Da], got shape {x.shape}")
    if not bandwidth > 0:
        raise ValueError(f"the ACE bandwidth must be > 0, got {bandwidth}")
    d2 = ((x[:, None] - x[None]) ** 2).mean(-1)  # [B, B, H]: mean over action dims
    density = np.exp(-d2 / (2.0 * bandwidth**2)).mean(1)  # [B, H]; the self term keeps it >= 1/B
    return float(-np.log(density).mean())
