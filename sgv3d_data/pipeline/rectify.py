"""Rectification into another camera (paper Eq. 10-11, and the ray transfer).

Both cameras are taken to share their centre's ground foot and ground x axis (a
roadside camera replaced by one at the same place, with another height, rotation
and intrinsics). A pixel ray of the source then maps to the target by the rotation
homography::

    dst_pix_from_src_pix = K_dst R_dst R_src^T K_src^-1        (R = rotation of cam_from_ground)

Where the objects go (``height_mode``):

* ``shift`` (Eq. 11): a point seen at source ground coordinates (x, y, z) is, relative
  to the camera centre, where the target sees (x, y, z + H_dst - H_src): the object
  keeps its place relative to the camera and floats (or sinks) by the height difference.
* ``ray`` (beyond the paper): each object slides along the viewing ray of its bottom
  centre until it stands on the target's ground as it stood on the source's. With the
  bottom at height z_b (= z - h / 2, 0 on the road) the ray from the target centre
  (0, 0, H_dst) along the source's direction (x, y, z_b - H_src) meets the height z_b at
  ``t = (H_dst - z_b) / (H_src - z_b)``: the box becomes (t x, t y, z, l, w, h, yaw), and
  its pixels, t times farther, are the rotation-warped ones shrunk by 1 / t about the
  bottom centre's pixel (the per-object homography ``S_t dst_pix_from_src_pix``). The
  label is exact; the pixels are exact for points at the bottom centre's depth
  (perspective across the object's depth is not redone).

                 source camera (H_src)         target camera (H_dst = 1.2 H_src)
                 *                             *
                  \\  ray                        \\  same direction
                   \\                             \\
    road ----------[box]--------       road ----------------[box]----  (t = 1.2: 1.2x as far)

Worked example: identical cameras give the identity homography and t = 1; a target
0.2 m higher shifts every object up by 0.2 m (shift), or, for a road user at 30 m
from a 6 m camera, moves it to 31 m and shrinks it by 1 / 1.0333 (ray).

Pixel frame as in ``docs/conventions.md`` (pixel centres at integers), which is also
OpenCV's ``warpPerspective`` convention, so the homography is used as is.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.camera import NEAR_PLANE_M, Camera
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.pipeline.completeness import cut_inside_target, kept_occluders, source_occluders
from sgv3d_data.pipeline.masks import boxes_from_instance
from sgv3d_data.sample import Objects


HEIGHT_MODES = ("shift", "ray")
CONTENTS = ("instances", "full")


@dataclass(frozen=True)
class RectifyConfig:
    """How ``ssdg rectify`` maps sources into background cameras.

    Attributes:
        height_mode: "ray" (objects slide along their viewing rays onto the target's ground;
            every source usable; measured better on the synthetic world, docs/ssdg.md) or
            "shift" (the paper's Eq. 11, gated by ``max_height_diff``).
        max_height_diff: in shift mode, skip a source whose camera height differs from the
            target's by more (m).
        include_own_camera: also rectify a source into its own camera's background.
        image_format: encoding of the warped images: "jpeg" (quality 98: the cost of a second JPEG
            generation is measured in docs/ssdg.md) or "png" (lossless, slower).
        content: "instances" stores only the objects' pixels (what compose pastes; the rest is
            0 and invalid), "full" the whole warped image.
    """

    height_mode: str = "ray"
    max_height_diff: float = 0.5
    include_own_camera: bool = False
    image_format: str = "jpeg"
    content: str = "instances"

    def __post_init__(self):
        if self.height_mode not in HEIGHT_MODES:
            raise ValueError(f"height_mode must be shift or ray, got {self.height_mode!r}")
        if not self.max_height_diff >= 0:
            raise ValueError(f"max_height_diff must be >= 0, got {self.max_height_diff}")
        if self.image_format not in ("png", "jpeg"):
            raise ValueError(f"image_format must be png or jpeg, got {self.image_format!r}")
        if self.content not in CONTENTS:
            raise ValueError(f"content must be instances or full, got {self.content!r}")


def dst_pix_from_src_pix(src: Camera, dst: Camera) -> np.ndarray:
    """(3, 3) homography taking source pixels (homogeneous) to target pixels (Eq. 10)."""
    r_src, r_dst = src.cam_from_ground[:3, :3], dst.cam_from_ground[:3, :3]
    return dst.K @ r_dst @ r_src.T @ np.linalg.inv(src.K)


def shift_boxes_to_camera(boxes, src: Camera, dst: Camera) -> np.ndarray:
    """(N, 7) boxes in the source's ground frame -> the target's: ``z += H_dst - H_src`` (Eq. 11)."""
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    out[:, 2] += dst.height_m - src.height_m
    return out


def ray_boxes_to_camera(boxes, src: Camera, dst: Camera) -> tuple[np.ndarray, np.ndarray]:
    """(N, 7) boxes slid along their bottom centre's viewing ray onto the target's ground.

    Returns ``(boxes (N, 7) in the target's ground frame, t (N,))`` with
    ``t = (H_dst - z_b) / (H_src - z_b)``, z_b = z - h / 2: x and y scale by t, z, size and
    yaw stay. t is NaN for a box whose bottom is not below both cameras.

    >>> from sgv3d_data.geometry.ground import cam_from_ground_from_plane
    >>> K = np.array([[500.0, 0, 320], [0, 500, 180], [0, 0, 1]])
    >>> lo = Camera(K, cam_from_ground_from_plane([0, -0.98, -0.2, 6.0]), 640, 360)
    >>> hi = Camera(K, cam_from_ground_from_plane([0, -0.98, -0.2, 7.2]), 640, 360)
    >>> boxes, t = ray_boxes_to_camera([[30.0, -2.0, 0.75, 4.2, 1.8, 1.5, 0.3]], lo, hi)
    >>> t.round(4).tolist(), boxes.round(4).tolist()
    ([1.2], [[36.0, -2.4, 0.75, 4.2, 1.8, 1.5, 0.3]])
    """
    out = np.array(boxes, dtype=np.float64).reshape(-1, 7)
    bottom = out[:, 2] - out[:, 5] / 2
    below = (bottom < src.height_m) & (bottom < dst.height_m)
    t = np.where(below, (dst.height_m - bottom) / np.where(below, src.height_m - bottom, 1.0), np.nan)
    out[:, :2] *= t[:, None]
    return out, t


def scaled_about(homography: np.ndarray, centre_uv, scale: float) -> np.ndarray:
    """(3, 3) ``homography`` followed by scaling the image by ``scale`` about pixel ``centre_uv``."""
    u, v = centre_uv
    s = np.array([[scale, 0.0, (1 - scale) * u], [0.0, scale, (1 - scale) * v], [0.0, 0.0, 1.0]])
    return s @ homography


def transfer_objects(boxes, src: Camera, dst: Camera, height_mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (N, 7) in the target's ground frame and the (N, 3, 3) homography of each object's pixels.

    ``shift``: Eq. 11 boxes, every object warped by :func:`dst_pix_from_src_pix`. ``ray``:
    :func:`ray_boxes_to_camera`, each object's warp shrunk by 1 / t about its new bottom
    centre's pixel. Objects that cannot be transferred get NaN boxes.
    """
    homography = dst_pix_from_src_pix(src, dst)
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    if height_mode == "shift":
        return shift_boxes_to_camera(boxes, src, dst), np.repeat(homography[None], len(boxes), axis=0)
    moved, t = ray_boxes_to_camera(boxes, src, dst)
    bottoms = moved[:, :3] - np.c_[np.zeros((len(moved), 2)), moved[:, 5] / 2]
    uv, depth = dst.project_ground(bottoms)
    homographies = np.empty((len(moved), 3, 3))
    for k in range(len(moved)):
        ok = np.isfinite(t[k]) and depth[k] > NEAR_PLANE_M
        homographies[k] = scaled_about(homography, uv[k], 1.0 / t[k]) if ok else np.nan
        if not ok:
            moved[k] = np.nan
    return moved, homographies


@dataclass(frozen=True)
class Rectified:
    """A source image, its masks and its objects seen by the target camera.

    Attributes:
        image: (H_dst, W_dst, 3) uint8, bilinear, 0 outside the source.
        valid: (H_dst, W_dst) bool, True where all interpolated source pixels were valid.
        instance: (H_dst, W_dst) uint16 instance mask (ids refer to ``objects``) or None.
        objects: the kept objects in the target's ground frame.
        kept: (M,) indices of the kept objects in the source's objects.
        occluders: per kept object, the kept objects hiding part of it in the source
            (``completeness.source_occluders``; -1: one that cannot be pasted); None without
            an instance mask.
        cut: (M,) bool, kept objects cut by the source's edge inside the target
            (``completeness.cut_inside_target``); None without an instance mask.
    """

    image: np.ndarray
    valid: np.ndarray
    instance: np.ndarray | None
    objects: Objects
    kept: np.ndarray
    occluders: list[list[int]] | None = None
    cut: np.ndarray | None = None


def warp_image(image: np.ndarray, homography: np.ndarray, dst: Camera) -> np.ndarray:
    """Bilinear warp of (H, W, C) or (H, W) ``image`` into ``dst``'s size, constant 0 border."""
    return cv2.warpPerspective(image, homography, (dst.width, dst.height), flags=cv2.INTER_LINEAR,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def _warp_window(array: np.ndarray, homography: np.ndarray, window, interpolation: int) -> np.ndarray:
    """``array`` warped by ``homography`` into the target window ``(x0, y0, x1, y1)`` (exclusive ends)."""
    x0, y0, x1, y1 = window
    shift = np.array([[1.0, 0, -x0], [0, 1.0, -y0], [0, 0, 1.0]])
    return cv2.warpPerspective(array, shift @ homography, (x1 - x0, y1 - y0), flags=interpolation,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def target_window(box2d, homography: np.ndarray, width: int, height: int, margin: int = 2):
    """Target pixels ``(x0, y0, x1, y1)`` (exclusive ends) covering source ``box2d`` after ``homography``.

    The target is ``width`` x ``height``; None when the window is empty; the whole target
    when a corner maps behind the camera.
    """
    x0, y0, x1, y1 = np.asarray(box2d, dtype=np.float64)
    corners = np.array([[x0, y0, 1], [x1, y0, 1], [x0, y1, 1], [x1, y1, 1]]) + [[-1, -1, 0], [1, -1, 0], [-1, 1, 0],
                                                                                 [1, 1, 0]]
    p = corners @ homography.T
    if not (p[:, 2] > 0).all():
        return (0, 0, width, height)
    uv = p[:, :2] / p[:, 2:]
    lo = np.clip(np.floor(uv.min(axis=0)) - margin, 0, [width, height]).astype(int)
    hi = np.clip(np.ceil(uv.max(axis=0)) + margin + 1, 0, [width, height]).astype(int)
    if (hi <= lo).any():
        return None
    return (int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1]))


def source_pixel_boxes(instance: np.ndarray, box2d) -> np.ndarray:
    """(N, 4) xyxy boxes bounding the pixels of ids 1..N of ``instance`` (H, W) (NaN: no box).

    The shard schema makes an object's 2D box the bounds of its visible pixels when the row
    has an instance mask, so the stored ``box2d`` (N, 4) is used when it holds every object
    pixel (checked: the pixels of each id inside its own box add up to all nonzero pixels);
    otherwise the tight boxes are computed from the mask.
    """
    boxes = np.asarray(box2d, dtype=np.float64).reshape(-1, 4)
    h, w = instance.shape
    inside = 0
    for k, box in enumerate(boxes):
        if np.isfinite(box).all():
            x0, y0 = np.clip(np.floor(box[:2]).astype(int), 0, [w, h])
            x1, y1 = np.clip(np.ceil(box[2:]).astype(int) + 1, 0, [w, h])
            inside += np.count_nonzero(instance[y0:y1, x0:x1] == k + 1)
    if inside == np.count_nonzero(instance):
        return boxes
    return boxes_from_instance(instance, len(boxes))[0]


def warp_objects(image, valid_u8, instance, src_boxes, homographies, order, canvas):
    """Warp each object's pixels by its own homography into ``canvas``, in ``order`` (far to near).

    image (H, W, 3) uint8, valid_u8 (H, W) uint8 (255 = valid) or None when every source pixel
    is valid, instance (H, W) uint16 of the source; src_boxes (N, 4) bounds of each object's
    source pixels; homographies (N, 3, 3); canvas = (image (H', W', 3), valid (H', W') bool)
    of the target, written in place. Returns the target's instance mask (H', W') uint16
    (same ids) and each object's box of its pixels left visible (N, 4), NaN for objects with none.

    A target pixel of object k samples the source within one pixel of a pixel of k, so when
    every source pixel is valid and k's box grown by one pixel lies inside the source, all
    of k's target pixels are valid without warping the valid mask.
    """
    warped, valid_w = canvas
    height, width = valid_w.shape
    src_h, src_w = instance.shape
    new_instance = np.zeros((height, width), np.uint16)
    windows = {}
    for k in order:
        window = target_window(src_boxes[k], homographies[k], width, height)
        if window is None:
            continue
        x0, y0, x1, y1 = windows[k] = window
        mine = _warp_window(instance, homographies[k], window, cv2.INTER_NEAREST) == k + 1  # (h', w')
        # masked copy into the window's view (OpenCV's is ~50x faster than np.copyto with a broadcast mask)
        cv2.copyTo(_warp_window(image, homographies[k], window, cv2.INTER_LINEAR), mine.view(np.uint8),
                   warped[y0:y1, x0:x1])
        bx0, by0, bx1, by1 = src_boxes[k]
        if valid_u8 is None and bx0 >= 1 and by0 >= 1 and bx1 <= src_w - 2 and by1 <= src_h - 2:
            np.copyto(valid_w[y0:y1, x0:x1], True, where=mine)
        else:
            full_valid = np.full(instance.shape, 255, np.uint8) if valid_u8 is None else valid_u8
            taps_valid = _warp_window(full_valid, homographies[k], window, cv2.INTER_LINEAR) == 255
            np.copyto(valid_w[y0:y1, x0:x1], taps_valid, where=mine)
        np.copyto(new_instance[y0:y1, x0:x1], np.uint16(k + 1), where=mine)
    box2d = np.full((len(src_boxes), 4), np.nan)
    for k, (x0, y0, x1, y1) in windows.items():  # what nearer objects left of each one
        mine = new_instance[y0:y1, x0:x1] == k + 1
        rows, cols = np.flatnonzero(mine.any(axis=1)), np.flatnonzero(mine.any(axis=0))
        if len(rows):
            box2d[k] = (x0 + cols[0], y0 + rows[0], x0 + cols[-1], y0 + rows[-1])
    return new_instance, box2d


def rectify_arrays(image, valid, instance, objects: Objects, src: Camera, dst: Camera,
                   height_mode: str = "shift", content: str = "full") -> Rectified:
    """Rectify one source (image (H, W, 3) uint8, valid (H, W) bool, instance (H, W) uint16 or None).

    Objects move by ``height_mode`` (:func:`transfer_objects`) and are dropped when a
    corner falls behind the target's near plane or their projection misses the image;
    with an instance mask, also when no pixel of theirs survives the warp. 2D boxes come
    from the warped mask when there is one (else from the projection); truncation from
    the projection.

    With an instance mask each object's pixels are warped by its own homography inside
    its target window, far to near (:func:`warp_objects`). ``content`` "full" also warps
    the whole image by the rotation homography underneath (the valid mask then marks every
    real pixel); "instances" leaves everything else 0 and invalid. Ray mode needs an
    instance mask (which pixels belong to which object).
    """
    homography = dst_pix_from_src_pix(src, dst)
    boxes, homographies = transfer_objects(objects.boxes, src, dst, height_mode)
    finite = np.isfinite(boxes).all(axis=1)
    boxes_or_0 = np.where(finite[:, None], boxes, 0.0)
    proj = project_boxes(dst, boxes_or_0)
    keep = finite & proj.visible & (proj.depth >= NEAR_PLANE_M).all(axis=1)
    whole = instance is None or content == "full"
    if instance is None and height_mode != "shift":
        raise DataError("--height-mode ray needs instance masks; run `ssdg segment` before rectify")
    all_valid = bool(valid.all())
    valid_u8 = None if all_valid else np.where(valid, np.uint8(255), np.uint8(0))  # (H, W) uint8, 255 = valid
    warped = warp_image(image, homography, dst) if whole else np.zeros((dst.height, dst.width, 3), np.uint8)
    if whole:
        full_valid = np.full(valid.shape, 255, np.uint8) if all_valid else valid_u8
        valid_w = warp_image(full_valid, homography, dst) == 255
    else:
        valid_w = np.zeros((dst.height, dst.width), bool)
    new_instance, box2d, occluders, cut = None, proj.box2d, None, None
    if instance is not None:
        src_boxes = source_pixel_boxes(instance, objects.box2d)
        depths = np.linalg.norm(dst.ground_to_cam(boxes_or_0[:, :3]), axis=-1)
        order = sorted(np.flatnonzero(keep & np.isfinite(src_boxes).all(axis=1)), key=lambda k: -depths[k])
        new_instance, box2d = warp_objects(image, valid_u8, instance, src_boxes, homographies, order,
                                           (warped, valid_w))
        keep &= np.isfinite(box2d).all(axis=1)
        kept = np.flatnonzero(keep)
        occluders = kept_occluders(source_occluders(instance, objects, src, src_boxes), kept)
        cut = cut_inside_target(instance, valid, homographies, kept, dst.width, dst.height)
        if len(kept) < len(objects):  # renumber the kept objects' pixels 1..M
            remap = np.zeros(len(objects) + 1, np.uint16)
            remap[kept + 1] = np.arange(1, len(kept) + 1)
            new_instance = remap[new_instance]
    kept = np.flatnonzero(keep)
    out = objects.select(kept).replace(boxes=boxes[kept], box2d=box2d[kept], truncated=proj.truncation[kept])
    return Rectified(warped, valid_w, new_instance, out, kept, occluders, cut)
