"""Conditional 1-D temporal UNet (Diffusion Policy style) with FiLM conditioning.

Input is an action chunk [B, H, Da]; the condition is [flow/diffusion time embedding, O_t].
The learned scores' `arch: unet` option uses it too (without O_t, or with O_t for RND), as the
FAIL-Detect authors did.
"""

from __future__ import annotations

import math

import torch
from torch import nn


class SinusoidalEmb(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        freqs = torch.exp(-math.log(10000) * torch.arange(half, device=t.device) / max(half - 1, 1))
        arg = t.float()[:, None] * freqs[None]
        return torch.cat([arg.sin(), arg.cos()], dim=-1)


class Conv1dBlock(nn.Sequential):
    def __init__(self, cin: int, cout: int, k: int, groups: int = 8):
        super().__init__(nn.Conv1d(cin, cout, k, padding=k // 2), nn.GroupNorm(min(groups, cout), cout), nn.Mish())


class CondResBlock(nn.Module):
    """Two conv blocks with FiLM from the condition between them: scale and bias, or (with
    `film_scale=False`, Diffusion Policy's `cond_predict_scale=False`) a bias only."""

    def __init__(self, cin: int, cout: int, cond_dim: int, k: int, film_scale: bool = True):
        super().__init__()
        self.film_scale = film_scale
        self.b1 = Conv1dBlock(cin, cout, k)
        self.b2 = Conv1dBlock(cout, cout, k)
        self.film = nn.Sequential(nn.Mish(), nn.Linear(cond_dim, (2 if film_scale else 1) * cout))
        self.skip = nn.Conv1d(cin, cout, 1) if cin != cout else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        if self.film_scale:
            scale, bias = self.film(cond).unsqueeze(-1).chunk(2, dim=1)
            y = self.b1(x) * scale + bias
        else:
            y = self.b1(x) + self.film(cond).unsqueeze(-1)
        return self.b2(y) + self.skip(x)


class ConditionalUnet1D(nn.Module):
    def __init__(
        self,
        action_dim: int,
        cond_dim: int,
        down_dims: list[int],
        kernel_size: int = 5,
        time_emb_dim: int = 64,
        film_scale: bool = True,
    ):
        super().__init__()
        self.levels = len(down_dims)
        self.time = nn.Sequential(
            SinusoidalEmb(time_emb_dim),
            nn.Linear(time_emb_dim, 4 * time_emb_dim),
            nn.Mish(),
            nn.Linear(4 * time_emb_dim, time_emb_dim),
        )
        cdim = time_emb_dim + cond_dim
        dims = [action_dim, *down_dims]
        pairs = list(zip(dims[:-1], dims[1:]))
        self.down = nn.ModuleList()
        for i, (a, b) in enumerate(pairs):
            last = i == len(pairs) - 1
            self.down.append(
                nn.ModuleList(
                    [
                        CondResBlock(a, b, cdim, kernel_size, film_scale),
                        CondResBlock(b, b, cdim, kernel_size, film_scale),
                        nn.Conv1d(b, b, 3, 2, 1) if not last else nn.Identity(),
                    ]
                )
            )
        mid = down_dims[-1]
        self.mid = nn.ModuleList(
            [
                CondResBlock(mid, mid, cdim, kernel_size, film_scale),
                CondResBlock(mid, mid, cdim, kernel_size, film_scale),
            ]
        )
        self.up = nn.ModuleList()
        # every up level upsamples, undoing the len(down_dims) - 1 downsamples
        for a, b in reversed(pairs[1:]):
            self.up.append(
                nn.ModuleList(
                    [
                        CondResBlock(2 * b, a, cdim, kernel_size, film_scale),
                        CondResBlock(a, a, cdim, kernel_size, film_scale),
                        nn.ConvTranspose1d(a, a, 4, 2, 1),
                    ]
                )
            )
        self.final = nn.Sequential(
            Conv1dBlock(down_dims[0], down_dims[0], kernel_size), nn.Conv1d(down_dims[0], action_dim, 1)
        )

    def forward(self, x: torch.Tensor, t: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        """x: [B, H, Da], t: [B], cond: [B, d_O] (d_O may be 0) -> [B, H, Da]; H must be a
        multiple of 2 ** (levels - 1), the downsampling."""
        g = torch.cat([self.time(t), cond], dim=-1)
        h = x.transpose(1, 2)
        skips = []
        for r1, r2, down in self.down:
            h = r2(r1(h, g), g)
            skips.append(h)
            h = down(h)
        for r in self.mid:
            h = r(h, g)
        for r1, r2, up in self.up:
            h = torch.cat([h, skips.pop()], dim=1)
            h = up(r2(r1(h, g), g))
        return self.final(h).transpose(1, 2)
