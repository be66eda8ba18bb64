"""Per-object pixel masks: projected cuboid hulls, depth ordering, masks -> labels.

Pixel frame as in ``docs/conventions.md``: pixel centres at integer (u, v), u right,
v down. A pixel belongs to a polygon when its centre lies inside it.

Masks are (N, H, W) bool, one per object; an *instance mask* is (H, W) uint16 with
0 = background and k = object k - 1 (``docs/shard_schema.md``).
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import box_corners
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.projection import project_boxes

def fill_polygon(points_uv: np.ndarray, height: int, width: int) -> np.ndarray:
    """(H, W) bool mask of the pixels whose *centre* lies in the convex hull of points (M, 2).

    Exact half-plane tests on the pixel centres of the hull's bounding box (OpenCV's
    polygon filling also takes pixels the edges merely touch). Centres on an edge count
    as inside.
    """
    mask = np.zeros((height, width), bool)
    pts = np.asarray(points_uv, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 3 or not np.isfinite(pts).all():
        return mask
    hull = cv2.convexHull(pts.astype(np.float32), clockwise=False)[:, 0].astype(np.float64)  # (K, 2)
    if len(hull) < 3:
        return mask
    u0, v0 = max(int(np.ceil(hull[:, 0].min())), 0), max(int(np.ceil(hull[:, 1].min())), 0)
    u1, v1 = min(int(np.floor(hull[:, 0].max())), width - 1), min(int(np.floor(hull[:, 1].max())), height - 1)
    if u1 < u0 or v1 < v0:
        return mask
    v = np.arange(v0, v1 + 1, dtype=np.float64)[:, None]  # (h, 1)
    u = np.arange(u0, u1 + 1, dtype=np.float64)[None, :]  # (1, w)
    a, b = hull, np.roll(hull, -1, axis=0)
    orientation = np.sign(np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1])) or 1.0  # signed area: ccw or cw
    inside = np.ones((v1 - v0 + 1, u1 - u0 + 1), bool)
    scale = np.abs(hull).max() + 1.0
    for (ax, ay), (bx, by) in zip(a, b):  # centre on the inner side of every edge (or on it)
        cross = (bx - ax) * (v - ay) - (by - ay) * (u - ax)  # (h, w) by broadcasting
        inside &= orientation * cross >= -1e-9 * scale * scale
    mask[v0:v1 + 1, u0:u1 + 1] = inside
    return mask


def box_rectangle_mask(box2d, height: int, width: int) -> np.ndarray:
    """(H, W) bool: pixels whose centres lie in the closed box ``(xmin, ymin, xmax, ymax)``."""
    mask = np.zeros((height, width), bool)
    x0, y0, x1, y1 = np.asarray(box2d, dtype=np.float64)
    if not np.isfinite([x0, y0, x1, y1]).all():
        return mask
    u0, v0 = max(int(np.ceil(x0)), 0), max(int(np.ceil(y0)), 0)
    u1, v1 = min(int(np.floor(x1)), width - 1), min(int(np.floor(y1)), height - 1)
    if u1 >= u0 and v1 >= v0:
        mask[v0:v1 + 1, u0:u1 + 1] = True
    return mask


def box_window(box2d, height: int, width: int, margin: int = 0) -> tuple[slice, slice]:
    """(rows, cols) slices covering the pixel centres of ``box2d`` grown by ``margin``, inside the image.

    A box with NaN coordinates (an object not in view) gives empty slices.
    """
    x0, y0, x1, y1 = np.asarray(box2d, dtype=np.float64)
    if not np.isfinite([x0, y0, x1, y1]).all():
        return slice(0, 0), slice(0, 0)
    u0, v0 = max(int(np.ceil(x0)) - margin, 0), max(int(np.ceil(y0)) - margin, 0)
    u1, v1 = min(int(np.floor(x1)) + margin, width - 1), min(int(np.floor(y1)) + margin, height - 1)
    return slice(v0, max(v1 + 1, v0)), slice(u0, max(u1 + 1, u0))


def grown_hull_in_window(corners_uv, rows: slice, cols: slice, grow_px: int) -> np.ndarray:
    """(h', w') bool: the hull of projected corners (M, 2), grown by ``grow_px``, inside the window ``rows, cols``."""
    h, w = rows.stop - rows.start, cols.stop - cols.start
    pad = grow_px
    mask = fill_polygon(np.asarray(corners_uv) - (cols.start - pad, rows.start - pad), h + 2 * pad, w + 2 * pad)
    if grow_px > 0:
        mask = cv2.dilate(mask.astype(np.uint8), np.ones((2 * grow_px + 1, 2 * grow_px + 1), np.uint8)) > 0
    return mask[pad:pad + h, pad:pad + w]


def hull_masks(camera: Camera, boxes) -> np.ndarray:
    """(N, H, W) bool silhouettes of ground-frame boxes (N, 7): the filled hull of the 8 projected corners.

    A box with a corner behind the near plane (``NEAR_PLANE_M``) gets its clipped 2D box
    (``project_boxes``) as a conservative silhouette instead.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    out = np.zeros((len(boxes), camera.height, camera.width), bool)
    if not len(boxes):
        return out
    proj = project_boxes(camera, boxes)
    for i in range(len(boxes)):
        if not proj.visible[i]:
            continue
        if (proj.depth[i] >= NEAR_PLANE_M).all():
            out[i] = fill_polygon(proj.corners_uv[i], camera.height, camera.width)
        else:
            out[i] = box_rectangle_mask(proj.box2d[i], camera.height, camera.width)
    return out


def object_depths(camera: Camera, boxes) -> np.ndarray:
    """(N,) distance (m) from the camera centre to each box's geometric centre."""
    centres = camera.ground_to_cam(np.asarray(boxes, dtype=np.float64).reshape(-1, 7)[:, :3])
    return np.linalg.norm(centres, axis=-1)


def nearest_corner_depths(camera: Camera, boxes) -> np.ndarray:
    """(N,) distance (m) from the camera centre to each box's nearest corner."""
    corners = camera.ground_to_cam(box_corners(np.asarray(boxes, dtype=np.float64).reshape(-1, 7)))
    return np.linalg.norm(corners, axis=-1).min(axis=1)


def instance_mask_by_depth(masks: np.ndarray, depths) -> np.ndarray:
    """Resolve overlapping masks (N, H, W) into an (H, W) uint16 instance mask: nearer wins.

    Objects are painted far to near, so a pixel claimed by several masks gets the id
    (k + 1) of the object with the smallest ``depths[k]``; ties go to the lower index.
    """
    masks = np.asarray(masks, dtype=bool)
    out = np.zeros(masks.shape[1:], np.uint16)
    order = np.lexsort((-np.arange(len(masks)), -np.asarray(depths, dtype=np.float64)))  # far first
    for k in order:
        out[masks[k]] = k + 1
    return out


def masks_from_instance(instance: np.ndarray, n: int) -> np.ndarray:
    """(n, H, W) bool masks of ids 1..n in an (H, W) instance mask."""
    return instance[None] == np.arange(1, n + 1, dtype=instance.dtype)[:, None, None]


def boxes_from_instance(instance: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Tight 2D boxes of ids 1..n: returns ``(box2d (n, 4) xyxy pixel centres, pixel_count (n,))``.

    Objects with no pixel get NaN boxes and count 0; ids above n are ignored. Uses
    per-(id, row) and per-(id, column) occupancy counts (two ``bincount`` calls).
    """
    h, w = instance.shape
    boxes = np.full((n, 4), np.nan)
    if n == 0:
        return boxes, np.zeros(0, np.int64)
    flat = instance.ravel()
    nz = np.flatnonzero((flat > 0) & (flat <= n))
    k = flat[nz].astype(np.int64) - 1
    vs, us = np.divmod(nz, w)
    counts = np.bincount(k, minlength=n)
    rows = np.bincount(k * h + vs, minlength=n * h).reshape(n, h) > 0  # (n, H) id k occupies row v
    cols = np.bincount(k * w + us, minlength=n * w).reshape(n, w) > 0  # (n, W)
    seen = counts > 0
    boxes[seen, 0] = cols[seen].argmax(axis=1)
    boxes[seen, 1] = rows[seen].argmax(axis=1)
    boxes[seen, 2] = w - 1 - cols[seen, ::-1].argmax(axis=1)
    boxes[seen, 3] = h - 1 - rows[seen, ::-1].argmax(axis=1)
    return boxes, counts


def occlusion_level(visible_pixels, full_pixels) -> np.ndarray:
    """KITTI occlusion level (N,) int8 from the visible share of each object's own mask.

    0 (fully visible) when >= 80 % of the object's unoccluded mask is visible, 1 (partly
    occluded) when >= 40 %, else 2 (largely occluded). ``full_pixels`` of 0 gives 2.
    """
    visible = np.asarray(visible_pixels, dtype=np.float64)
    full = np.asarray(full_pixels, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where(full > 0, visible / np.where(full > 0, full, 1), 0.0)
    return np.where(frac >= 0.8, 0, np.where(frac >= 0.4, 1, 2)).astype(np.int8)
