"""Camera-pose augmentation on the batch, on the training device (official SGV3D, kornia warp).

A roadside detector must not learn one camera's focal length, roll and pitch. With
probability ``p`` a sample's camera is replaced by a virtual camera at the same centre,
zoomed and rotated (the geometry of paper Eq. 10 with the same camera centre)::

    K'                = K with fx, fy (and skew) x f,   f ~ N(1, focal_sigma)
    R_delta           = R_x(pitch) @ R_z(roll),   roll ~ N(0, roll_sigma), pitch ~ N(0, pitch_sigma)
    cam_from_ground'  = [R_delta | 0] @ cam_from_ground          (camera frame C rotates, G stays)
    img_pix' = K' R_delta K^-1 img_pix                            (exact: the centre does not move)
    in_pix'  = input_from_image @ K' R_delta K^-1 @ input_from_image^-1 @ in_pix

The network input (and the semantic map) is warped by the last homography with kornia's
``warp_perspective`` (source -> destination pixel homography, pixel centres at integer
coordinates, as in docs/conventions.md); ``input_from_image`` stays, so the lift of an
augmented pixel through (K', cam_from_ground') is the ray of the original pixel through
(K, cam_from_ground) and ground-frame labels need no change. R_x rotates about the camera's
+x (right) axis, R_z about its optical axis, both counter-clockwise for positive angles.

Brightness (official, independent of the pose, probability ``brightness_p``): with u ~ U[0, 1)
and g the image's mean grey level (0-255), every channel is shifted by
``beta = sign(b) * min(|b|, brightness_max)``, ``b = u * (100 - g)``, then clipped to [0, 255].

The random numbers come from the dataset (a function of seed, epoch and sample index, so
runs stay deterministic across resumes and process counts) as one (6,) vector per sample:
``[pose_on, f, roll_rad, pitch_rad, brightness_on, u]``; the warp runs here, batched.
"""
from __future__ import annotations

import numpy as np
import torch
from kornia.geometry.transform import warp_perspective

from sgv3d_det.config import PoseAugment

NUM_POSE_PARAMS = 6


def sample_pose_params(rng: np.random.Generator, cfg: PoseAugment) -> np.ndarray:
    """(6,) float64 random parameters of one sample (module docstring for the layout).

    The focal factor is clipped to [0.4, 1.6] (3 sigma of the official N(1, 0.2)), so a rare
    draw cannot flip or collapse the image.
    """
    pose_on = rng.uniform() < cfg.p
    focal = float(np.clip(rng.normal(1.0, cfg.focal_sigma), 0.4, 1.6))
    roll = np.deg2rad(rng.normal(0.0, cfg.roll_sigma_deg))
    pitch = np.deg2rad(rng.normal(0.0, cfg.pitch_sigma_deg))
    bright_on = rng.uniform() < cfg.brightness_p
    return np.array([float(pose_on), focal, roll, pitch, float(bright_on), rng.uniform()])


def no_pose_params() -> np.ndarray:
    """(6,) parameters that change nothing (evaluation samples)."""
    return np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])


def rotation_delta(roll: torch.Tensor, pitch: torch.Tensor) -> torch.Tensor:
    """(B,) roll, pitch (rad) -> (B, 3, 3) ``R_x(pitch) @ R_z(roll)`` in the camera frame."""
    cr, sr, cp, sp = roll.cos(), roll.sin(), pitch.cos(), pitch.sin()
    one, zero = torch.ones_like(roll), torch.zeros_like(roll)
    r_z = torch.stack([cr, -sr, zero, sr, cr, zero, zero, zero, one], dim=-1).reshape(-1, 3, 3)
    r_x = torch.stack([one, zero, zero, zero, cp, -sp, zero, sp, cp], dim=-1).reshape(-1, 3, 3)
    return r_x @ r_z


def augmented_camera(K: torch.Tensor, cam_from_ground: torch.Tensor, focal: torch.Tensor, roll: torch.Tensor,
                     pitch: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The virtual camera and its image homography.

    K (B, 3, 3), cam_from_ground (B, 4, 4), focal / roll / pitch (B,). Returns K' (B, 3, 3),
    cam_from_ground' (B, 4, 4) and ``img_pix' <- img_pix`` homography (B, 3, 3).
    """
    K_new = K.clone()
    K_new[:, :2, :2] = K[:, :2, :2] * focal[:, None, None]
    r_delta = rotation_delta(roll, pitch)
    delta = torch.eye(4, dtype=K.dtype, device=K.device).repeat(len(K), 1, 1)
    delta[:, :3, :3] = r_delta
    homography = K_new @ r_delta @ torch.linalg.inv(K)
    return K_new, delta @ cam_from_ground, homography


def brighten(image: torch.Tensor, u: torch.Tensor, limit: float) -> torch.Tensor:
    """The official brightness shift: image (B, 3, H, W) in [0, 1], u (B,) in [0, 1)."""
    grey = (0.299 * image[:, 0] + 0.587 * image[:, 1] + 0.114 * image[:, 2]).mean(dim=(1, 2)) * 255  # (B,)
    beta = u * (100 - grey)
    beta = beta.sign() * beta.abs().clamp(max=limit)
    return (image + beta[:, None, None, None] / 255).clamp(0, 1)


def warp_labels(labels: torch.Tensor, homography: torch.Tensor) -> torch.Tensor:
    """Nearest-neighbour warp of label maps (B, H, W) int64 >= 0 by (B, 3, 3); outside -> 0."""
    warped = warp_perspective(labels[:, None].float(), homography.float(), tuple(labels.shape[-2:]), mode="nearest")
    return warped[:, 0].round().long()


def apply_pose_augment(batch: dict, brightness_max: float = 50.0) -> dict:
    """A copy of a collated batch with each sample's ``pose_params`` applied (module docstring).

    Changes ``image``, ``semantic`` (rows without a mask stay all -1), ``K`` and
    ``cam_from_ground``; every tensor stays on its device. Samples whose flags are 0 are
    returned untouched (bitwise).
    """
    params = batch["pose_params"].double()  # (B, 6)
    out = dict(batch)
    image = batch["image"]
    pose = params[:, 0] > 0
    if bool(pose.any()):
        idx = pose.nonzero()[:, 0]
        K, T = batch["K"][idx].double(), batch["cam_from_ground"][idx].double()
        A = batch["input_from_image"][idx].double()
        K_new, T_new, img_h = augmented_camera(K, T, params[idx, 1], params[idx, 2], params[idx, 3])
        in_h = (A @ img_h @ torch.linalg.inv(A)).float()  # (n, 3, 3) in_pix' <- in_pix
        image = image.clone()
        image[idx] = warp_perspective(image[idx], in_h.to(image.dtype), tuple(image.shape[-2:]), mode="bilinear")
        semantic = batch["semantic"].clone()
        has = batch["has_mask"][idx]
        if bool(has.any()):
            rows = idx[has]
            semantic[rows] = warp_labels(semantic[rows], in_h[has])
        out["semantic"] = semantic
        out["K"] = batch["K"].clone()
        out["K"][idx] = K_new.to(batch["K"].dtype)
        out["cam_from_ground"] = batch["cam_from_ground"].clone()
        out["cam_from_ground"][idx] = T_new.to(batch["cam_from_ground"].dtype)
    bright = params[:, 4] > 0
    if bool(bright.any()):
        idx = bright.nonzero()[:, 0]
        image = image.clone() if image is batch["image"] else image
        image[idx] = brighten(image[idx], params[idx, 5].to(image.dtype), brightness_max)
    out["image"] = image
    return out
