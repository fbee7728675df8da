"""RND-OE (FIPER): random network distillation on the policy's observation embedding O_t only.
A frozen random target MLP and a deeper predictor MLP, both orthogonally initialised (gain
sqrt 2, zero biases) with LeakyReLU; the predictor learns the target on the demos' O_t, and the
score is the L2 norm of their difference (not squared): large where O_t is unlike the demos.
Trained as FIPER's code does: AdamW, a cosine learning rate down to `min_lr`, and early stopping
on held-out demo calls (the best held-out epoch is kept). FIPER's sizes are target
D-1024-2048-4096-512 and predictor D-1024-2048-4096-2048-1024-512 (the paper profile); the
default profile's are smaller to fit the CPU budget."""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
from pydantic import Field
from torch import nn

from pipeline.scores.base import ScoreMethod, TrainedConfig, TrainingDiverged


class RND_OEConfig(TrainedConfig):
    target: list[int] = Field(
        min_length=1, description="hidden widths of the frozen target MLP (FIPER: 1024, 2048, 4096)"
    )
    predictor: list[int] = Field(
        min_length=1, description="hidden widths of the predictor MLP (FIPER: 1024, 2048, 4096, 2048, 1024)"
    )
    out_dim: int = Field(ge=1, description="output width of both nets (FIPER: 512)")
    weight_decay: float = Field(ge=0, description="AdamW weight decay (FIPER: 1e-5)")
    min_lr: float = Field(ge=0, description="the cosine schedule's final learning rate (FIPER: 1e-6)")
    holdout: float = Field(gt=0, lt=1, description="share of demo calls held out for early stopping")
    patience: int = Field(ge=1, description="epochs without a better held-out loss before training stops")


def orthogonal_mlp(din: int, hidden: list[int], dout: int) -> nn.Sequential:
    """Linear layers with LeakyReLU between them, orthogonal weights (gain sqrt 2), zero biases."""
    dims = [din, *hidden, dout]
    mods: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(dims[:-1], dims[1:])):
        layer = nn.Linear(a, b)
        nn.init.orthogonal_(layer.weight, gain=math.sqrt(2.0))
        nn.init.zeros_(layer.bias)
        mods.append(layer)
        if i < len(dims) - 2:
            mods.append(nn.LeakyReLU())
    return nn.Sequential(*mods)


class RND_OE(ScoreMethod):
    name = "RND_OE"
    family = "one-class"
    Config = RND_OEConfig
    uses = "obs"

    def _build(self) -> None:
        torch.manual_seed(self.seed + 7)  # the target is defined by its seed
        self.nets["target"] = orthogonal_mlp(self.dims[0], self.cfg.target, self.cfg.out_dim)
        self.nets["predictor"] = orthogonal_mlp(self.dims[0], self.cfg.predictor, self.cfg.out_dim)

    def _distance(self, x: torch.Tensor) -> torch.Tensor:
        return torch.linalg.vector_norm(self.nets["predictor"](x) - self.nets["target"](x), dim=-1)

    def _fit(self, obs, actions) -> None:
        self.build()
        for p in self.nets["target"].parameters():
            p.requires_grad_(False)
        x = self.tensor(np.asarray(obs, np.float32))
        gen = torch.Generator().manual_seed(self.seed)
        perm = torch.randperm(len(x), generator=gen)
        n_val = max(1, int(round(self.cfg.holdout * len(x))))
        val, train = perm[:n_val], perm[n_val:]
        if len(train) == 0:
            train = val
        history, best = self._train(x, train, val, gen)
        self.state.update(epochs_run=len(history), best_epoch=best, val_loss=history[best - 1], val_calls=n_val)

    def _train(self, x: torch.Tensor, train: torch.Tensor, val: torch.Tensor, gen: torch.Generator):
        cfg, pred = self.cfg, self.nets["predictor"]
        opt = torch.optim.AdamW(pred.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, foreach=True)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=cfg.epochs, eta_min=cfg.min_lr)
        history, best, best_state, waited = [], 0, copy.deepcopy(pred.state_dict()), 0
        for epoch in range(cfg.epochs):
            pred.train()
            order = train[torch.randperm(len(train), generator=gen)]
            for i in range(0, len(order), cfg.batch_size):
                loss = self._distance(x[order[i : i + cfg.batch_size]]).pow(2).mean()
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
            sched.step()
            pred.eval()
            with torch.no_grad():
                v = float(self._distance(x[val]).pow(2).mean())
            if not math.isfinite(v):
                raise TrainingDiverged(f"training diverged: the held-out loss is {v} in epoch {epoch + 1}; lower lr")
            history.append(v)
            if best == 0 or v < history[best - 1]:
                best, best_state, waited = epoch + 1, copy.deepcopy(pred.state_dict()), 0
            else:
                waited += 1
                if waited >= cfg.patience:
                    break
        pred.load_state_dict(best_state)
        return history, best

    def _score(self, obs, actions, **_):
        return self._distance(self.tensor(np.asarray(obs, np.float32))).cpu().numpy()
