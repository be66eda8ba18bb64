"""Ground planes and the ground frame G built from them.

A ground plane in the camera frame C is ``(a, b, c, d)`` with ``a x + b y + c z + d = 0``,
``n = (a, b, c)`` the *upward* unit normal in C and ``d = H`` the camera height (this is
Rope3D's ``denorm``). The ground frame G it defines::

          camera at (0, 0, H)
             o----> optical axis
            /|\\
           / | \\        +z (up, the plane normal)
          /  |H          ^   +x: optical axis projected onto the ground
    ground ---+---> +x    |  /
         foot = origin    | /   +y = z cross x (to the left)
                          +----> x

``cam_from_ground`` (4x4) maps ``p_C = R p_G + t`` with ``R = [x_G y_G z_G]`` (the G axes
written in C, as columns) and ``t = -H n``.

Worked example: a camera 6 m up pitched 12 deg down with no roll has
``n = (0, -cos 12deg, -sin 12deg)``; its ground foot is at ``-H n = (0, 5.869, 1.247)`` in C.

>>> import numpy as np
>>> p = np.deg2rad(12.0)
>>> T = cam_from_ground_from_plane([0.0, -np.cos(p), -np.sin(p), 6.0])
>>> (T @ [0, 0, 0, 1])[:3].round(3).tolist()
[0.0, 5.869, 1.247]
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.checks import as_array, require_finite

# How close the optical axis may come to the plane normal before the ground x axis
# (its projection onto the plane) is undefined: a camera looking straight down.
_MIN_AXIS_PROJECTION = 1e-6


class GroundPlaneError(DataError):
    """A ground plane that cannot define a ground frame (camera on or under it, zero normal)."""


def normalise_plane(plane) -> np.ndarray:
    """Scale ``(a, b, c, d)`` so that ``(a, b, c)`` has unit length; reject a zero normal."""
    plane = require_finite(as_array(plane, "plane", (4,)), "plane")
    norm = np.linalg.norm(plane[:3])
    if norm < 1e-12:
        raise GroundPlaneError("ground plane has a zero normal")
    return plane / norm


def cam_from_ground_from_plane(plane_in_cam) -> np.ndarray:
    """``cam_from_ground`` (4, 4) from a ground plane ``(a, b, c, d)`` in the camera frame.

    ``(a, b, c)`` must point up (away from the ground, toward the camera side) so that
    ``d`` (after normalising) is the camera height and positive; a camera on or under
    its plane raises :class:`GroundPlaneError`.
    """
    plane = normalise_plane(plane_in_cam)
    n, height = plane[:3], plane[3]
    if height <= 0:
        raise GroundPlaneError(
            f"camera is at or below its ground plane (height {height:.3f} m); "
            "the plane normal must point up, toward the camera"
        )
    optical_axis = np.array([0.0, 0.0, 1.0])
    x_axis = optical_axis - (optical_axis @ n) * n
    if np.linalg.norm(x_axis) < _MIN_AXIS_PROJECTION:
        raise GroundPlaneError("optical axis is perpendicular to the ground: ground x axis undefined")
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(n, x_axis)
    cam_from_ground = np.eye(4)
    cam_from_ground[:3, :3] = np.stack([x_axis, y_axis, n], axis=1)
    cam_from_ground[:3, 3] = -height * n
    return cam_from_ground


def check_camera_looks_down(plane_in_cam) -> None:
    """Raise GroundPlaneError unless the camera's optical axis meets the ground plane ahead.

    A roadside camera looks down on its road: along the optical axis ``(0, 0, 1)`` the
    plane ``n . p + H = 0`` (upward ``n``, ``H > 0``) is reached at depth ``-H / c``,
    which is in front of the camera only when ``c = n . (0, 0, 1) < 0``. A plane seen
    from below (e.g. a ``denorm`` with its normal flipped, ``-a -b -c d``) or from
    level has ``c >= 0`` and would put the road above the horizon.

    >>> p = np.deg2rad(12.0)
    >>> check_camera_looks_down([0.0, -np.cos(p), -np.sin(p), 6.0])
    >>> try:
    ...     check_camera_looks_down([0.0, np.cos(p), np.sin(p), 6.0])  # the same plane, normal flipped
    ... except GroundPlaneError as err:
    ...     print(str(err)[:48])
    the camera does not look down on this ground pla
    """
    plane = normalise_plane(plane_in_cam)
    if plane[3] > 0 and plane[2] < 0:
        return
    raise GroundPlaneError(
        "the camera does not look down on this ground plane (its optical axis does not meet it ahead: "
        f"normal . axis = {plane[2]:+.3f}, must be < 0); is the normal (a, b, c) flipped? It must point up, "
        "out of the road")


def ground_gap_m(boxes) -> float:
    """Median distance (m) of (N, 7) ground-frame boxes' bottoms from the ground (0 for none).

    A box's bottom is ``z - h / 2`` (geometric-centre convention); labels that sit on
    their frame's ground plane give a few centimetres, a wrong ground plane metres.

    >>> ground_gap_m([[10, 0, 0.75, 4, 2, 1.5, 0], [20, 1, 12.8, 4, 2, 1.6, 0]])
    6.0
    """
    b = as_array(boxes, "boxes", (-1, 7))
    return float(np.median(np.abs(b[:, 2] - b[:, 5] / 2))) if len(b) else 0.0


def plane_in_cam_from_cam_from_ground(cam_from_ground) -> np.ndarray:
    """The ground plane ``(a, b, c, d)`` in C (Rope3D ``denorm``) of a ``cam_from_ground``."""
    cam_from_ground = as_array(cam_from_ground, "cam_from_ground", (4, 4))
    n = cam_from_ground[:3, 2]
    d = -n @ cam_from_ground[:3, 3]
    return np.concatenate([n, [d]])


def plane_in_cam_from_pose(cam_from_world, plane_in_world) -> np.ndarray:
    """Express a world plane ``n_w . p_w + d_w = 0`` in the camera frame.

    ``cam_from_world`` (4, 4) maps world points into C. The returned plane keeps the
    world normal's direction, so pass an upward ``n_w`` to get a ``denorm``.
    """
    cam_from_world = as_array(cam_from_world, "cam_from_world", (4, 4))
    plane = normalise_plane(plane_in_world)
    world_from_cam = np.linalg.inv(cam_from_world)
    n_cam = cam_from_world[:3, :3] @ plane[:3]
    d_cam = plane[:3] @ world_from_cam[:3, 3] + plane[3]
    return np.concatenate([n_cam, [d_cam]])


def camera_height(cam_from_ground) -> float:
    """Height (m) of the camera centre above the ground: the z of ``ground_from_cam @ 0``."""
    cam_from_ground = as_array(cam_from_ground, "cam_from_ground", (4, 4))
    rot, t = cam_from_ground[:3, :3], cam_from_ground[:3, 3]
    return float(-(rot.T @ t)[2])


def fit_plane_robust(points, *, inlier_m: float = 0.15, iterations: int = 200, seed: int = 0):
    """Fit a plane to (N, 3) points by RANSAC then least squares on the inliers.

    Returns ``(plane, inlier_mask)`` with ``plane = (a, b, c, d)``, unit normal oriented
    so that ``c >= 0`` (+z up in the points' frame). Raises GroundPlaneError with fewer
    than 3 non-collinear points. Deterministic for a given ``seed``.
    """
    pts = require_finite(as_array(points, "points", (-1, 3)), "points")
    if len(pts) < 3:
        raise GroundPlaneError(f"need at least 3 points to fit a plane, got {len(pts)}")
    rng = np.random.default_rng(seed)
    best = None
    best_count = -1
    for _ in range(iterations if len(pts) > 3 else 1):
        idx = rng.choice(len(pts), 3, replace=False) if len(pts) > 3 else np.arange(3)
        p0, p1, p2 = pts[idx]
        normal = np.cross(p1 - p0, p2 - p0)
        if np.linalg.norm(normal) < 1e-9:
            continue
        normal /= np.linalg.norm(normal)
        count = int((np.abs((pts - p0) @ normal) < inlier_m).sum())
        if count > best_count:
            best, best_count = (normal, p0), count
    if best is None:
        raise GroundPlaneError("points are collinear: no plane")
    normal, p0 = best
    inliers = np.abs((pts - p0) @ normal) < inlier_m
    centre = pts[inliers].mean(axis=0)
    _, _, vt = np.linalg.svd(pts[inliers] - centre)
    normal = vt[-1]
    if normal[2] < 0:
        normal = -normal
    plane = np.concatenate([normal, [-normal @ centre]])
    return plane, np.abs(pts @ normal + plane[3]) < inlier_m


def camera_pitch_roll_deg(plane_in_cam) -> tuple[float, float]:
    """``(pitch, roll)`` in degrees of a camera over the plane ``(a, b, c, d)`` (upward normal in C).

    Pitch is the downward tilt of the optical axis, ``asin(-c)``; roll the rotation about
    it, ``atan2(-a, -b)``.
    Inverse of :func:`sgv3d_data.synth.scene.ground_normal_in_cam`.

    >>> p, r = np.deg2rad(12.0), np.deg2rad(-1.5)
    >>> n = [-np.sin(r) * np.cos(p), -np.cos(r) * np.cos(p), -np.sin(p)]
    >>> [round(v, 6) for v in camera_pitch_roll_deg([*n, 6.0])]
    [12.0, -1.5]
    """
    a, b, c, _ = normalise_plane(plane_in_cam)
    return float(np.rad2deg(np.arcsin(-c))), float(np.rad2deg(np.arctan2(-a, -b)))
