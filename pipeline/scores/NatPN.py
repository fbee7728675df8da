"""NatPN (Charpentier et al.): k-means labels on O give pseudo-classes; an encoder maps O to
a latent z, a normalizing flow (zuko MAF) models p(z) and a linear head gives class
probabilities. Training uses the Bayesian loss on the Dirichlet posterior
alpha = 1 + N p(z) softmax(W z). Score = -log p(z).

The default encoder is linear (`encoder: linear`): an MLP encoder collapsed the directions
the k-means pseudo-labels ignore, so shifted inputs landed in dense latent regions (AUROC
0.58 on the synthetic contract vs 0.96 linear). `encoder: mlp` adds the MLP on top of the
linear skip."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import torch
import zuko
from pydantic import Field
from sklearn.cluster import KMeans
from torch import nn

from pipeline.scores.base import ScoreMethod, Standardizer, TrainedConfig, mlp, train_loop


class NatPNConfig(TrainedConfig):
    latent_dim: int = Field(ge=1)
    clusters: int = Field(ge=2, description="k-means pseudo-classes (capped at N/10)")
    hidden: int = Field(ge=2)
    transforms: int = Field(ge=1, description="MAF transforms of the latent flow")
    encoder: Literal["linear", "mlp"]
    entropy_reg: float = Field(ge=0, description="weight of the Dirichlet entropy bonus")
    flow_weight: float = Field(ge=0, description="weight of the latent flow's own NLL")


class NatPNNet(nn.Module):
    """Encoder with a linear skip (so the latent keeps directions the pseudo-labels ignore,
    limiting NatPN's feature collapse), a class head and a density flow on the latent."""

    def __init__(self, din: int, latent: int, classes: int, hidden: int, transforms: int, nonlinear: bool = True):
        super().__init__()
        self.nonlinear = nonlinear
        self.linear = nn.Linear(din, latent)
        self.encoder = mlp(din, hidden, latent, 2)
        self.norm = nn.BatchNorm1d(latent, affine=False)
        self.head = nn.Linear(latent, classes)
        self.flow = zuko.flows.MAF(features=latent, transforms=transforms, hidden_features=[hidden // 2] * 2)

    def forward(self, x):
        z = self.linear(x) + (self.encoder(x) if self.nonlinear else 0.0)
        z = self.norm(z)
        return z, self.flow().log_prob(z), self.head(z)

    def density(self, z):
        return self.flow().log_prob(z)


class NatPN(ScoreMethod):
    name = "NatPN"
    family = "second-order"
    Config = NatPNConfig

    def _build(self) -> None:
        self.nets["net"] = NatPNNet(
            self.dims[0],
            self.cfg.latent_dim,
            self.state["classes"],
            self.cfg.hidden,
            self.cfg.transforms,
            self.cfg.encoder == "mlp",
        )

    def _fit(self, obs, actions) -> None:
        scaler = Standardizer().fit(obs)
        self.state["scaler"] = scaler.state()
        xs = scaler(obs)
        k = int(min(self.cfg.clusters, max(2, len(obs) // 10)))
        labels = KMeans(k, n_init=3, random_state=self.seed).fit_predict(xs)
        self.state["classes"] = k
        self.build()
        x, y = self.tensor(xs), self.tensor(labels.astype(np.int64))
        net = self.nets["net"]
        log_budget = math.log(len(obs))  # evidence scale N_H, the number of training samples
        entropy_reg, flow_weight = self.cfg.entropy_reg, self.cfg.flow_weight

        def loss(idx, gen):
            z, log_q, logits = net(x[idx])
            nll_flow = -net.density(z.detach()).mean()  # the flow fits the latent; it cannot move it
            alpha = 1.0 + torch.exp((log_q + log_budget).clamp(max=30.0))[:, None] * torch.softmax(logits, -1)
            a0 = alpha.sum(-1)
            expected_ll = torch.digamma(alpha.gather(1, y[idx][:, None]).squeeze(1)) - torch.digamma(a0)
            ent = torch.distributions.Dirichlet(alpha).entropy()
            # a small flow NLL term keeps the density well-trained where the Bayesian loss is flat
            return (-expected_ll - entropy_reg * ent).mean() + flow_weight * nll_flow

        self.state["loss"] = train_loop(net.parameters(), loss, len(x), self.cfg, self.seed)[-1]

    def _score(self, obs, actions, **_):
        x = self.tensor(Standardizer.from_state(self.state["scaler"])(obs))
        _, log_q, _ = self.nets["net"](x)
        return (-log_q).cpu().numpy()
