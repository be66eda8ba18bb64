"""Camera ids: from the dataset, from ``camera_ids.json``, or a calibration fingerprint."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError

CAMERA_IDS_FILE = "camera_ids.json"


def calibration_fingerprint(K, extra) -> str:
    """``cam-<8 hex>`` from intrinsics (rounded to 0.1 px) and extrinsics (rounded to 1 mm / 1e-3).

    Frames of one fixed camera share it; a re-calibrated camera gets a new one.
    """
    k = np.round(np.asarray(K, dtype=np.float64).ravel() * 10).astype(np.int64)
    e = np.round(np.asarray(extra, dtype=np.float64).ravel() * 1000).astype(np.int64)
    digest = hashlib.sha1(k.tobytes() + e.tobytes()).hexdigest()
    return f"cam-{digest[:8]}"


def camera_id_overrides(root: Path) -> dict[str, str]:
    """``{sample_id: camera_id}`` from ``ROOT/camera_ids.json`` if present, else empty."""
    path = Path(root) / CAMERA_IDS_FILE
    if not path.exists():
        return {}
    content = json.loads(path.read_text())
    if not isinstance(content, dict):
        raise DataError(f"{path}: expected an object mapping sample id to camera id")
    return {str(k): str(v) for k, v in content.items()}


def rope3d_camera_name(token: str) -> str | None:
    """The camera/scene name inside a Rope3D token ``<n>_<camera>_420_<t0>_<t1>_<k>_obstacle``."""
    parts = token.split("_")
    if len(parts) >= 3 and parts[-1] == "obstacle" and parts[0].isdigit():
        return parts[1]
    return None
