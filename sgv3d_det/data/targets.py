"""CenterPoint targets on the BEV grid and segmentation targets for the BSM.

Regression channels per object, at its centre cell ``(i, j)`` (``i`` along +x) and, with
``regression_radius`` r > 0, at every cell within r cells of it (each with its own offset)::

    0, 1  offset of the centre from the cell's corner along x and y, in cells: in [0, 1)
          at the centre cell, in [-r, r + 1) at a neighbour
    2     z of the geometric centre (m)
    3-5   log l, log w, log h (m)
    6, 7  sin yaw, cos yaw

Worked example (cell 0.8 m, x_min 0): a centre at x = 10.0 m is at 12.5 cells, so
i = 12 and the x offset is 0.5; decoding gives (12 + 0.5) * 0.8 = 10.0 m.

>>> grid = BevGrid(x_min_m=0.0, x_max_m=51.2, y_min_m=-25.6, y_max_m=25.6, cell_m=0.8)
>>> t = build_head_targets(np.array([[10.0, 0.4, 0.75, 4.2, 1.8, 1.5, 0.0]]), np.array([0]), grid, 1)
>>> int(t.index[0]) // grid.shape[1], round(float(t.regression[0, 0]), 6)
(12, 0.5)

Why neighbours: decoding takes the box at the heatmap's peak, and a peak one cell off the
centre (features lifted from a few image pixels are smeared over several BEV cells) would
read an unsupervised cell. With r = 1 the 3 x 3 cells around the centre all regress the
same box, weighted by the target Gaussian (1 at the centre), so a peak one cell off still
decodes the object's own centre, size and heading (CenterNet's ``dense_wh`` idea).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from sgv3d_det.config import BevGrid

NUM_REGRESSION = 8


def gaussian_radius(length_cells: float, width_cells: float, min_overlap: float) -> float:
    """CenterNet's radius so that a box shifted by it keeps IoU >= ``min_overlap``."""
    h, w = length_cells, width_cells
    b1 = h + w
    c1 = w * h * (1 - min_overlap) / (1 + min_overlap)
    r1 = (b1 + np.sqrt(b1 ** 2 - 4 * c1)) / 2
    b2 = 2 * (h + w)
    c2 = (1 - min_overlap) * w * h
    r2 = (b2 + np.sqrt(b2 ** 2 - 16 * c2)) / 2
    a3 = 4 * min_overlap
    b3 = -2 * min_overlap * (h + w)
    c3 = (min_overlap - 1) * w * h
    r3 = (b3 + np.sqrt(b3 ** 2 - 4 * a3 * c3)) / 2
    return float(min(r1, r2, r3))


def gaussian_patch(radius: int, extent: int | None = None) -> np.ndarray:
    """The heatmap target's Gaussian of ``radius`` (sigma = (2 radius + 1) / 6, peak 1) at the
    cell offsets -e .. e, e = ``extent`` (default ``radius``): (2e + 1, 2e + 1) float64."""
    e = radius if extent is None else extent
    sigma = (2 * radius + 1) / 6.0
    di, dj = np.ogrid[-e:e + 1, -e:e + 1]
    return np.exp(-(di * di + dj * dj) / (2 * sigma * sigma))


def _window(i: int, j: int, extent: int, shape: tuple[int, int]):
    """The cells within ``extent`` of (i, j) inside a grid of ``shape``: (grid slices, the
    matching slices of a (2 extent + 1)-square patch centred on (i, j))."""
    nx, ny = shape
    i0, i1 = max(0, i - extent), min(nx, i + extent + 1)
    j0, j1 = max(0, j - extent), min(ny, j + extent + 1)
    return ((slice(i0, i1), slice(j0, j1)),
            (slice(i0 - i + extent, i1 - i + extent), slice(j0 - j + extent, j1 - j + extent)))


def draw_gaussian(heatmap: np.ndarray, i: int, j: int, radius: int) -> None:
    """Max-paint :func:`gaussian_patch` of ``radius`` centred on cell (i, j) of (Nx, Ny)."""
    cells, part = _window(i, j, radius, heatmap.shape)
    np.maximum(heatmap[cells], gaussian_patch(radius)[part], out=heatmap[cells])


@dataclass
class HeadTargets:
    """Targets of one sample, padded to M = ``max_objects * (2 r + 1) ** 2`` supervised cells.

    heatmap (num_classes, Nx, Ny) float32; index (M,) int64 flat cell ``i * Ny + j``;
    mask (M,) float32 regression weight of the cell: 1 at an object's centre, the target
    Gaussian's value at a neighbour, 0 for padding; regression (M, 8) float32 (module docstring).
    """

    heatmap: np.ndarray
    index: np.ndarray
    mask: np.ndarray
    regression: np.ndarray


def build_head_targets(boxes: np.ndarray, labels: np.ndarray, grid: BevGrid, num_classes: int,
                       min_radius: int = 2, min_overlap: float = 0.1, max_objects: int = 128,
                       regression_radius: int = 0) -> HeadTargets:
    """Targets from boxes (N, 7) in G and labels (N,) class indices (-1 = not a head class).

    ``regression_radius`` r: the regression is supervised at the centre cell (r = 0,
    CenterPoint) or at every cell within r cells of it (module docstring); a cell two
    objects claim regresses the one whose Gaussian weight is higher there (the first on a tie).
    """
    nx, ny = grid.shape
    r = int(regression_radius)
    heat = np.zeros((num_classes, nx, ny), np.float32)
    weight_map = np.full((nx, ny), -1.0)  # regression weight of the object that holds each cell (-1: none)
    target_map = np.zeros((nx, ny, NUM_REGRESSION), np.float32)
    di, dj = np.mgrid[-r:r + 1, -r:r + 1]  # offsets of the window's cells from the centre cell
    m = 0
    for box, label in zip(np.asarray(boxes, np.float64).reshape(-1, 7), np.asarray(labels).reshape(-1)):
        ci = (box[0] - grid.x_min_m) / grid.cell_m
        cj = (box[1] - grid.y_min_m) / grid.cell_m
        i, j = int(np.floor(ci)), int(np.floor(cj))
        if label < 0 or not (0 <= i < nx and 0 <= j < ny) or m >= max_objects:
            continue
        radius = max(min_radius, int(gaussian_radius(box[3] / grid.cell_m, box[4] / grid.cell_m, min_overlap)))
        draw_gaussian(heat[int(label)], i, j, radius)
        cells, part = _window(i, j, r, (nx, ny))
        weight = gaussian_patch(radius, r)[part]
        target = np.empty(weight.shape + (NUM_REGRESSION,), np.float32)
        target[..., 0], target[..., 1] = ci - (i + di[part]), cj - (j + dj[part])
        target[..., 2:] = [box[2], *np.log(box[3:6]), np.sin(box[6]), np.cos(box[6])]
        wins = weight > weight_map[cells]
        weight_map[cells][wins] = weight[wins]
        target_map[cells][wins] = target[wins]
        m += 1
    held = np.flatnonzero(weight_map.reshape(-1) >= 0)  # flat cells i * Ny + j, ascending
    size = max_objects * (2 * r + 1) ** 2
    index = np.zeros(size, np.int64)
    mask = np.zeros(size, np.float32)
    reg = np.zeros((size, NUM_REGRESSION), np.float32)
    index[:len(held)] = held
    mask[:len(held)] = weight_map.reshape(-1)[held]
    reg[:len(held)] = target_map.reshape(-1, NUM_REGRESSION)[held]
    return HeadTargets(heat, index, mask, reg)


def semantic_map(instance_mask: np.ndarray, object_classes: np.ndarray) -> np.ndarray:
    """(H, W) semantic class ids from an instance mask (H, W) (k = objects[k-1]) and the
    BSM class id of each object (N,); instance ids beyond N become background."""
    lut = np.zeros(max(int(instance_mask.max()), len(object_classes)) + 1, np.int64)
    lut[1:len(object_classes) + 1] = object_classes
    return lut[instance_mask.astype(np.int64)]


def seg_labels_at_stride(semantic: torch.Tensor, stride: int, num_classes: int,
                         min_fg_fraction: float = 0.0) -> torch.Tensor:
    """Segmentation labels of the stride-``stride`` feature cells from input-resolution maps.

    semantic (B, H, W) int64 BSM class ids, -1 where unknown (rows without a mask).
    Returns (B, h, w) int64: a cell is foreground when *any* of its pixels is (the official
    labels take the max over the cell), labelled with its most frequent foreground class;
    0 when all its pixels are background; -1 when any pixel is unknown. Under this rule a
    cell the lift sees an object in is a cell the segmentation branch is taught to keep.
    ``min_fg_fraction`` > 0 labels a cell foreground only when at least that share of its
    pixels is (the ``"teacher_forced"`` ablation rule of :class:`~sgv3d_det.config.BsmConfig`).

    >>> sem = torch.zeros(1, 4, 8, dtype=torch.long)
    >>> sem[0, 0, 0] = 5  # one pedestrian pixel of 16 in the left cell
    >>> seg_labels_at_stride(sem, 4, 7).tolist()
    [[[5, 0]]]
    """
    unknown = semantic < 0
    onehot = F.one_hot(semantic.clamp(min=0), num_classes).permute(0, 3, 1, 2).float()  # (B, C_s, H, W)
    counts = F.avg_pool2d(onehot, stride)[:, 1:]  # (B, C_s - 1, h, w) foreground fractions per class
    fg_fraction = counts.sum(dim=1)  # (B, h, w)
    foreground = fg_fraction > 0 if min_fg_fraction <= 0 else fg_fraction >= min_fg_fraction
    labels = torch.where(foreground, counts.argmax(dim=1) + 1, torch.zeros_like(foreground, dtype=torch.long))
    unknown_cells = F.max_pool2d(unknown[:, None].float(), stride)[:, 0] > 0
    return torch.where(unknown_cells, torch.full_like(labels, -1), labels)


def truth_foreground_at_stride(semantic: torch.Tensor, stride: int) -> torch.Tensor:
    """(B, H, W) semantic ids (-1 unknown) -> (B, 1, h, w) float: 1 where any pixel of the
    stride cell is a known foreground pixel (the ``"teacher_forced"`` training gate).

    >>> sem = torch.zeros(1, 4, 8, dtype=torch.long)
    >>> sem[0, 3, 7] = 1
    >>> truth_foreground_at_stride(sem, 4).tolist()
    [[[[0.0, 1.0]]]]
    """
    return F.max_pool2d((semantic > 0).float()[:, None], stride)
