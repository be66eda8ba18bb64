"""Small on-disk datasets in the real layouts (``docs/datasets.md``), written without project code."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

WIDTH, HEIGHT = 192, 108
K = np.array([[218.3, 0.0, 94.1], [0.0, 232.9, 56.8], [0.0, 0.0, 1.0]])  # DAIR-like, scaled by 1/10


def jpeg_bytes(seed: int) -> bytes:
    img = np.random.default_rng(seed).integers(0, 255, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    return cv2.imencode(".jpg", img)[1].tobytes()


def write(path: Path, content) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(content) if isinstance(content, bytes) else path.write_text(content)
    return path


ROPE3D_DENORM = (-0.01091203, -0.9771157, -0.2124285, 7.0043797493)  # Rope3D's sample frame
ROPE3D_LABELS = [  # type trunc occl alpha box2d(4) h w l x y z ry
    "car 0 0 1.2 40 50 80 70 1.48 1.87 4.25 -3.1 5.9 31.2 1.70",
    "pedestrian 1 1 0.3 100 40 104 60 1.70 0.62 0.55 4.4 5.1 18.0 -0.40",
    "unknown_unmovable 0 2 0.0 10 10 20 20 1.00 1.00 1.00 -8.0 6.2 40.0 0.0",
    "car 0 0 0 1 1 9 9 0 0 0 0.0 0.0 0.0 0.0",  # a 2D-only annotation: skipped
]


def make_rope3d(root: Path, n_frames: int = 3, camera: str = "fa2sd4a11North") -> list[str]:
    """Rope3D raw layout: training/{calib,denorm,label_2}, images in training-image_2a/b."""
    tokens = []
    for i in range(n_frames):
        token = f"{1000 + i}_{camera}_420_1612431546_1612432197_{i}_obstacle"
        tokens.append(token)
        folder = "training-image_2a" if i % 2 == 0 else "training-image_2b"
        write(root / folder / f"{token}.jpg", jpeg_bytes(i))
        P = f"{K[0, 0]} 0 {K[0, 2]} 0 0 {K[1, 1]} {K[1, 2]} 0 0 0 1 0"
        write(root / "training" / "calib" / f"{token}.txt", f"P2: {P}")
        write(root / "training" / "denorm" / f"{token}.txt", " ".join(map(str, ROPE3D_DENORM)))
        write(root / "training" / "label_2" / f"{token}.txt", "\n".join(ROPE3D_LABELS) + "\n")
    return tokens


# DAIR rig: road plane 1.7 m below the virtual-LiDAR origin, tilted 0.8 deg about L's y axis.
DAIR_TILT = np.deg2rad(0.8)
DAIR_PLANE_L = np.array([np.sin(DAIR_TILT), 0.0, np.cos(DAIR_TILT), 1.7])


def dair_cam_from_lidar(yaw_deg: float = 25.0, pitch_deg: float = 13.0, height_m: float = 4.5) -> np.ndarray:
    """A camera ``height_m`` above L's origin, yawed from L's +x, pitched down, no roll."""
    yaw, pitch = np.deg2rad(yaw_deg), np.deg2rad(pitch_deg)
    fwd = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch), -np.sin(pitch)])
    right = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    down = np.cross(fwd, right)
    lidar_from_cam = np.eye(4)
    lidar_from_cam[:3, :3] = np.stack([right, down, fwd], axis=1)
    lidar_from_cam[:3, 3] = [0.0, 0.0, height_m]
    return np.linalg.inv(lidar_from_cam)


def dair_boxes(frame: int, count: int = 6, plane_l=DAIR_PLANE_L, noise_m: float = 0.0) -> np.ndarray:
    """(N, 7) virtual-LiDAR boxes standing on the road plane ``plane_l`` (bottoms on it, +- noise)."""
    rng = np.random.default_rng(100 + frame)
    out = []
    for _ in range(count):
        x, y = rng.uniform(15, 60), rng.uniform(-15, 25)
        l, w, h = rng.uniform(3.8, 4.8), rng.uniform(1.7, 2.0), rng.uniform(1.4, 1.7)
        z_road = -(plane_l[3] + plane_l[0] * x + plane_l[1] * y) / plane_l[2] + rng.normal(0.0, noise_m)
        out.append([x, y, z_road + h / 2, l, w, h, rng.uniform(-np.pi, np.pi)])
    return np.array(out)


def make_dair(root: Path, n_frames: int = 4, key_style: str = "std", boxes_per_frame: int = 6,
              heights_m=(4.5,), plane_l=DAIR_PLANE_L, noise_m: float = 0.0) -> list[str]:
    """DAIR-V2X-I single-infrastructure-side: numbers as JSON strings, nested translation.

    Frame ``i`` is seen by a camera ``heights_m[i % len(heights_m)]`` above L's origin.
    """
    info, ids = [], []
    for i in range(n_frames):
        T = dair_cam_from_lidar(height_m=heights_m[i % len(heights_m)])
        fid = f"{i:06d}"
        ids.append(fid)
        write(root / "image" / f"{fid}.jpg", jpeg_bytes(50 + i))
        write(root / "calib" / "camera_intrinsic" / f"{fid}.json",
              json.dumps({"cam_D": ["0"] * 5, "cam_K": [str(v) for v in K.ravel()]}))
        write(root / "calib" / "virtuallidar_to_camera" / f"{fid}.json",
              json.dumps({"rotation": T[:3, :3].tolist(), "translation": [[v] for v in T[:3, 3]]}))
        labels = [{"type": "Car", "truncated_state": 0, "occluded_state": 1, "alpha": "0",
                   "2d_box": {"xmin": "10.5", "ymin": "20", "xmax": "50", "ymax": "40"},
                   "3d_dimensions": {"h": f"{b[5]:.6f}", "w": f"{b[4]:.6f}", "l": f"{b[3]:.6f}"},
                   "3d_location": {"x": f"{b[0]:.6f}", "y": f"{b[1]:.6f}", "z": f"{b[2]:.6f}"},
                   "rotation": f"{b[6]:.6f}"} for b in dair_boxes(i, boxes_per_frame, plane_l, noise_m)]
        write(root / "label" / "camera" / f"{fid}.json", json.dumps(labels))
        label_key = "label_camera_std_path" if key_style == "std" else "label_camera_path"
        info.append({"image_path": f"image/{fid}.jpg", "calib_camera_intrinsic_path": f"calib/camera_intrinsic/{fid}.json",
                     "calib_virtuallidar_to_camera_path": f"calib/virtuallidar_to_camera/{fid}.json",
                     label_key: f"label/camera/{fid}.json"})
    write(root / "data_info.json", json.dumps(info))
    return ids


def make_kitti(root: Path, n_frames: int = 3) -> list[str]:
    """KITTI-with-denorm layout (what export-kitti and synth write), with ImageSets."""
    ids = [f"{i:06d}" for i in range(n_frames)]
    for i, fid in enumerate(ids):
        write(root / "training" / "image_2" / f"{fid}.jpg", jpeg_bytes(200 + i))
        P = f"{K[0, 0]} 0 {K[0, 2]} 0 0 {K[1, 1]} {K[1, 2]} 0 0 0 1 0"
        write(root / "training" / "calib" / f"{fid}.txt", f"P2: {P}\n")
        write(root / "training" / "denorm" / f"{fid}.txt", " ".join(map(str, ROPE3D_DENORM)) + "\n")
        write(root / "training" / "label_2" / f"{fid}.txt", ROPE3D_LABELS[0].replace("car", "Car") + "\n")
    write(root / "ImageSets" / "train.txt", "\n".join(ids[:-1]) + "\n")
    write(root / "ImageSets" / "val.txt", ids[-1] + "\n")
    return ids
