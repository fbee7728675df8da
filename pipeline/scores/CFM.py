"""CFM: a consistency flow (velocity-consistency regularized) on O. Score = variance of the
velocity along the straight observation-to-noise path x_s = O + s (z - O): the consistency
loss makes it constant for training-like O, so a varying velocity flags unfamiliar inputs."""

from __future__ import annotations

import torch
from pydantic import Field

from pipeline.scores.flows import FlowConfig, FlowOnObs


class CFMConfig(FlowConfig):
    consistency: float = Field(ge=0, description="weight of the velocity-consistency loss")
    path_points: int = Field(ge=2, description="points on the path where the velocity is sampled")


class CFM(FlowOnObs):
    name = "CFM"
    Config = CFMConfig

    def _consistency(self) -> float:
        return self.cfg.consistency

    def _score(self, obs, actions, **_):
        x0 = self._x(obs)
        k = self.cfg.path_points
        gen = torch.Generator().manual_seed(self.seed + 2)
        # one fixed noise point for every row, so a row's score does not depend on its batch
        z = torch.randn((1, x0.shape[1]), generator=gen)
        vs = []
        for s_val in torch.linspace(0.0, 1.0, k):
            s = torch.full((len(x0),), float(s_val))
            vs.append(self.nets["flow"](x0 + s[:, None] * (z - x0), s))
        v = torch.stack(vs)  # [k, N, d]
        return v.var(dim=0).sum(-1).numpy()
