"""logpZO: a flow on O alone; score = ||O + f(O, 0)||^2, the squared norm of the one-step
estimate of the noise O maps to (in-distribution, f(O, 0) ~ E[z] - O = -O, so ~0)."""

from __future__ import annotations

import numpy as np
import torch

from pipeline.scores.base import ScoreMethod, Standardizer, train_loop
from pipeline.scores.flows import VelocityNet, fm_loss


class FlowOnObs(ScoreMethod):
    """Shared fitting for methods built on an observation flow."""

    consistency = 0.0

    def _build(self) -> None:
        self.nets["flow"] = VelocityNet(self.dims[0], self.hp("hidden", 256), self.hp("layers", 3))

    def _fit(self, obs, actions) -> None:
        scaler = Standardizer().fit(obs)
        self.state["scaler"] = scaler.state()
        self._build()
        x = torch.from_numpy(scaler(obs))
        net = self.nets["flow"]
        self.state["loss"] = train_loop(
            net.parameters(),
            lambda idx, gen: fm_loss(net, x[idx], gen, self.hp("consistency", self.consistency)),
            len(x), self.hp("epochs", 50), self.hp("batch_size", 256), self.hp("lr", 1e-3), self.seed,
        )[-1]

    def _x(self, obs: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(Standardizer.from_state(self.state["scaler"])(obs))


class LogpZO(FlowOnObs):
    name = "logpZO"

    def _score(self, obs, actions, **_):
        x = self._x(obs)
        z = x + self.nets["flow"](x, torch.zeros(len(x)))
        return (z**2).sum(-1).numpy()
