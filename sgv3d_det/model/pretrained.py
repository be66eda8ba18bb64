"""Pretrained backbone weights: the rule that a paper preset starts from ImageNet, or says so.

The ``r50`` / ``r101`` presets expect torchvision's ImageNet ResNet files
(``resnet50-0676ba61.pth``, ``resnet101-63fe2227.pth``; nothing is downloaded). Training
refuses to start without one (:class:`MissingWeightsError`) unless the config says it
trains from scratch (``ResNetBackbone(expects_pretrained=False)``). A given file is
checked by a strict load and its sha256 is recorded in the config, so every checkpoint
names the weights it started from.
"""
from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path

from sgv3d_det.config import DetectorConfig, ResNetBackbone
from sgv3d_det.model.backbones.resnet import ResNet, WeightsError, load_torchvision_weights


class MissingWeightsError(ValueError):
    """A backbone that expects pretrained weights was given none."""


def file_sha256(path) -> str:
    """Hex sha256 of a file (read in 1 MiB blocks)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def check_backbone_weights(spec) -> None:
    """Raise MissingWeightsError when ``spec`` expects pretrained weights and has no file."""
    if isinstance(spec, ResNetBackbone) and spec.expects_pretrained and not spec.weights_path:
        raise MissingWeightsError(
            f"the ResNet-{spec.depth} backbone of this preset starts from ImageNet weights: pass "
            f"--backbone-weights PATH (torchvision's resnet{spec.depth}-*.pth) or --from-scratch")


def with_backbone_weights(config: DetectorConfig, path) -> DetectorConfig:
    """``config`` with its ResNet backbone loading ``path`` (checked by a strict load now,
    sha256 recorded). Raises WeightsError for a file that does not fit, and for a
    backbone that is not a ResNet."""
    if not isinstance(config.backbone, ResNetBackbone):
        raise WeightsError(f"--backbone-weights is for ResNet backbones; preset {config.preset!r} has "
                           f"{type(config.backbone).__name__}")
    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"{path}: no such weight file")
    load_torchvision_weights(ResNet(config.backbone.depth), path)
    backbone = dataclasses.replace(config.backbone, weights_path=str(path.resolve()), weights_sha256=file_sha256(path))
    return dataclasses.replace(config, backbone=backbone)


def from_scratch(config: DetectorConfig) -> DetectorConfig:
    """``config`` whose backbone no longer expects pretrained weights."""
    if isinstance(config.backbone, ResNetBackbone):
        return dataclasses.replace(config, backbone=dataclasses.replace(config.backbone, expects_pretrained=False))
    return config
