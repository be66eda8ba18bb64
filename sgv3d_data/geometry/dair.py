"""DAIR-V2X-I virtual-LiDAR boxes <-> ground-frame boxes.

DAIR-V2X-I labels live in the virtual-LiDAR frame L (+z up, x-y parallel to the ground
but z = 0 *not* on the road, ``docs/datasets.md``): geometric centre ``3d_location``,
``3d_dimensions`` l w h, and ``rotation`` = yaw about L's +z from +x to the length axis.
The road plane is estimated per camera from the boxes' bottoms (``fit_plane_robust``),
which defines the ground frame G; this module maps boxes between L and G. The heading
is carried through :mod:`heading` so the conversion is exact both ways even when the
fitted plane is slightly tilted against L's x-y plane.
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.geometry.boxes import wrap_angle
from sgv3d_data.geometry.checks import as_array
from sgv3d_data.geometry.ground import cam_from_ground_from_plane
from sgv3d_data.geometry.heading import theta_for_ground_yaw, yaw_in_ground


def plane_in_cam_from_lidar_plane(plane_in_lidar, cam_from_lidar) -> np.ndarray:
    """Map a plane ``n_L . p + d_L = 0`` in L into the camera frame (normal direction kept)."""
    plane = as_array(plane_in_lidar, "plane_in_lidar", (4,))
    T = as_array(cam_from_lidar, "cam_from_lidar", (4, 4))
    n_cam = T[:3, :3] @ plane[:3]
    return np.concatenate([n_cam, [plane[3] - n_cam @ T[:3, 3]]])


def ground_from_lidar(plane_in_lidar, cam_from_lidar) -> np.ndarray:
    """(4, 4) ``ground_from_lidar`` for a road plane given in L (upward normal)."""
    cam_from_ground = cam_from_ground_from_plane(plane_in_cam_from_lidar_plane(plane_in_lidar, cam_from_lidar))
    return np.linalg.inv(cam_from_ground) @ np.asarray(cam_from_lidar, dtype=np.float64)


def ground_boxes_from_lidar(boxes_lidar, ground_from_lidar_T) -> np.ndarray:
    """(N, 7) L boxes ``(x, y, z, l, w, h, rotation)`` (geometric centres) -> (N, 7) G boxes."""
    b = as_array(boxes_lidar, "boxes_lidar", (-1, 7))
    T = as_array(ground_from_lidar_T, "ground_from_lidar", (4, 4))
    centre = b[:, :3] @ T[:3, :3].T + T[:3, 3]
    yaw = yaw_in_ground(b[:, 6], T[:3, 0], T[:3, 1])
    return np.column_stack([centre, b[:, 3:6], wrap_angle(yaw)])


def lidar_boxes_from_ground(boxes, ground_from_lidar_T) -> np.ndarray:
    """Inverse of :func:`ground_boxes_from_lidar`."""
    b = as_array(boxes, "boxes", (-1, 7))
    T = as_array(ground_from_lidar_T, "ground_from_lidar", (4, 4))
    centre = (b[:, :3] - T[:3, 3]) @ T[:3, :3]
    rotation = theta_for_ground_yaw(b[:, 6], T[:3, 0], T[:3, 1])
    return np.column_stack([centre, b[:, 3:6], wrap_angle(rotation)])
