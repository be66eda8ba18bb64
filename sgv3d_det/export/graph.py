"""The detector as one function for export: (image, K, cam_from_ground) -> head outputs.

Inputs (batch B)::

    image            (B, 3, H, W) float32 RGB in [0, 1] at the exported input size
    K                (B, 3, 3)    float32 intrinsics of that image (pixel centres at
                                  integer coordinates; a resize is folded in beforehand)
    cam_from_ground  (B, 4, 4)    float32, p_C = cam_from_ground @ p_G (OpenCV camera C,
                                  ground frame G: x forward, y left, z up)

Outputs on the BEV grid: ``heatmap`` (B, num_classes, Nx, Ny) logits and ``regression``
(B, 8, Nx, Ny), exactly :class:`~sgv3d_det.model.detector.Detector`'s head outputs. The
graph is the detector's own ``forward`` with ``input_from_image`` = identity, so it
holds every step: backbone, FPN, HeightNet, BSM, the height-based lift (geometry from K
and cam_from_ground, computed per frame, not cached), voxel pooling, BEV encoder, head.
Decoding stays outside, shared with the PyTorch path.
"""
from __future__ import annotations

import torch
from torch import nn

INPUT_NAMES = ("image", "K", "cam_from_ground")
OUTPUT_NAMES = ("heatmap", "regression")


class DetectorGraph(nn.Module):
    """Wraps a Detector (eval mode) for ``torch.onnx.export``; returns a tuple, not a dataclass."""

    def __init__(self, detector: nn.Module):
        super().__init__()
        self.detector = detector

    def forward(self, image: torch.Tensor, K: torch.Tensor, cam_from_ground: torch.Tensor):
        eye = torch.eye(3, dtype=K.dtype, device=K.device).expand(K.shape[0], 3, 3)
        head = self.detector(image, K, cam_from_ground, eye).head
        return head["heatmap"], head["regression"]
