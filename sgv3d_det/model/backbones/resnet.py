"""ResNet-18/34/50/101 with torchvision's parameter names (``conv1``, ``layer1.0.bn2`` ...).

A torchvision ``resnet50-*.pth`` state dict loads with :func:`load_torchvision_weights`.
Batch-norm statistics are frozen (detection practice for small batches): BN layers stay
in eval mode while their affine parameters train. ``forward`` returns the stride-16
(``layer3``) and stride-32 (``layer4``) maps.
"""
from __future__ import annotations

import torch
from torch import nn

from sgv3d_det.model.backbones.frozen_bn import FrozenBatchNormModule
from sgv3d_det.model.state_dict import load_strict

_LAYERS = {18: ("basic", (2, 2, 2, 2)), 34: ("basic", (3, 4, 6, 3)),
           50: ("bottleneck", (3, 4, 6, 3)), 101: ("bottleneck", (3, 4, 23, 3))}


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, in_ch: int, ch: int, stride: int = 1, downsample: nn.Module | None = None):
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, ch, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(ch)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(ch, ch, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(ch)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(out)) + identity)


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, in_ch: int, ch: int, stride: int = 1, downsample: nn.Module | None = None):
        super().__init__()
        self.conv1 = nn.Conv2d(in_ch, ch, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(ch)
        self.conv2 = nn.Conv2d(ch, ch, 3, stride, 1, bias=False)  # torchvision v1.5: stride in 3x3
        self.bn2 = nn.BatchNorm2d(ch)
        self.conv3 = nn.Conv2d(ch, ch * 4, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(ch * 4)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        identity = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        return self.relu(self.bn3(self.conv3(out)) + identity)


class ResNet(FrozenBatchNormModule):
    """ResNet trunk; ``out_channels`` = (stride-16 channels, stride-32 channels).

    Input (B, 3, H, W) normalised with ImageNet mean/std; output two maps of shape
    (B, C16, H/16, W/16) and (B, C32, H/32, W/32).
    """

    def __init__(self, depth: int):
        super().__init__()
        if depth not in _LAYERS:
            raise ValueError(f"ResNet depth must be one of {sorted(_LAYERS)}, got {depth}")
        kind, counts = _LAYERS[depth]
        self.depth = depth
        block = BasicBlock if kind == "basic" else Bottleneck
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        self._in = 64
        self.layer1 = self._make_layer(block, 64, counts[0], 1)
        self.layer2 = self._make_layer(block, 128, counts[1], 2)
        self.layer3 = self._make_layer(block, 256, counts[2], 2)
        self.layer4 = self._make_layer(block, 512, counts[3], 2)
        self.out_channels = (256 * block.expansion, 512 * block.expansion)
        self.mean = (0.485, 0.456, 0.406)
        self.std = (0.229, 0.224, 0.225)
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def _make_layer(self, block, ch: int, count: int, stride: int) -> nn.Sequential:
        down = None
        if stride != 1 or self._in != ch * block.expansion:
            down = nn.Sequential(nn.Conv2d(self._in, ch * block.expansion, 1, stride, bias=False),
                                 nn.BatchNorm2d(ch * block.expansion))
        layers = [block(self._in, ch, stride, down)]
        self._in = ch * block.expansion
        layers += [block(self._in, ch) for _ in range(count - 1)]
        return nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        c16 = self.layer3(self.layer2(self.layer1(x)))
        return c16, self.layer4(c16)


class WeightsError(ValueError):
    """A weight file that cannot be read or does not fit the ResNet it is loaded into."""


def load_torchvision_weights(model: ResNet, path) -> None:
    """Load a torchvision ResNet state dict (``resnet50-0676ba61.pth`` ...) strictly.

    The classifier ``fc.*`` is ignored; every other key must match name and shape (batch
    norm's ``num_batches_tracked`` may be absent, as in older torchvision files). Raises
    :class:`WeightsError` naming the file and what does not fit (e.g. a ResNet-18 file for
    a ResNet-50).
    """
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unpickling failure means "not a weight file"
        raise WeightsError(f"{path} is not a readable torchvision state dict: {exc}") from None
    if not isinstance(state, dict):
        raise WeightsError(f"{path} holds a {type(state).__name__}, not a state dict")
    state = {k: v for k, v in state.items() if not k.startswith("fc.")}
    load_strict(model, state, f"{path} does not fit a torchvision ResNet-{model.depth}", WeightsError,
                optional_suffixes=("num_batches_tracked",))
