"""CenterPoint-style head: per-class Gaussian heatmaps + regression, focal/L1 losses, decode.

Outputs on the BEV grid (B, *, Nx, Ny): ``heatmap`` logits (num_classes) and ``regression``
(8 channels, layout in :mod:`sgv3d_det.data.targets`). Decoding: sigmoid, 3x3 max-pool
peak picking, top-k over classes and cells, then greedy same-class circle NMS on BEV
centre distance with one radius per class (:func:`decode_head_outputs`, shared by the
PyTorch and ONNX paths). Boxes come out in G as (x, y, z, l, w, h, yaw).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from sgv3d_det.config import BevGrid, HeadConfig
from sgv3d_det.data.targets import NUM_REGRESSION


@dataclass
class Detections:
    """One image's detections: boxes (N, 7) in G, scores (N,), labels (N,) class indices."""

    boxes: torch.Tensor
    scores: torch.Tensor
    labels: torch.Tensor


def _branch(cin: int, ch: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, ch, 3, 1, 1), nn.ReLU(inplace=True), nn.Conv2d(ch, cout, 1))


def focal_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """CenterNet's Gaussian focal loss per sample: (B, K, Nx, Ny) -> (B,), normalised by #peaks."""
    pred = torch.sigmoid(logits.float()).clamp(1e-4, 1 - 1e-4)
    pos = target.eq(1).float()
    pos_loss = torch.log(pred) * (1 - pred) ** 2 * pos
    neg_loss = torch.log(1 - pred) * pred ** 2 * (1 - target) ** 4 * (1 - pos)
    num_pos = pos.sum(dim=(1, 2, 3)).clamp(min=1)
    return -(pos_loss + neg_loss).sum(dim=(1, 2, 3)) / num_pos


def gather_cells(maps: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """(B, C, Nx, Ny) at flat indices (B, M) -> (B, M, C)."""
    flat = maps.flatten(2)  # (B, C, Nx*Ny)
    return flat.gather(2, index[:, None, :].expand(-1, flat.shape[1], -1)).transpose(1, 2)


def nms_bev_distance(boxes: torch.Tensor, scores: torch.Tensor, labels: torch.Tensor,
                     radius_m: float | torch.Tensor) -> torch.Tensor:
    """Greedy same-class circle NMS on BEV centre distance; returns kept indices (score order).

    ``radius_m``: one radius (m) for every class, or (num_classes,) radii indexed by label;
    a detection is dropped when a kept one of its class is closer than its class radius.
    """
    order = scores.argsort(descending=True)
    b, lab = boxes[order, :2], labels[order]
    radius = torch.as_tensor(radius_m, dtype=b.dtype, device=b.device)
    radius = radius[lab] if radius.ndim else radius.expand(len(lab))  # (N,)
    close = (torch.cdist(b, b) < radius[:, None]) & (lab[:, None] == lab[None, :])  # (N, N)
    suppressed = torch.zeros(len(order), dtype=torch.bool, device=boxes.device)
    keep = []
    for n in range(len(order)):
        if suppressed[n]:
            continue
        keep.append(n)
        suppressed |= close[n]
    return order[torch.tensor(keep, dtype=torch.long, device=boxes.device)]


def nms_bev_distance_reference(boxes, scores, labels, radius_m) -> list[int]:
    """Plain-Python twin of :func:`nms_bev_distance` (tests only); ``radius_m`` a float or a
    sequence indexed by label."""
    def radius(label: int) -> float:
        return float(radius_m) if isinstance(radius_m, (int, float)) else float(radius_m[label])

    order = sorted(range(len(scores)), key=lambda n: -float(scores[n]))
    keep: list[int] = []
    for n in order:
        if all(int(labels[k]) != int(labels[n]) or
               float(torch.dist(boxes[k, :2], boxes[n, :2])) >= radius(int(labels[n])) for k in keep):
            keep.append(n)
    return keep


class CenterHead(nn.Module):
    """(B, C, Nx, Ny) BEV features -> {"heatmap": (B, K, Nx, Ny), "regression": (B, 8, Nx, Ny)}."""

    def __init__(self, in_channels: int, config: HeadConfig, grid: BevGrid):
        super().__init__()
        self.config = config
        self.grid = grid
        ch = config.channels
        self.shared = nn.Sequential(nn.Conv2d(in_channels, ch, 3, 1, 1, bias=False), nn.GroupNorm(8, ch),
                                    nn.ReLU(inplace=True))
        self.heatmap = _branch(ch, ch, len(config.classes))
        nn.init.constant_(self.heatmap[-1].bias, -2.19)
        self.regression = _branch(ch, ch, NUM_REGRESSION)

    def forward(self, bev: torch.Tensor) -> dict[str, torch.Tensor]:
        x = self.shared(bev)
        return {"heatmap": self.heatmap(x), "regression": self.regression(x)}

    def loss(self, out: dict, heatmap: torch.Tensor, index: torch.Tensor, mask: torch.Tensor,
             regression: torch.Tensor) -> dict[str, torch.Tensor]:
        """Per-sample losses averaged over the batch (so DDP averaging equals a big batch).

        heatmap (B, K, Nx, Ny); index (B, M); mask (B, M) regression weights; regression (B, M, 8)
        (:class:`~sgv3d_det.data.targets.HeadTargets`). The L1 is the weighted mean over cells.
        """
        heat = focal_loss(out["heatmap"], heatmap)
        pred = gather_cells(out["regression"].float(), index)  # (B, M, 8)
        l1 = ((pred - regression).abs().sum(-1) * mask).sum(1) / mask.sum(1).clamp(min=1)
        return {"heatmap": heat.mean() * self.config.heatmap_weight,
                "regression": l1.mean() * self.config.regression_weight}

    def decode(self, out: dict, score_threshold: float | None = None) -> list[Detections]:
        """Boxes in G per image; ``score_threshold`` defaults to the config's."""
        return decode_head_outputs(out["heatmap"], out["regression"], self.grid, self.config, score_threshold)


@torch.no_grad()
def decode_head_outputs(heatmap: torch.Tensor, regression: torch.Tensor, grid: BevGrid, cfg: HeadConfig,
                        score_threshold: float | None = None) -> list[Detections]:
    """Decode head outputs into boxes in G: the one decoding rule of the PyTorch and ONNX paths.

    heatmap (B, K, Nx, Ny) logits, regression (B, 8, Nx, Ny) (layout in
    :mod:`sgv3d_det.data.targets`); any float dtype, any device (e.g. ``torch.from_numpy`` of
    an ONNX session's outputs). Sigmoid, 3x3 max-pool peaks, top ``cfg.max_detections``
    over classes and cells, score threshold (default ``cfg.score_threshold``), then
    same-class circle NMS with the class radii ``cfg.nms_radius_m``.
    """
    thr = cfg.score_threshold if score_threshold is None else score_threshold
    heat = torch.sigmoid(heatmap.float())  # (B, K, Nx, Ny)
    peaks = heat * (F.max_pool2d(heat, 3, 1, 1) == heat)
    b, k, nx, ny = heat.shape
    scores, flat = peaks.reshape(b, -1).topk(min(cfg.max_detections, k * nx * ny))  # (B, top)
    labels, cell = flat // (nx * ny), flat % (nx * ny)
    reg = gather_cells(regression.float(), cell)  # (B, top, 8)
    i, j = (cell // ny).float(), (cell % ny).float()
    x = (i + reg[..., 0]) * grid.cell_m + grid.x_min_m
    y = (j + reg[..., 1]) * grid.cell_m + grid.y_min_m
    dims = reg[..., 3:6].clamp(max=4.0).exp()
    yaw = torch.atan2(reg[..., 6], reg[..., 7])
    boxes = torch.cat([x[..., None], y[..., None], reg[..., 2:3], dims, yaw[..., None]], dim=-1)  # (B, top, 7)
    radii = torch.tensor(cfg.nms_radius_m, dtype=boxes.dtype, device=boxes.device)
    results = []
    for n in range(b):
        sel = scores[n] > thr
        bx, sc, lb = boxes[n][sel], scores[n][sel], labels[n][sel]
        keep = nms_bev_distance(bx, sc, lb, radii)
        results.append(Detections(bx[keep], sc[keep], lb[keep]))
    return results
