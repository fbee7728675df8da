"""Generative heads over action chunks: flow matching and DDPM/DDIM diffusion.

Flow matching follows the paper: x_s = A + s (z - A), the net regresses the velocity z - A,
and sampling integrates by Euler from z at s = 1 back to s = 0.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from pipeline.core import device as dev

TIME_SCALE = 1000.0  # flow time s in [0, 1] is embedded as s * 1000, like diffusion steps


class FlowHead(nn.Module):
    def __init__(self, net: nn.Module, sample_steps: int = 5):
        super().__init__()
        self.net = net
        self.sample_steps = sample_steps

    def loss(self, a: torch.Tensor, cond: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        z = dev.randn(a.shape, generator, a.device)
        s = dev.rand(a.shape[0], generator, a.device)
        xs = a + s[:, None, None] * (z - a)
        return F.mse_loss(self.net(xs, s * TIME_SCALE, cond), z - a)

    @torch.no_grad()
    def sample(
        self,
        cond: torch.Tensor,
        shape: tuple[int, int],
        generator: torch.Generator | None = None,
        steps: int | None = None,
    ) -> torch.Tensor:
        k = steps or self.sample_steps
        x = dev.randn((cond.shape[0], *shape), generator, cond.device)
        for i in range(k):
            s = torch.full((cond.shape[0],), 1.0 - i / k, device=cond.device)
            x = x - (1.0 / k) * self.net(x, s * TIME_SCALE, cond)
        return x


def cosine_alpha_bar(n: int, max_beta: float = 0.999) -> torch.Tensor:
    """Cumulative alphas of the squared-cosine schedule (Nichol & Dhariwal), betas capped."""
    f = lambda t: math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    betas = torch.tensor([min(1 - f((i + 1) / n) / f(i / n), max_beta) for i in range(n)], dtype=torch.float64)
    return torch.cumprod(1 - betas, 0).float()


class DiffusionHead(nn.Module):
    """DDPM over action chunks; the net predicts the noise (`epsilon`) or the clean chunk
    (`sample`), and sampling runs DDIM (eta = 0) or ancestral DDPM from either."""

    def __init__(
        self,
        net: nn.Module,
        train_steps: int = 100,
        sample_steps: int = 10,
        sampler: str = "ddim",
        prediction: str = "epsilon",
        clip_sample: bool = True,
    ):
        super().__init__()
        if sampler not in ("ddim", "ddpm"):
            raise ValueError(f"sampler must be 'ddim' or 'ddpm', got {sampler!r}")
        if prediction not in ("epsilon", "sample"):
            raise ValueError(f"prediction must be 'epsilon' or 'sample', got {prediction!r}")
        if not 1 <= sample_steps <= train_steps:
            raise ValueError(f"sample_steps must be in [1, {train_steps}], got {sample_steps}")
        self.net = net
        self.train_steps = train_steps
        self.sample_steps = sample_steps
        self.sampler = sampler
        self.prediction = prediction
        self.clip_sample = clip_sample
        self.register_buffer("alpha_bar", cosine_alpha_bar(train_steps), persistent=False)

    def loss(self, a: torch.Tensor, cond: torch.Tensor, generator: torch.Generator | None = None) -> torch.Tensor:
        eps = dev.randn(a.shape, generator, a.device)
        t = dev.randint(self.train_steps, (a.shape[0],), generator, a.device)
        ab = self.alpha_bar[t][:, None, None]
        xt = ab.sqrt() * a + (1 - ab).sqrt() * eps
        return F.mse_loss(self.net(xt, t.float(), cond), eps if self.prediction == "epsilon" else a)

    def timesteps(self, steps: int) -> list[int]:
        stride = self.train_steps / steps
        return [int(round(self.train_steps - 1 - i * stride)) for i in range(steps)]

    @torch.no_grad()
    def sample(
        self,
        cond: torch.Tensor,
        shape: tuple[int, int],
        generator: torch.Generator | None = None,
        steps: int | None = None,
    ) -> torch.Tensor:
        k = steps or self.sample_steps
        b = cond.shape[0]
        x = dev.randn((b, *shape), generator, cond.device)
        if self.sampler == "ddpm":
            k = self.train_steps
        ts = self.timesteps(k)
        for i, t in enumerate(ts):
            prev = ts[i + 1] if i + 1 < len(ts) else -1
            ab = self.alpha_bar[t]
            ab_prev = self.alpha_bar[prev] if prev >= 0 else torch.tensor(1.0, device=cond.device)
            out = self.net(x, torch.full((b,), float(t), device=cond.device), cond)
            x0 = (x - (1 - ab).sqrt() * out) / ab.sqrt() if self.prediction == "epsilon" else out
            if self.clip_sample:
                x0 = x0.clamp(-1, 1)
            if self.sampler == "ddim":
                eps = (x - ab.sqrt() * x0) / (1 - ab).sqrt()
                x = ab_prev.sqrt() * x0 + (1 - ab_prev).sqrt() * eps
            else:
                beta = 1 - ab / ab_prev
                mean = (ab_prev.sqrt() * beta / (1 - ab)) * x0 + ((1 - beta).sqrt() * (1 - ab_prev) / (1 - ab)) * x
                if prev >= 0:
                    var = beta * (1 - ab_prev) / (1 - ab)
                    x = mean + var.clamp_min(1e-20).sqrt() * dev.randn(x.shape, generator, x.device)
                else:
                    x = mean
        return x
