"""Reading per-frame KITTI-style files (Rope3D raw and KITTI-with-denorm share them).

* ``calib/<id>.txt``: a ``P2:`` line of 12 numbers (3x4, last column zero); K = P2[:, :3].
* ``denorm/<id>.txt``: ``a b c d``, the ground plane in the camera frame (``ground.py``).
* ``label_2/<id>.txt``: KITTI lines in the Rope3D convention (``kitti_label.py``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sgv3d_data.categories import CATEGORIES, canonical_category
from sgv3d_data.geometry.boxes import validate_boxes
from sgv3d_data.geometry.camera import Camera, GeometryError
from sgv3d_data.geometry.ground import GroundPlaneError, cam_from_ground_from_plane, check_camera_looks_down
from sgv3d_data.geometry.kitti_label import LabelFormatError, ground_boxes_from_kitti, read_kitti_label_file
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.readers.frames import FrameError
from sgv3d_data.sample import Objects

#: Class names the supported datasets use (lower case). Names outside this list are
#: rejected unless the import is told to keep them as ``other``.
KNOWN_SOURCE_NAMES = frozenset(CATEGORIES) | {
    "trunk", "barrowlist", "traffic_cone", "pedestrianignore", "carignore", "otherignore",
    "unknown_unmovable", "unknown_movable", "person_sitting", "tram", "misc", "bicycle",
    "motorcycle", "tricycle", "big_vehicle",
    "trailer", "emergency_vehicle",  # TUMTraf (kept as 'other')
}
SKIPPED_NAMES = frozenset({"dontcare"})


def read_numbers(path: Path, what: str) -> list[float]:
    """All whitespace-separated numbers of a small text file."""
    if not Path(path).exists():
        raise FrameError(path, f"missing calibration ({what} file not found)")
    try:
        values = [float(v) for v in Path(path).read_text().split()]
    except ValueError:
        raise FrameError(path, f"{what} file has non-numeric values") from None
    if not np.all(np.isfinite(values)):
        raise FrameError(path, f"{what} file has NaN or infinite values")
    return values


def read_p2_matrix(path: Path) -> np.ndarray:
    """P2 (3, 4) from the ``P2:`` line of a KITTI calib file; FrameError naming the file otherwise."""
    if not Path(path).exists():
        raise FrameError(path, "missing calibration (calib file not found)")
    for line in Path(path).read_text().splitlines():
        key, _, rest = line.partition(":")
        if key.strip() == "P2":
            try:
                values = np.array([float(v) for v in rest.split()])
            except ValueError:
                raise FrameError(path, "P2 has non-numeric values") from None
            if values.size != 12 or not np.all(np.isfinite(values)):
                raise FrameError(path, f"P2 must hold 12 finite numbers, got {values.size}")
            return values.reshape(3, 4)
    raise FrameError(path, "no P2 line")


def read_p2(path: Path) -> np.ndarray:
    """K (3, 3) from the ``P2:`` line of a KITTI calib file (a single rectified camera: last column zero)."""
    P = read_p2_matrix(path)
    if np.abs(P[:, 3]).max() > 1e-6 * max(abs(P[0, 0]), 1.0):
        raise FrameError(path, "P2 has a non-zero 4th column; only single rectified cameras are supported")
    return P[:, :3]


def camera_from_files(calib: Path, denorm: Path, width: int, height: int) -> Camera:
    """The camera of a frame from its calib and denorm files (validated)."""
    K = read_p2(calib)
    plane = read_numbers(denorm, "denorm")
    if len(plane) != 4:
        raise FrameError(denorm, f"denorm must hold 4 numbers (a b c d), got {len(plane)}")
    try:
        check_camera_looks_down(plane)
        return Camera(K, cam_from_ground_from_plane(plane), width, height)
    except GroundPlaneError as err:
        raise FrameError(denorm, str(err)) from None
    except GeometryError as err:
        raise FrameError(calib, str(err)) from None


def category_of(name: str, where, unknown_as_other: bool) -> str:
    """Canonical category of a source class name; unknown names are an error unless allowed.

    ``where`` names the place in the file (``<file>:<line>``, or the file and object).
    """
    if name.lower() not in KNOWN_SOURCE_NAMES and not unknown_as_other:
        raise FrameError(where, f"unknown category {name!r} (known: {', '.join(sorted(KNOWN_SOURCE_NAMES))}; "
                                "pass --unknown-as-other to keep it as 'other')")
    return canonical_category(name)


def read_kitti_objects(path: Path, camera: Camera, *, truncation_is_level: bool,
                       unknown_as_other: bool = False, allow_empty: bool = False) -> Objects:
    """Objects of a label file in the Rope3D convention, as ground-frame boxes of ``camera``.

    2D-only lines (all-zero size and location) and DontCare lines are skipped. With
    ``truncation_is_level`` (Rope3D's 0/1/2 column) truncation is replaced by the
    geometric fraction of the projected box outside the image; otherwise the column is
    a KITTI fraction and kept.
    """
    if not Path(path).exists():
        raise FrameError(path, "label file not found")
    if not Path(path).read_text().strip() and not allow_empty:
        raise FrameError(path, "empty label file (pass --allow-empty-labels if the frame really has no objects)")
    rows, names, sources = [], [], []
    try:
        labels = read_kitti_label_file(path)
    except LabelFormatError as err:
        raise FrameError(err.where, err.reason) from None
    for number, label in labels:
        if label.type.lower() in SKIPPED_NAMES or label.is_2d_only:
            continue
        if min(label.hwl_xyz_ry[:3]) <= 0:
            raise FrameError(f"{path}:{number}", f"non-positive box size (h, w, l) = {label.hwl_xyz_ry[:3]}")
        names.append(category_of(label.type, f"{path}:{number}", unknown_as_other))
        sources.append(label.type)
        rows.append(label)
    if not rows:
        return Objects()
    boxes = validate_boxes(ground_boxes_from_kitti(np.array([r.hwl_xyz_ry for r in rows]), camera.cam_from_ground))
    truncated = np.array([r.truncated for r in rows])
    if truncation_is_level:
        truncated = project_boxes(camera, boxes).truncation
    return Objects(
        category=names,
        source_category=sources,
        boxes=boxes,
        score=[1.0 if r.score is None else r.score for r in rows],
        box2d=np.array([r.box2d for r in rows]),
        truncated=np.clip(truncated, 0.0, 1.0),
        occluded=np.clip([r.occluded for r in rows], 0, 2),
    )
