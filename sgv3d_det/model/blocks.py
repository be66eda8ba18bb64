"""Building blocks shared by the detector's modules."""
from __future__ import annotations

import torch
from torch import nn


class ResBlock(nn.Module):
    """Residual block at constant size: relu(x + GN(conv3x3(relu(GN(conv3x3(x)))))), (B, C, h, w) -> same.

    GroupNorm with 8 groups, so ``channels`` must be a multiple of 8.
    """

    def __init__(self, channels: int):
        super().__init__()
        self.body = nn.Sequential(nn.Conv2d(channels, channels, 3, 1, 1, bias=False), nn.GroupNorm(8, channels),
                                  nn.ReLU(inplace=True), nn.Conv2d(channels, channels, 3, 1, 1, bias=False),
                                  nn.GroupNorm(8, channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(x + self.body(x))
