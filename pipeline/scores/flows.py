"""A flow-matching velocity net on observation features, shared by logpZO, logpO and CFM.

Convention (paper): x_s = x0 + s (z - x0), z ~ N(0, I), the net regresses z - x0.
"""

from __future__ import annotations

import numpy as np
import torch
from pydantic import Field
from torch import nn

from pipeline.core import device as dev
from pipeline.scores.base import ScoreMethod, Standardizer, TrainedConfig, mlp, train_loop


class FlowConfig(TrainedConfig):
    hidden: int = Field(ge=1)
    layers: int = Field(ge=1)


class VelocityNet(nn.Module):
    def __init__(self, dim: int, hidden: int, layers: int, time_dim: int = 32):
        super().__init__()
        self.time_dim = time_dim
        self.net = mlp(dim + time_dim, hidden, dim, layers)

    def forward(self, x: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        half = self.time_dim // 2
        freqs = torch.exp(-torch.arange(half, dtype=torch.float32, device=x.device) * (9.0 / max(half - 1, 1)))
        arg = s[:, None] * 100.0 * freqs[None]
        return self.net(torch.cat([x, arg.sin(), arg.cos()], dim=-1))


def fm_loss(
    net: VelocityNet, x0: torch.Tensor, gen: torch.Generator, consistency: float = 0.0, delta: float = 0.05
) -> torch.Tensor:
    """Flow matching from x0 (s = 0) to noise z (s = 1) along x_s = x0 + s (z - x0), with s
    uniform on the whole path [0, 1]. With `consistency` > 0, the Consistency-FM term: the
    velocity at s and at s + delta (s uniform on [0, 1 - delta], the later one detached) must
    agree, which straightens the learned flow."""
    z = dev.randn(x0.shape, gen, x0.device)
    s = dev.rand(len(x0), gen, x0.device)
    target = z - x0
    v = net(x0 + s[:, None] * target, s)
    loss = ((v - target) ** 2).sum(-1).mean()
    if consistency > 0:
        sc = dev.rand(len(x0), gen, x0.device) * (1 - delta)
        v1 = net(x0 + sc[:, None] * target, sc)
        s2 = sc + delta
        v2 = net(x0 + s2[:, None] * target, s2).detach()
        loss = loss + consistency * ((v1 - v2) ** 2).sum(-1).mean()
    return loss


class FlowOnObs(ScoreMethod):
    """Shared fitting for the methods built on an observation flow (logpZO, logpO, CFM)."""

    Config = FlowConfig

    def _consistency(self) -> float:
        """Weight of the velocity-consistency term in the FM loss (0: plain flow matching)."""
        return 0.0

    def _build(self) -> None:
        self.nets["flow"] = VelocityNet(self.dims[0], self.cfg.hidden, self.cfg.layers)

    def _fit(self, obs, actions) -> None:
        scaler = Standardizer().fit(obs)
        self.state["scaler"] = scaler.state()
        self.build()
        x = self.tensor(scaler(obs))
        net = self.nets["flow"]
        weight = self._consistency()
        self.state["loss"] = train_loop(
            net.parameters(),
            lambda idx, gen: fm_loss(net, x[idx], gen, weight),
            len(x),
            self.cfg,
            self.seed,
        )[-1]

    def _x(self, obs: np.ndarray) -> torch.Tensor:
        return self.tensor(Standardizer.from_state(self.state["scaler"])(obs))
