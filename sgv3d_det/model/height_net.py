"""HeightNet (BEVHeight): a camera-aware height-bin distribution plus context features.

As BEVDepth's DepthNet, the camera enters through an MLP whose output gates the
features channel-wise (squeeze-excitation), once for the context and once for the
height branch. Camera parameters (see :func:`camera_params`) are the intrinsics of the
network input (after augmentation) in units of the input size, the rotation of
``cam_from_ground`` and the camera height / 10 m.
"""
from __future__ import annotations

import torch
from torch import nn

from sgv3d_det.model.blocks import ResBlock

NUM_CAMERA_PARAMS = 14


def camera_params(K_input: torch.Tensor, cam_from_ground: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """(B, 14) camera descriptor from ``K_input`` (B, 3, 3) (intrinsics of the network
    input, pixels) and ``cam_from_ground`` (B, 4, 4); ``size`` = (H, W) of the input."""
    h, w = size
    intr = torch.stack([K_input[:, 0, 0] / w, K_input[:, 1, 1] / h,
                        K_input[:, 0, 2] / w, K_input[:, 1, 2] / h], dim=1)  # (B, 4)
    rot = cam_from_ground[:, :3, :3].reshape(-1, 9)  # (B, 9)
    t = cam_from_ground[:, :3, 3]
    height = -(cam_from_ground[:, :3, :3].transpose(1, 2) @ t[..., None])[:, 2]  # (B, 1)
    return torch.cat([intr, rot, height / 10.0], dim=1)


class _SE(nn.Module):
    """features * sigmoid(MLP(camera)) per channel."""

    def __init__(self, channels: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(NUM_CAMERA_PARAMS, channels), nn.ReLU(inplace=True),
                                 nn.Linear(channels, channels))

    def forward(self, x: torch.Tensor, cam: torch.Tensor) -> torch.Tensor:
        return x * torch.sigmoid(self.mlp(cam))[:, :, None, None]  # (B, C, 1, 1) gate


class HeightNet(nn.Module):
    """(B, C_in, h, w) features + (B, 14) camera -> height logits (B, D, h, w), context (B, C_ctx, h, w)."""

    def __init__(self, in_channels: int, mid_channels: int, context_channels: int, num_bins: int):
        super().__init__()
        self.reduce = nn.Sequential(nn.Conv2d(in_channels, mid_channels, 3, 1, 1, bias=False),
                                    nn.GroupNorm(8, mid_channels), nn.ReLU(inplace=True))
        self.context_se = _SE(mid_channels)
        self.height_se = _SE(mid_channels)
        self.context = nn.Conv2d(mid_channels, context_channels, 1)
        self.height = nn.Sequential(ResBlock(mid_channels), ResBlock(mid_channels),
                                    nn.Conv2d(mid_channels, num_bins, 1))

    def forward(self, x: torch.Tensor, cam: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.reduce(x)
        return self.height(self.height_se(x, cam)), self.context(self.context_se(x, cam))
