"""BEV encoder: a small two-scale residual network, (B, C_in, Nx, Ny) -> (B, C, Nx, Ny)."""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from sgv3d_det.model.blocks import ResBlock


def _conv(cin: int, cout: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.GroupNorm(8, cout), nn.ReLU(inplace=True))


class BevEncoder(nn.Module):
    """Full-resolution stem, a stride-2 stage, upsample and fuse back to full resolution."""

    def __init__(self, in_channels: int, channels: int):
        super().__init__()
        self.stem = nn.Sequential(_conv(in_channels, channels), ResBlock(channels))
        self.down = nn.Sequential(_conv(channels, 2 * channels, 2), ResBlock(2 * channels), ResBlock(2 * channels))
        self.fuse = _conv(3 * channels, channels)

    def forward(self, bev: torch.Tensor) -> torch.Tensor:
        x = self.stem(bev)
        low = F.interpolate(self.down(x), size=x.shape[-2:], mode="bilinear", align_corners=False)
        return self.fuse(torch.cat([x, low], dim=1))
