"""A flow-matching velocity net on observation features, shared by logpZO, logpO and CFM.

Convention (paper): x_s = x0 + s (z - x0), z ~ N(0, I), the net regresses z - x0.
`arch: mlp` (ours) is an MLP on standardized O_t; `arch: unet` (the authors') is their UNet
over standardized O_t zero-padded into rows (pipeline/scores/unets.py): the flow then lives
on the padded vector, padding included, as in their code.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import torch
from pydantic import Field
from torch import nn

from pipeline.core import device as dev
from pipeline.scores.base import ScoreMethod, Standardizer, TrainedConfig, mlp, train_loop
from pipeline.scores.unets import ObsUNet, ObsUNetConfig, pad_obs


class FlowConfig(TrainedConfig):
    arch: Literal["mlp", "unet"] = Field(description="the velocity net: mlp (ours) or unet (the authors')")
    hidden: int = Field(ge=1, description="arch mlp: width")
    layers: int = Field(ge=1, description="arch mlp: hidden layers")
    unet: ObsUNetConfig = Field(description="arch unet: the UNet's sizes and O_t's row width")


class VelocityNet(nn.Module):
    def __init__(self, dim: int, hidden: int, layers: int, time_dim: int = 32):
        super().__init__()
        self.dim = dim  # the flow's state size (the UNet's is O_t padded)
        self.time_dim = time_dim
        self.net = mlp(dim + time_dim, hidden, dim, layers)

    def forward(self, x: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        half = self.time_dim // 2
        freqs = torch.exp(-torch.arange(half, dtype=torch.float32, device=x.device) * (9.0 / max(half - 1, 1)))
        arg = s[:, None] * 100.0 * freqs[None]
        return self.net(torch.cat([x, arg.sin(), arg.cos()], dim=-1))


def flow_net(dim: int, cfg: FlowConfig) -> nn.Module:
    """The velocity net `cfg.arch` names, on d_O = `dim` features; its `.dim` is the state size."""
    return VelocityNet(dim, cfg.hidden, cfg.layers) if cfg.arch == "mlp" else ObsUNet(dim, cfg.unet)


def fm_loss(
    net: nn.Module,
    x0: torch.Tensor,
    gen: torch.Generator,
    consistency: float = 0.0,
    delta: float = 0.05,
    style: str = "velocity",
) -> torch.Tensor:
    """Flow matching from x0 (s = 0) to noise z (s = 1) along x_s = x0 + s (z - x0), with s
    uniform on the whole path [0, 1]. With `consistency` > 0, a Consistency-FM term that
    straightens the learned flow:
    - `velocity` (ours): the velocity at s and at s + delta (s uniform on [0, 1 - delta], the
      later one detached) must agree; weight `consistency`;
    - `endpoint` (the authors'): the endpoints f(s) = x_s + (1 - s) v(x_s, s) predicted from s
      and from min(s + delta, 1) (detached) must agree, at the same s as the FM term, with the
      adaptive weight beta = consistency x L_FM / L_f (both detached), so the term stays a
      fixed share of the loss."""
    z = dev.randn(x0.shape, gen, x0.device)
    s = dev.rand(len(x0), gen, x0.device)
    target = z - x0
    xs = x0 + s[:, None] * target
    v = net(xs, s)
    loss = ((v - target) ** 2).sum(-1).mean()
    if consistency <= 0:
        return loss
    if style == "endpoint":
        s2 = (s + delta).clamp(max=1.0)
        x2 = x0 + s2[:, None] * target
        with torch.no_grad():
            f2 = x2 + (1 - s2)[:, None] * net(x2, s2)
        lf = ((xs + (1 - s)[:, None] * v - f2) ** 2).sum(-1).mean()
        beta = consistency * loss.item() / max(lf.item(), 1e-12)
        return loss + beta * lf
    sc = dev.rand(len(x0), gen, x0.device) * (1 - delta)
    v1 = net(x0 + sc[:, None] * target, sc)
    s2 = sc + delta
    v2 = net(x0 + s2[:, None] * target, s2).detach()
    return loss + consistency * ((v1 - v2) ** 2).sum(-1).mean()


class FlowOnObs(ScoreMethod):
    """Shared fitting for the methods built on an observation flow (logpZO, logpO, CFM)."""

    Config = FlowConfig

    def _consistency(self) -> dict:
        """The consistency term's fm_loss arguments (none: plain flow matching)."""
        return {}

    def _build(self) -> None:
        self.nets["flow"] = flow_net(self.dims[0], self.cfg)

    def _fit(self, obs, actions) -> None:
        scaler = Standardizer().fit(obs)
        self.state["scaler"] = scaler.state()
        self.build()
        net = self.nets["flow"]
        x = pad_obs(self.tensor(scaler(obs)), net.dim)
        extra = self._consistency()
        self.state["loss"] = train_loop(
            net.parameters(),
            lambda idx, gen: fm_loss(net, x[idx], gen, **extra),
            len(x),
            self.cfg,
            self.seed,
        )[-1]

    def _x(self, obs: np.ndarray) -> torch.Tensor:
        """Standardized O_t as the flow's state (zero-padded for the UNet)."""
        return pad_obs(self.tensor(Standardizer.from_state(self.state["scaler"])(obs)), self.nets["flow"].dim)
