"""Reader of TUMTraf Intersection (A9 successor): OpenLABEL JSON per LiDAR frame (``docs/datasets.md``).

::

    ROOT/[train|val|test/]images/<camera>/<sec>_<nsec>_<camera>.jpg       (or _images/ in a release folder)
    ROOT/[train|val|test/]labels_point_clouds/<lidar>/<sec>_<nsec>_<lidar>.json   (or _labels/)

A label file is OpenLABEL JSON with one frame (``readers/openlabel.py``): a tree of
coordinate systems ``s110_base`` (road level, +z up) -> LiDARs -> cameras with their
``pose_wrt_parent``, each camera's ``[K | 0]``, and the objects' cuboids in the label
LiDAR's frame. A camera's pose is ``cam_from_lidar``; the direction of the LiDAR's pose
is not settled by the dataset's tools, so it is settled here geometrically
(:func:`settle_lidar_direction`).

One label folder is read per image (the south LiDAR's when there are several: the
release holds the same objects again in the north LiDAR's frame). Each image listed by a
label file becomes a row; the objects are those whose projection reaches the image. The
road plane is fitted per label folder to all box bottoms, in ``s110_base``
(``readers/road_planes.py``).
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgv3d_data.geometry.camera import Camera, GeometryError
from sgv3d_data.geometry.cuboids import cuboid_bottoms, ground_boxes_from_cuboids
from sgv3d_data.geometry.dair import plane_in_cam_from_lidar_plane
from sgv3d_data.geometry.ground import GroundPlaneError, cam_from_ground_from_plane, check_camera_looks_down
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.readers.frames import DatasetListing, FrameError, FrameRef, LoadedFrame
from sgv3d_data.readers.kitti import IMAGE_SUFFIXES
from sgv3d_data.readers.labels import category_of
from sgv3d_data.readers.openlabel import image_names, pose_wrt_parent, read_camera, read_cuboids, read_openlabel
from sgv3d_data.readers.road_planes import fit_ground_planes
from sgv3d_data.sample import Objects

LABEL_DIRS = ("labels_point_clouds", "_labels")
IMAGE_DIRS = ("images", "_images")
SPLIT_FOLDERS = ("train", "val", "test")
BASE_FRAME = "s110_base"
#: The label folder read when a group has several (the one the camera set was labelled in).
PREFERRED_LIDAR = "s110_lidar_ouster_south"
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
    """(4, 4) ``s110_base_from_lidar`` under the settled direction (identity when the listing found no pose:
    the road plane is then in the LiDAR's frame)."""
    if direction == "none":
        return np.eye(4)
    pose = pose_wrt_parent(label, lidar, path)
    if pose is None:
        raise FrameError(path, f"LiDAR {lidar} has no pose_wrt_parent here, unlike the other label files")
    return pose if direction == "parent_from_child" else np.linalg.inv(pose)


def _label_folder(labels_dir: Path) -> tuple[Path | None, list[str]]:
    folders = sorted(p for p in labels_dir.iterdir() if p.is_dir())
    chosen = next((p for p in folders if p.name == PREFERRED_LIDAR), folders[0] if folders else None)
    return chosen, [p.name for p in folders if p != chosen]


@dataclass
class _Group:
    """One ``images/`` + ``labels_point_clouds/`` pair as listed: its frames and road-plane evidence."""

    key: str  # ``<split>/<lidar>``: the road plane's name
    lidar: str | None
    direction: str = "none"  # how the LiDAR's pose_wrt_parent was read (DIRECTIONS), or "none"
    pending: list = field(default_factory=list)  # (label file, camera, image)
    bottoms_base: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    notes: list = field(default_factory=list)
    problems: list = field(default_factory=list)


def _list_group(images_dir: Path, labels_dir: Path, split: str | None, labeled: bool) -> _Group:
    """Frames of one ``images/`` + ``labels_point_clouds/`` pair, with its road-plane evidence."""
    lidar_dir, ignored = _label_folder(labels_dir)
    lidar = lidar_dir.name if lidar_dir else None
    group = _Group(key=f"{split}/{lidar}" if split else str(lidar), lidar=lidar)
    if ignored:
        group.notes.append(f"{group.key}: read labels of {lidar}; ignored {', '.join(ignored)} (the same objects in "
                           "another LiDAR's frame)")
    images = {p.name: (cam.name, p) for cam in sorted(images_dir.iterdir()) if cam.is_dir()
              for p in sorted(cam.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES}
    used, missing, unread, bottoms, cameras, pose = set(), 0, 0, [], [], None
    for path in sorted(lidar_dir.glob("*.json")) if lidar_dir else []:
        try:
            label = read_openlabel(path)
            names = image_names(label)
        except FrameError as err:
            group.problems.append((err.where, err.reason))
            unread += 1
            continue
        found = [images[n] for n in names if n in images]
        missing += len(names) - len(found)
        if not found:
            group.problems.append((str(path), f"label without an image (none of {names or 'no image_file_names'} "
                                              f"is in {images_dir})"))
        for camera, image in found:
            used.add(image.name)
            group.pending.append((path, camera, image))
        try:  # road-plane and pose-direction evidence; a bad file is rejected when its frames load
            pose = pose_wrt_parent(label, lidar, path) if pose is None else pose
            bottoms.append(cuboid_bottoms(read_cuboids(label, path, unknown_as_other=True)[0]))
            for camera, _ in found:
                cam_from_lidar = read_camera(label, camera, lidar, path)[1]
                cameras.append(-cam_from_lidar[:3, :3].T @ cam_from_lidar[:3, 3])
        except FrameError:
            pass
    if missing:
        group.notes.append(f"{group.key}: {missing} image(s) named by label files are not in {images_dir} (skipped)")
    unnamed = [p for n, (_, p) in images.items() if n not in used]
    why = f" ({unread} of its label files could not be read: see their entries)" if unread else ""
    if labeled:
        group.problems += [(str(p), f"image named by no readable label file of {lidar or labels_dir}{why}")
                           for p in unnamed]
    elif unnamed:
        group.notes.append(f"{group.key}: {len(unnamed)} image(s) named by no readable label file{why}: no "
                           "calibration, skipped")
    bottoms_l = np.concatenate(bottoms) if bottoms else np.zeros((0, 3))
    if pose is None:
        group.notes.append(f"{group.key}: the LiDAR has no pose to {BASE_FRAME}; road plane fitted in the LiDAR frame")
        group.bottoms_base = bottoms_l
        return group
    group.direction, gap = settle_lidar_direction(pose, bottoms_l, np.array(cameras).reshape(-1, 3))
    chosen = pose if group.direction == "parent_from_child" else np.linalg.inv(pose)
    group.bottoms_base = bottoms_l @ chosen[:3, :3].T + chosen[:3, 3]
    group.notes.append(f"{group.key}: LiDAR pose_wrt_parent read as {group.direction.replace('_', ' ')} (box bottoms "
                       f"{gap:.2f} m from {BASE_FRAME} z = 0, median)")
    return group


def list_tumtraf(root: Path, *, labeled: bool) -> DatasetListing:
    """Every (label file, image) pair of a TUMTraf Intersection folder, with a road plane per label folder."""
    groups = [(_list_group(images, labels, split, labeled), split) for images, labels, split in find_tumtraf_groups(root)]
    if not groups:
        raise FileNotFoundError(f"{root}: no images/ and labels_point_clouds/ folders (TUMTraf layout)")
    bottoms = defaultdict(list)
    for group, _ in groups:
        bottoms[group.key].append(group.bottoms_base)
    planes, plane_notes = fit_ground_planes(dict(bottoms), frame=BASE_FRAME, zero_is_road=True)
    frames = [FrameRef(sample_id=image.stem, camera_id=camera, split=split, format="tumtraf", image=image,
                       labels=path if labeled else None,
                       calib={"label_file": path, "camera": camera, "lidar": g.lidar, "lidar_pose": g.direction,
                              "ground": {**planes[g.key], "frame": BASE_FRAME if g.direction != "none" else g.lidar}})
              for g, split in groups for path, camera, image in g.pending]
    return DatasetListing("tumtraf", frames, notes=[n for g, _ in groups for n in g.notes] + plane_notes,
                          problems=[p for g, _ in groups for p in g.problems])


def load_tumtraf_frame(ref: FrameRef, width: int, height: int, *, unknown_as_other: bool,
                       allow_empty: bool) -> LoadedFrame:
    """One image of a label frame: its camera on the fitted road, and the objects in its view."""
    path, lidar = ref.calib["label_file"], ref.calib["lidar"]
    label = read_openlabel(path)
    K, cam_from_lidar = read_camera(label, ref.calib["camera"], lidar, path)
    cam_from_base = cam_from_lidar @ np.linalg.inv(base_from_lidar(label, lidar, ref.calib["lidar_pose"], path))
    try:
        plane_c = plane_in_cam_from_lidar_plane(ref.calib["ground"]["plane_in_lidar"], cam_from_base)  # any frame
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
