"""The calibration file of one fixed camera (what ``ssdg calibrate`` writes, ``ssdg import-video`` reads).

JSON, every matrix row-major as nested lists::

    {
      "format": "sgv3d-calibration/1",
      "image_size": [W, H],                 # pixels
      "K": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],
      "cam_from_ground": 4x4,               # p_C = cam_from_ground @ p_G (docs/conventions.md)
      "denorm": [a, b, c, d],               # road plane in C, upward unit normal, d = camera height
      "camera_height": H,                   # metres
      "pitch_deg": ..., "roll_deg": ...,
      "rms_px": ...,                        # reprojection error of the control points
      "ground_from_user": 4x4,              # the control points' own frame U -> G
      "focal_fitted": true | false,
      "points": [{"name", "u", "v", "x", "y", "residual_px"}, ...]
    }

Only ``image_size``, ``K`` and ``cam_from_ground`` are read back; ``denorm`` and
``camera_height`` must agree with ``cam_from_ground`` (a hand-edited file that breaks
this is refused).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.calibration.fit import Calibration, ControlPoints
from sgv3d_data.errors import DataError
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import plane_in_cam_from_cam_from_ground

FORMAT = "sgv3d-calibration/1"


class CalibrationFileError(DataError):
    """A calibration file that cannot be read; the message names the file."""


def calibration_json(calib: Calibration, points: ControlPoints) -> dict:
    """The JSON document of ``calib`` fitted to ``points`` (layout in the module docstring)."""
    pitch, roll = calib.pitch_roll_deg
    return {
        "format": FORMAT,
        "image_size": [calib.width, calib.height],
        "K": calib.K.tolist(),
        "cam_from_ground": calib.cam_from_ground.tolist(),
        "denorm": calib.denorm.tolist(),
        "camera_height": calib.camera_height,
        "pitch_deg": pitch,
        "roll_deg": roll,
        "rms_px": calib.rms_px,
        "ground_from_user": calib.ground_from_user.tolist(),
        "focal_fitted": calib.focal_fitted,
        "points": [{"name": name, "u": float(uv[0]), "v": float(uv[1]), "x": float(xy[0]), "y": float(xy[1]),
                    "residual_px": float(r)}
                   for name, uv, xy, r in zip(points.names, points.uv, points.xy, calib.residuals_px)],
    }


def write_calibration(path: Path, calib: Calibration, points: ControlPoints) -> None:
    """Write the calibration file ``path`` atomically."""
    write_text_atomic(Path(path), json.dumps(calibration_json(calib, points), indent=2) + "\n")


@dataclass(frozen=True)
class CameraFile:
    """A camera read from a calibration file: ``camera`` and the file it came from."""

    camera: Camera
    path: Path


def read_calibration(path: Path) -> CameraFile:
    """The camera of the calibration file ``path``; CalibrationFileError naming the file and the problem."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CalibrationFileError(f"{path}: not a readable calibration file ({err})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise CalibrationFileError(f"{path}: not a calibration file of `ssdg calibrate` (format {FORMAT!r} expected)")
    try:
        width, height = (int(v) for v in doc["image_size"])
        camera = Camera(np.array(doc["K"], np.float64), np.array(doc["cam_from_ground"], np.float64), width, height)
    except KeyError as err:
        raise CalibrationFileError(f"{path}: missing field {err}") from None
    except (TypeError, ValueError) as err:  # GeometryError is a ValueError
        raise CalibrationFileError(f"{path}: {err}") from None
    plane = plane_in_cam_from_cam_from_ground(camera.cam_from_ground)
    for name, want in (("denorm", plane), ("camera_height", plane[3])):
        if name in doc and not np.allclose(np.asarray(doc[name], np.float64), want, atol=1e-6):
            raise CalibrationFileError(f"{path}: {name} disagrees with cam_from_ground")
    return CameraFile(camera, path)
