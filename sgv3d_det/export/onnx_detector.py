"""An exported detector run by onnxruntime, with the notebook API of a checkpoint.

``Detector.from_onnx(path)`` gives an :class:`OnnxDetector`: ``predict(image, K,
cam_from_ground)`` resizes the image to the graph's input size (folding the resize into
K), runs the graph and decodes its head outputs with the head's own decoding
(:func:`~sgv3d_det.model.head.decode_head_outputs`, with the settings and BEV grid in the
file's metadata), exactly as :func:`sgv3d_det.predict.predict_image` does for a checkpoint.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from sgv3d_det.config import BevGrid, HeadConfig, ImageSize
from sgv3d_det.export.extra import onnxruntime
from sgv3d_det.export.graph import INPUT_NAMES, OUTPUT_NAMES
from sgv3d_det.export.onnx_export import (
    METADATA_BEV, METADATA_FORMAT, METADATA_HEAD, METADATA_IMAGE_SIZE, ONNX_FORMAT, size_text,
)
from sgv3d_det.model.detector import DetectorOutput
from sgv3d_det.model.head import Detections, decode_head_outputs
from sgv3d_det.predict import predict_image


class OnnxModelError(ValueError):
    """A file that is not a usable ``sgv3d export-onnx`` model, or inputs it cannot take."""


def _settings(cls, text: str):
    """A frozen config dataclass from its JSON metadata (lists back to tuples)."""
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in json.loads(text).items()})


class OnnxDetector:
    """An ``sgv3d export-onnx`` file in an onnxruntime CPU session.

    Attributes:
        path: the ONNX file.
        input_hw: (H, W) of the graph's image input.
        head_config: the head's decoding settings (classes, score threshold, top-k, NMS).
        bev: the BEV grid of the head outputs.
        session: the ``onnxruntime.InferenceSession``.
    """

    def __init__(self, path, threads: int | None = None):
        ort = onnxruntime()
        self.path = Path(path)
        options = ort.SessionOptions()
        if threads is not None:
            options.intra_op_num_threads = threads
            options.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(str(self.path), options, providers=["CPUExecutionProvider"])
        except Exception as err:  # noqa: BLE001 - onnxruntime raises its own types for any unreadable file
            raise OnnxModelError(f"{self.path} is not a readable ONNX model: {err}") from None
        meta = self.session.get_modelmeta().custom_metadata_map
        if meta.get(METADATA_FORMAT) != ONNX_FORMAT:
            raise OnnxModelError(f"{self.path} was not written by `sgv3d export-onnx` (metadata "
                                 f"{METADATA_FORMAT}={meta.get(METADATA_FORMAT)!r}, expected {ONNX_FORMAT!r})")
        try:
            height, width = (int(v) for v in meta[METADATA_IMAGE_SIZE].split("x"))
            self.head_config = _settings(HeadConfig, meta[METADATA_HEAD])
            self.bev = _settings(BevGrid, meta[METADATA_BEV])
        except (KeyError, TypeError, ValueError) as err:
            raise OnnxModelError(f"{self.path}: metadata this version cannot read ({err}); export it again") from None
        self.input_hw = (height, width)

    @property
    def classes(self) -> tuple[str, ...]:
        """Head classes (decoded labels index into these)."""
        return self.head_config.classes

    def __call__(self, image: np.ndarray, K: np.ndarray, cam_from_ground: np.ndarray) -> DetectorOutput:
        """Head outputs (as torch tensors) of image (B, 3, H, W) float32 in [0, 1] at the
        exported size, K (B, 3, 3) of that image and cam_from_ground (B, 4, 4)."""
        if image.ndim != 4 or image.shape[1] != 3 or tuple(image.shape[2:]) != self.input_hw:
            got = f"{image.shape[2]}x{image.shape[3]}" if image.ndim == 4 else f"shape {tuple(image.shape)}"
            raise OnnxModelError(f"{self.path} was exported for {size_text(ImageSize(*self.input_hw))} (HxW) input "
                                 f"images, got {got}: "
                                 f"resize the image (predict() does) or export again with --image-size")
        feed = {"image": image, "K": K, "cam_from_ground": cam_from_ground}
        feed = {name: np.ascontiguousarray(feed[name], dtype=np.float32) for name in INPUT_NAMES}
        heatmap, regression = self.session.run(list(OUTPUT_NAMES), feed)
        return DetectorOutput({"heatmap": torch.from_numpy(heatmap), "regression": torch.from_numpy(regression)},
                              None, None)

    def decode(self, out: DetectorOutput, score_threshold: float | None = None) -> list[Detections]:
        """Per image: boxes (N, 7) in G, scores, labels; the same decoding as ``Detector.decode``."""
        return decode_head_outputs(out.head["heatmap"], out.head["regression"], self.bev, self.head_config,
                                   score_threshold)

    def predict(self, image: np.ndarray, K, cam_from_ground, score_threshold: float | None = None):
        """Detect objects in one image; see :func:`sgv3d_det.predict.predict_image`."""
        return predict_image(self, image, K, cam_from_ground, score_threshold)
