"""The picture that shows whether a calibration fits: the road grid and the control points.

Grid lines every :data:`GRID_STEP_M` metres of the control points' own frame U (where the
user measured them; its x = 0 and y = 0 lines in red), out to 3 times the farthest
control point from the camera's foot; each point is a circle where the user clicked it
and a cross where the fit puts it, with its number. Straight road lines stay straight
under a pinhole camera, so each grid edge is one segment cut to the near plane and the
image.
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.calibration.fit import Calibration, ControlPoints
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.viz.boxes import check_image, draw_segment
from sgv3d_data.viz.text import put_text, text_size

GRID_STEP_M = 5.0
#: The grid reaches 3 times as far as the farthest control point, within these bounds (m).
GRID_RANGE_M = (30.0, 120.0)
_GRID, _AXIS, _CLICKED, _FITTED = (255, 255, 0), (255, 80, 80), (0, 255, 0), (255, 0, 255)


def _grid_edges(calib: Calibration, points: ControlPoints) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """Grid edges ``(a_U (2,), b_U (2,), on_axis)`` between neighbouring 5 m nodes of U whose ends
    both lie within the grid's range of the camera's foot (the origin of G)."""
    ground_xy = points.xy @ calib.ground_from_user[:2, :2].T + calib.ground_from_user[:2, 3]
    reach = float(np.clip(3.0 * np.linalg.norm(ground_xy, axis=1).max(), *GRID_RANGE_M))
    user_from_ground = np.linalg.inv(calib.ground_from_user)
    foot_u = user_from_ground[:2, 3]
    lo = np.floor((foot_u - reach) / GRID_STEP_M) * GRID_STEP_M
    hi = np.ceil((foot_u + reach) / GRID_STEP_M) * GRID_STEP_M
    xs = np.arange(lo[0], hi[0] + GRID_STEP_M / 2, GRID_STEP_M)
    ys = np.arange(lo[1], hi[1] + GRID_STEP_M / 2, GRID_STEP_M)

    def near(p):
        return np.linalg.norm(p - foot_u) <= reach

    edges = []
    for x in xs:
        for y in ys:
            a = np.array([x, y])
            for b, on_axis in ((a + [GRID_STEP_M, 0.0], y == 0), (a + [0.0, GRID_STEP_M], x == 0)):
                if near(a) and near(b):
                    edges.append((a, b, bool(on_axis)))
    return edges


def draw_calibration(image_rgb: np.ndarray, calib: Calibration, points: ControlPoints) -> np.ndarray:
    """A copy of ``image_rgb`` (H, W, 3) uint8 with the grid, the points and the fit's numbers."""
    out = np.ascontiguousarray(check_image(image_rgb, "image_rgb").copy())
    camera = Camera(calib.K, calib.cam_from_ground, calib.width, calib.height)
    cam_from_user = calib.cam_from_ground @ calib.ground_from_user

    def to_cam(xy):
        return cam_from_user[:3, :3] @ np.array([xy[0], xy[1], 0.0]) + cam_from_user[:3, 3]

    for a, b, on_axis in _grid_edges(calib, points):
        draw_segment(out, camera, to_cam(a), to_cam(b), _AXIS if on_axis else _GRID, 1)
    fitted, _ = camera.project_cam(np.stack([to_cam(xy) for xy in points.xy]))
    for k, (clicked, where) in enumerate(zip(points.uv, fitted), start=1):
        c = tuple(int(round(v)) for v in clicked)
        f = tuple(int(round(v)) for v in where)
        cv2.circle(out, c, 6, _CLICKED, 2, cv2.LINE_AA)
        cv2.drawMarker(out, f, _FITTED, cv2.MARKER_CROSS, 10, 2, cv2.LINE_AA)
        put_text(out, str(k), (c[0] + 8, c[1] - 8), _CLICKED)
    pitch, roll = calib.pitch_roll_deg
    text = (f"height {calib.camera_height:.2f} m  pitch {pitch:.2f} deg  roll {roll:.2f} deg  "
            f"rms {calib.rms_px:.2f} px  grid {GRID_STEP_M:g} m")
    scale = 0.45 if out.shape[1] >= 480 else 0.3
    width, height = text_size(text, scale)
    cv2.rectangle(out, (0, 0), (min(out.shape[1] - 1, width + 12), height + 12), (0, 0, 0), -1)
    put_text(out, text, (6, height + 5), scale=scale, outline=None)
    return out
