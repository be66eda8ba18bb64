"""``ssdg calibrate``: an image (or a video's first frame) and control points -> calibration file + picture."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgv3d_data.calibration.file import write_calibration
from sgv3d_data.calibration.fit import Calibration, CalibrationInputError, ControlPoints, calibrate
from sgv3d_data.calibration.overlay import draw_calibration
from sgv3d_data.calibration.points import read_points_csv
from sgv3d_data.jobs import OutputExistsError
from sgv3d_data.video import open_source
from sgv3d_data.viz.png import save_png


@dataclass(frozen=True)
class CalibrateConfig:
    """Intrinsics given to ``ssdg calibrate`` (neither: the focal length is fitted).

    Attributes:
        K_file: a file holding K: nine numbers (row-major) or JSON with a ``"K"`` entry.
        focal_px: ``(fx, fy)`` in pixels (principal point at ``principal_point``).
        principal_point: ``(cx, cy)`` in pixels (None: the image centre).
    """

    K_file: str | None = None
    focal_px: tuple[float, float] | None = None
    principal_point: tuple[float, float] | None = None

    def __post_init__(self):
        if self.K_file is not None and (self.focal_px is not None or self.principal_point is not None):
            raise ValueError("give a K file, or a focal length (and principal point), not both")


def read_k_file(path: Path) -> np.ndarray:
    """K (3, 3) from nine numbers (spaces, commas or newlines) or a JSON document with ``"K"``."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise CalibrationInputError(f"{path}: cannot read K ({err})") from None
    try:
        values = np.asarray(json.loads(text)["K"], np.float64) if text.lstrip().startswith("{") else \
            np.array([float(v) for v in text.replace(",", " ").split()])
    except (ValueError, KeyError, TypeError):
        raise CalibrationInputError(f"{path}: expected nine numbers or JSON with a 'K' entry") from None
    if values.size != 9:
        raise CalibrationInputError(f"{path}: K needs nine numbers, got {values.size}")
    return values.reshape(3, 3)


def overlay_path(out_json: Path) -> Path:
    """Where the picture of a calibration goes: ``OUT.json`` -> ``OUT.png``."""
    return Path(out_json).with_suffix(".png")


def calibrate_image(image: Path, points_csv: Path, out_json: Path, config: CalibrateConfig,
                    overwrite: bool = False) -> tuple[Calibration, ControlPoints]:
    """Fit the camera of ``image`` (a picture, a video or a frame folder: its first frame) to the
    points of ``points_csv``; write ``out_json`` and its picture :func:`overlay_path`."""
    out_json = Path(out_json)
    for path in (out_json, overlay_path(out_json)):
        if path.exists() and not overwrite:
            raise OutputExistsError(f"{path} exists; pass --overwrite to replace it")
    source = open_source(Path(image))
    frame = source.read(0)
    points = read_points_csv(points_csv)
    K = read_k_file(Path(config.K_file)) if config.K_file else None
    calib = calibrate(points, source.width, source.height, K=K, focal_px=config.focal_px,
                      principal_point=config.principal_point)
    write_calibration(out_json, calib, points)
    save_png(overlay_path(out_json), draw_calibration(frame, calib, points))
    return calib, points
