"""The FAIL-Detect authors' score networks (`arch: unet`): Diffusion Policy's 1-D temporal UNet.

The authors built logpZO, logpO and CFM on a UNet without conditioning over O_t zero-padded
and reshaped into rows (`row` features per row, the rows padded to a multiple the UNet can
downsample), with the flow time fed as a discrete step (s x 100, floored); RND on a UNet over
the action chunk with O_t as FiLM conditioning (scale and bias). Their sizes: down_dims
[256, 512, 1024], kernel 5, GroupNorm groups 8, a 128-wide time embedding.
"""

from __future__ import annotations

import torch
from pydantic import BaseModel, ConfigDict, Field, field_validator
from torch import nn

from pipeline.core.errors import PipelineError
from pipeline.policy.unet import ConditionalUnet1D

TIME_STEPS = 100  # the authors' UNet takes the flow time as an integer step s x 100


class UNetConfig(BaseModel):
    """A score's UNet sizes (every field required, as in every `scores.<name>` block)."""

    model_config = ConfigDict(extra="forbid")

    down_dims: list[int] = Field(min_length=1, description="channels per UNet level (the authors: 256, 512, 1024)")
    kernel_size: int = Field(ge=1, description="conv kernel (odd)")
    time_dim: int = Field(ge=2, description="width of the time-step embedding (even)")

    @field_validator("down_dims")
    @classmethod
    def _positive(cls, v: list[int]) -> list[int]:
        if any(d < 1 for d in v):
            raise ValueError(f"down_dims must be positive, got {v}")
        return v

    @field_validator("kernel_size")
    @classmethod
    def _odd(cls, v: int) -> int:
        if v % 2 == 0:
            raise ValueError(f"kernel_size must be odd, got {v}")
        return v

    @field_validator("time_dim")
    @classmethod
    def _even(cls, v: int) -> int:
        if v % 2:
            raise ValueError(f"time_dim must be even, got {v}")
        return v

    @property
    def multiple(self) -> int:
        """The sequence length must be a multiple of this (one halving per level but the last)."""
        return 2 ** (len(self.down_dims) - 1)

    def unet(self, channels: int, cond_dim: int, film_scale: bool) -> ConditionalUnet1D:
        return ConditionalUnet1D(channels, cond_dim, self.down_dims, self.kernel_size, self.time_dim, film_scale)


class ObsUNetConfig(UNetConfig):
    row: int = Field(ge=1, description="O_t's features per row of the reshaped input (the authors: 10 on can)")


def obs_layout(dim: int, row: int, multiple: int) -> tuple[int, int]:
    """(rows, padded dim) of the authors' reshape: pad O_t to a multiple of `row`, then the rows
    to a multiple of `multiple` (e.g. 274 features, row 10 -> 28 rows, 280)."""
    rows = -(-dim // row)
    rows = -(-rows // multiple) * multiple
    return rows, rows * row


def pad_obs(x: torch.Tensor, padded: int) -> torch.Tensor:
    """Zero-pad [N, d] features to [N, padded]."""
    return torch.cat([x, x.new_zeros(len(x), padded - x.shape[1])], dim=1) if padded > x.shape[1] else x


class ObsUNet(nn.Module):
    """The UNet over padded O_t [N, padded] -> [N, padded], conditioned on the time step only
    (a flow's velocity v(x, s), or DER's body at s = 0). FiLM is a bias only for the flows
    (the authors' `cond_predict_scale=False`), scale and bias for DER's body."""

    def __init__(self, dim: int, cfg: ObsUNetConfig, film_scale: bool = False):
        super().__init__()
        self.rows, self.dim = obs_layout(dim, cfg.row, cfg.multiple)
        self.row = cfg.row
        self.unet = cfg.unet(cfg.row, 0, film_scale=film_scale)

    def forward(self, x: torch.Tensor, s: torch.Tensor) -> torch.Tensor:
        t = (s * TIME_STEPS).long()
        h = self.unet(x.reshape(len(x), self.rows, self.row), t, x.new_zeros(len(x), 0))
        return h.reshape(len(x), self.dim)


class ActionUNet(nn.Module):
    """RND's net: the action chunk [N, H, Da] through the UNet, FiLM-conditioned on O_t, at time 0."""

    def __init__(self, obs_dim: int, horizon: int, action_dim: int, cfg: UNetConfig):
        super().__init__()
        if horizon % cfg.multiple:
            raise PipelineError(
                f"the UNet's {len(cfg.down_dims)} levels need a chunk length that is a multiple of "
                f"{cfg.multiple}, got H = {horizon}: use fewer down_dims"
            )
        self.unet = cfg.unet(action_dim, obs_dim, film_scale=True)

    def forward(self, actions: torch.Tensor, obs: torch.Tensor) -> torch.Tensor:
        return self.unet(actions, torch.zeros(len(actions), device=actions.device), obs)
