"""Reader of DAIR-V2X-I single-infrastructure-side in its native JSON layout (``docs/datasets.md``).

::

    ROOT/data_info.json   ROOT/image/<id>.jpg
    ROOT/calib/camera_intrinsic/<id>.json        {"cam_K": [9 numbers], ...}
    ROOT/calib/virtuallidar_to_camera/<id>.json  {"rotation": 3x3, "translation": 3 or 3x1}
    ROOT/label/camera/<id>.json                  [{"type", "3d_location", "3d_dimensions", "rotation", ...}]

Numbers may be JSON strings. Boxes live in the virtual-LiDAR frame L, whose z = 0 is
*not* the road. The road plane of each camera is therefore fitted (RANSAC + least
squares) to the bottoms of all that camera's labelled boxes, and defines the ground
frame G (``geometry/dair.py``). A camera with 3 to 9 box bottoms (a small subset) gets
the road parallel to L's x-y plane at their median height (one offset, no tilt); one
with fewer falls back to L's z = 0 plane, with a warning. The listing notes and each
sample's provenance say which (``readers/road_planes.py``).

V2X-Seq SPD's infrastructure side has the same layout plus sequences; it is read by the
same code with its own :class:`DairLayout` (``readers/v2x_seq.py``).
"""
from __future__ import annotations

import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from sgv3d_data.geometry.camera import Camera, GeometryError, validate_rotation
from sgv3d_data.geometry.dair import ground_boxes_from_lidar, ground_from_lidar, plane_in_cam_from_lidar_plane
from sgv3d_data.geometry.ground import (
    GroundPlaneError,
    cam_from_ground_from_plane,
    check_camera_looks_down,
)
from sgv3d_data.geometry.boxes import validate_boxes
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.readers.camera_ids import calibration_fingerprint, camera_id_overrides
from sgv3d_data.readers.frames import DatasetListing, FrameError, FrameRef, LoadedFrame
from sgv3d_data.readers.labels import category_of
from sgv3d_data.readers.road_planes import ZERO_PLANE, fit_ground_planes
from sgv3d_data.sample import Objects

# Keys of data_info.json: the devkit code's names first, the devkit README's second.
_LABEL_KEYS = ("label_camera_std_path", "label_camera_path")


def _no_camera(entry: dict) -> None:
    return None


def _no_info(entry: dict) -> dict:
    return {}


@dataclass(frozen=True)
class DairLayout:
    """What differs between DAIR-V2X-I and the layouts built on it (V2X-Seq SPD).

    Attributes:
        format: the reader's name, stored in each row's provenance.
        camera_of: a ``data_info.json`` entry -> its camera id, or None to fingerprint K and
            the extrinsics (module-level function, so that frames stay picklable).
        frame_info: a ``data_info.json`` entry -> fields kept in the row's provenance.
        max_scale_error: None: ``virtuallidar_to_camera`` rotations must be rotations; a
            number: a 3x3 whose singular values lie within ``1 +- max_scale_error`` is
            replaced by its nearest rotation (see :func:`read_cam_from_lidar`).
    """

    format: str = "dair-v2x-i"
    camera_of: Callable[[dict], str | None] = _no_camera
    frame_info: Callable[[dict], dict] = _no_info
    max_scale_error: float | None = None


DAIR_V2X_I = DairLayout()


def _load_json(path: Path, what: str):
    if not path.exists():
        raise FrameError(path, f"missing {what} file")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise FrameError(path, f"{what} is not valid JSON ({err.msg})") from None


def _num(value, path: Path, key: str) -> float:
    """A number that may be stored as a JSON string."""
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise FrameError(path, f"{key} is not a number: {value!r}") from None
    if not np.isfinite(out):
        raise FrameError(path, f"{key} is NaN or infinite")
    return out


def read_intrinsics(path: Path) -> np.ndarray:
    """K (3, 3) from ``cam_K`` (row-major, 9 numbers)."""
    data = _load_json(path, "camera intrinsic")
    if "cam_K" not in data:
        raise FrameError(path, "no cam_K")
    values = [_num(v, path, "cam_K") for v in np.ravel(data["cam_K"])]
    if len(values) != 9:
        raise FrameError(path, f"cam_K must hold 9 numbers, got {len(values)}")
    return np.array(values).reshape(3, 3)


def read_cam_from_lidar(path: Path, *, max_scale_error: float | None = None) -> np.ndarray:
    """(4, 4) ``cam_from_lidar``: ``p_cam = R p_L + t``.

    With ``max_scale_error`` None, ``R`` must be a rotation (to 1e-3). Otherwise a 3x3 ``M``
    whose singular values ``s`` satisfy ``|s - 1| <= max_scale_error`` (and ``det M > 0``) is
    replaced by its nearest rotation ``U V^T`` (``M = U S V^T``, the orthogonal polar
    factor, closest to ``M`` in the Frobenius norm); ``t`` is kept.
    """
    rot, t = read_extrinsic_parts(path)
    if max_scale_error is not None:
        singular = extrinsic_singular_values(rot)
        if np.linalg.det(rot) <= 0 or np.abs(singular - 1.0).max() > max_scale_error:
            raise FrameError(path, f"rotation is not close to a rotation (singular values "
                                   f"{np.round(singular, 3).tolist()}, det {np.linalg.det(rot):.3f}; accepted: "
                                   f"within 1 +- {max_scale_error}, det > 0)")
        u, _, vt = np.linalg.svd(rot)
        rot = u @ vt
    try:
        validate_rotation(rot, "virtuallidar_to_camera rotation")
    except GeometryError as err:
        raise FrameError(path, str(err)) from None
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot, t
    return out


def extrinsic_singular_values(rot) -> np.ndarray:
    """Singular values (3,) of a 3x3 linear part, largest first (all 1 for a rotation)."""
    return np.linalg.svd(np.asarray(rot, dtype=np.float64), compute_uv=False)


def read_extrinsic_parts(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The raw ``rotation`` (3, 3) and ``translation`` (3,) of a ``virtuallidar_to_camera`` file."""
    data = _load_json(path, "virtuallidar_to_camera")
    try:
        rot = np.array([_num(v, path, "rotation") for v in np.ravel(data["rotation"])]).reshape(3, 3)
        t = np.array([_num(v, path, "translation") for v in np.ravel(data["translation"])]).reshape(3)
    except (KeyError, ValueError) as err:
        if isinstance(err, FrameError):
            raise
        raise FrameError(path, f"rotation must be 3x3 and translation 3 numbers ({err})") from None
    return rot, t


def read_lidar_boxes(path: Path, unknown_as_other: bool) -> tuple[np.ndarray, list[dict]]:
    """Boxes (N, 7) ``(x, y, z, l, w, h, rotation)`` in L plus each entry's raw dict."""
    data = _load_json(path, "label")
    if not isinstance(data, list):
        raise FrameError(path, "label file must hold a JSON list of objects")
    boxes = []
    for i, obj in enumerate(data):
        try:
            loc, dim = obj["3d_location"], obj["3d_dimensions"]
            boxes.append([_num(loc[k], path, f"object {i} 3d_location.{k}") for k in "xyz"]
                         + [_num(dim[k], path, f"object {i} 3d_dimensions.{k}") for k in "lwh"]
                         + [_num(obj["rotation"], path, f"object {i} rotation")])
        except (KeyError, TypeError) as err:
            raise FrameError(path, f"object {i} lacks {err}") from None
        category_of(str(obj.get("type", "")), f"{path} object {i}", unknown_as_other)
    arr = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    try:
        validate_boxes(arr)
    except ValueError as err:
        raise FrameError(path, str(err)) from None
    return arr, data


def _frame_entries(root: Path) -> list[dict]:
    """``[{"id", "image", "intrinsic", "extrinsic", "label", "info"}]`` from data_info.json or the folders.

    ``info`` is the frame's ``data_info.json`` entry (empty when the folders are scanned).
    """
    info = root / "data_info.json"
    if info.exists():
        entries = []
        for e in json.loads(info.read_text()):
            label = next((e[k] for k in _LABEL_KEYS if k in e), None)
            image = root / e["image_path"]
            entries.append({"id": image.stem, "image": image,
                            "intrinsic": root / e["calib_camera_intrinsic_path"],
                            "extrinsic": root / e["calib_virtuallidar_to_camera_path"],
                            "label": root / label if label else root / "label" / "camera" / f"{image.stem}.json",
                            "info": e})
        return entries
    return [{"id": p.stem, "image": p, "intrinsic": root / "calib" / "camera_intrinsic" / f"{p.stem}.json",
             "extrinsic": root / "calib" / "virtuallidar_to_camera" / f"{p.stem}.json",
             "label": root / "label" / "camera" / f"{p.stem}.json", "info": {}}
            for p in sorted((root / "image").glob("*.jpg"))]


def list_dair(root: Path, *, labeled: bool, unknown_as_other: bool = False,
              layout: DairLayout = DAIR_V2X_I) -> DatasetListing:
    """Every frame of a DAIR-V2X-I (or ``layout``) dataset, with a fitted road plane per camera."""
    root = Path(root)
    overrides = camera_id_overrides(root)
    pending, problems = [], []
    bottoms: dict[str, list[np.ndarray]] = defaultdict(list)
    for e in _frame_entries(root):
        try:
            K = read_intrinsics(e["intrinsic"])
            cam_from_lidar = read_cam_from_lidar(e["extrinsic"], max_scale_error=layout.max_scale_error)
        except FrameError:
            camera_id = overrides.get(e["id"]) or layout.camera_of(e["info"]) or "unknown"  # rejected when loaded
        else:
            camera_id = (overrides.get(e["id"]) or layout.camera_of(e["info"])
                         or calibration_fingerprint(K, cam_from_lidar[:3]))
            try:
                boxes, _ = read_lidar_boxes(e["label"], unknown_as_other=True)
                bottoms[camera_id].append(boxes[:, :3] - np.c_[np.zeros((len(boxes), 2)), boxes[:, 5] / 2])
            except FrameError:
                bottoms.setdefault(camera_id, [])
        pending.append((e, camera_id))
    planes, notes = fit_ground_planes(bottoms)
    frames = [FrameRef(sample_id=e["id"], camera_id=camera_id, split=None, format=layout.format, image=e["image"],
                       labels=e["label"] if labeled else None,
                       calib={"intrinsic": e["intrinsic"], "extrinsic": e["extrinsic"],
                              "max_scale_error": layout.max_scale_error, "frame_info": layout.frame_info(e["info"]),
                              "ground": planes.get(camera_id, ZERO_PLANE)})
              for e, camera_id in pending]
    if labeled and (root / "label" / "camera").is_dir():
        known = {f.sample_id for f in frames}
        problems += [(str(p), "label without an image (data_info.json or image/ lists no frame with this id)")
                     for p in sorted((root / "label" / "camera").glob("*.json")) if p.stem not in known]
    return DatasetListing(layout.format, frames, notes=notes, problems=problems)


def load_dair_camera(ref: FrameRef, width: int, height: int) -> tuple[Camera, np.ndarray]:
    """The frame's camera in its fitted ground frame, and ``ground_from_lidar`` (4, 4)."""
    K = read_intrinsics(ref.calib["intrinsic"])
    cam_from_lidar = read_cam_from_lidar(ref.calib["extrinsic"], max_scale_error=ref.calib["max_scale_error"])
    plane_l = np.array(ref.calib["ground"]["plane_in_lidar"])
    try:
        plane_c = plane_in_cam_from_lidar_plane(plane_l, cam_from_lidar)
        check_camera_looks_down(plane_c)
        camera = Camera(K, cam_from_ground_from_plane(plane_c), width, height)
    except GroundPlaneError as err:
        raise FrameError(ref.calib["extrinsic"], f"road plane ({ref.calib['ground']['source']}): {err}") from None
    except GeometryError as err:
        raise FrameError(ref.calib["intrinsic"], str(err)) from None
    return camera, ground_from_lidar(plane_l, cam_from_lidar)


def read_dair_objects(ref: FrameRef, camera: Camera, ground_from_lidar_T: np.ndarray, *,
                      unknown_as_other: bool, allow_empty: bool) -> tuple[Objects, list[dict]]:
    """Objects of a DAIR label file in the frame's ground frame, and the file's raw entries."""
    boxes_l, raw = read_lidar_boxes(ref.labels, unknown_as_other)
    if not raw:
        if allow_empty:
            return Objects(), raw
        raise FrameError(ref.labels, "empty label file (pass --allow-empty-labels if the frame really has no objects)")
    boxes = ground_boxes_from_lidar(boxes_l, ground_from_lidar_T)
    box2d = []
    for i, obj in enumerate(raw):
        b = obj.get("2d_box", {})
        box2d.append([_num(b.get(k, "nan"), ref.labels, f"object {i} 2d_box.{k}") for k in ("xmin", "ymin", "xmax", "ymax")])
    objects = Objects(
        category=[category_of(str(o["type"]), f"{ref.labels} object {i}", unknown_as_other) for i, o in enumerate(raw)],
        source_category=[str(o["type"]) for o in raw],
        boxes=boxes,
        score=np.ones(len(raw)),
        box2d=box2d,
        truncated=project_boxes(camera, boxes).truncation,
        occluded=np.clip([int(_num(o.get("occluded_state", 0), ref.labels, "occluded_state")) for o in raw], 0, 2),
    )
    return objects, raw


def load_dair_frame(ref: FrameRef, width: int, height: int, *, unknown_as_other: bool,
                    allow_empty: bool) -> LoadedFrame:
    """A DAIR-style frame: camera, objects and provenance (ground plane, the layout's frame info).

    With a ``max_scale_error``, the extrinsic rotation's singular values are recorded too.
    Label entries carrying a ``track_id`` (V2X-Seq SPD) give ``provenance["track_ids"]``, one
    per object in the row's order (None for objects without one, e.g. SPD's traffic cones).
    """
    camera, ground_from_lidar_T = load_dair_camera(ref, width, height)
    provenance = {"ground_plane": ref.calib["ground"], **ref.calib["frame_info"]}
    if ref.calib["max_scale_error"] is not None:  # the rotation may have been replaced by its nearest one
        rot, _ = read_extrinsic_parts(ref.calib["extrinsic"])
        provenance["extrinsic_singular_values"] = [round(float(v), 6) for v in extrinsic_singular_values(rot)]
    objects = Objects()
    if ref.labels:
        objects, raw = read_dair_objects(ref, camera, ground_from_lidar_T, unknown_as_other=unknown_as_other,
                                         allow_empty=allow_empty)
        if any("track_id" in o for o in raw):
            provenance["track_ids"] = [None if o.get("track_id") is None else str(o["track_id"]) for o in raw]
    return LoadedFrame(camera, objects, provenance, f"the road plane fitted for camera {ref.camera_id}")
