"""Background-Suppressed Module (SGV3D paper Sec. 3.3, Eq. 4-8).

::

    F_context --seg branch (3 residual blocks + deformable conv)--> M_seg  (B, C_s, h, w)
    F = Conv3x3([softmax(M_seg), F_context])                                 (Eq. 5)
    F_att = sigmoid(Phi . GAP(F)) * F                                        (Eq. 6)
    M_bin = 1 - softmax(M_seg)_background > T_fg                             (Eq. 7)
    F_out = F_att * M_bin            (masked features go to the lift)        (Eq. 8)

Eq. 7 is computed as the official code does (pixels with P(background) > 1 - T_fg are
zeroed), so a vehicle whose probability is split over car / van / truck is kept.

One rule in training and inference: the predicted ``M_bin`` gates the lift in both (the
official ``bsm_lss_fpn.py`` gates with the prediction). The ``"teacher_forced"`` rule of
:class:`~sgv3d_det.config.BsmConfig` (this project's earlier one) exists only for the
benchmark's ablation: ``forward(context, truth_fg)`` then opens the gate where the truth has
foreground, in training only. At initialisation the softmax is
near uniform over the C_s = 7 classes, P(background) ~ 1/7, so the gate starts open and
closes where the segmentation branch learns background.

A BSM whose segmentation branch never saw a mask (``supervised_steps == 0``, e.g. trained
only on shards without instance masks) has no meaning for its mask; it passes features
unmasked, in training and inference alike, and warns at inference. The count is kept
by the module itself: :meth:`BSM.count_supervised_step`, called by the detector's loss
when a batch has masks.

With ``coarse_head`` (two-scale supervision, ``BsmConfig.seg_scales == 2``) a 1x1 classifier
on the 2x average-pooled segmentation features gives a stride-32 prediction that is
upsampled to stride 16 for the loss only, as the official averages the loss of its
coarse (upsampled) and fine predictions; the gate uses the fine one.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from sgv3d_det.model.blocks import ResBlock
from sgv3d_det.model.deform_conv import DeformConv2d


@dataclass
class BsmOutput:
    """features (B, C, h, w) masked; seg_logits (B, C_s, h, w); fg_mask (B, 1, h, w) float 0/1;
    coarse_logits (B, C_s, h, w) (the stride-32 prediction upsampled) or None."""

    features: torch.Tensor
    seg_logits: torch.Tensor
    fg_mask: torch.Tensor
    coarse_logits: torch.Tensor | None = None


def foreground_mask(seg_logits: torch.Tensor, fg_threshold: float) -> torch.Tensor:
    """Eq. 7: (B, C_s, h, w) logits -> (B, 1, h, w) float mask, 1 where 1 - P(background) > T_fg.

    >>> logits = torch.log(torch.tensor([0.05, 0.40, 0.24, 0.15, 0.08, 0.04, 0.04]))[None, :, None, None]
    >>> foreground_mask(logits, 0.55).item()  # car 0.40, van 0.24, ...: a vehicle, kept
    1.0
    """
    p_background = seg_logits.softmax(dim=1)[:, :1]  # (B, 1, h, w)
    return (1 - p_background > fg_threshold).to(seg_logits.dtype)


class BSM(nn.Module):
    """Background suppression on the context features (B, C, h, w)."""

    def __init__(self, channels: int, num_classes: int = 7, fg_threshold: float = 0.55, coarse_head: bool = False,
                 teacher_forced: bool = False):
        super().__init__()
        self.fg_threshold = fg_threshold
        #: The ``"teacher_forced"`` ablation rule (:class:`~sgv3d_det.config.BsmConfig`): in
        #: training the detector passes the truth mask and the gate is max(predicted, truth).
        self.teacher_forced = teacher_forced
        self.seg_branch = nn.Sequential(ResBlock(channels), ResBlock(channels), ResBlock(channels),
                                        DeformConv2d(channels, num_classes, 3))
        self.coarse_seg = nn.Conv2d(channels, num_classes, 1) if coarse_head else None
        self.fuse = nn.Sequential(nn.Conv2d(channels + num_classes, channels, 3, 1, 1), nn.ReLU(inplace=True))
        self.phi = nn.Linear(channels, channels)
        self.register_buffer("supervised_steps", torch.zeros((), dtype=torch.long))
        #: ``supervised_steps > 0`` as a plain bool, kept in step with the buffer (counting and
        #: loading), so that forward branches on no tensor: no device sync, and export traces it.
        self.segmentation_trained = False

    def foreground(self, seg_logits: torch.Tensor) -> torch.Tensor:
        """Eq. 7 with this module's T_fg (see :func:`foreground_mask`)."""
        return foreground_mask(seg_logits, self.fg_threshold)

    @torch.no_grad()
    def count_supervised_step(self) -> None:
        """Record one optimisation step in which the segmentation branch was supervised."""
        self.supervised_steps += 1
        self.segmentation_trained = True

    def _load_from_state_dict(self, state_dict, prefix, *args, **kwargs):
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)
        self.segmentation_trained = bool(self.supervised_steps)

    def forward(self, context: torch.Tensor, truth_fg: torch.Tensor | None = None) -> BsmOutput:
        """context (B, C, h, w) -> :class:`BsmOutput` (the same rule in train and eval mode).

        ``truth_fg`` (B, 1, h, w), given only in training under the ``"teacher_forced"``
        ablation rule, opens the gate where the truth has foreground."""
        trunk = self.seg_branch[:-1](context)
        seg = self.seg_branch[-1](trunk)
        coarse = None
        if self.coarse_seg is not None:
            coarse = self.coarse_seg(F.avg_pool2d(trunk, 2, ceil_mode=True))  # (B, C_s, h/2, w/2)
            coarse = F.interpolate(coarse, size=seg.shape[-2:], mode="bilinear", align_corners=False)
        fused = self.fuse(torch.cat([seg.softmax(dim=1), context], dim=1))
        gate = torch.sigmoid(self.phi(fused.mean(dim=(2, 3))))  # (B, C) channel attention
        attended = fused * gate[:, :, None, None]
        mask = self.foreground(seg)
        if not self.segmentation_trained:
            if not self.training:
                warnings.warn("BSM segmentation branch was never trained on instance masks: background "
                              "suppression is off (train on shards with instance_mask, e.g. after `ssdg segment`)",
                              stacklevel=2)
            mask = torch.ones_like(mask)
        if truth_fg is not None:
            mask = torch.maximum(mask, truth_fg.to(mask.dtype))
        return BsmOutput(attended * mask, seg, mask, coarse)
