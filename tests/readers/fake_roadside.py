"""TUMTraf Intersection and V2X-Seq SPD folders in their published formats, written without project code.

Every pose has roll, pitch and yaw; boxes have l != w and headings all round; the truth
each file was built from is returned, so tests compare the reader against it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from tests.readers.fake_datasets import jpeg_bytes, write

# --------------------------------------------------------------------------- rotations


def rodrigues(axis, angle_deg: float) -> np.ndarray:
    """(3, 3) rotation by ``angle_deg`` about ``axis`` (OpenCV's Rodrigues, not the project's code)."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    return cv2.Rodrigues(axis * np.deg2rad(angle_deg))[0]


def quaternion_xyzw(axis, angle_deg: float) -> np.ndarray:
    """Scalar-last unit quaternion of a rotation about ``axis``."""
    axis = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    half = np.deg2rad(angle_deg) / 2
    return np.r_[axis * np.sin(half), np.cos(half)]


def quaternion_product(a, b) -> np.ndarray:
    """Hamilton product ``a * b`` of scalar-last quaternions (rotation ``b`` first, then ``a``)."""
    (ax, ay, az, aw), (bx, by, bz, bw) = a, b
    return np.array([aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz])


def quaternion_from_axis_pairs(rotations) -> np.ndarray:
    """Product of ``[(axis, deg), ...]`` quaternions, applied left to right as written (last first)."""
    q = np.array([0.0, 0.0, 0.0, 1.0])
    for axis, deg in rotations:
        q = quaternion_product(q, quaternion_xyzw(axis, deg))
    return q


def world_from_cam(position, yaw_deg: float, pitch_deg: float, roll_deg: float, world_up=(0, 0, 1)) -> np.ndarray:
    """(4, 4) pose of an OpenCV camera at ``position``: heading ``yaw`` from +x, pitched down, rolled."""
    yaw, pitch = np.deg2rad(yaw_deg), np.deg2rad(pitch_deg)
    fwd = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)])
    right = np.cross(fwd, world_up)
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    R = np.stack([right, down, fwd], axis=1) @ rodrigues([0, 0, 1], roll_deg)  # roll about the optical axis
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, position
    return T


@dataclass
class Truth:
    """What a fixture was built from, in its reference frame W (TUMTraf: s110_base; SPD: virtual LiDAR).

    ``plane``: road ``n . p + d = 0`` (upward unit n); ``w_from_cam``: camera -> W per camera
    name; ``boxes``: per sample id, rows ``(x, y, z, l, w, h)`` geometric centres in W and
    ``headings`` (N, 3) the boxes' +x axes in W; ``expected_ids``: per sample id, the
    indices of the label-file objects the row must hold.
    """

    plane: np.ndarray
    w_from_cam: dict
    centres: dict
    sizes: dict
    headings: dict
    camera_of: dict
    extra: dict


def ground_truth(truth: Truth, sample_id: str):
    """Independent ground-frame truth of a row: ``(centres (N, 3), yaw (N,), camera height)``."""
    n, d = truth.plane[:3], truth.plane[3]
    T = truth.w_from_cam[truth.camera_of[sample_id]]
    centre_cam = T[:3, 3]
    height = n @ centre_cam + d
    foot = centre_cam - height * n
    axis = T[:3, 2] - (T[:3, 2] @ n) * n
    x_g = axis / np.linalg.norm(axis)
    y_g = np.cross(n, x_g)
    rel = truth.centres[sample_id] - foot
    heading = truth.headings[sample_id]
    return (np.c_[rel @ x_g, rel @ y_g, rel @ n], np.arctan2(heading @ y_g, heading @ x_g), height)


def _road_boxes(rng, plane, cams, count: int, min_range=14.0, max_range=38.0):
    """Boxes on the road in W, all in view of every camera in ``cams`` (K, w_from_cam, width, height)."""
    n, d = plane[:3], plane[3]
    # the rotation taking W's +z onto the road normal (so boxes stand on the road)
    axis = np.cross([0, 0, 1], n)
    tilt = np.degrees(np.arcsin(np.linalg.norm(axis)))
    if tilt > 0:
        road_R, road_q = rodrigues(axis, tilt), quaternion_xyzw(axis, tilt)
    else:
        road_R, road_q = np.eye(3), np.array([0.0, 0.0, 0.0, 1.0])
    out = []
    while len(out) < count:
        K, T, width, height = cams[0]
        bearing = np.deg2rad(rng.uniform(-12, 12)) + np.arctan2(T[1, 2], T[0, 2])
        rng_m = rng.uniform(min_range, max_range)
        xy = T[:2, 3] + rng_m * np.array([np.cos(bearing), np.sin(bearing)])
        z = -(d + n[:2] @ xy) / n[2]
        l, w, h = rng.uniform(3.9, 4.9), rng.uniform(1.6, 2.0), rng.uniform(1.4, 1.8)
        yaw = rng.uniform(-180, 180)
        centre = np.r_[xy, z] + n * h / 2
        corners = np.array([[sx * l / 2, sy * w / 2, sz * h / 2] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        R = road_R @ rodrigues([0, 0, 1], yaw)
        world = corners @ R.T + centre
        ok = True
        for K_, T_, w_, h_ in cams:
            cam = (world - T_[:3, 3]) @ T_[:3, :3]
            uv = cam @ K_.T
            uv = uv[:, :2] / uv[:, 2:]
            ok &= bool((cam[:, 2] > 1).all() and (uv[:, 0] > 0).all() and (uv[:, 0] < w_ - 1).all()
                       and (uv[:, 1] > 0).all() and (uv[:, 1] < h_ - 1).all())
        if ok:
            out.append((centre, (l, w, h), R[:, 0], quaternion_product(road_q, quaternion_xyzw([0, 0, 1], yaw))))
    return out


# --------------------------------------------------------------------------- TUMTraf

TUMTRAF_W, TUMTRAF_H = 192, 120
TUMTRAF_K = np.array([[140.03, 0.0, 96.78], [0.0, 140.30, 58.17], [0.0, 0.0, 1.0]])  # the south1 8 mm lens / 10
SOUTH_LIDAR = "s110_lidar_ouster_south"
CAMERAS = ("s110_camera_basler_south1_8mm", "s110_camera_basler_south2_8mm")
# The published s110_lidar_ouster_south -> s110_base transform (dev kit calib file), orthonormalised.
_BASE_FROM_LIDAR = np.array([[0.21479485, -0.9761028, 0.03296187, -15.87257873],
                             [0.97627128, 0.21553835, 0.02091894, 2.30019086],
                             [-0.02752358, 0.02768645, 0.99923767, 7.48077521], [0, 0, 0, 1.0]])
_u, _, _vt = np.linalg.svd(_BASE_FROM_LIDAR[:3, :3])
_BASE_FROM_LIDAR[:3, :3] = _u @ _vt
# The road: 0.8 m below s110_base's z = 0 (the published calibrations disagree by about that), tilted.
TUMTRAF_PLANE = np.r_[rodrigues([1, 0.3, 0], 0.7) @ [0, 0, 1], 0.0]
TUMTRAF_PLANE[3] = 0.8 * TUMTRAF_PLANE[2]
TUMTRAF_BASE_FROM_CAM = {
    CAMERAS[0]: world_from_cam([-14.0, 3.0, 8.3], yaw_deg=35.0, pitch_deg=16.0, roll_deg=1.5),
    CAMERAS[1]: world_from_cam([-13.2, 3.6, 8.1], yaw_deg=50.0, pitch_deg=13.0, roll_deg=-2.0),
}


def make_tumtraf(root: Path, *, lidar_pose: str = "child_from_parent", splits=("train",), frames_per_split: int = 3,
                 boxes_per_frame: int = 5, north_copy: bool = True, drop_image=(1, CAMERAS[1]),
                 plane=TUMTRAF_PLANE) -> Truth:
    """TUMTraf Intersection in the dev kit's split layout: ``<split>/{images,labels_point_clouds}/<sensor>/``.

    ``lidar_pose``: how the LiDAR's ``pose_wrt_parent`` is written (``child_from_parent``:
    ``lidar_from_base``, as the dev kit's converter reads it; ``parent_from_child``: the
    inverse). Each frame also holds one object behind the cameras (out of view). Frame
    ``drop_image[0]`` of each split has no image of camera ``drop_image[1]``. ``plane``: the road in
    s110_base.
    """
    lidar_from_base = np.linalg.inv(_BASE_FROM_LIDAR)
    pose = lidar_from_base if lidar_pose == "child_from_parent" else _BASE_FROM_LIDAR
    q_lidar_from_base = _quaternion_of(lidar_from_base[:3, :3])
    cams = [(TUMTRAF_K, TUMTRAF_BASE_FROM_CAM[c], TUMTRAF_W, TUMTRAF_H) for c in CAMERAS]
    truth = Truth(np.asarray(plane, dtype=float), dict(TUMTRAF_BASE_FROM_CAM), {}, {}, {}, {}, {"label_files": []})
    coordinate_systems = {
        "s110_base": {"type": "scene_cs", "parent": "", "children": [SOUTH_LIDAR]},
        SOUTH_LIDAR: {"type": "sensor_cs", "parent": "s110_base", "children": list(CAMERAS),
                      "pose_wrt_parent": {"matrix4x4": pose.ravel().tolist()}},
    }
    streams = {}
    for cam in CAMERAS:
        cam_from_lidar = np.linalg.inv(TUMTRAF_BASE_FROM_CAM[cam]) @ _BASE_FROM_LIDAR
        coordinate_systems[cam] = {"type": "sensor_cs", "parent": SOUTH_LIDAR, "children": [],
                                   "pose_wrt_parent": {"matrix4x4": cam_from_lidar.ravel().tolist()}}
        streams[cam] = {"type": "camera", "uri": "", "description": "Basler ace acA1920-50gc, 8 mm",
                        "stream_properties": {"intrinsics_pinhole": {
                            "width_px": TUMTRAF_W, "height_px": TUMTRAF_H,
                            "camera_matrix_3x4": np.c_[TUMTRAF_K, np.zeros(3)].tolist()}}}
    rng = np.random.default_rng(7)
    for s, split in enumerate(splits):
        for f in range(frames_per_split):
            sec = 1646667310 + 10 * s + f
            boxes = _road_boxes(rng, truth.plane, cams, boxes_per_frame)
            behind = (TUMTRAF_BASE_FROM_CAM[CAMERAS[0]] @ [0.0, 0.0, -12.0, 1.0])[:3]  # 12 m behind camera 1
            behind[2] = -(truth.plane[3] + truth.plane[:2] @ behind[:2]) / truth.plane[2] + 0.8
            all_boxes = boxes + [(behind, (4.4, 1.8, 1.6), np.array([1.0, 0, 0]), np.array([0, 0, 0, 1.0]))]
            objects = {}
            for i, (centre, (l, w, h), _, q_base) in enumerate(all_boxes):
                centre_l = lidar_from_base[:3, :3] @ centre + lidar_from_base[:3, 3]
                q = quaternion_product(q_lidar_from_base, q_base)
                kind = ("CAR", "VAN", "TRUCK", "BUS", "TRAILER", "EMERGENCY_VEHICLE")[i % 6]
                objects[f"uuid-{s}-{f}-{i}"] = {"object_data": {
                    "name": f"{kind}_{i}", "type": kind,
                    "cuboid": {"name": "shape3D", "val": [*centre_l, *q, l, w, h], "attributes": {
                        "text": [{"name": "occlusion_level",
                                  "val": ("NOT_OCCLUDED", "PARTIALLY_OCCLUDED", "MOSTLY_OCCLUDED")[i % 3]}],
                        "num": [{"name": "num_points", "val": 40 + i}]}}}}
            images = []
            for c, cam in enumerate(CAMERAS):
                name = f"{sec}_{100000000 + 33 * c:09d}_{cam}.jpg"
                images.append(name)
                if (f, cam) == tuple(drop_image):
                    continue
                write(root / split / "images" / cam / name, jpeg_bytes(1000 + 10 * s + f + c))
                sample = Path(name).stem
                truth.camera_of[sample] = cam
                truth.centres[sample] = np.array([b[0] for b in boxes])
                truth.sizes[sample] = np.array([b[1] for b in boxes])
                truth.headings[sample] = np.array([b[2] for b in boxes])
            label = {"openlabel": {"metadata": {"schema_version": "1.0.0"}, "coordinate_systems": coordinate_systems,
                                   "streams": streams, "frames": {str(f): {
                                       "frame_properties": {"timestamp": sec + 0.05,
                                                            "point_cloud_file_names": [f"{sec}_050000000_{SOUTH_LIDAR}.pcd"],
                                                            "image_file_names": images},
                                       "objects": objects}}}}
            path = write(root / split / "labels_point_clouds" / SOUTH_LIDAR / f"{sec}_050000000_{SOUTH_LIDAR}.json",
                         json.dumps(label))
            truth.extra["label_files"].append(path)
            if north_copy:  # the same objects again in another LiDAR's frame: must not be read
                north = json.loads(json.dumps(label))
                for obj in north["openlabel"]["frames"][str(f)]["objects"].values():
                    obj["object_data"]["cuboid"]["val"][0] += 40.0
                write(root / split / "labels_point_clouds" / "s110_lidar_ouster_north" /
                      f"{sec}_050000000_s110_lidar_ouster_north.json", json.dumps(north))
    return truth


def _quaternion_of(R) -> np.ndarray:
    """Scalar-last quaternion of a rotation matrix (through OpenCV's axis-angle)."""
    rvec = cv2.Rodrigues(np.asarray(R, dtype=np.float64))[0].ravel()
    angle = np.linalg.norm(rvec)
    return quaternion_xyzw(rvec / angle, np.degrees(angle)) if angle > 0 else np.array([0, 0, 0, 1.0])


# --------------------------------------------------------------------------- V2X-Seq SPD

SPD_W, SPD_H = 192, 108
SPD_K = np.array([[217.56, 0.0, 96.98], [0.0, 232.01, 57.28], [0.0, 0.0, 1.0]])  # the example's camera / 10
#: The published example's virtual LiDAR z axis comes out 0.83 long in the camera frame.
SPD_Z_SCALE = 0.83
SPD_PLANE = np.r_[rodrigues([0.2, 1, 0], 0.9) @ [0, 0, 1], 0.0]
SPD_PLANE[3] = 1.55 * SPD_PLANE[2]  # road about 1.55 m below L's z = 0
SPD_CAMERAS = {  # (intersection_loc, camera_ip) -> virtual-LiDAR pose of the camera
    ("yizhuang09", "172_18_9_101"): world_from_cam([0.4, -3.6, 5.5], yaw_deg=-8.0, pitch_deg=11.0, roll_deg=1.2),
    ("yizhuang06", "172_18_6_102"): world_from_cam([-0.3, 2.1, 6.2], yaw_deg=21.0, pitch_deg=14.0, roll_deg=-0.8),
}


def make_v2x_seq_spd(root: Path, *, frames_per_sequence: int = 3, boxes_per_frame: int = 4) -> Truth:
    """V2X-Seq SPD infrastructure side: DAIR files plus sequences, tracks and scaled rotations.

    Two cameras, one sequence each. ``virtuallidar_to_camera`` holds ``R diag(1, 1, 0.83)``
    (as the published example does), ``t`` the true translation; labels add ``track_id`` and
    ``token``, and each frame a traffic cone without a track id.
    """
    truth = Truth(SPD_PLANE, {}, {}, {}, {}, {}, {"track_ids": {}, "info": {}})
    info, frame = [], 10699
    rng = np.random.default_rng(11)
    for seq, ((loc, ip), L_from_cam) in enumerate(SPD_CAMERAS.items()):
        cam_from_L = np.linalg.inv(L_from_cam)
        truth.w_from_cam[f"{loc}_{ip}"] = L_from_cam
        stored = cam_from_L[:3, :3] @ np.diag([1.0, 1.0, SPD_Z_SCALE])
        first = frame
        tracks = [f"{3870 + 10 * seq + k:06d}" for k in range(boxes_per_frame)]
        for f in range(frames_per_sequence):
            fid = f"{frame:06d}"
            frame += 1
            boxes = _road_boxes(rng, SPD_PLANE, [(SPD_K, L_from_cam, SPD_W, SPD_H)], boxes_per_frame + 1)
            write(root / "image" / f"{fid}.jpg", jpeg_bytes(300 + frame))
            write(root / "calib" / "camera_intrinsic" / f"{fid}.json", json.dumps(
                {"height": 1080, "width": 1920, "cam_D": [-0.43, 0.18, 0.001, -0.0002, 0.0],
                 "cam_K": SPD_K.ravel().tolist()}))
            write(root / "calib" / "virtuallidar_to_camera" / f"{fid}.json", json.dumps(
                {"rotation": stored.tolist(), "translation": [[v] for v in cam_from_L[:3, 3]]}))
            write(root / "calib" / "virtuallidar_to_world" / f"{fid}.json", json.dumps(
                {"rotation": np.eye(3).tolist(), "translation": [[3663.2], [2323.9], [20.3]]}))
            labels = []
            for i, (centre, (l, w, h), heading, _) in enumerate(boxes):
                cone = i == boxes_per_frame
                # DAIR boxes are yaw-only in L: the heading is the road-standing box's +x projected on L's x-y
                labels.append({"token": f"tok-{fid}-{i}", "type": "TrafficCone" if cone else ("Car", "Van", "Bus")[i % 3],
                               **({} if cone else {"track_id": tracks[i]}),
                               "truncated_state": 0, "occluded_state": i % 3, "alpha": 0.0,
                               "2d_box": {"xmin": 1.0, "ymin": 2.0, "xmax": 30.0, "ymax": 40.0},
                               "3d_dimensions": {"l": l, "w": w, "h": h},
                               "3d_location": {"x": centre[0], "y": centre[1], "z": centre[2]},
                               "rotation": float(np.arctan2(heading[1], heading[0]))})
            write(root / "label" / "camera" / f"{fid}.json", json.dumps(labels))
            truth.camera_of[fid] = f"{loc}_{ip}"
            truth.centres[fid] = np.array([b[0] for b in boxes])
            truth.sizes[fid] = np.array([b[1] for b in boxes])
            flat = np.array([[b[2][0], b[2][1], 0.0] for b in boxes])
            truth.headings[fid] = flat / np.linalg.norm(flat, axis=1, keepdims=True)
            truth.extra["track_ids"][fid] = tracks + [None]
            entry = {"image_path": f"image/{fid}.jpg", "pointcloud_path": f"velodyne/{fid}.pcd",
                     "calib_camera_intrinsic_path": f"calib/camera_intrinsic/{fid}.json",
                     "calib_virtuallidar_to_camera_path": f"calib/virtuallidar_to_camera/{fid}.json",
                     "calib_virtuallidar_to_world_path": f"calib/virtuallidar_to_world/{fid}.json",
                     "label_camera_std_path": f"label/camera/{fid}.json",
                     "label_lidar_std_path": f"label/virtuallidar/{fid}.json",
                     "intersection_loc": loc, "camera_ip": ip, "camera_id": str(seq + 1), "lidar_id": "151",
                     "image_timestamp": str(1626167047023639 + 100000 * f),
                     "pointcloud_timestamp": str(1626167047014914 + 100000 * f), "frame_id": fid,
                     "valid_frames_splits": [{"start_frame_id": f"{first:06d}",
                                              "end_frame_id": f"{first + frames_per_sequence - 1:06d}"}],
                     "num_frames": frames_per_sequence, "sequence_id": f"{58 + seq:04d}"}
            info.append(entry)
            truth.extra["info"][fid] = entry
    write(root / "data_info.json", json.dumps(info))
    return truth
