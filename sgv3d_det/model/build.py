"""Keyword-only builder: a :class:`DetectorConfig` (e.g. a preset) -> :class:`Detector`."""
from __future__ import annotations

from sgv3d_det.config import TEACHER_FORCED_MIN_FG_FRACTION, DetectorConfig, EfficientNetLite0Backbone, ResNetBackbone
from sgv3d_det.model.backbones.efficientnet_lite import EfficientNetLite0
from sgv3d_det.model.backbones.resnet import ResNet, load_torchvision_weights
from sgv3d_det.model.bev_encoder import BevEncoder
from sgv3d_det.model.bsm import BSM
from sgv3d_det.model.detector import Detector
from sgv3d_det.model.fpn import FPN
from sgv3d_det.model.head import CenterHead
from sgv3d_det.model.seg_loss import SegLoss
from sgv3d_det.model.height_net import HeightNet
from sgv3d_det.model.lift import HeightLift
from sgv3d_det.model.voxel_pool import VoxelPool


def build_backbone(spec: ResNetBackbone | EfficientNetLite0Backbone, load_weights: bool = True):
    """The image encoder of ``spec``; ``load_weights=False`` skips pretrained files (e.g.
    when a checkpoint will overwrite them)."""
    if isinstance(spec, ResNetBackbone):
        model = ResNet(spec.depth)
        if spec.weights_path and load_weights:
            load_torchvision_weights(model, spec.weights_path)
        return model
    if isinstance(spec, EfficientNetLite0Backbone):
        return EfficientNetLite0(pretrained=spec.pretrained and load_weights)
    raise TypeError(f"unknown backbone config {spec!r}")


def build_detector(*, config: DetectorConfig, load_weights: bool = True) -> Detector:
    """All parts of ``config``; the BSM is omitted when ``config.bsm.enabled`` is False."""
    backbone = build_backbone(config.backbone, load_weights)
    ctx = config.context_channels
    bsm = (BSM(ctx, config.bsm.num_classes, config.bsm.fg_threshold, coarse_head=config.bsm.seg_scales == 2,
               teacher_forced=config.bsm.rule == "teacher_forced")
           if config.bsm.enabled else None)
    return Detector(
        backbone=backbone,
        fpn=FPN(backbone.out_channels, config.fpn_channels),
        height_net=HeightNet(config.fpn_channels, config.fpn_channels, ctx, config.height_bins.num),
        bsm=bsm,
        lift=HeightLift(config.height_bins.centres(), stride=16),
        voxel_pool=VoxelPool(config.bev),
        bev_encoder=BevEncoder(ctx, config.bev_channels),
        head=CenterHead(config.bev_channels, config.head, config.bev),
        input_hw=(config.image.height, config.image.width),
        seg_loss=seg_loss_of(config) if config.bsm.enabled else None,
    )


def seg_loss_of(config: DetectorConfig) -> SegLoss:
    """The segmentation loss term of ``config.bsm``."""
    b = config.bsm
    return SegLoss(num_classes=b.num_classes, kind=b.seg_loss, weight=b.seg_loss_weight, alpha=b.focal_alpha,
                   gamma=b.focal_gamma,
                   min_fg_fraction=TEACHER_FORCED_MIN_FG_FRACTION if b.rule == "teacher_forced" else 0.0)
