"""Segmentation losses of the BSM: softmax cross-entropy or the official multi-class focal loss.

Both take logits (B, C_s, h, w) and labels (B, h, w) int64 (-1 = unknown, ignored) and
return a per-sample mean over the known cells, (B,), so that a batch of N equals N
batches of one (DDP averaging). A sample without known cells contributes 0.

The focal variant is the one the official SGV3D code trains with
(``FocalLoss(mode='multiclass', alpha=0.25, gamma=2)`` of segmentation_models_pytorch):
for every class c a binary sigmoid focal term on "label == c" against logit c,

    FL_c = -a_t (1 - p_t)^gamma log(p_t),   p = sigmoid(logit_c),
    p_t = p where label == c else 1 - p,     a_t = alpha where label == c else 1 - alpha,

averaged over the cells and summed over the classes. The gate still reads the softmax of
the same logits (as the official does).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from sgv3d_det.data.targets import seg_labels_at_stride


def _per_sample_mean(loss: torch.Tensor, known: torch.Tensor) -> torch.Tensor:
    """loss (B, h, w), known (B, h, w) bool -> (B,) mean over known cells."""
    k = known.float()
    return (loss * k).sum(dim=(1, 2)) / k.sum(dim=(1, 2)).clamp(min=1)


def cross_entropy_per_sample(logits: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """(B, C_s, h, w), (B, h, w) -> (B,) mean softmax cross-entropy over known cells."""
    ce = F.cross_entropy(logits.float(), labels, ignore_index=-1, reduction="none")  # (B, h, w)
    return _per_sample_mean(ce, labels >= 0)


def focal_per_sample(logits: torch.Tensor, labels: torch.Tensor, alpha: float = 0.25,
                     gamma: float = 2.0) -> torch.Tensor:
    """(B, C_s, h, w), (B, h, w) -> (B,) multi-class sigmoid focal loss (module docstring)."""
    logits = logits.float()
    target = F.one_hot(labels.clamp(min=0), logits.shape[1]).permute(0, 3, 1, 2).float()  # (B, C_s, h, w)
    log_pt = -F.binary_cross_entropy_with_logits(logits, target, reduction="none")  # log p_t
    a_t = alpha * target + (1 - alpha) * (1 - target)
    focal = -a_t * (1 - log_pt.exp()) ** gamma * log_pt  # (B, C_s, h, w)
    return _per_sample_mean(focal.sum(dim=1), labels >= 0)


def segmentation_loss(logits: list[torch.Tensor], labels: torch.Tensor, kind: str, alpha: float = 0.25,
                      gamma: float = 2.0) -> torch.Tensor:
    """Mean over the batch and over the scales in ``logits`` (each (B, C_s, h, w), all at
    the resolution of ``labels``) of the ``kind`` loss ("cross_entropy" or "focal")."""
    if kind == "cross_entropy":
        per_scale = [cross_entropy_per_sample(x, labels) for x in logits]
    elif kind == "focal":
        per_scale = [focal_per_sample(x, labels, alpha, gamma) for x in logits]
    else:
        raise ValueError(f"unknown segmentation loss {kind!r}")
    return torch.stack(per_scale).mean(dim=0).mean()


@dataclass(frozen=True)
class SegLoss:
    """The segmentation loss term of the detector: labels from input-resolution semantic maps,
    ``kind`` loss over the given scales, times ``weight`` (see :class:`~sgv3d_det.config.BsmConfig`)."""

    num_classes: int
    kind: str = "cross_entropy"
    weight: float = 1.0
    alpha: float = 0.25
    gamma: float = 2.0
    min_fg_fraction: float = 0.0

    def __call__(self, logits: list[torch.Tensor], semantic: torch.Tensor, stride: int) -> torch.Tensor:
        """logits: (B, C_s, h, w) per scale; semantic (B, H, W) int64 (-1 unknown) -> scalar."""
        labels = seg_labels_at_stride(semantic, stride, self.num_classes, self.min_fg_fraction)  # (B, h, w)
        return segmentation_loss(logits, labels, self.kind, self.alpha, self.gamma) * self.weight
