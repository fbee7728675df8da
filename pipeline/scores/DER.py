"""DER: multivariate deep evidential regression of A_t | O_t with a Normal-Inverse-Wishart
head (Meinert & Lavin), with the true dimension p = H * Da (the official code's trap is a
wrong p). Psi is diagonal. Predictive: Student-t with nu - p + 1 dof, scale
Psi (kappa + 1) / (kappa (nu - p + 1)). Score = the trace of the epistemic covariance:
`epistemic: nu` (the authors' code, default) tr(Psi) / (nu (nu - p - 1)), i.e. the aleatoric
covariance over nu; `epistemic: kappa` (Meinert & Lavin's NIW posterior of the mean)
tr(Psi) / (kappa (nu - p - 1)).

Known limitation, measured on the default profile's can-flow embeddings: the evidence head
extrapolates, so shifted observations get *more* evidence (kappa higher: per-call AUROC of
kappa, OOD after the bump vs ID, 0.57-0.61 for reg 0.01-1 and three input scalings) and a
smaller tr(Psi). With `kappa` the score is inverted (per-call AUROC 0.42), with `nu` it is
uninformative (0.51); logpZO reaches 0.88 on the same calls. Nothing in the likelihood ties
evidence to data density, and no OOD data exists to train it; see docs/DESIGN.md.

The body uses tanh: with SiLU the evidence outputs grow linearly off the training manifold,
so shifted inputs looked *more* certain (AUROC 0.31 on the synthetic contract vs 0.88 with tanh)."""

from __future__ import annotations

import math
from typing import Literal

import torch
import torch.nn.functional as F
from pydantic import Field
from torch import nn

from pipeline.scores.base import ScoreMethod, Standardizer, TrainedConfig, flat_actions, mlp, train_loop


class DERConfig(TrainedConfig):
    hidden: int = Field(ge=1)
    reg: float = Field(ge=0, description="weight of the evidence regularizer")
    activation: Literal["tanh", "silu"]
    epistemic: Literal["nu", "kappa"] = Field(
        description="divisor of the epistemic trace: nu (the authors') or kappa (NIW posterior of the mean)"
    )


class NIWHead(nn.Module):
    def __init__(self, din: int, p: int, hidden: int, act: str = "silu"):
        super().__init__()
        self.p = p
        self.body = mlp(din, hidden, hidden, 2, act=nn.Tanh if act == "tanh" else nn.SiLU)
        self.out = nn.Linear(hidden, 2 * p + 2)

    def forward(self, x):
        h = self.out(torch.nn.functional.silu(self.body(x)))
        p = self.p
        mu = h[:, :p]
        psi = F.softplus(h[:, p : 2 * p]) + 1e-4
        kappa = F.softplus(h[:, 2 * p]) + 1e-3
        nu = p + 1.0 + F.softplus(h[:, 2 * p + 1]) + 1e-3  # nu > p + 1: finite epistemic covariance
        return mu, psi, kappa, nu


def niw_nll(y, mu, psi, kappa, nu, reg: float) -> torch.Tensor:
    p = y.shape[1]
    dof = nu - p + 1
    scale = psi * ((kappa + 1) / (kappa * dof))[:, None]
    maha = (((y - mu) ** 2) / scale).sum(-1)
    logp = (
        torch.lgamma((dof + p) / 2)
        - torch.lgamma(dof / 2)
        - 0.5 * p * torch.log(dof * math.pi)
        - 0.5 * torch.log(scale).sum(-1)
        - 0.5 * (dof + p) * torch.log1p(maha / dof)
    )
    evidence = 2 * kappa + nu
    return (-logp + reg * (y - mu).abs().mean(-1) * evidence / p).mean()


class DER(ScoreMethod):
    name = "DER"
    family = "second-order"
    Config = DERConfig
    uses = "obs"  # trained on (O, A); the epistemic score is a function of O

    def _build(self) -> None:
        self.nets["head"] = NIWHead(self.dims[0], self.dims[1] * self.dims[2], self.cfg.hidden, self.cfg.activation)

    def _fit(self, obs, actions) -> None:
        scaler = Standardizer().fit(obs)
        self.state["scaler"] = scaler.state()
        self.build()
        x = self.tensor(scaler(obs))
        y = self.tensor(flat_actions(actions))
        head, reg = self.nets["head"], self.cfg.reg
        self.state["loss"] = train_loop(
            head.parameters(),
            lambda idx, gen: niw_nll(y[idx], *head(x[idx]), reg),
            len(x),
            self.cfg,
            self.seed,
        )[-1]

    def _score(self, obs, actions, **_):
        x = self.tensor(Standardizer.from_state(self.state["scaler"])(obs))
        mu, psi, kappa, nu = self.nets["head"](x)
        p = psi.shape[1]
        divisor = nu if self.cfg.epistemic == "nu" else kappa
        return (psi.sum(-1) / (divisor * (nu - p - 1))).cpu().numpy()
