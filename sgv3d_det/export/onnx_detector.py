"""An exported detector run by onnxruntime, with the notebook API of a checkpoint.

``Detector.from_onnx(path)`` gives an :class:`OnnxDetector`: ``predict(image, K,
cam_from_ground)`` resizes the image to the graph's input size (folding the resize into
K), runs the graph and decodes its head outputs with the detector head's own decoding
(:meth:`~sgv3d_det.model.head.CenterHead.decode`, built from the config in the file's
metadata), exactly as :func:`sgv3d_det.predict.predict_image` does for a checkpoint.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from sgv3d_det.config import DetectorConfig, config_from_dict
from sgv3d_det.export.extra import onnxruntime
from sgv3d_det.export.graph import INPUT_NAMES, OUTPUT_NAMES
from sgv3d_det.export.onnx_export import METADATA_CONFIG, METADATA_FORMAT, ONNX_FORMAT, size_text
from sgv3d_det.model.detector import DetectorOutput
from sgv3d_det.model.head import CenterHead, Detections
from sgv3d_det.predict import predict_image


class OnnxModelError(ValueError):
    """A file that is not a usable ``sgv3d export-onnx`` model, or inputs it cannot take."""


class OnnxDetector:
    """An ``sgv3d export-onnx`` file in an onnxruntime CPU session.

    Attributes:
        path: the ONNX file.
        config: the detector config stored in its metadata (input size, classes, BEV
            grid, score threshold and the other decoding settings).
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
        self.config: DetectorConfig = config_from_dict(json.loads(meta[METADATA_CONFIG]))
        # The head module is built for its decode() only; its weights are in the graph.
        self._decoder = CenterHead(self.config.bev_channels, self.config.head, self.config.bev)

    def __call__(self, image: np.ndarray, K: np.ndarray, cam_from_ground: np.ndarray) -> DetectorOutput:
        """Head outputs (as torch tensors) of image (B, 3, H, W) float32 in [0, 1] at the
        exported size, K (B, 3, 3) of that image and cam_from_ground (B, 4, 4)."""
        size = self.config.image
        if image.ndim != 4 or image.shape[1] != 3 or image.shape[2:] != (size.height, size.width):
            got = f"{image.shape[2]}x{image.shape[3]}" if image.ndim == 4 else f"shape {tuple(image.shape)}"
            raise OnnxModelError(f"{self.path} was exported for {size_text(size)} (HxW) input images, got {got}: "
                                 f"resize the image (predict() does) or export again with --image-size")
        feed = {"image": image, "K": K, "cam_from_ground": cam_from_ground}
        feed = {name: np.ascontiguousarray(feed[name], dtype=np.float32) for name in INPUT_NAMES}
        heatmap, regression = self.session.run(list(OUTPUT_NAMES), feed)
        return DetectorOutput({"heatmap": torch.from_numpy(heatmap), "regression": torch.from_numpy(regression)},
                              None, None)

    def decode(self, out: DetectorOutput, score_threshold: float | None = None) -> list[Detections]:
        """Per image: boxes (N, 7) in G, scores, labels; the same decoding as ``Detector.decode``."""
        return self._decoder.decode(out.head, score_threshold)

    def predict(self, image: np.ndarray, K, cam_from_ground, score_threshold: float | None = None):
        """Detect objects in one image; see :func:`sgv3d_det.predict.predict_image`."""
        return predict_image(self, image, K, cam_from_ground, score_threshold)
