"""Voxel pooling: sum lifted features into the BEV grid with index_add (runs anywhere, exports).

Each lifted point (b, k, v, u) carries ``height_prob[b, k, v, u] * context[b, :, v, u]``;
points falling in BEV cell (i, j) are summed. Roadside cameras do not move, so the flat
BEV index of every point is cached per camera fingerprint (K, cam_from_ground,
input_from_image and the feature shape); the cache is used at inference only (training
augmentation changes the geometry every sample) and not while exporting the network
(the ONNX graph computes the geometry from its K and cam_from_ground inputs).
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np
import torch
from torch import nn

from sgv3d_det.config import BevGrid


def bev_indices(points: torch.Tensor, valid: torch.Tensor, grid: BevGrid) -> torch.Tensor:
    """Flat cell index ``i * Ny + j`` of each point, -1 where invalid or outside the grid.

    points (..., 3) in G, valid (...); returns (...) int64.
    """
    nx, ny = grid.shape
    i = torch.floor((points[..., 0] - grid.x_min_m) / grid.cell_m).long()
    j = torch.floor((points[..., 1] - grid.y_min_m) / grid.cell_m).long()
    inside = valid & (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    return torch.where(inside, i * ny + j, torch.full_like(i, -1))


def voxel_pool(height_prob: torch.Tensor, context: torch.Tensor, index: torch.Tensor, grid: BevGrid) -> torch.Tensor:
    """Sum features into BEV.

    height_prob (B, D, h, w); context (B, C, h, w); index (B, D, h, w) from
    :func:`bev_indices`. Returns (B, C, Nx, Ny).
    """
    b, d, h, w = height_prob.shape
    c = context.shape[1]
    nx, ny = grid.shape
    feats = height_prob[:, :, None] * context[:, None]  # (B, D, C, h, w)
    feats = feats.permute(0, 1, 3, 4, 2).reshape(-1, c)  # (B*D*h*w, C)
    flat = index + torch.arange(b, device=index.device)[:, None, None, None] * (nx * ny)  # (B, D, h, w)
    flat = flat.reshape(-1)
    keep = index.reshape(-1) >= 0
    bev = feats.new_zeros(b * nx * ny, c).index_add_(0, flat[keep], feats[keep])
    return bev.reshape(b, nx, ny, c).permute(0, 3, 1, 2)  # (B, Nx, Ny, C) -> (B, C, Nx, Ny)


def voxel_pool_reference(height_prob: torch.Tensor, context: torch.Tensor, points: torch.Tensor,
                         valid: torch.Tensor, grid: BevGrid) -> torch.Tensor:
    """Plain Python-loop twin of ``voxel_pool(bev_indices(points, valid))`` (tests only; slow)."""
    b, d, h, w = height_prob.shape
    nx, ny = grid.shape
    out = torch.zeros(b, context.shape[1], nx, ny, dtype=context.dtype)
    for bi in range(b):
        for k in range(d):
            for v in range(h):
                for u in range(w):
                    if not valid[bi, k, v, u]:
                        continue
                    x, y = float(points[bi, k, v, u, 0]), float(points[bi, k, v, u, 1])
                    i = int(np.floor((x - grid.x_min_m) / grid.cell_m))
                    j = int(np.floor((y - grid.y_min_m) / grid.cell_m))
                    if 0 <= i < nx and 0 <= j < ny:
                        out[bi, :, i, j] += height_prob[bi, k, v, u] * context[bi, :, v, u]
    return out


def camera_fingerprint(K: torch.Tensor, cam_from_ground: torch.Tensor, input_from_image: torch.Tensor,
                       feat_hw: tuple[int, int]) -> bytes:
    """Bytes identifying one camera's geometry (matrices rounded to 1e-6)."""
    mats = torch.cat([K.reshape(-1), cam_from_ground.reshape(-1), input_from_image.reshape(-1)]).double()
    return np.round(mats.detach().cpu().numpy(), 6).tobytes() + np.asarray(feat_hw, np.int64).tobytes()


class VoxelPool(nn.Module):
    """Geometry -> BEV indices (cached per camera in eval mode) -> index_add pooling."""

    def __init__(self, grid: BevGrid, cache_size: int = 64):
        super().__init__()
        self.grid = grid
        self.cache_size = cache_size
        self._cache: OrderedDict[bytes, torch.Tensor] = OrderedDict()

    def indices(self, lift, feat_hw, K, cam_from_ground, input_from_image, use_cache: bool) -> torch.Tensor:
        """(B, D, h, w) BEV indices for a batch; ``lift`` is the HeightLift module."""
        if not use_cache or torch.compiler.is_exporting():
            return bev_indices(*lift(feat_hw, K, cam_from_ground, input_from_image), self.grid)
        rows = []
        for b in range(K.shape[0]):
            key = camera_fingerprint(K[b], cam_from_ground[b], input_from_image[b], feat_hw)
            if key not in self._cache:
                pts, valid = lift(feat_hw, K[b:b + 1], cam_from_ground[b:b + 1], input_from_image[b:b + 1])
                self._cache[key] = bev_indices(pts, valid, self.grid)[0]
                if len(self._cache) > self.cache_size:
                    self._cache.popitem(last=False)
            self._cache.move_to_end(key)
            rows.append(self._cache[key])
        return torch.stack(rows)

    def forward(self, height_prob: torch.Tensor, context: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
        return voxel_pool(height_prob, context, index, self.grid)
