"""Relocation that keeps labels exact: the camera turned about the vertical through its centre.

The camera centre is at (0, 0, H) in its ground frame G (``docs/conventions.md``). Turning
the whole world by an angle ``theta`` about G's +z axis through the camera centre moves a
point X to ``Rz(theta) X`` and leaves the camera where it is, so its pixel moves by the
pure rotation homography::

    relocated_pix_from_pix = K R Rz(theta) R^T K^-1        (R = rotation of cam_from_ground)

This is exact for every point of the object, not only its ground contact: the object is
seen from the same relative direction, at the same distance, ``theta`` further round the
camera's foot, and its heading turns by ``theta`` too. Its box becomes
``(Rz(theta) (x, y), z, l, w, h, yaw + theta)``.

What it cannot do is change an object's range or its angle to the viewing ray (that would
show another side of it): placement (:mod:`sgv3d_data.pipeline.placement`) picks, for a
target spot, a source instance whose range and viewing angle are already close. What is
left of the range is bridged by a small, inexact step: the turned object slides along the
ground away from (``scale`` > 1) or toward the camera foot, its box moving exactly and its
pixels by the similarity that takes its bottom centre's pixel to the new one and scales
by the ratio of the two depths. The label-corner error this leaves (the box's projected
corners against the same similarity applied to the turned box's corners: where a true
render would draw the object against where its pixels are) is :func:`step_error_px`, and
placement only takes steps that keep it within a bound.

Worked example: a camera looking along +x, an object at (20, 0) heading 0.3 rad, turned
by +90 deg, stands at (0, 20) heading 0.3 + pi / 2.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.geometry.boxes import box_corners, rotation_z, wrap_angle
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.pipeline.rectify import target_window


def azimuth(xy) -> np.ndarray:
    """(...) direction (rad, from +x toward +y) of ground points ``xy`` (..., 2) seen from the camera foot."""
    xy = np.asarray(xy, dtype=np.float64)
    return np.arctan2(xy[..., 1], xy[..., 0])


def viewing_angle(boxes) -> np.ndarray:
    """(N,) heading of each box (N, 7) relative to the ray from the camera foot to its centre (rad, wrapped).

    Turning about the camera's vertical keeps it: it says which side of the object the camera sees.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    return wrap_angle(boxes[:, 6] - azimuth(boxes[:, :2]))


def turned_boxes(boxes, theta: float) -> np.ndarray:
    """(N, 7) ground-frame boxes turned by ``theta`` (rad) about the vertical through the camera foot.

    >>> turned_boxes([[20.0, 0.0, 0.75, 4.0, 1.8, 1.5, 0.3]], np.pi / 2).round(4).tolist()
    [[0.0, 20.0, 0.75, 4.0, 1.8, 1.5, 1.8708]]
    """
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    out[:, :2] = out[:, :2] @ rotation_z(theta)[0, :2, :2].T
    out[:, 6] = wrap_angle(out[:, 6] + theta)
    return out


def stepped_boxes(boxes, scale: float) -> np.ndarray:
    """(N, 7) boxes moved along the ground ray from the camera foot: (x, y) times ``scale``."""
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    out[:, :2] *= scale
    return out


def step_similarity(camera: Camera, box, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3) pixel similarity of a range step of ``box`` (7,) by ``scale``, and the stepped box (7,).

    It takes the bottom centre's pixel to the stepped bottom centre's and scales by the
    ratio of their camera depths.
    """
    box = np.asarray(box, dtype=np.float64).reshape(7)
    moved = stepped_boxes(box, scale)[0]
    bottoms = np.array([box[:3], moved[:3]]) - [0.0, 0.0, box[5] / 2]
    uv, depth = camera.project_ground(bottoms)
    k = depth[0] / depth[1]
    sim = np.array([[k, 0.0, uv[1, 0] - k * uv[0, 0]], [0.0, k, uv[1, 1] - k * uv[0, 1]], [0.0, 0.0, 1.0]])
    return sim, moved


def step_error_px(camera: Camera, box, scale: float) -> float:
    """Largest pixel distance between the stepped box's projected corners and the step's similarity of the box's."""
    sim, moved = step_similarity(camera, box, scale)
    before, _ = camera.project_ground(box_corners(np.asarray(box, dtype=np.float64).reshape(1, 7))[0])
    after, _ = camera.project_ground(box_corners(moved[None])[0])
    mapped = np.c_[before, np.ones(len(before))] @ sim.T
    return float(np.abs(mapped[:, :2] / mapped[:, 2:] - after).max())


def turn_homography(camera: Camera, theta: float) -> np.ndarray:
    """(3, 3) pixel homography of the world turned by ``theta`` about the camera's vertical: K R Rz R^T K^-1."""
    r = camera.cam_from_ground[:3, :3]
    return camera.K @ r @ rotation_z(theta)[0] @ r.T @ np.linalg.inv(camera.K)


@dataclass(frozen=True)
class Relocated:
    """One object's pixels and box after turning.

    Attributes:
        box: (7,) its box in the ground frame.
        rows, cols: the window (slices of the (H, W) image) its pixels land in.
        pixels: (h', w', 3) uint8 its warped colours in the window (nearest neighbour, like the mask, so
            no colour from outside the object is blended in).
        mask: (h', w') bool its warped pixels (nearest neighbour).
    """

    box: np.ndarray
    rows: slice
    cols: slice
    pixels: np.ndarray
    mask: np.ndarray


def relocate(image: np.ndarray, instance_mask: np.ndarray, box2d, box, camera: Camera,
             theta: float, scale: float = 1.0) -> Relocated | None:
    """Object ``instance_mask`` (H, W) bool of ``image`` (H, W, 3) uint8, turned by ``theta`` (rad).

    ``box2d`` bounds its pixels, ``box`` (7,) is its ground-frame box in ``camera``; with
    ``scale`` != 1 the turned object also steps along its ground ray (:func:`step_similarity`,
    not exact). The image border cuts what lands outside it. None when the moved box reaches
    behind the near plane, or no pixel of it lands in the image.
    """
    turned = turned_boxes(box, theta)
    homography = turn_homography(camera, theta)
    moved = turned
    if scale != 1.0:
        sim, stepped = step_similarity(camera, turned[0], scale)
        homography, moved = sim @ homography, stepped[None]
    proj = project_boxes(camera, moved)
    if not (proj.depth[0] > NEAR_PLANE_M).all():
        return None
    window = target_window(box2d, homography, camera.width, camera.height)
    if window is None:
        return None
    x0, y0, x1, y1 = window
    shift = np.array([[1.0, 0, -x0], [0, 1.0, -y0], [0, 0, 1.0]]) @ homography
    size = (x1 - x0, y1 - y0)
    mask = cv2.warpPerspective(instance_mask.astype(np.uint8), shift, size, flags=cv2.INTER_NEAREST,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 0
    if not mask.any():
        return None
    pixels = cv2.warpPerspective(image, shift, size, flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                                 borderValue=0)
    return Relocated(moved[0], slice(y0, y1), slice(x0, x1), pixels, mask)
