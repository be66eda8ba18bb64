"""A pinhole camera with its ground frame: intrinsics, ``cam_from_ground`` and image size.

Pixel frame: origin at the centre of the top-left pixel, u right, v down, so pixel
centres sit at integer coordinates and the image spans [-0.5, W - 0.5] x [-0.5, H - 0.5].
Projection is plain pinhole, ``u = fx x / z + cx``, ``v = fy y / z + cy`` (no distortion).

>>> import numpy as np
>>> from sgv3d_data.geometry.ground import cam_from_ground_from_plane
>>> cam = Camera(K=np.array([[1000., 0, 960], [0, 1000, 540], [0, 0, 1]]),
...              cam_from_ground=cam_from_ground_from_plane([0, -1, 0, 5.0]), width=1920, height=1080)
>>> cam.height_m
5.0
>>> uv, depth = cam.project_ground(np.array([[20.0, 0.0, 0.0]]))  # road point 20 m ahead
>>> uv.round(3).tolist(), depth.round(3).tolist()
([[960.0, 790.0]], [20.0])
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.checks import as_array, require_finite
from sgv3d_data.geometry.ground import GroundPlaneError, camera_height

# Smallest depth (m) at which a point counts as in front of the camera.
NEAR_PLANE_M = 0.1


class GeometryError(DataError):
    """Calibration that cannot describe a real camera (singular K, not a rotation, ...)."""


def validate_intrinsics(K) -> np.ndarray:
    """Return K (3, 3) float64 or raise GeometryError when non-finite, singular or skewed wrong."""
    try:
        K = require_finite(as_array(K, "K", (3, 3)), "K")
    except ValueError as err:
        raise GeometryError(str(err)) from None
    if K[0, 0] <= 0 or K[1, 1] <= 0 or abs(np.linalg.det(K)) < 1e-9:
        raise GeometryError(f"K is singular or has non-positive focal lengths (fx={K[0, 0]}, fy={K[1, 1]})")
    if not np.allclose(K[2], [0.0, 0.0, 1.0], atol=1e-9):
        raise GeometryError(f"K's last row must be (0, 0, 1), got {K[2].tolist()}")
    return K


def validate_rotation(rot, name: str = "rotation", tol: float = 1e-3) -> np.ndarray:
    """Return ``rot`` (3, 3) or raise GeometryError if it is not orthonormal with det +1."""
    try:
        rot = require_finite(as_array(rot, name, (3, 3)), name)
    except ValueError as err:
        raise GeometryError(str(err)) from None
    err = np.abs(rot @ rot.T - np.eye(3)).max()
    if err > tol or np.linalg.det(rot) < 0:
        raise GeometryError(
            f"{name} is not a rotation (|R R^T - I| = {err:.2e}, det = {np.linalg.det(rot):.3f})"
        )
    return rot


@dataclass(frozen=True)
class Camera:
    """A calibrated roadside camera.

    Attributes:
        K: (3, 3) intrinsics in pixels.
        cam_from_ground: (4, 4) rigid transform, ``p_C = cam_from_ground @ p_G``.
        width, height: image size in pixels.
    """

    K: np.ndarray
    cam_from_ground: np.ndarray
    width: int
    height: int

    def __post_init__(self):
        object.__setattr__(self, "K", validate_intrinsics(self.K))
        try:
            T = require_finite(as_array(self.cam_from_ground, "cam_from_ground", (4, 4)), "cam_from_ground")
        except ValueError as err:
            raise GeometryError(str(err)) from None
        validate_rotation(T[:3, :3], "cam_from_ground rotation")
        if not np.allclose(T[3], [0, 0, 0, 1]):
            raise GeometryError("cam_from_ground's last row must be (0, 0, 0, 1)")
        object.__setattr__(self, "cam_from_ground", T)
        if camera_height(T) <= 0:
            raise GroundPlaneError(f"camera is at or below its ground plane (height {camera_height(T):.3f} m)")
        if int(self.width) <= 0 or int(self.height) <= 0:
            raise GeometryError(f"image size must be positive, got {self.width}x{self.height}")

    @property
    def height_m(self) -> float:
        """Camera height above the ground plane (m)."""
        return camera_height(self.cam_from_ground)

    @property
    def ground_from_cam(self) -> np.ndarray:
        """(4, 4) inverse of ``cam_from_ground``."""
        rot, t = self.cam_from_ground[:3, :3], self.cam_from_ground[:3, 3]
        out = np.eye(4)
        out[:3, :3] = rot.T
        out[:3, 3] = -rot.T @ t
        return out

    def ground_to_cam(self, points_ground) -> np.ndarray:
        """(..., 3) points in G -> (..., 3) points in C."""
        pts = np.asarray(points_ground, dtype=np.float64)
        return pts @ self.cam_from_ground[:3, :3].T + self.cam_from_ground[:3, 3]

    def cam_to_ground(self, points_cam) -> np.ndarray:
        """(..., 3) points in C -> (..., 3) points in G."""
        pts = np.asarray(points_cam, dtype=np.float64)
        return (pts - self.cam_from_ground[:3, 3]) @ self.cam_from_ground[:3, :3]

    def project_cam(self, points_cam):
        """Project (..., 3) camera-frame points: returns ``(uv (..., 2), depth (...))``.

        Points at depth <= 0 get non-finite or meaningless uv; check ``depth`` first.
        """
        pts = np.asarray(points_cam, dtype=np.float64)
        depth = pts[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uvw = pts @ self.K.T
            uv = uvw[..., :2] / uvw[..., 2:3]
        return uv, depth

    def project_ground(self, points_ground):
        """Project (..., 3) ground-frame points: returns ``(uv (..., 2), depth (...))``."""
        return self.project_cam(self.ground_to_cam(points_ground))

    def unproject(self, uv, depth) -> np.ndarray:
        """Pixels (..., 2) at depths (...) along the optical axis -> (..., 3) points in C."""
        uv = np.asarray(uv, dtype=np.float64)
        rays = self.pixel_rays_cam(uv)
        return rays * np.asarray(depth, dtype=np.float64)[..., None]

    def pixel_rays_cam(self, uv) -> np.ndarray:
        """(..., 2) pixels -> (..., 3) rays in C scaled to z = 1."""
        uv = np.asarray(uv, dtype=np.float64)
        ones = np.ones(uv.shape[:-1] + (1,))
        return np.concatenate([uv, ones], axis=-1) @ np.linalg.inv(self.K).T

    def pixel_rays_ground(self, uv) -> np.ndarray:
        """(..., 2) pixels -> (..., 3) unit ray directions in G (origin: the camera at (0, 0, H))."""
        rays = self.pixel_rays_cam(uv) @ self.cam_from_ground[:3, :3]
        return rays / np.linalg.norm(rays, axis=-1, keepdims=True)

    def ground_points_of_pixels(self, uv, height_above_ground=0.0):
        """Where pixel rays meet the plane ``z = height_above_ground`` in G.

        Returns ``(points (..., 3), valid (...))``; ``valid`` is False for rays at or
        above the horizon (they never reach the plane in front of the camera).
        """
        rays = self.pixel_rays_ground(uv)
        dz = np.asarray(height_above_ground, dtype=np.float64) - self.height_m
        with np.errstate(divide="ignore", invalid="ignore"):
            t = dz / rays[..., 2]
        valid = np.isfinite(t) & (t > 0)
        origin = np.array([0.0, 0.0, self.height_m])
        points = origin + np.where(valid, t, 0.0)[..., None] * rays
        return points, valid
