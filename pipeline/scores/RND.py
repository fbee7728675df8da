"""RND: a predictor trained to match a frozen random target network on (A_t, O_t), both
standardized. Score = squared prediction error."""

from __future__ import annotations

import numpy as np
import torch
from pydantic import Field

from pipeline.scores.base import ScoreMethod, Standardizer, TrainedConfig, flat_actions, mlp, train_loop


class RNDConfig(TrainedConfig):
    hidden: int = Field(ge=1)
    embed_dim: int = Field(ge=1, description="output size of the target and predictor nets")


class RND(ScoreMethod):
    name = "RND"
    family = "one-class"
    Config = RNDConfig
    uses = "both"

    def _inputs(self, obs, actions) -> np.ndarray:
        return np.concatenate([obs, flat_actions(actions)], axis=1)

    def _build(self) -> None:
        din = self.dims[0] + self.dims[1] * self.dims[2]
        h, out = self.cfg.hidden, self.cfg.embed_dim
        torch.manual_seed(self.seed + 7)  # the target is defined by its seed
        self.nets["target"] = mlp(din, h, out, 2)
        self.nets["predictor"] = mlp(din, h, out, 3)

    def _fit(self, obs, actions) -> None:
        raw = self._inputs(obs, actions)
        scaler = Standardizer().fit(raw)
        self.state["scaler"] = scaler.state()
        self.build()
        x = self.tensor(scaler(raw))
        target, pred = self.nets["target"], self.nets["predictor"]
        for p in target.parameters():
            p.requires_grad_(False)
        with torch.no_grad():
            y = target(x)
        self.state["loss"] = train_loop(
            pred.parameters(),
            lambda idx, gen: ((pred(x[idx]) - y[idx]) ** 2).sum(-1).mean(),
            len(x),
            self.cfg,
            self.seed,
        )[-1]

    def _score(self, obs, actions, **_):
        x = self.tensor(Standardizer.from_state(self.state["scaler"])(self._inputs(obs, actions)))
        return ((self.nets["predictor"](x) - self.nets["target"](x)) ** 2).sum(-1).cpu().numpy()
