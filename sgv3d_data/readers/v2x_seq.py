"""Reader of V2X-Seq SPD (sequential perception dataset), infrastructure side.

The layout is DAIR-V2X-I's (``readers/dair.py``) plus sequences::

    ROOT/data_info.json     [{"image_path", "calib_camera_intrinsic_path", "calib_virtuallidar_to_camera_path",
                              "label_camera_std_path", "intersection_loc", "camera_ip", "camera_id",
                              "sequence_id", "frame_id", "image_timestamp", "pointcloud_timestamp", ...}]
    ROOT/image/<id>.jpg     ROOT/calib/{camera_intrinsic,virtuallidar_to_camera,virtuallidar_to_world}/<id>.json
    ROOT/label/camera/<id>.json   DAIR label objects plus "track_id" and "token"

Boxes follow DAIR's convention (geometric centre in the virtual-LiDAR frame L, yaw about
L's +z from +x); the road plane is fitted per camera to its box bottoms as for DAIR. What
differs:

* the camera id is ``<intersection_loc>_<camera_ip>`` from ``data_info.json`` (the
  extrinsics are re-estimated per frame, so a calibration fingerprint would split one
  pole's camera into many);
* the published ``virtuallidar_to_camera`` rotations are not orthonormal (one singular
  value about 0.83 in the example sequence): the nearest rotation is used, and the
  singular values are kept in the provenance (``extrinsic_singular_values``);
* each row's provenance keeps ``sequence_id``, ``frame_id``, ``image_timestamp``,
  ``pointcloud_timestamp`` (microseconds, as in the file) and ``intersection_loc``, and
  ``track_ids``: one per object, in the row's object order.
"""
from __future__ import annotations

import json
from pathlib import Path

from sgv3d_data.readers.dair import DairLayout, extrinsic_singular_values, list_dair, read_extrinsic_parts
from sgv3d_data.readers.frames import DatasetListing, FrameError

#: data_info.json fields kept in each row's provenance.
FRAME_FIELDS = ("sequence_id", "frame_id", "image_timestamp", "pointcloud_timestamp", "intersection_loc")
#: A ``virtuallidar_to_camera`` 3x3 is accepted when its singular values lie within 1 +- this.
MAX_SCALE_ERROR = 0.25


def spd_camera_id(entry: dict) -> str | None:
    """``<intersection_loc>_<camera_ip>`` (e.g. ``yizhuang09_172_18_9_101``), or None when absent."""
    loc, ip = entry.get("intersection_loc"), entry.get("camera_ip")
    return f"{loc}_{ip}" if loc and ip else None


def spd_frame_info(entry: dict) -> dict:
    """The sequence fields of a ``data_info.json`` entry, as stored (strings stay strings)."""
    return {key: entry[key] for key in FRAME_FIELDS if key in entry}


V2X_SEQ_SPD = DairLayout(format="v2x-seq-spd", camera_of=spd_camera_id, frame_info=spd_frame_info,
                         max_scale_error=MAX_SCALE_ERROR)


def is_v2x_seq_spd(root: Path) -> bool:
    """True when ``root`` has DAIR's layout with sequences (``virtuallidar_to_world`` or ``sequence_id``)."""
    root = Path(root)
    if (root / "calib" / "virtuallidar_to_world").is_dir():
        return True
    info = root / "data_info.json"
    if not info.exists():
        return False
    try:
        entries = json.loads(info.read_text())
    except json.JSONDecodeError:
        return False
    return isinstance(entries, list) and bool(entries) and isinstance(entries[0], dict) and "sequence_id" in entries[0]


def list_v2x_seq_spd(root: Path, *, labeled: bool, unknown_as_other: bool = False) -> DatasetListing:
    """Every frame of a V2X-Seq SPD infrastructure-side folder, with a road plane per camera."""
    listing = list_dair(root, labeled=labeled, unknown_as_other=unknown_as_other, layout=V2X_SEQ_SPD)
    scaled = {f.camera_id for f in listing.frames if _is_scaled(f.calib["extrinsic"])}
    if scaled:
        listing.notes.append(f"{len(scaled)} camera(s) have virtuallidar_to_camera rotations that are not orthonormal "
                             f"({', '.join(sorted(scaled)[:3])}{', ...' if len(scaled) > 3 else ''}); their nearest "
                             "rotations are used (singular values in each row's provenance)")
    return listing


def _is_scaled(path: Path) -> bool:
    try:
        rot, _ = read_extrinsic_parts(path)
    except FrameError:
        return False
    return bool(abs(extrinsic_singular_values(rot) - 1.0).max() > 1e-3)

