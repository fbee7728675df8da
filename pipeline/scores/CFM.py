"""CFM (the paper's): the curvature of the learned observation-to-noise flow. A flow f on O is
trained with the Consistency-FM objective (flow matching plus a velocity-consistency term,
pipeline/scores/flows.py), which makes the learned flow straight, i.e. its velocity constant,
where training observations lie. The score integrates the learned flow from x_0 = O (s = 0)
to s = 1 with `path_points` Euler steps and returns the empirical variance of the velocity
along that path, summed over dims: high for unfamiliar O, whose flow bends."""

from __future__ import annotations

import torch
from pydantic import Field

from pipeline.scores.flows import FlowConfig, FlowOnObs


class CFMConfig(FlowConfig):
    consistency: float = Field(ge=0, description="weight of the velocity-consistency loss")
    path_points: int = Field(ge=2, description="Euler steps along the learned flow; the velocity is sampled at each")


class CFM(FlowOnObs):
    name = "CFM"
    family = "one-class"
    Config = CFMConfig

    def _consistency(self) -> float:
        return self.cfg.consistency

    def _score(self, obs, actions, **_):
        x = self._x(obs)
        k = self.cfg.path_points
        vs = []
        for i in range(k):  # deterministic: a row's score does not depend on its batch
            s = torch.full((len(x),), i / k, device=x.device)
            v = self.nets["flow"](x, s)
            vs.append(v)
            x = x + v / k
        return torch.stack(vs).var(dim=0).sum(-1).cpu().numpy()  # [k, N, d] -> [N]
