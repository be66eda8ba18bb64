"""Reader of TUMTraf Intersection (A9 successor): OpenLABEL JSON per LiDAR frame (``docs/datasets.md``).

::

    ROOT/[train|val|test/]images/<camera>/<sec>_<nsec>_<camera>.jpg       (or _images/ in a release folder)
    ROOT/[train|val|test/]labels_point_clouds/<lidar>/<sec>_<nsec>_<lidar>.json   (or _labels/)

A label file is ``{"openlabel": {"coordinate_systems", "streams", "frames"}}`` with one frame:

* ``coordinate_systems``: ``s110_base`` (road level, +z up) -> the LiDARs -> their cameras,
  each child with ``pose_wrt_parent.matrix4x4`` (16 numbers, row-major). A camera's is
  ``cam_from_lidar`` (``p_cam = M p_lidar``). The LiDAR's direction is not settled by the
  dataset's tools, so it is settled here geometrically (:func:`settle_lidar_direction`).
* ``streams.<camera>.stream_properties.intrinsics_pinhole.camera_matrix_3x4``: ``[K | 0]``.
* ``frames.<id>.frame_properties``: ``timestamp`` (s) and ``image_file_names``.
* ``frames.<id>.objects.<uuid>.object_data``: ``type`` (upper case) and ``cuboid.val`` =
  ``[x, y, z, qx, qy, qz, qw, l, w, h]`` in the label LiDAR's frame (``geometry/cuboids.py``).

One label folder is read per image (the south LiDAR's when there are several: the
release holds the same objects again in the north LiDAR's frame). Each image listed by a
label file becomes a row; the objects are those whose projection reaches the image. The
road plane is fitted per label folder to all box bottoms, in ``s110_base``
(``readers/road_planes.py``).
"""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from sgv3d_data.geometry.camera import Camera, GeometryError, validate_rotation
from sgv3d_data.geometry.cuboids import QUATERNION_NORM_TOL, cuboid_bottoms, ground_boxes_from_cuboids
from sgv3d_data.geometry.dair import plane_in_cam_from_lidar_plane
from sgv3d_data.geometry.ground import GroundPlaneError, cam_from_ground_from_plane, check_camera_looks_down
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.readers.frames import DatasetListing, FrameError, FrameRef, LoadedFrame
from sgv3d_data.readers.labels import category_of
from sgv3d_data.readers.road_planes import fit_ground_planes
from sgv3d_data.sample import Objects

LABEL_DIRS = ("labels_point_clouds", "_labels")
IMAGE_DIRS = ("images", "_images")
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")
SPLIT_FOLDERS = ("train", "val", "test")
BASE_FRAME = "s110_base"
#: The label folder read when a group has several (the one the camera set was labelled in).
PREFERRED_LIDAR = "s110_lidar_ouster_south"
OCCLUSION_LEVELS = {"NOT_OCCLUDED": 0, "PARTIALLY_OCCLUDED": 1, "MOSTLY_OCCLUDED": 2}
#: How a LiDAR's ``pose_wrt_parent`` maps points: ``base_from_lidar = M`` or ``inv(M)``.
DIRECTIONS = ("parent_from_child", "child_from_parent")


def _first_dir(folder: Path, names) -> Path | None:
    return next((folder / n for n in names if (folder / n).is_dir()), None)


def find_tumtraf_groups(root: Path) -> list[tuple[Path, Path, str | None]]:
    """``(images_dir, labels_dir, split)`` for ``root`` and its sub-folders two levels down."""
    root = Path(root)
    candidates = [root] + sorted(p for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    candidates += sorted(q for p in candidates[1:] for q in p.iterdir() if q.is_dir())
    groups = []
    for folder in candidates:
        images, labels = _first_dir(folder, IMAGE_DIRS), _first_dir(folder, LABEL_DIRS)
        if images is not None and labels is not None:
            groups.append((images, labels, folder.name if folder.name in SPLIT_FOLDERS else None))
    return groups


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


def settle_lidar_direction(pose, bottoms_lidar, cameras_lidar) -> tuple[str, float]:
    """Which way the LiDAR's ``pose_wrt_parent`` maps, from where it puts the road and the cameras.

    ``pose`` (4, 4), ``bottoms_lidar`` (N, 3) box bottoms and ``cameras_lidar`` (C, 3) camera
    centres in the LiDAR frame. ``s110_base`` lies at road level with +z up, so the right
    direction puts the box bottoms near its z = 0 and every camera above them. Returns the
    direction (one of :data:`DIRECTIONS`) and the median ``|z|`` (m) of the bottoms under it.
    """
    scores = []
    for direction in DIRECTIONS:
        base_from_lidar = pose if direction == "parent_from_child" else np.linalg.inv(pose)
        z_bottoms = bottoms_lidar @ base_from_lidar[2, :3] + base_from_lidar[2, 3]
        z_cameras = cameras_lidar @ base_from_lidar[2, :3] + base_from_lidar[2, 3]
        road = float(np.median(z_bottoms)) if len(z_bottoms) else 0.0
        above = bool(len(z_cameras) == 0 or (z_cameras > road).all())
        scores.append((not above, abs(road), direction))
    _, gap, direction = min(scores)
    return direction, gap


def base_from_lidar(label: dict, lidar: str, direction: str, path: Path) -> np.ndarray:
    """(4, 4) ``s110_base_from_lidar`` under the settled direction (identity when the LiDAR has no pose)."""
    pose = pose_wrt_parent(label, lidar, path)
    if pose is None:
        return np.eye(4)
    return pose if direction == "parent_from_child" else np.linalg.inv(pose)


def _label_folder(labels_dir: Path) -> tuple[Path | None, list[str]]:
    folders = sorted(p for p in labels_dir.iterdir() if p.is_dir())
    chosen = next((p for p in folders if p.name == PREFERRED_LIDAR), folders[0] if folders else None)
    return chosen, [p.name for p in folders if p != chosen]


def _list_group(images_dir: Path, labels_dir: Path, split: str | None, labeled: bool):
    """Frames of one ``images/`` + ``labels_point_clouds/`` pair, with its road-plane evidence."""
    lidar_dir, ignored = _label_folder(labels_dir)
    key = f"{split}/{lidar_dir.name}" if split and lidar_dir else (lidar_dir.name if lidar_dir else "")
    notes = [f"{key}: read labels of {lidar_dir.name}; ignored {', '.join(ignored)} (the same objects in "
             "another LiDAR's frame)"] if ignored else []
    images = {p.name: (cam.name, p) for cam in sorted(images_dir.iterdir()) if cam.is_dir()
              for p in sorted(cam.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES}
    pending, problems, used, missing = [], [], set(), 0
    bottoms, cameras, pose = [], [], None
    for path in sorted(lidar_dir.glob("*.json")) if lidar_dir else []:
        try:
            label = read_openlabel(path)
            names = image_names(label)
        except FrameError as err:
            problems.append((err.where, err.reason))
            continue
        found = [images[n] for n in names if n in images]
        missing += len(names) - len(found)
        if not found:
            problems.append((str(path), f"label without an image (none of {names or 'no image_file_names'} is in "
                                        f"{images_dir})"))
        for camera, image in found:
            used.add(image.name)
            pending.append((path, camera, image))
        try:  # road-plane and pose-direction evidence; a bad file is rejected when its frames load
            pose = pose_wrt_parent(label, lidar_dir.name, path) if pose is None else pose
            bottoms.append(cuboid_bottoms(read_cuboids(label, path, unknown_as_other=True)[0]))
            for camera, _ in found:
                cam_from_lidar = read_camera(label, camera, lidar_dir.name, path)[1]
                cameras.append(-cam_from_lidar[:3, :3].T @ cam_from_lidar[:3, 3])
        except FrameError:
            pass
    if missing:
        notes.append(f"{key}: {missing} image(s) named by label files are not in {images_dir} (skipped)")
    if labeled:
        unread = len(problems) - sum(r.startswith("label without an image") for _, r in problems)
        why = f" ({unread} of its label files could not be read: see their entries)" if unread else ""
        problems += [(str(p), f"image named by no readable label file of {lidar_dir.name if lidar_dir else labels_dir}"
                              f"{why}") for n, (_, p) in images.items() if n not in used]
    bottoms_l = np.concatenate(bottoms) if bottoms else np.zeros((0, 3))
    if pose is None:
        direction = "none"
        notes.append(f"{key}: the LiDAR has no pose to {BASE_FRAME}; road plane fitted in the LiDAR frame")
        bottoms_base = bottoms_l
    else:
        direction, gap = settle_lidar_direction(pose, bottoms_l, np.array(cameras).reshape(-1, 3))
        chosen = pose if direction == "parent_from_child" else np.linalg.inv(pose)
        bottoms_base = bottoms_l @ chosen[:3, :3].T + chosen[:3, 3]
        notes.append(f"{key}: LiDAR pose_wrt_parent read as {direction.replace('_', ' ')} (box bottoms "
                     f"{gap:.2f} m from {BASE_FRAME} z = 0, median)")
    return key, lidar_dir.name if lidar_dir else None, direction, pending, bottoms_base, notes, problems


def list_tumtraf(root: Path, *, labeled: bool) -> DatasetListing:
    """Every (label file, image) pair of a TUMTraf Intersection folder, with a road plane per label folder."""
    groups = find_tumtraf_groups(root)
    if not groups:
        raise FileNotFoundError(f"{root}: no images/ and labels_point_clouds/ folders (TUMTraf layout)")
    notes, problems, listed, bottoms = [], [], [], defaultdict(list)
    for images_dir, labels_dir, split in groups:
        key, lidar, direction, pending, bottoms_base, group_notes, group_problems = _list_group(
            images_dir, labels_dir, split, labeled)
        notes += group_notes
        problems += group_problems
        bottoms[key].append(bottoms_base)
        listed += [(key, lidar, direction, split, *p) for p in pending]
    planes, plane_notes = fit_ground_planes(dict(bottoms), frame=BASE_FRAME, zero_is_road=True)
    frames = [FrameRef(sample_id=image.stem, camera_id=camera, split=split, format="tumtraf", image=image,
                       labels=path if labeled else None,
                       calib={"label_file": path, "camera": camera, "lidar": lidar, "lidar_pose": direction,
                              "ground": {**planes[key], "frame": BASE_FRAME if direction != "none" else lidar}})
              for key, lidar, direction, split, path, camera, image in listed]
    return DatasetListing("tumtraf", frames, notes=notes + plane_notes, problems=problems)


def load_tumtraf_frame(ref: FrameRef, width: int, height: int, *, unknown_as_other: bool,
                       allow_empty: bool) -> LoadedFrame:
    """One image of a label frame: its camera on the fitted road, and the objects in its view."""
    path, lidar = ref.calib["label_file"], ref.calib["lidar"]
    label = read_openlabel(path)
    K, cam_from_lidar = read_camera(label, ref.calib["camera"], lidar, path)
    cam_from_base = cam_from_lidar @ np.linalg.inv(base_from_lidar(label, lidar, ref.calib["lidar_pose"], path))
    try:
        plane_c = plane_in_cam_from_lidar_plane(ref.calib["ground"]["plane_in_lidar"], cam_from_base)
        check_camera_looks_down(plane_c)
        camera = Camera(K, cam_from_ground_from_plane(plane_c), width, height)
    except GroundPlaneError as err:
        raise FrameError(path, f"road plane ({ref.calib['ground']['source']}) for {ref.calib['camera']}: {err}") from None
    except GeometryError as err:
        raise FrameError(path, f"{ref.calib['camera']}: {err}") from None
    provenance = {"ground_plane": ref.calib["ground"], "label_file": str(path), "lidar": lidar,
                  "lidar_pose_wrt_parent": ref.calib["lidar_pose"],
                  "timestamp": label["frame"].get("frame_properties", {}).get("timestamp")}
    objects = Objects()
    if ref.labels:
        cuboids, types, occluded = read_cuboids(label, path, unknown_as_other)
        boxes = ground_boxes_from_cuboids(cuboids, np.linalg.inv(camera.cam_from_ground) @ cam_from_lidar)
        projected = project_boxes(camera, boxes)
        keep = np.flatnonzero(projected.visible)
        provenance["objects_out_of_view"] = int(len(boxes) - len(keep))
        if not len(keep) and not allow_empty:
            raise FrameError(path, f"no labelled object in the view of {ref.calib['camera']} (pass --allow-empty-labels "
                                   "if the frame really has none)")
        objects = Objects(
            category=[category_of(types[i], f"{path} object {i}", unknown_as_other) for i in keep],
            source_category=[types[i] for i in keep], boxes=boxes[keep], score=np.ones(len(keep)),
            box2d=projected.box2d[keep], truncated=projected.truncation[keep], occluded=occluded[keep])
    return LoadedFrame(camera, objects, provenance, f"the road plane fitted for {lidar}")
