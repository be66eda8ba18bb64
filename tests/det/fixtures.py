"""Small synthetic roadside scenes and a pyarrow shard writer for the detector tests.

Independent of ``sgv3d_data``: the camera, the cuboid projection and the schema are
written out here from docs/conventions.md and docs/shard_schema.md, so the tests check the detector against
first principles. Boxes are drawn as shaded faces of their projected cuboids (painter's
algorithm, far to near) on a textured ground, with a matching instance mask.
"""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

SIZES = {"car": (4.2, 1.8, 1.5), "van": (5.0, 2.0, 2.1), "truck": (8.0, 2.5, 3.2), "bus": (11.0, 2.6, 3.2),
         "pedestrian": (0.6, 0.6, 1.75), "cyclist": (1.8, 0.6, 1.7)}
# Unit-box corners (l, w, h signs): bottom 0-3, top 4-7 (as sgv3d_data.geometry.boxes).
_SIGNS = np.array([[1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1],
                   [1, 1, 1], [1, -1, 1], [-1, -1, 1], [-1, 1, 1]], float) / 2
_FACES = [(0, 1, 2, 3), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]


def camera(height_m=6.0, pitch_deg=12.0, size=(640, 360), focal=520.0):
    """K (3, 3) and cam_from_ground (4, 4) of a camera ``height_m`` up, pitched down, no roll.

    G: +x forward on the ground, +y left, +z up; C: OpenCV. With pitch p the optical axis
    in G is (cos p, 0, -sin p), camera x (right) is -y_G, camera y (down) completes it.
    """
    w, h = size
    p = np.deg2rad(pitch_deg)
    z_c = np.array([np.cos(p), 0.0, -np.sin(p)])
    x_c = np.array([0.0, -1.0, 0.0])
    y_c = np.cross(z_c, x_c)
    rot = np.stack([x_c, y_c, z_c])  # rows: camera axes in G -> cam_from_ground rotation
    T = np.eye(4)
    T[:3, :3] = rot
    T[:3, 3] = -rot @ np.array([0.0, 0.0, height_m])
    K = np.array([[focal, 0, (w - 1) / 2], [0, focal, (h - 1) / 2], [0, 0, 1.0]])
    return K, T


def corners(box) -> np.ndarray:
    """(8, 3) corners in G of a box (x, y, z, l, w, h, yaw)."""
    c, s = np.cos(box[6]), np.sin(box[6])
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return (_SIGNS * box[3:6]) @ rot.T + box[:3]


def project(points_g, K, T):
    """(N, 3) G points -> (N, 2) pixels and (N,) depths."""
    pc = points_g @ T[:3, :3].T + T[:3, 3]
    uv = pc @ K.T
    return uv[:, :2] / uv[:, 2:3], pc[:, 2]


def render(boxes, K, T, size=(640, 360), seed=0):
    """Image (H, W, 3) uint8 RGB and instance mask (H, W) uint16 of boxes (N, 7) on a textured ground."""
    w, h = size
    rng = np.random.default_rng(seed)
    # Ground texture: lift each pixel to the ground and colour by a checker of 2 m tiles.
    vv, uu = np.mgrid[0:h, 0:w].astype(np.float64)
    rays = np.stack([uu, vv, np.ones_like(uu)], -1) @ np.linalg.inv(K).T @ T[:3, :3]  # (H, W, 3) in G
    origin = -T[:3, :3].T @ T[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -origin[2] / rays[..., 2]
    gx, gy = origin[0] + t * rays[..., 0], origin[1] + t * rays[..., 1]
    ground = (t > 0) & np.isfinite(t)
    checker = ((np.floor(gx / 2) + np.floor(gy / 2)) % 2).astype(np.float64)
    lane = (np.abs(np.abs(gy) - 3.5) < 0.12)
    img = np.zeros((h, w, 3), np.float64)
    img[:] = (150, 190, 230)  # sky
    base = np.array([90, 92, 96]) + rng.integers(-10, 10, 3)
    img[ground] = base + 12 * checker[ground, None]
    img[ground & lane] = (230, 230, 230)
    img = img.astype(np.uint8)
    mask = np.zeros((h, w), np.uint16)
    order = np.argsort([-np.linalg.norm(b[:2]) for b in boxes])  # far to near
    for k in order:
        box = boxes[k]
        cg = corners(box)
        uv, depth = project(cg, K, T)
        if (depth <= 0.5).any():
            continue
        colour = np.array([200, 40, 40]) if k % 3 == 0 else np.array([40, 80, 200]) if k % 3 == 1 else np.array([60, 170, 60])
        faces = sorted(_FACES, key=lambda f: -np.linalg.norm(cg[list(f)].mean(0) - origin))
        for shade, f in zip((0.55, 0.7, 0.85, 0.9, 1.0, 1.0), faces):
            poly = np.round(uv[list(f)] * 16).astype(np.int32)
            fill = tuple(int(v) for v in np.clip(colour * shade + (40 if f == _FACES[1] else 0), 0, 255))
            cv2.fillPoly(img, [poly], fill, lineType=cv2.LINE_AA, shift=4)
            cv2.fillPoly(mask, [poly], int(k + 1), shift=4)
    return img, mask


def random_boxes(rng, n, categories=("car",)):
    """n boxes (N, 7) standing on the ground 12-45 m ahead, with their categories."""
    cats = [categories[i % len(categories)] for i in range(n)]
    boxes = []
    for i, cat in enumerate(cats):
        l, w, h = SIZES[cat]
        for _ in range(50):
            cand = np.array([rng.uniform(12, 45), rng.uniform(-8, 8), h / 2, l, w, h, rng.uniform(-np.pi, np.pi)])
            if all(np.linalg.norm(cand[:2] - b[:2]) > 6 for b in boxes):
                break
        boxes.append(cand)
    return np.array(boxes).reshape(-1, 7), cats


_OBJECT = pa.struct([("category", pa.string()), ("source_category", pa.string())]
                    + [(k, pa.float32()) for k in ("x", "y", "z", "l", "w", "h", "yaw", "score")]
                    + [("box2d", pa.list_(pa.float32(), 4)), ("truncated", pa.float32()), ("occluded", pa.int8()),
                       ("origin", pa.string())])
SCHEMA = pa.schema([
    ("sample_id", pa.string()), ("camera_id", pa.string()), ("kind", pa.string()), ("split", pa.string()),
    ("image", pa.binary()), ("image_format", pa.string()), ("width", pa.int32()), ("height", pa.int32()),
    ("K", pa.list_(pa.float64(), 9)), ("cam_from_ground", pa.list_(pa.float64(), 16)),
    ("camera_height", pa.float64()), ("objects", pa.list_(_OBJECT)), ("instance_mask", pa.binary()),
    ("valid_mask", pa.binary()), ("provenance", pa.string()),
])


def make_row(sample_id, image, K, T, boxes, categories, mask=None, camera_id="cam0"):
    """One schema row (dict) from decoded data."""
    h, w = image.shape[:2]
    objects = []
    for k, (box, cat) in enumerate(zip(boxes, categories)):
        uv, _ = project(corners(box), K, T)
        objects.append({"category": cat, "source_category": cat, **dict(zip("x y z l w h yaw".split(), map(float, box))),
                        "score": 1.0, "box2d": [float(uv[:, 0].min()), float(uv[:, 1].min()),
                                                 float(uv[:, 0].max()), float(uv[:, 1].max())],
                        "truncated": 0.0, "occluded": 0, "origin": None})
    return {"sample_id": sample_id, "camera_id": camera_id, "kind": "labeled", "split": "train",
            "image": cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))[1].tobytes(),
            "image_format": "png", "width": w, "height": h, "K": K.reshape(-1).tolist(),
            "cam_from_ground": T.reshape(-1).tolist(), "camera_height": float(-(T[:3, :3].T @ T[:3, 3])[2]),
            "objects": objects, "instance_mask": None if mask is None else cv2.imencode(".png", mask)[1].tobytes(),
            "valid_mask": None, "provenance": json.dumps({"command": "tests.det.fixtures"})}


def write_shards(out, rows, manifest=True) -> Path:
    """Write rows as ``out/part-00000-00000.parquet`` (+ ``_manifest.json``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pylist(rows, schema=SCHEMA).replace_schema_metadata({"sgv3d.schema_version": "1"})
    pq.write_table(table, out / "part-00000-00000.parquet", row_group_size=8)
    if manifest:
        (out / "_manifest.json").write_text(json.dumps({
            "schema_version": 1, "files": [{"path": "part-00000-00000.parquet", "rows": len(rows)}],
            "total_rows": len(rows)}))
    return out


def synthetic_shards(out, n_images=4, size=(640, 360), n_objects=3, seed=0, categories=("car",),
                     with_masks=True) -> Path:
    """A shard set of ``n_images`` rendered frames of one camera."""
    rng = np.random.default_rng(seed)
    K, T = camera(size=size, focal=520.0 * size[0] / 640)
    rows = []
    for n in range(n_images):
        boxes, cats = random_boxes(rng, n_objects, categories)
        image, mask = render(boxes, K, T, size, seed=seed)
        rows.append(make_row(f"s{n:04d}", image, K, T, boxes, cats, mask if with_masks else None))
    return write_shards(out, rows)
