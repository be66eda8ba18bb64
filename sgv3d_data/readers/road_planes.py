"""Road planes fitted to labelled box bottoms, one per camera (or per label frame).

Datasets whose labels live in a sensor frame without a measured road (DAIR-V2X-I and
V2X-Seq SPD's virtual LiDAR; TUMTraf's ``s110_base``, whose published calibrations
disagree by about a metre) get their road plane from the bottoms of their own boxes:

* 10 or more bottoms: a tilted plane, RANSAC then least squares on the inliers
  (:func:`~sgv3d_data.geometry.ground.fit_plane_robust`);
* 3 to 9 (a small subset): the road parallel to the frame's x-y plane at the median
  bottom height (one offset, no tilt);
* fewer: the frame's own z = 0 plane, with a warning when that is not the road.

Each plane is ``(a, b, c, d)`` in the points' frame with ``(a, b, c)`` the upward unit
normal (+z up in that frame), stored with how it was obtained (``source``: ``fitted``,
``offset`` or ``fallback z=0``).
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.geometry.ground import fit_plane_robust

#: Box bottoms needed for a tilted (RANSAC) road-plane fit, and for the one-offset fit.
MIN_PLANE_POINTS = 10
MIN_OFFSET_POINTS = 3

#: The plane used when a camera has too few boxes: its frame's z = 0.
ZERO_PLANE = {"plane_in_lidar": [0.0, 0.0, 1.0, 0.0], "source": "fallback z=0", "points": 0}


def fit_ground_planes(bottoms_by_camera: dict[str, list[np.ndarray]], *, frame: str = "virtual-LiDAR",
                      zero_is_road: bool = False) -> tuple[dict, list[str]]:
    """Road plane per camera from its box bottoms (chunks of (N, 3) points in ``frame``).

    Returns ``(planes, notes)``: ``planes[camera] = {"plane_in_lidar": [a, b, c, d], "source",
    "points", ...}`` (the key keeps its historical name: the plane is in the points' frame)
    and one human-readable line per camera. ``zero_is_road`` says whether the fallback
    z = 0 plane is the road by the dataset's own calibration (a note) or not (a warning).
    """
    planes, notes = {}, []
    for camera_id, chunks in sorted(bottoms_by_camera.items()):
        points = np.concatenate(chunks) if chunks else np.zeros((0, 3))
        if len(points) >= MIN_PLANE_POINTS:
            plane, inliers = fit_plane_robust(points)
            residual = np.abs(points[inliers] @ plane[:3] + plane[3])
            planes[camera_id] = {"plane_in_lidar": plane.tolist(), "source": "fitted",
                                 "points": int(len(points)), "inliers": int(inliers.sum()),
                                 "rms_m": float(np.sqrt(np.mean(residual ** 2)))}
            notes.append(f"{camera_id}: road plane fitted to {inliers.sum()}/{len(points)} box bottoms "
                         f"(rms {planes[camera_id]['rms_m']:.3f} m, z0 = {-plane[3] / plane[2]:.2f} m in {frame})")
        elif len(points) >= MIN_OFFSET_POINTS:
            z0 = float(np.median(points[:, 2]))
            residual = points[:, 2] - z0
            planes[camera_id] = {"plane_in_lidar": [0.0, 0.0, 1.0, -z0], "source": "offset",
                                 "points": int(len(points)), "rms_m": float(np.sqrt(np.mean(residual ** 2)))}
            notes.append(f"{camera_id}: only {len(points)} box bottoms, too few for a tilted road-plane fit (needs "
                         f"{MIN_PLANE_POINTS}); road taken parallel to the {frame} x-y plane at the median "
                         f"box bottom, z0 = {z0:.2f} m (rms {planes[camera_id]['rms_m']:.3f} m)")
        else:
            planes[camera_id] = {**ZERO_PLANE, "points": int(len(points))}
            if zero_is_road:
                notes.append(f"{camera_id}: only {len(points)} box bottoms; using the {frame} z = 0 plane "
                             "(the road by the dataset's calibration, unchecked)")
            else:
                notes.append(f"WARNING {camera_id}: only {len(points)} box bottoms; using the {frame} z = 0 plane, "
                             "which is not the road (heights will be off)")
    return planes, notes
