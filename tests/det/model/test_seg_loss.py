"""Segmentation losses against numbers computed by hand."""
import math

import torch

from sgv3d_det.model.seg_loss import cross_entropy_per_sample, focal_per_sample, segmentation_loss


def test_focal_loss_known_value():
    # Two classes, one cell labelled 1, logits 0 -> p = 0.5 for both classes:
    # class 0 (negative): (1 - a) * 0.5^2 * log 2; class 1 (positive): a * 0.5^2 * log 2.
    logits = torch.zeros(1, 2, 1, 1)
    labels = torch.ones(1, 1, 1, dtype=torch.long)
    expected = (0.75 + 0.25) * 0.25 * math.log(2)
    assert abs(focal_per_sample(logits, labels).item() - expected) < 1e-6


def test_unknown_cells_are_ignored_and_scales_are_averaged():
    logits = torch.randn(2, 3, 2, 2)
    labels = torch.tensor([[[0, 1], [2, -1]], [[-1, -1], [-1, -1]]])
    ce = cross_entropy_per_sample(logits, labels)
    manual = torch.nn.functional.cross_entropy(logits[0].permute(1, 2, 0).reshape(-1, 3)[:3], labels[0].reshape(-1)[:3])
    assert abs(ce[0].item() - manual.item()) < 1e-6 and ce[1].item() == 0
    both = segmentation_loss([logits, 2 * logits], labels, "cross_entropy")
    single = [segmentation_loss([x], labels, "cross_entropy") for x in (logits, 2 * logits)]
    assert abs(both.item() - (single[0] + single[1]).item() / 2) < 1e-6
