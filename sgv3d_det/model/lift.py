"""Height-based 2D -> 3D lift (BEVHeight): each pixel ray cut at the planes z = h_k in G.

Frames: the network input pixel ``q`` comes from the image pixel ``p`` by the
augmentation ``q = input_from_image @ p`` (homogeneous, 3x3); ``p = K x_C / z_C`` (OpenCV
camera); ``x_C = cam_from_ground @ x_G``. The lift undoes the augmentation, back-projects
through K, rotates the ray into G and intersects it with z = h_k::

    camera centre o = (0, 0, H) in G,   ray r = R^T K^-1 input_from_image^-1 q
    point_k = o + t_k r,   t_k = (h_k - H) / r_z,   kept when t_k > 0

so rays at or above the horizon (r_z >= 0) never reach a bin below the camera and are
dropped. Worked example: H = 6 m, a ray pitched 45 deg down along +x meets z = 0 at
x = 6 m and z = 1 m at x = 5 m.
"""
from __future__ import annotations

import torch
from torch import nn

from sgv3d_det.errors import InputError


class CalibrationError(InputError):
    """Calibration with which no pixel of the image can see the ground."""


def feature_pixel_centres(feat_hw: tuple[int, int], stride: int, device=None, dtype=torch.float32) -> torch.Tensor:
    """(h, w, 3) homogeneous input-pixel centres of a stride-``stride`` feature map.

    Cell (i, j) covers input pixels ``j*s .. j*s + s - 1``, so its centre is at
    ``u = j*s + (s - 1)/2`` (pixel centres are at integer coordinates).
    """
    h, w = feat_hw
    v = torch.arange(h, device=device, dtype=dtype) * stride + (stride - 1) / 2.0
    u = torch.arange(w, device=device, dtype=dtype) * stride + (stride - 1) / 2.0
    vv, uu = torch.meshgrid(v, u, indexing="ij")
    return torch.stack([uu, vv, torch.ones_like(uu)], dim=-1)


def inverse_3x3(m: torch.Tensor) -> torch.Tensor:
    """Inverse of (..., 3, 3) matrices by the adjugate: ``inv(m) = adj(m) / det(m)``.

    Plain products and sums (no LAPACK call), so the lift exports to ONNX, which has no
    matrix inverse. The columns of ``adj(m)`` are cross products of the rows of ``m``.

    >>> m = torch.tensor([[2.0, 0.0, 1.0], [0.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
    >>> inverse_3x3(m)
    tensor([[ 0.5000,  0.0000, -0.5000],
            [ 0.0000,  0.2500,  0.0000],
            [ 0.0000,  0.0000,  1.0000]])
    """
    r0, r1, r2 = m[..., 0, :], m[..., 1, :], m[..., 2, :]
    adj = torch.stack([torch.cross(r1, r2, dim=-1), torch.cross(r2, r0, dim=-1), torch.cross(r0, r1, dim=-1)],
                      dim=-1)  # (..., 3, 3), column k = row_{k+1} x row_{k+2}
    det = (r0 * adj[..., :, 0]).sum(-1)  # (...,) = r0 . (r1 x r2)
    return adj / det[..., None, None]


def rays_in_ground(pixels: torch.Tensor, K: torch.Tensor, cam_from_ground: torch.Tensor,
                   input_from_image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Rays of input pixels in G.

    pixels (h, w, 3) homogeneous input pixels; K (B, 3, 3); cam_from_ground (B, 4, 4);
    input_from_image (B, 3, 3). Returns origin (B, 3) (the camera centre in G) and
    directions (B, h, w, 3) (not normalised).
    """
    rot, t = cam_from_ground[:, :3, :3], cam_from_ground[:, :3, 3]
    ground_from_input = rot.transpose(1, 2) @ inverse_3x3(input_from_image @ K)  # (B, 3, 3)
    dirs = torch.einsum("bij,hwj->bhwi", ground_from_input, pixels)  # (B, h, w, 3)
    origin = -(rot.transpose(1, 2) @ t[..., None])[..., 0]  # (B, 3)
    return origin, dirs


def get_geometry(heights: torch.Tensor, pixels: torch.Tensor, K: torch.Tensor, cam_from_ground: torch.Tensor,
                 input_from_image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """G-frame points where each pixel ray meets z = h_k.

    heights (D,) metres above the ground. Returns points (B, D, h, w, 3) and valid
    (B, D, h, w) (False where the ray does not reach the plane in front of the camera).
    """
    origin, dirs = rays_in_ground(pixels, K, cam_from_ground, input_from_image)
    rz = dirs[..., 2][:, None]  # (B, 1, h, w)
    dz = heights[None, :, None, None] - origin[:, 2, None, None, None]  # (B, D, 1, 1)
    safe_rz = torch.where(rz.abs() > 1e-9, rz, torch.full_like(rz, 1e-9))
    t = dz / safe_rz  # (B, D, h, w)
    valid = (t > 0) & (rz.abs() > 1e-9)
    points = origin[:, None, None, None, :] + t[..., None] * dirs[:, None]  # (B, D, h, w, 3)
    return points, valid


def check_sees_ground(K, cam_from_ground, width: int, height: int) -> None:
    """Raise CalibrationError when every pixel of a (height, width) image looks at or
    above the horizon (K (3, 3), cam_from_ground (4, 4), array-likes)."""
    K = torch.as_tensor(K, dtype=torch.float64).reshape(1, 3, 3)
    T = torch.as_tensor(cam_from_ground, dtype=torch.float64).reshape(1, 4, 4)
    corners = torch.tensor([[[0.0, 0.0, 1.0], [width - 1.0, 0.0, 1.0]],
                            [[0.0, height - 1.0, 1.0], [width - 1.0, height - 1.0, 1.0]]], dtype=torch.float64)
    origin, dirs = rays_in_ground(corners, K, T, torch.eye(3, dtype=torch.float64)[None])
    if origin[0, 2] <= 0:
        raise CalibrationError(f"camera is at or below the ground (height {float(origin[0, 2]):.3f} m)")
    if not bool((dirs[..., 2] < 0).any()):
        raise CalibrationError("calibration puts the whole image above the horizon: no pixel ray "
                               "reaches the ground (check the sign of cam_from_ground / the pitch)")


class HeightLift(nn.Module):
    """Holds the height bins and the feature stride; computes the lift geometry."""

    def __init__(self, heights_m, stride: int = 16):
        super().__init__()
        self.stride = stride
        self.register_buffer("heights", torch.as_tensor(heights_m, dtype=torch.float32), persistent=False)

    def forward(self, feat_hw: tuple[int, int], K: torch.Tensor, cam_from_ground: torch.Tensor,
                input_from_image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Geometry for a (h, w) feature map: points (B, D, h, w, 3) in G and valid (B, D, h, w).

        Computed in float64 (the matrices are inverted) and returned as float32.
        """
        pixels = feature_pixel_centres(feat_hw, self.stride, K.device, torch.float64)
        points, valid = get_geometry(self.heights.double(), pixels, K.double(), cam_from_ground.double(),
                                     input_from_image.double())
        return points.float(), valid
