"""The picture that shows whether a calibration fits: the road grid and the control points.

Grid lines every :data:`GRID_STEP_M` metres of the control points' own frame U (where the
user measured them), drawn where the camera sees the road up to :data:`GRID_RANGE_M`;
each point is a circle where the user clicked it and a cross where the fit puts it,
with its number. Straight road lines stay straight under a pinhole camera, so each grid
line is one segment cut to the near plane and the image.
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.calibration.fit import Calibration, ControlPoints
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.viz.boxes import check_image, draw_segment
from sgv3d_data.viz.text import put_text

GRID_STEP_M = 5.0
GRID_RANGE_M = 150.0
_GRID, _AXIS, _CLICKED, _FITTED = (255, 255, 0), (255, 80, 80), (0, 255, 0), (255, 0, 255)


def _visible_extent(camera: Camera, user_from_ground: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(min_xy, max_xy) in U of the road the camera sees within GRID_RANGE_M, or None."""
    us, vs = np.meshgrid(np.linspace(0, camera.width - 1, 33), np.linspace(0, camera.height - 1, 33))
    ground, valid = camera.ground_points_of_pixels(np.stack([us, vs], -1).reshape(-1, 2))
    ground = ground[valid & (np.linalg.norm(ground[:, :2], axis=1) < GRID_RANGE_M)]
    if not len(ground):
        return None
    user = ground @ user_from_ground[:3, :3].T + user_from_ground[:3, 3]
    lo = np.floor(user[:, :2].min(0) / GRID_STEP_M) * GRID_STEP_M
    hi = np.ceil(user[:, :2].max(0) / GRID_STEP_M) * GRID_STEP_M
    return lo, hi


def draw_calibration(image_rgb: np.ndarray, calib: Calibration, points: ControlPoints) -> np.ndarray:
    """A copy of ``image_rgb`` (H, W, 3) uint8 with the grid, the points and the fit's numbers."""
    out = np.ascontiguousarray(check_image(image_rgb, "image_rgb").copy())
    camera = Camera(calib.K, calib.cam_from_ground, calib.width, calib.height)
    user_from_ground = np.linalg.inv(calib.ground_from_user)
    cam_from_user = calib.cam_from_ground @ calib.ground_from_user
    extent = _visible_extent(camera, user_from_ground)

    def to_cam(xy):
        return cam_from_user[:3, :3] @ np.array([xy[0], xy[1], 0.0]) + cam_from_user[:3, 3]

    if extent is not None:
        (x0, y0), (x1, y1) = extent
        for x in np.arange(x0, x1 + GRID_STEP_M / 2, GRID_STEP_M):
            draw_segment(out, camera, to_cam((x, y0)), to_cam((x, y1)), _AXIS if x == 0 else _GRID, 1)
        for y in np.arange(y0, y1 + GRID_STEP_M / 2, GRID_STEP_M):
            draw_segment(out, camera, to_cam((x0, y)), to_cam((x1, y)), _AXIS if y == 0 else _GRID, 1)
    fitted, _ = camera.project_cam(np.stack([to_cam(xy) for xy in points.xy]))
    for k, (clicked, where) in enumerate(zip(points.uv, fitted), start=1):
        c = tuple(int(round(v)) for v in clicked)
        f = tuple(int(round(v)) for v in where)
        cv2.circle(out, c, 6, _CLICKED, 2, cv2.LINE_AA)
        cv2.drawMarker(out, f, _FITTED, cv2.MARKER_CROSS, 10, 2, cv2.LINE_AA)
        put_text(out, str(k), (c[0] + 8, c[1] - 8), _CLICKED)
    pitch, roll = calib.pitch_roll_deg
    put_text(out, f"height {calib.camera_height:.2f} m  pitch {pitch:.2f} deg  roll {roll:.2f} deg  "
                  f"rms {calib.rms_px:.2f} px  grid {GRID_STEP_M:g} m", (8, 20))
    return out
