"""The detector: BEVHeight's pipeline with the BSM before the lift (paper Fig. 3).

One method per step, as in lift-splat-shoot::

    get_cam_feats   image (B, 3, H, W) -> backbone -> FPN (stride 16) -> HeightNet
                    -> height logits (B, D, h, w), context (B, C, h, w) -> BSM (optional)
    bev_cell_indices  BEV cell index of every (height bin, feature pixel) (cached per camera)
    voxel_pooling   softmax(height) x context summed into BEV (B, C, Nx, Ny)
    bev_encode      BEV encoder -> CenterPoint head

``forward`` returns :class:`DetectorOutput`; ``loss(...)`` and ``decode(...)`` are explicit.
Images enter as RGB floats in [0, 1]; the backbone's normalisation is applied inside.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from sgv3d_det.config import BevGrid
from sgv3d_det.data.targets import truth_foreground_at_stride
from sgv3d_det.model.bsm import BSM
from sgv3d_det.model.head import CenterHead, Detections
from sgv3d_det.model.height_net import HeightNet, camera_params
from sgv3d_det.model.lift import HeightLift
from sgv3d_det.model.seg_loss import SegLoss
from sgv3d_det.model.voxel_pool import VoxelPool


@dataclass
class DetectorOutput:
    """head: {"heatmap", "regression"} on the BEV grid; seg_logits (B, C_s, h, w), fg_mask
    (B, 1, h, w) and coarse_logits (B, C_s, h, w) (two-scale supervision only) from the BSM
    (None when it is off)."""

    head: dict
    seg_logits: torch.Tensor | None
    fg_mask: torch.Tensor | None
    coarse_logits: torch.Tensor | None = None


class Detector(nn.Module):
    """Takes its parts and the few values no part holds: ``input_hw`` (H, W) of the network
    input and the segmentation loss (None without a BSM);
    :func:`~sgv3d_det.model.build.build_detector` supplies a preset's."""

    def __init__(self, backbone: nn.Module, fpn: nn.Module, height_net: HeightNet, bsm: BSM | None,
                 lift: HeightLift, voxel_pool: VoxelPool, bev_encoder: nn.Module, head: CenterHead, *,
                 input_hw: tuple[int, int], seg_loss: SegLoss | None = None):
        super().__init__()
        if (bsm is None) != (seg_loss is None):
            raise ValueError("a BSM needs its segmentation loss and a detector without one has none")
        self.backbone, self.fpn, self.height_net, self.bsm = backbone, fpn, height_net, bsm
        self.lift, self.voxel_pool, self.bev_encoder, self.head = lift, voxel_pool, bev_encoder, head
        self.input_hw = tuple(input_hw)
        self.seg_loss = seg_loss
        self.register_buffer("pixel_mean", torch.tensor(backbone.mean).reshape(1, 3, 1, 1), persistent=False)
        self.register_buffer("pixel_std", torch.tensor(backbone.std).reshape(1, 3, 1, 1), persistent=False)

    def get_cam_feats(self, image, K, cam_from_ground, input_from_image, truth_fg=None):
        """-> height logits (B, D, h, w), lifted features (B, C, h, w) and the BSM output (or None);
        ``truth_fg``: see :meth:`BSM.forward` (the teacher-forced ablation rule only)."""
        c16, c32 = self.backbone((image - self.pixel_mean) / self.pixel_std)
        feats = self.fpn(c16, c32)
        K_input = input_from_image @ K  # intrinsics of the network input (rotation/flip folded in)
        cam = camera_params(K_input, cam_from_ground, image.shape[-2:])
        height_logits, context = self.height_net(feats, cam)
        if self.bsm is None:
            return height_logits, context, None
        out = self.bsm(context, truth_fg)
        return height_logits, out.features, out

    def bev_cell_indices(self, feat_hw, K, cam_from_ground, input_from_image) -> torch.Tensor:
        """(B, D, h, w) flat BEV cell index of every (height bin, feature pixel), -1 = dropped;
        cached per camera in eval mode."""
        return self.voxel_pool.indices(self.lift, feat_hw, K, cam_from_ground, input_from_image,
                                       use_cache=not self.training)

    def voxel_pooling(self, height_logits: torch.Tensor, feats: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        """softmax(height) (B, D, h, w) x features (B, C, h, w) summed into BEV (B, C, Nx, Ny)."""
        return self.voxel_pool(height_logits.softmax(dim=1), feats.float(), index)

    def bev_encode(self, bev: torch.Tensor) -> dict:
        """BEV (B, C, Nx, Ny) -> encoder -> head outputs {"heatmap", "regression"}."""
        return self.head(self.bev_encoder(bev))

    def forward(self, image: torch.Tensor, K: torch.Tensor, cam_from_ground: torch.Tensor,
                input_from_image: torch.Tensor, truth_fg: torch.Tensor | None = None) -> DetectorOutput:
        """image (B, 3, H, W) in [0, 1]; K (B, 3, 3); cam_from_ground (B, 4, 4);
        input_from_image (B, 3, 3). The same computation in train and eval mode (``truth_fg``,
        the teacher-forced ablation's training gate, aside: :meth:`training_inputs`)."""
        height_logits, feats, bsm = self.get_cam_feats(image, K, cam_from_ground, input_from_image, truth_fg)
        index = self.bev_cell_indices(feats.shape[-2:], K, cam_from_ground, input_from_image)
        head = self.bev_encode(self.voxel_pooling(height_logits, feats, index))
        if bsm is None:
            return DetectorOutput(head, None, None)
        return DetectorOutput(head, bsm.seg_logits, bsm.fg_mask, bsm.coarse_logits)

    def training_inputs(self, batch: dict) -> dict:
        """Forward keyword arguments from a collated batch: the inputs of inference, plus the
        truth gate (B, 1, h, w) under the BSM's ``"teacher_forced"`` ablation rule."""
        inputs = {k: batch[k] for k in ("image", "K", "cam_from_ground", "input_from_image")}
        if self.bsm is not None and self.bsm.teacher_forced:
            inputs["truth_fg"] = truth_foreground_at_stride(batch["semantic"], self.lift.stride)
        return inputs

    def loss(self, out: DetectorOutput, batch: dict) -> dict[str, torch.Tensor]:
        """Losses (each a scalar) and their sum under ``"total"``.

        The segmentation labels are computed once per batch (:class:`SegLoss`) from the
        input-resolution ``batch["semantic"]``, after the on-device pose augmentation (which
        must warp full-resolution pixels, so the labels cannot come from the dataset), by the
        any-pixel rule of :func:`~sgv3d_det.data.targets.seg_labels_at_stride`; rows without
        a mask contribute zero. A batch with masks counts as a supervised step of the BSM.
        """
        losses = self.head.loss(out.head, batch["heatmap"], batch["index"], batch["mask"], batch["regression"])
        if out.seg_logits is not None:
            logits = [out.seg_logits] + ([out.coarse_logits] if out.coarse_logits is not None else [])
            losses["segmentation"] = self.seg_loss(logits, batch["semantic"], self.lift.stride)
            if self.training and bool(batch["has_mask"].any()):
                self.bsm.count_supervised_step()
        losses["total"] = sum(losses.values())
        return losses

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
