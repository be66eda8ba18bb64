"""A tiny detector trained for one epoch (four steps) on frames of two cameras, shared by the
ONNX and prediction tests through the session fixture ``trained_tiny`` in ``tests/conftest.py``.

Input 96x160 keeps export and inference fast. A few steps leave the segmentation branch
untrained, so T_fg is set to 0.02 (every pixel passes the BSM gate and the lift carries
features; the whole BSM is still in the graph), and the large learning rate (one image
per step) gives the heatmaps a few peaks that stand clear of the rest (the comparison
tests need boxes whose scores are not ties).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sgv3d_det.config import EfficientNetLite0Backbone, ImageSize
from sgv3d_det.presets import tiny
from sgv3d_det.train.loop import train
from tests.det.fixtures import camera, make_row, random_boxes, render, write_shards

FRAME_SIZE = (320, 180)
CAMERAS = {"cam-a": dict(height_m=6.0, pitch_deg=12.0, focal=260.0),
           "cam-b": dict(height_m=8.0, pitch_deg=17.0, focal=200.0)}


@dataclass(frozen=True)
class TrainedTiny:
    shards: Path
    checkpoint: Path


def two_camera_shards(out, frames_per_camera: int = 2, seed: int = 0) -> Path:
    """A shard set of rendered frames, ``frames_per_camera`` from each camera of CAMERAS."""
    rng = np.random.default_rng(seed)
    rows = []
    for camera_id, params in CAMERAS.items():
        K, T = camera(size=FRAME_SIZE, **params)
        for n in range(frames_per_camera):
            boxes, cats = random_boxes(rng, 3, ("car", "pedestrian"))
            image, mask = render(boxes, K, T, FRAME_SIZE, seed=n)
            rows.append(make_row(f"{camera_id}-{n:02d}", image, K, T, boxes, cats, mask, camera_id=camera_id))
    return write_shards(out, rows)


def train_tiny(root) -> TrainedTiny:
    """Train the tiny preset (random backbone, 96x160 input) for one epoch on two cameras."""
    root = Path(root)
    shards = two_camera_shards(root / "shards")
    cfg = tiny()
    cfg = replace(cfg, image=ImageSize(height=96, width=160), backbone=EfficientNetLite0Backbone(pretrained=False),
                  bsm=replace(cfg.bsm, fg_threshold=0.02),
                  train=replace(cfg.train, epochs=1, batch_size=1, lr=1e-2, seed=0))
    train([shards], root / "run", cfg, progress=False, device="cpu")
    return TrainedTiny(shards, root / "run" / "checkpoints" / "last.pt")
