"""The detector: BEVHeight's pipeline with the BSM before the lift (paper Fig. 3).

One method per step, as in lift-splat-shoot::

    get_cam_feats   image (B, 3, H, W) -> backbone -> FPN (stride 16) -> HeightNet
                    -> height logits (B, D, h, w), context (B, C, h, w) -> BSM (optional)
    get_geometry    BEV cell index of every (height bin, feature pixel) (cached per camera)
    voxel_pooling   softmax(height) x context summed into BEV (B, C, Nx, Ny)
    bev_encode      BEV encoder -> CenterPoint head

``forward`` returns :class:`DetectorOutput`; ``loss(...)`` and ``decode(...)`` are explicit.
Images enter as RGB floats in [0, 1]; the backbone's normalisation is applied inside.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from sgv3d_det.config import BevGrid, DetectorConfig
from sgv3d_det.data.targets import seg_targets_at_stride
from sgv3d_det.model.bsm import BSM
from sgv3d_det.model.head import CenterHead, Detections
from sgv3d_det.model.height_net import HeightNet, camera_params
from sgv3d_det.model.lift import HeightLift
from sgv3d_det.model.voxel_pool import VoxelPool


@dataclass
class DetectorOutput:
    """head: {"heatmap", "regression"} on the BEV grid; seg_logits (B, C_s, h, w) and
    fg_mask (B, 1, h, w) from the BSM (None when it is off)."""

    head: dict
    seg_logits: torch.Tensor | None
    fg_mask: torch.Tensor | None


class Detector(nn.Module):
    """Takes its parts; :func:`~sgv3d_det.model.build.build_detector` supplies a preset's."""

    def __init__(self, backbone: nn.Module, fpn: nn.Module, height_net: HeightNet, bsm: BSM | None,
                 lift: HeightLift, voxel_pool: VoxelPool, bev_encoder: nn.Module, head: CenterHead,
                 config: DetectorConfig):
        super().__init__()
        self.backbone, self.fpn, self.height_net, self.bsm = backbone, fpn, height_net, bsm
        self.lift, self.voxel_pool, self.bev_encoder, self.head = lift, voxel_pool, bev_encoder, head
        self.config = config
        self.register_buffer("pixel_mean", torch.tensor(backbone.mean).reshape(1, 3, 1, 1), persistent=False)
        self.register_buffer("pixel_std", torch.tensor(backbone.std).reshape(1, 3, 1, 1), persistent=False)

    def get_cam_feats(self, image, K, cam_from_ground, input_from_image, gt_fg=None):
        """-> height logits (B, D, h, w), lifted features (B, C, h, w), seg logits, fg mask."""
        c16, c32 = self.backbone((image - self.pixel_mean) / self.pixel_std)
        feats = self.fpn(c16, c32)
        K_input = input_from_image @ K  # intrinsics of the network input (rotation/flip folded in)
        cam = camera_params(K_input, cam_from_ground, image.shape[-2:])
        height_logits, context = self.height_net(feats, cam)
        if self.bsm is None:
            return height_logits, context, None, None
        out = self.bsm(context, gt_fg)
        return height_logits, out.features, out.seg_logits, out.fg_mask

    def get_geometry(self, feat_hw, K, cam_from_ground, input_from_image) -> torch.Tensor:
        """(B, D, h, w) BEV cell indices (-1 = dropped); cached per camera in eval mode."""
        return self.voxel_pool.indices(self.lift, feat_hw, K, cam_from_ground, input_from_image,
                                       use_cache=not self.training)

    def forward(self, image: torch.Tensor, K: torch.Tensor, cam_from_ground: torch.Tensor,
                input_from_image: torch.Tensor, gt_fg: torch.Tensor | None = None) -> DetectorOutput:
        """image (B, 3, H, W) in [0, 1]; K (B, 3, 3); cam_from_ground (B, 4, 4);
        input_from_image (B, 3, 3); gt_fg (B, 1, h, w) training-time lift mask (see bsm.py)."""
        height_logits, feats, seg, fg = self.get_cam_feats(image, K, cam_from_ground, input_from_image, gt_fg)
        index = self.get_geometry(feats.shape[-2:], K, cam_from_ground, input_from_image)
        bev = self.voxel_pool(height_logits.softmax(dim=1), feats.float(), index)  # (B, C, Nx, Ny)
        return DetectorOutput(self.head(self.bev_encoder(bev)), seg, fg)

    def training_inputs(self, batch: dict) -> dict:
        """Forward keyword arguments from a collated batch (adds the training lift mask)."""
        inputs = {k: batch[k] for k in ("image", "K", "cam_from_ground", "input_from_image")}
        if self.bsm is not None:
            _, fg = seg_targets_at_stride(batch["semantic"], self.lift.stride, self.config.bsm.num_classes)
            no_mask = ~batch["has_mask"]
            fg[no_mask] = 1.0  # rows without masks are not suppressed in training
            inputs["gt_fg"] = fg
        return inputs

    def loss(self, out: DetectorOutput, batch: dict) -> dict[str, torch.Tensor]:
        """Losses (each a scalar) and their sum under ``"total"``.

        The segmentation loss is a per-sample mean cross-entropy; rows without a mask
        contribute zero (their labels are all -1).
        """
        losses = self.head.loss(out.head, batch["heatmap"], batch["index"], batch["mask"], batch["regression"])
        if out.seg_logits is not None:
            labels, _ = seg_targets_at_stride(batch["semantic"], self.lift.stride, self.config.bsm.num_classes)
            ce = F.cross_entropy(out.seg_logits.float(), labels, ignore_index=-1, reduction="none")  # (B, h, w)
            known = (labels >= 0).float()
            per_sample = (ce * known).sum(dim=(1, 2)) / known.sum(dim=(1, 2)).clamp(min=1)
            losses["segmentation"] = per_sample.mean() * self.config.bsm.seg_loss_weight
        losses["total"] = sum(losses.values())
        return losses

    @property
    def input_hw(self) -> tuple[int, int]:
        """(H, W) of the network input."""
        return (self.config.image.height, self.config.image.width)

    @property
    def classes(self) -> tuple[str, ...]:
        """Head classes (decoded labels index into these)."""
        return self.head.config.classes

    @property
    def bev(self) -> BevGrid:
        """The BEV grid of the head and the pooling."""
        return self.head.grid

    def decode(self, out: DetectorOutput, score_threshold: float | None = None) -> list[Detections]:
        """Per image: boxes (N, 7) in G, scores, labels (indices into :attr:`classes`)."""
        return self.head.decode(out.head, score_threshold)

    @classmethod
    def from_checkpoint(cls, path, device=None) -> "Detector":
        """Load a ``checkpoints/*.pt`` written by training; eval mode, on ``device``
        (default: CUDA when available, else CPU)."""
        from sgv3d_det.train.checkpoint import load_detector
        return load_detector(path, device)

    @staticmethod
    def from_onnx(path, threads: int | None = None):
        """An :class:`~sgv3d_det.export.onnx_detector.OnnxDetector` for a file of
        ``sgv3d export-onnx``: onnxruntime on the CPU (``threads``: intra-op threads, None
        for all cores), with the same ``predict`` as a checkpoint. Needs the ``[onnx]`` extra."""
        from sgv3d_det.export.onnx_detector import OnnxDetector
        return OnnxDetector(path, threads)

    def predict(self, image: np.ndarray, K, cam_from_ground, score_threshold: float | None = None):
        """Detect objects in one image; see :func:`sgv3d_det.predict.predict_image`."""
        from sgv3d_det.predict import predict_image
        return predict_image(self, image, K, cam_from_ground, score_threshold)
