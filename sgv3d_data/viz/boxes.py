"""Drawing boxes onto camera images: projected 3D cuboids and 2D rectangles.

Images are (H, W, 3) uint8 RGB in the pixel frame of ``geometry/camera.py`` (origin at
the centre of the top-left pixel, u right, v down). 3D boxes are (N, 7)
``(x, y, z, l, w, h, yaw)`` in the camera's ground frame G (``geometry/boxes.py``).
Each of a cuboid's 12 edges is clipped at the camera's near plane before it is
projected, so boxes that reach behind the camera still draw correctly; the front face
(corners 0, 1, 5, 4: the ``+l/2`` end, where the heading points) gets a cross::

    seen from -y (its right side)   front face, seen from ahead

      6 --------- 5                 5 ------- 4
      |           |  heading ->     |  \\   /  |
      |           |                 |    X    |
      2 --------- 1                 |  /   \\  |
                                    1 ------- 0
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import BOX_EDGES, box_corners
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.checks import as_array
from sgv3d_data.viz.palette import category_color
from sgv3d_data.viz.text import put_text

# Sub-pixel precision of OpenCV drawing calls: coordinates are multiplied by 2**_SHIFT.
_SHIFT = 4
# Diagonals of the front face (corner index pairs).
_FRONT_CROSS = ((0, 5), (1, 4))


def check_image(image: np.ndarray, name: str = "image") -> np.ndarray:
    """Return ``image`` if it is (H, W, 3) uint8, else raise ValueError naming it."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"{name} must be (H, W, 3) uint8 RGB, got {image.shape} {image.dtype}")
    return image


def _check_categories(categories, n: int) -> list[str]:
    categories = list(categories)
    if len(categories) != n:
        raise ValueError(f"categories has {len(categories)} entries for {n} boxes")
    return categories


def clip_segment_to_rect(p, q, width: float, height: float, margin: float = 2.0):
    """Liang-Barsky clip of the 2D segment p-q to [-margin, W - 1 + margin] x [-margin, H - 1 + margin].

    Returns the clipped ``(p, q)`` (each (2,) float) or None when the segment misses the rectangle.
    """
    p, q = np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)
    d = q - p
    t0, t1 = 0.0, 1.0
    lo = (-margin, -margin)
    hi = (width - 1 + margin, height - 1 + margin)
    for axis in (0, 1):
        for num, den in ((p[axis] - lo[axis], -d[axis]), (hi[axis] - p[axis], d[axis])):
            if den == 0:
                if num < 0:
                    return None
                continue
            t = num / den
            if den < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    if t0 > t1:
        return None
    return p + t0 * d, p + t1 * d


def _clip_to_near_plane(a: np.ndarray, b: np.ndarray):
    """Camera-frame segment a-b (each (3,)) cut to depth >= NEAR_PLANE_M, or None if all behind."""
    za, zb = a[2], b[2]
    if za < NEAR_PLANE_M and zb < NEAR_PLANE_M:
        return None
    if za < NEAR_PLANE_M:
        a = a + (NEAR_PLANE_M - za) / (zb - za) * (b - a)
    elif zb < NEAR_PLANE_M:
        b = b + (NEAR_PLANE_M - zb) / (za - zb) * (a - b)
    return a, b


def draw_segment(image, camera: Camera, a, b, color, thickness: int) -> np.ndarray | None:
    """Draw the camera-frame segment a-b; return its clipped endpoints (2, 2) in pixels, or None."""
    cut = _clip_to_near_plane(a, b)
    if cut is None:
        return None
    uv, _ = camera.project_cam(np.stack(cut))  # (2, 2)
    seg = clip_segment_to_rect(uv[0], uv[1], image.shape[1], image.shape[0])
    if seg is None:
        return None
    p, q = (tuple(int(round(v * (1 << _SHIFT))) for v in point) for point in seg)
    cv2.line(image, p, q, color, thickness, cv2.LINE_AA, _SHIFT)
    return np.stack(seg)


def draw_boxes_3d(image_rgb, camera: Camera, boxes, categories, scores=None, thickness: int = 2) -> np.ndarray:
    """A copy of ``image_rgb`` (H, W, 3) uint8 with the (N, 7) ground-frame ``boxes`` drawn.

    Edges are coloured by ``categories`` (N,) (``palette.CATEGORY_COLORS``); the front
    face is crossed with thinner lines. ``scores`` (N,) adds ``0.87``-style text above
    each box. Farther boxes are drawn first, so nearer ones stay on top. The image must
    have the camera's size.
    """
    image = check_image(image_rgb, "image_rgb")
    if image.shape[:2] != (camera.height, camera.width):
        raise ValueError(f"image_rgb is {image.shape[1]}x{image.shape[0]}, camera is {camera.width}x{camera.height}")
    boxes = as_array(boxes, "boxes", (-1, 7))
    categories = _check_categories(categories, len(boxes))
    if scores is not None:
        scores = as_array(scores, "scores", (len(boxes),))
    out = image.copy()
    corners = camera.ground_to_cam(box_corners(boxes))  # (N, 8, 3) in C
    for i in np.argsort(-corners[..., 2].mean(axis=1)):
        color = category_color(categories[i])
        drawn = [draw_segment(out, camera, corners[i, a], corners[i, b], color, thickness) for a, b in BOX_EDGES]
        for a, b in _FRONT_CROSS:
            draw_segment(out, camera, corners[i, a], corners[i, b], color, max(1, thickness // 2))
        points = [seg for seg in drawn if seg is not None]
        if scores is not None and points:
            pts = np.concatenate(points)  # (2M, 2)
            top = pts[np.argmin(pts[:, 1])]
            put_text(out, f"{scores[i]:.2f}", (top[0], max(top[1] - 4, 12)), color, scale=0.45)
    return out


def draw_boxes_2d(image, box2d, categories, thickness: int = 1) -> np.ndarray:
    """A copy of ``image`` (H, W, 3) uint8 with (N, 4) ``xmin ymin xmax ymax`` pixel boxes drawn.

    Boxes with NaN coordinates (not visible) are skipped.
    """
    out = check_image(image).copy()
    box2d = as_array(box2d, "box2d", (-1, 4))
    categories = _check_categories(categories, len(box2d))
    for box, category in zip(box2d, categories):
        if not np.all(np.isfinite(box)):
            continue
        x0, y0, x1, y1 = (int(round(v * (1 << _SHIFT))) for v in box)
        cv2.rectangle(out, (x0, y0), (x1, y1), category_color(category), thickness, cv2.LINE_8, _SHIFT)
    return out
