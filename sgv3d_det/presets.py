"""Named presets: ``tiny`` (CPU and CI), ``r50`` and ``r101`` (the paper's settings).

Each preset is a function returning a fresh :class:`~sgv3d_det.config.DetectorConfig`;
change fields with :func:`dataclasses.replace`.

>>> cfg = tiny()
>>> cfg.bev.shape, cfg.image.height, cfg.image.width
((104, 96), 352, 640)
"""
from __future__ import annotations

from sgv3d_det.config import (
    Augment, BevGrid, DetectorConfig, EfficientNetLite0Backbone, HeadConfig, HeightBins,
    ImageSize, ResNetBackbone, TrainConfig,
)

# The paper's BEV range (BEVHeight's Rope3D / DAIR-V2X-I configs).
_PAPER_X = (0.0, 102.4)
_PAPER_Y = (-51.2, 51.2)


def tiny() -> DetectorConfig:
    """CPU preset: pretrained EfficientNet-Lite0, 352x640 input, 0.8 m BEV cells.

    The BEV range is the paper's shortened to x in [0, 83.2] m, y in [-38.4, 38.4] m
    (104 x 96 cells; the BEV encoder costs as much as the backbone otherwise). One image
    per step at 352x640 (a 640x360 frame at nearly full size; stride 16 leaves far cars
    only a few feature pixels): on 16 synthetic 640x360 frames, 60 epochs reach Car BEV
    AP 91.7 (3D 84.0) in about 14 minutes on two CPU cores, against 89.1 with x up to
    76.8 m, 80.1 at 320x576 and 78.9 with two images per step (docs/benchmarks.md,
    Detector). Image-view augmentation is mild (scale +-3 %, rotation +-2 deg, crop
    jitter; no flip, which confused headings).
    """
    return DetectorConfig(
        image=ImageSize(height=352, width=640),
        backbone=EfficientNetLite0Backbone(pretrained=True),
        fpn_channels=96,
        context_channels=48,
        height_bins=HeightBins(min_m=-0.5, max_m=3.5, num=16),
        bev=BevGrid(x_min_m=0.0, x_max_m=83.2, y_min_m=-38.4, y_max_m=38.4, cell_m=0.8),
        bev_channels=48,
        head=HeadConfig(channels=48, regression_weight=0.5),
        augment=Augment(scale_min=0.97, scale_max=1.03, rotate_deg=2.0, flip=False, crop_jitter_px=8),
        train=TrainConfig(epochs=60, batch_size=1, lr=1e-3),
        preset="tiny",
    )


def _paper(depth: int) -> DetectorConfig:
    return DetectorConfig(
        image=ImageSize(height=864, width=1536),
        backbone=ResNetBackbone(depth=depth),
        fpn_channels=256,
        context_channels=80,
        height_bins=HeightBins(min_m=-1.0, max_m=4.0, num=90),
        bev=BevGrid(x_min_m=_PAPER_X[0], x_max_m=_PAPER_X[1], y_min_m=_PAPER_Y[0],
                    y_max_m=_PAPER_Y[1], cell_m=0.4),
        bev_channels=128,
        head=HeadConfig(channels=64),
        augment=Augment(scale_min=0.9, scale_max=1.1, rotate_deg=5.4, flip=True, crop_jitter_px=32),
        train=TrainConfig(epochs=100, batch_size=2, lr=2e-4),
        preset=f"r{depth}",
    )


def r50() -> DetectorConfig:
    """The paper's ResNet-50 setting: 864x1536 input, BEV x in [0, 102.4], y in [-51.2, 51.2] m."""
    return _paper(50)


def r101() -> DetectorConfig:
    """The paper's ResNet-101 setting (as :func:`r50` with a deeper backbone)."""
    return _paper(101)


#: Preset name (as given on the command line) -> builder.
PRESETS = {"tiny": tiny, "r50": r50, "r101": r101}
