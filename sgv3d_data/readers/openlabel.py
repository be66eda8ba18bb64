"""Reading OpenLABEL label files as TUMTraf writes them: one frame, cameras under a LiDAR.

::

    {"openlabel": {
      "coordinate_systems": {"s110_base": {...}, "<lidar>": {"parent": "s110_base", "pose_wrt_parent": {"matrix4x4": [16]}},
                             "<camera>": {"parent": "<lidar>", "pose_wrt_parent": {"matrix4x4": [16]}}},
      "streams": {"<camera>": {"stream_properties": {"intrinsics_pinhole": {"camera_matrix_3x4": [[4], [4], [4]]}}}},
      "frames": {"<id>": {"frame_properties": {"timestamp": s, "image_file_names": [...]},
                          "objects": {"<uuid>": {"object_data": {"type": "CAR", "cuboid": {"val": [10],
                                      "attributes": {"text": [{"name": "occlusion_level", "val": "..."}]}}}}}}}}}

``matrix4x4`` is row-major. A camera's pose is ``cam_from_lidar``; ``camera_matrix_3x4`` is
``[K | 0]``; ``cuboid.val`` is ``[x, y, z, qx, qy, qz, qw, l, w, h]`` (``geometry/cuboids.py``).
Every function raises :class:`FrameError` naming the file and the field.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sgv3d_data.geometry.camera import GeometryError, validate_rotation
from sgv3d_data.geometry.cuboids import QUATERNION_NORM_TOL
from sgv3d_data.readers.frames import FrameError
from sgv3d_data.readers.labels import category_of

OCCLUSION_LEVELS = {"NOT_OCCLUDED": 0, "PARTIALLY_OCCLUDED": 1, "MOSTLY_OCCLUDED": 2}


def read_openlabel(path: Path) -> dict:
    """``{"coordinate_systems", "streams", "frame"}`` of a one-frame OpenLABEL file; FrameError otherwise."""
    try:
        data = json.loads(Path(path).read_text())["openlabel"]
        frames = data["frames"]
    except FileNotFoundError:
        raise FrameError(path, "label file not found") from None
    except json.JSONDecodeError as err:
        raise FrameError(path, f"label file is not valid JSON ({err.msg})") from None
    except (KeyError, TypeError):
        raise FrameError(path, "not an OpenLABEL file (no openlabel.frames)") from None
    if not isinstance(frames, dict) or len(frames) != 1:
        raise FrameError(path, f"expected one frame in openlabel.frames, got {len(frames) if isinstance(frames, dict) else frames!r}")
    return {"coordinate_systems": data.get("coordinate_systems", {}), "streams": data.get("streams", {}),
            "frame": next(iter(frames.values()))}


def image_names(label: dict) -> list[str]:
    """File names of the images a label frame lists (``image_file_names``, or one ``image_file_name``)."""
    props = label["frame"].get("frame_properties", {})
    names = props.get("image_file_names", props.get("image_file_name", []))
    return [Path(n).name for n in ([names] if isinstance(names, str) else names)]


def _matrix(value, path: Path, what: str, shape: tuple[int, int]) -> np.ndarray:
    try:
        out = np.array(value, dtype=np.float64).reshape(shape)
    except (TypeError, ValueError):
        raise FrameError(path, f"{what} must hold {shape[0] * shape[1]} numbers") from None
    if not np.isfinite(out).all():
        raise FrameError(path, f"{what} has NaN or infinite values")
    return out


def pose_wrt_parent(label: dict, name: str, path: Path) -> np.ndarray | None:
    """(4, 4) ``pose_wrt_parent.matrix4x4`` of coordinate system ``name``, or None when it has none."""
    pose = label["coordinate_systems"].get(name, {}).get("pose_wrt_parent")
    if pose is None:
        return None
    M = _matrix(pose.get("matrix4x4"), path, f"coordinate_systems.{name}.pose_wrt_parent.matrix4x4", (4, 4))
    try:
        validate_rotation(M[:3, :3], f"{name} pose rotation")
    except GeometryError as err:
        raise FrameError(path, str(err)) from None
    return M


def read_camera(label: dict, camera: str, lidar: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``K`` (3, 3) and ``cam_from_lidar`` (4, 4) of ``camera`` in a label frame."""
    parent = label["coordinate_systems"].get(camera, {}).get("parent")
    if parent != lidar:
        raise FrameError(path, f"camera {camera}'s coordinate system has parent {parent!r}, not the label LiDAR {lidar}")
    try:
        P = label["streams"][camera]["stream_properties"]["intrinsics_pinhole"]["camera_matrix_3x4"]
    except (KeyError, TypeError):
        raise FrameError(path, f"no streams.{camera}.stream_properties.intrinsics_pinhole.camera_matrix_3x4") from None
    P = _matrix(P, path, f"{camera} camera_matrix_3x4", (3, 4))
    if np.abs(P[:, 3]).max() > 1e-6 * max(abs(P[0, 0]), 1.0):
        raise FrameError(path, f"{camera} camera_matrix_3x4 has a non-zero 4th column; expected intrinsics [K | 0]")
    cam_from_lidar = pose_wrt_parent(label, camera, path)
    if cam_from_lidar is None:
        raise FrameError(path, f"camera {camera} has no pose_wrt_parent")
    return P[:, :3], cam_from_lidar


def read_cuboids(label: dict, path: Path, unknown_as_other: bool) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Cuboids (N, 10), their ``type`` names and occlusion levels (N,) 0/1/2 (0 when not given)."""
    cuboids, types, occluded = [], [], []
    for uid, obj in label["frame"].get("objects", {}).items():
        data = obj.get("object_data", {}) if isinstance(obj, dict) else {}
        try:
            val = np.array(data["cuboid"]["val"], dtype=np.float64).reshape(10)
        except (KeyError, TypeError, ValueError):
            raise FrameError(path, f"object {uid}: cuboid.val must hold 10 numbers [x y z qx qy qz qw l w h]") from None
        if not np.isfinite(val).all():
            raise FrameError(path, f"object {uid}: cuboid has NaN or infinite values")
        if abs(np.linalg.norm(val[3:7]) - 1.0) > QUATERNION_NORM_TOL:
            raise FrameError(path, f"object {uid}: quaternion (qx qy qz qw) = {val[3:7].tolist()} is not unit length")
        if (val[7:10] <= 0).any():
            raise FrameError(path, f"object {uid}: non-positive size (l, w, h) = {val[7:10].tolist()}")
        types.append(str(data.get("type", "")))
        category_of(types[-1], f"{path} object {uid}", unknown_as_other)
        attributes = data["cuboid"].get("attributes", {}).get("text", [])
        level = next((a.get("val") for a in attributes if a.get("name") == "occlusion_level"), None)
        occluded.append(OCCLUSION_LEVELS.get(level, 0))
        cuboids.append(val)
    return np.array(cuboids).reshape(-1, 10), types, np.array(occluded, dtype=int)
