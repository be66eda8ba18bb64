"""Rectification into another camera (paper Eq. 10-11).

Both cameras are taken to share their centre's ground foot and ground x axis (a
roadside camera replaced by one at the same place, with another height, rotation
and intrinsics). A pixel ray of the source then maps to the target by the rotation
homography::

    dst_pix_from_src_pix = K_dst R_dst R_src^T K_src^-1        (R = rotation of cam_from_ground)

and a point seen at source ground coordinates (x, y, z) is, relative to the camera
centre, where the target sees (x, y, z + H_dst - H_src) (Eq. 11).

Worked example: identical cameras give the identity homography; a target 0.2 m higher
shifts every object up by 0.2 m.

Pixel frame as in ``docs/conventions.md`` (pixel centres at integers), which is also
OpenCV's ``warpPerspective`` convention, so the homography is used as is.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.pipeline.masks import boxes_from_instance
from sgv3d_data.sample import Objects


@dataclass(frozen=True)
class RectifyConfig:
    """How ``ssdg rectify`` maps sources into background cameras.

    Attributes:
        max_height_diff: skip a source whose camera height differs from the target's by more (m).
        include_own_camera: also rectify a source into its own camera's background.
        image_format: encoding of the warped images ("png" or "jpeg").
    """

    max_height_diff: float = 0.5
    include_own_camera: bool = False
    image_format: str = "png"

    def __post_init__(self):
        if not self.max_height_diff >= 0:
            raise ValueError(f"max_height_diff must be >= 0, got {self.max_height_diff}")
        if self.image_format not in ("png", "jpeg"):
            raise ValueError(f"image_format must be png or jpeg, got {self.image_format!r}")


def dst_pix_from_src_pix(src: Camera, dst: Camera) -> np.ndarray:
    """(3, 3) homography taking source pixels (homogeneous) to target pixels (Eq. 10)."""
    r_src, r_dst = src.cam_from_ground[:3, :3], dst.cam_from_ground[:3, :3]
    return dst.K @ r_dst @ r_src.T @ np.linalg.inv(src.K)


def shift_boxes_to_camera(boxes, src: Camera, dst: Camera) -> np.ndarray:
    """(N, 7) boxes in the source's ground frame -> the target's: ``z += H_dst - H_src`` (Eq. 11)."""
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    out[:, 2] += dst.height_m - src.height_m
    return out


@dataclass(frozen=True)
class Rectified:
    """A source image, its masks and its objects seen by the target camera.

    Attributes:
        image: (H_dst, W_dst, 3) uint8, bilinear, 0 outside the source.
        valid: (H_dst, W_dst) bool, True where all interpolated source pixels were valid.
        instance: (H_dst, W_dst) uint16 instance mask (ids refer to ``objects``) or None.
        objects: the kept objects in the target's ground frame.
        kept: (M,) indices of the kept objects in the source's objects.
    """

    image: np.ndarray
    valid: np.ndarray
    instance: np.ndarray | None
    objects: Objects
    kept: np.ndarray


def warp_image(image: np.ndarray, homography: np.ndarray, dst: Camera) -> np.ndarray:
    """Bilinear warp of (H, W, C) or (H, W) ``image`` into ``dst``'s size, constant 0 border."""
    return cv2.warpPerspective(image, homography, (dst.width, dst.height), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def rectify_arrays(image, valid, instance, objects: Objects, src: Camera, dst: Camera) -> Rectified:
    """Rectify one source (image (H, W, 3) uint8, valid (H, W) bool, instance (H, W) uint16 or None).

    Objects are shifted by Eq. 11 and dropped when a corner falls behind the target's
    near plane or their projection misses the image; with an instance mask, also when
    no pixel of theirs survives the warp. 2D boxes come from the warped mask when
    there is one (else from the projection); truncation from the projection.
    """
    homography = dst_pix_from_src_pix(src, dst)
    warped = warp_image(image, homography, dst)
    valid_w = warp_image(np.where(valid, 255, 0).astype(np.uint8), homography, dst) == 255
    boxes = shift_boxes_to_camera(objects.boxes, src, dst)
    proj = project_boxes(dst, boxes)
    keep = proj.visible & (proj.depth >= NEAR_PLANE_M).all(axis=1)
    new_instance = None
    box2d = proj.box2d
    if instance is not None:
        inst_w = cv2.warpPerspective(instance, homography, (dst.width, dst.height), flags=cv2.INTER_NEAREST,
                                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        mask_boxes, counts = boxes_from_instance(inst_w, len(objects))
        keep &= counts > 0
        kept = np.flatnonzero(keep)
        remap = np.zeros(len(objects) + 1, np.uint16)
        remap[kept + 1] = np.arange(1, len(kept) + 1)
        new_instance = remap[inst_w]
        box2d = mask_boxes
    kept = np.flatnonzero(keep)
    out = objects.select(kept).replace(boxes=boxes[kept], box2d=box2d[kept], truncated=proj.truncation[kept])
    return Rectified(warped, valid_w, new_instance, out, kept)
