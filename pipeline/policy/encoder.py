"""Per-camera ResNet-style CNN with GroupNorm and spatial-softmax keypoints (no torchvision).

`ObsEncoder` turns T_O frames of both cameras plus proprio into O_t, the vector every score
method consumes: for each frame, [camera features..., normalized proprio], concatenated over
the T_O frames.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from pipeline.core import device as dev


def _gn(c: int) -> nn.GroupNorm:
    return nn.GroupNorm(max(1, c // 8), c)


class ResBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.c1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.n1 = _gn(cout)
        self.c2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.n2 = _gn(cout)
        self.skip = (
            nn.Identity()
            if stride == 1 and cin == cout
            else nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), _gn(cout))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.n1(self.c1(x)))
        return F.relu(self.n2(self.c2(y)) + self.skip(x))


class SpatialSoftmax(nn.Module):
    """Expected image coordinates of K learned keypoint heat maps: [B, C, H, W] -> [B, 2K]."""

    def __init__(self, cin: int, keypoints: int):
        super().__init__()
        self.proj = nn.Conv2d(cin, keypoints, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.proj(x)
        b, k, hh, ww = h.shape
        attn = torch.softmax(h.flatten(2), dim=-1).view(b, k, hh, ww)
        ys = torch.linspace(-1, 1, hh, device=x.device)
        xs = torch.linspace(-1, 1, ww, device=x.device)
        ex = (attn.sum(2) * xs).sum(-1)
        ey = (attn.sum(3) * ys).sum(-1)
        return torch.cat([ex, ey], dim=1)


class CameraEncoder(nn.Module):
    def __init__(self, channels: list[int], blocks: int, keypoints: int, feature_dim: int):
        super().__init__()
        c0 = channels[0]
        layers: list[nn.Module] = [nn.Conv2d(3, c0, 3, 2, 1, bias=False), _gn(c0), nn.ReLU()]
        cin = c0
        for i, c in enumerate(channels[1:]):
            for j in range(blocks):
                layers.append(ResBlock(cin, c, stride=2 if (j == 0 and i < 2) else 1))
                cin = c
        self.net = nn.Sequential(*layers)
        self.pool = SpatialSoftmax(cin, keypoints)
        self.out = nn.Linear(2 * keypoints, feature_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.out(self.pool(self.net(x)))


def crop_images(x: torch.Tensor, size: int, train: bool, generator: torch.Generator | None = None) -> torch.Tensor:
    """Random crop per sample in training, centre crop at eval. x: [B, C, H, W]."""
    h, w = x.shape[-2:]
    if size >= h and size >= w:
        return x
    if not train:
        top, left = (h - size) // 2, (w - size) // 2
        return x[..., top : top + size, left : left + size]
    # drawn on the CPU (the generator's device): only their values are used
    tops = torch.randint(0, h - size + 1, (x.shape[0],), generator=generator)
    lefts = torch.randint(0, w - size + 1, (x.shape[0],), generator=generator)
    return torch.stack(
        [x[i, :, t : t + size, left : left + size] for i, (t, left) in enumerate(zip(tops.tolist(), lefts.tolist()))]
    )


class ObsEncoder(nn.Module):
    def __init__(
        self,
        cameras: list[str],
        proprio_dim: int,
        obs_horizon: int,
        crop: int,
        channels: list[int],
        blocks: int,
        keypoints: int,
        feature_dim: int,
        camera_dropout: dict[str, float] | None = None,
    ):
        super().__init__()
        self.cameras = list(cameras)
        self.camera_dropout = dict(camera_dropout or {})
        self.crop = crop
        self.obs_horizon = obs_horizon
        self.proprio_dim = proprio_dim
        self.nets = nn.ModuleDict({c: CameraEncoder(channels, blocks, keypoints, feature_dim) for c in self.cameras})
        self.out_dim = obs_horizon * (len(self.cameras) * feature_dim + proprio_dim)

    def forward(
        self, images: dict[str, torch.Tensor], proprio: torch.Tensor, generator: torch.Generator | None = None
    ) -> torch.Tensor:
        """images[cam]: uint8 [B, T_O, H, W, 3]; proprio: normalized [B, T_O, P] -> [B, d_O]."""
        b, t = proprio.shape[:2]
        feats = []
        for cam in self.cameras:
            x = images[cam].reshape(b * t, *images[cam].shape[2:]).permute(0, 3, 1, 2).float() / 255.0
            x = crop_images(x, self.crop, self.training, generator)
            f = self.nets[cam](x).view(b, t, -1)
            p = self.camera_dropout.get(cam, 0.0)
            if self.training and p > 0:  # zero this camera for a random subset of the samples
                keep = (dev.rand(b, generator, f.device) >= p).to(f.dtype)
                f = f * keep[:, None, None]
            feats.append(f)
        feats.append(proprio)
        return torch.cat(feats, dim=-1).reshape(b, -1)
