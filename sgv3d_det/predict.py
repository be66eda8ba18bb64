"""Prediction: boxes in each sample's ground frame G, as arrays (no file formats here).

One path for both kinds of model, a :class:`~sgv3d_det.model.detector.Detector` from a
checkpoint and an :class:`~sgv3d_det.export.onnx_detector.OnnxDetector` from an ONNX
file::

    image (H, W, 3) uint8, K, cam_from_ground
      --network_inputs--> image (B, 3, h, w) float in [0, 1] at the model's input size,
                          K of that input (the resize folded in), cam_from_ground
      --head_outputs-->   heatmap (B, K_cls, Nx, Ny), regression (B, 8, Nx, Ny)
      --model.decode-->   boxes, scores, labels        (the head's decoding, shared)

``sgv3d predict`` (``cli/predictions.py``) turns these into KITTI label files or shards.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np
import torch
from torch import nn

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


def network_inputs(input_hw: tuple[int, int], images, Ks, Ts) -> dict[str, np.ndarray]:
    """The model inputs of images (H, W, 3) uint8 RGB with K (3, 3) and cam_from_ground (4, 4).

    Returns ``image`` (B, 3, h, w) float32 RGB in [0, 1], resized to ``input_hw``; ``K``
    (B, 3, 3) float32, the intrinsics of that resized input (``resize_matrix @ K``, pixel
    centres at integer coordinates); ``cam_from_ground`` (B, 4, 4) float32. Raises
    CalibrationError when a camera sees no ground.
    """
    dst = tuple(input_hw)
    warped, K_input = [], []
    for img, K, T in zip(images, Ks, Ts):
        check_sees_ground(K, T, img.shape[1], img.shape[0])
        A = resize_matrix(img.shape[:2], dst)
        warped.append(warp(img, A, dst).transpose(2, 0, 1))  # (3, h, w)
        K_input.append(A @ np.asarray(K, np.float64))
    return {"image": np.stack(warped).astype(np.float32) / np.float32(255.0),
            "K": np.stack(K_input).astype(np.float32),
            "cam_from_ground": np.stack([np.asarray(T, np.float64) for T in Ts]).astype(np.float32)}


def head_outputs(model, inputs: dict[str, np.ndarray]):
    """Run ``model`` on :func:`network_inputs` -> a DetectorOutput (eval mode, no gradients).

    A torch Detector gets the inputs on its device with ``input_from_image`` = identity
    (the resize is already in K); any other model (the ONNX one) is called with them.
    """
    if not isinstance(model, nn.Module):
        return model(**inputs)
    device = next(model.parameters()).device
    tensors = {name: torch.from_numpy(arr).to(device) for name, arr in inputs.items()}
    eye = torch.eye(3, device=device).expand(len(inputs["image"]), 3, 3)
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            return model(**tensors, input_from_image=eye)
    finally:
        model.train(was_training)


def predict_batch(model, images, Ks, Ts, score_threshold: float | None = None) -> list[Prediction]:
    """Predictions for lists of images (H, W, 3) uint8 RGB, K (3, 3), cam_from_ground (4, 4).

    ``model`` is a Detector or an OnnxDetector (both give ``input_hw``, ``classes`` and
    ``decode``); ``score_threshold`` defaults to the model's.
    """
    out = head_outputs(model, network_inputs(model.input_hw, images, Ks, Ts))
    dets = model.decode(out, score_threshold)
    classes = model.classes
    return [Prediction(d.boxes.double().cpu().numpy(), d.scores.double().cpu().numpy(),
                       [classes[int(i)] for i in d.labels]) for d in dets]


def predict_image(model, image, K, cam_from_ground, score_threshold: float | None = None) -> Prediction:
    """One image (H, W, 3) uint8 RGB with K (3, 3) and cam_from_ground (4, 4) -> Prediction.

    Any image size works: it is resized to the model's input with the resize folded
    into K. Raises CalibrationError when no pixel can see the ground.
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
