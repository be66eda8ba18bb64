"""Prediction: boxes in each sample's ground frame G, as arrays (no file formats here).

``sgv3d predict`` (``cli/sgv3d_predict.py``) turns these into KITTI label files or shards.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
import torch

from sgv3d_det.data.augment import resize_matrix, warp
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.model.lift import check_sees_ground


@dataclass
class Prediction:
    """boxes (N, 7) float64 (x, y, z, l, w, h, yaw) in G, geometric centre; scores (N,);
    categories: N canonical lower-case names."""

    boxes: np.ndarray
    scores: np.ndarray
    categories: list[str]


@dataclass
class PredictedSample:
    """A shard row's identity, image and calibration with its prediction."""

    sample_id: str
    camera_id: str
    image: np.ndarray
    K: np.ndarray
    cam_from_ground: np.ndarray
    prediction: Prediction


def _check_shape(value, name: str, shape: tuple) -> np.ndarray:
    arr = np.asarray(value)
    if arr.ndim != len(shape) or any(s != -1 and s != a for s, a in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {tuple(arr.shape)}")
    return arr


def _inputs(model, images, Ks, Ts) -> dict:
    dst = model.input_hw
    device = next(model.parameters()).device
    warped, mats = [], []
    for img, K, T in zip(images, Ks, Ts):
        check_sees_ground(K, T, img.shape[1], img.shape[0])
        A = resize_matrix(img.shape[:2], dst)
        warped.append(torch.from_numpy(warp(img, A, dst)).permute(2, 0, 1).float() / 255.0)  # (3, h, w)
        mats.append(A)
    stacked = {name: torch.as_tensor(np.stack(arrs), dtype=torch.float32, device=device)
               for name, arrs in (("K", Ks), ("cam_from_ground", Ts), ("input_from_image", mats))}
    return {"image": torch.stack(warped).to(device), **stacked}  # image (B, 3, h, w)


@torch.no_grad()
def predict_batch(model, images, Ks, Ts, score_threshold: float | None = None) -> list[Prediction]:
    """Predictions for lists of images (H, W, 3) uint8 RGB, K (3, 3), cam_from_ground (4, 4)."""
    was_training = model.training
    model.eval()
    try:
        dets = model.decode(model(**_inputs(model, images, Ks, Ts)), score_threshold)
    finally:
        model.train(was_training)
    classes = model.classes
    return [Prediction(d.boxes.double().cpu().numpy(), d.scores.double().cpu().numpy(),
                       [classes[int(i)] for i in d.labels]) for d in dets]


def predict_image(model, image, K, cam_from_ground, score_threshold: float | None = None) -> Prediction:
    """One image (H, W, 3) uint8 RGB with K (3, 3) and cam_from_ground (4, 4) -> Prediction.

    Any image size works: it is resized to the model's input with the resize folded
    into the geometry. Raises CalibrationError when no pixel can see the ground.
    """
    image = _check_shape(image, "image", (-1, -1, 3))
    if image.dtype != np.uint8:
        raise ValueError(f"image must be uint8 RGB, got {image.dtype}")
    K = _check_shape(K, "K", (3, 3)).astype(np.float64)
    T = _check_shape(cam_from_ground, "cam_from_ground", (4, 4)).astype(np.float64)
    return predict_batch(model, [image], [K], [T], score_threshold)[0]


def predict_shards(model, shards, score_threshold: float | None = None, batch_size: int = 4) -> Iterator[PredictedSample]:
    """Predict every row of the shard sets ``shards`` (in order), ``batch_size`` at a time."""
    reader = ShardReader(shards)
    for start in range(0, len(reader), batch_size):
        rows = [reader[n] for n in range(start, min(start + batch_size, len(reader)))]
        preds = predict_batch(model, [r.image for r in rows], [r.K for r in rows], [r.cam_from_ground for r in rows],
                              score_threshold)
        for row, pred in zip(rows, preds):
            yield PredictedSample(row.sample_id, row.camera_id, row.image, row.K, row.cam_from_ground, pred)
