"""Backgrounds without a teacher: mask the median with the frames' own foreground.

A plain temporal median keeps whatever covers a pixel in more than half of the frames:
a queue at a far stop line that rarely empties stays in the background as a ghost, and
no teacher box (below ``--mask-score``, or no teacher at all) says where it is. The
frames themselves do: where they differ from the background, something stands in front
of it. :func:`refine_with_foreground` iterates, ``iterations`` times::

    foreground_t = blobs of |frame_t - background| > 20 levels      (opened by 1 px, grown by GROW_PX),
                   outside the teacher's objects and their shadow bands (those are masked already)
    background   = median over the frames, leaving out foreground_t (and the teacher's objects)
    busy         = pixels foreground in at least ``busy_share`` of the frames (grown by 2 px)
    road         = background inpainted over ``busy`` from the road around it (OpenCV Telea)
    background   = over ``busy``: median of the frames within 30 levels of ``road``
                   (the masked median stays where no frame is that close)

The first two lines are the masked median of the frames' own foreground; they remove
what stands in less than half of the frames but leaves traces (edges, blur) in a plain
median. A pixel busy in a quarter of the frames or more is where the median is unsafe:
there the road predicted from the pixels around it picks, among the frames, the ones
that show the road, and the median of those keeps its real texture (lane markings,
stains) where inpainting alone would smear it.

Measured on the synthetic world (``ssdg synth --scenes 3 --frames 36 --size 640x360
--seed 0 --frame-interval 10``, the new camera's 24 unlabelled frames, no teacher;
``bench/ssdg_quality.py``, ``docs/ssdg.md``): the levels (20), the busy share (0.25) and
the road tolerance (30) were chosen there (the bench prints the ghost share per busy
share; 1.0 is the masked median rounds alone, which do not help there: the queue covers
its pixels in most frames, so the frames that show the road are the ones that differ
from the median).

Memory stays bounded like the median's (:mod:`~sgv3d_data.pipeline.background`): frames
are read one at a time from the :class:`FrameStack` for the foreground, band by band for
the medians. Each frame's foreground is stored in its mask codes as the ``FOREGROUND``
bit, so the stack's object / shadow-band codes (the teacher's) stay as they were and the
masked median leaves foreground pixels out without a change.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.pipeline.background import (
    DEFAULT_BAND_BYTES,
    BackgroundEstimate,
    FREE,
    FrameStack,
    band_rows,
    lower_median_uint8,
    temporal_median,
)

#: Bit of a stack's mask code marking the frame's own foreground (codes 0-2 keep their meaning below it).
FOREGROUND = 4
#: Foreground blobs are grown by this many pixels (their blurred edges and shadows' rims).
GROW_PX = 2
#: Busy pixels are grown by this many pixels before the road is predicted over them.
BUSY_GROW_PX = 2
#: Radius (pixels) of the neighbourhood Telea inpainting draws each pixel from.
INPAINT_RADIUS_PX = 5
#: A frame pixel is foreground when some channel differs from the background by more than this.
FOREGROUND_LEVELS = 20
#: Over busy pixels, frames within this many levels (every channel) of the predicted road show the road.
ROAD_TOLERANCE = 30


def _disk(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def foreground_of(frame: np.ndarray, background: np.ndarray, levels: int) -> np.ndarray:
    """(H, W) bool blobs of ``frame`` (H, W, 3) uint8 differing from ``background`` by more than ``levels``.

    Opened by a 3 x 3 disk (sensor noise), then grown by ``GROW_PX``.

    >>> bg = np.zeros((9, 9, 3), np.uint8); frame = bg.copy(); frame[3:6, 3:6] = 90; frame[0, 0] = 90
    >>> mask = foreground_of(frame, bg, 20)
    >>> bool(mask[4, 4]), bool(mask[0, 0]), int(mask.sum()) > 9
    (True, False, True)
    """
    diff = np.abs(frame.astype(np.int16) - background.astype(np.int16)).max(axis=-1) > levels
    blobs = cv2.morphologyEx(diff.astype(np.uint8), cv2.MORPH_OPEN, _disk(1))
    return cv2.dilate(blobs, _disk(GROW_PX)) > 0


def mark_foreground(stack: FrameStack, background: np.ndarray, levels: int) -> np.ndarray:
    """Store each frame's :func:`foreground_of` ``background`` as the ``FOREGROUND`` bit of its codes.

    Only where the code is ``FREE``: inside a teacher's object or its shadow band the
    teacher has said already what is there (marking its shadow band too would leave a
    labelled camera's median fewer frames to choose from). Replaces the bit of an earlier
    round. Returns (H, W) the number of frames in which each pixel is foreground.
    """
    t, h, w = stack.shape
    count = np.zeros((h, w), np.int32)
    for i in range(t):
        frame, codes = stack.frame(i)
        base = codes & ~np.uint8(FOREGROUND)
        fg = foreground_of(frame, background, levels) & (base == FREE)
        count += fg
        stack.put_codes(i, np.where(fg, codes | FOREGROUND, codes & ~np.uint8(FOREGROUND)))
    return count


def road_over(image: np.ndarray, busy: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 ``image`` inpainted over ``busy`` (H, W) bool from the pixels around it."""
    return cv2.inpaint(image, busy.astype(np.uint8) * 255, INPAINT_RADIUS_PX, cv2.INPAINT_TELEA)


def frames_showing(stack: FrameStack, road: np.ndarray, busy: np.ndarray, fallback: np.ndarray, tolerance: int,
                   band_bytes: int = DEFAULT_BAND_BYTES) -> np.ndarray:
    """(H, W, 3) uint8: over ``busy``, the lower median of the frames within ``tolerance`` of ``road``.

    ``fallback`` (H, W, 3) where no frame is that close and outside ``busy``. Band by band
    over the stack's frames.
    """
    t, h, w = stack.shape
    out = fallback.copy()
    rows = band_rows(t, w, band_bytes)
    for r0 in range(0, h, rows):
        r1 = min(h, r0 + rows)
        if not busy[r0:r1].any():
            continue
        band, _ = stack.band(r0, r1)  # (T, b, W, 3)
        near = (np.abs(band.astype(np.int16) - road[r0:r1].astype(np.int16)).max(axis=-1) <= tolerance)
        picked, n = lower_median_uint8(band, near[..., None])
        use = busy[r0:r1] & (n[..., 0] > 0)
        out[r0:r1][use] = picked[use]
    return out


@dataclass(frozen=True)
class ForegroundResult:
    """The refined estimate and what the refinement did.

    Attributes:
        estimate: the background estimate (the masked median with the busy pixels re-estimated).
        busy: (H, W) bool pixels given the road prediction in the last round.
        foreground_share: (H, W) share of the frames in which each pixel was foreground (last round).
    """

    estimate: BackgroundEstimate
    busy: np.ndarray
    foreground_share: np.ndarray


def refine_with_foreground(stack: FrameStack, estimate: BackgroundEstimate, iterations: int, busy_share: float,
                           band_bytes: int = DEFAULT_BAND_BYTES) -> ForegroundResult:
    """``estimate`` (the first median of ``stack``) refined by the frames' own foreground (module docstring).

    ``iterations`` rounds; ``busy_share`` as in the module docstring. ``stack`` must hold
    mask codes (``with_masks=True``); its teacher codes stay in force.
    The loose median (shadow bands), when the stack has one, is refined the same way.
    """
    if not stack.with_masks:
        raise ValueError("refining a background by its foreground needs a FrameStack with masks")
    t, h, w = stack.shape
    busy = np.zeros((h, w), bool)
    share = np.zeros((h, w))
    for _ in range(iterations):
        count = mark_foreground(stack, estimate.image, FOREGROUND_LEVELS)
        estimate = temporal_median(stack, use_masks=True, band_bytes=band_bytes)
        share = count / t
        busy = cv2.dilate((share >= busy_share).astype(np.uint8), _disk(BUSY_GROW_PX)) > 0
        if not busy.any():
            continue
        image = frames_showing(stack, road_over(estimate.image, busy), busy, estimate.image, ROAD_TOLERANCE,
                               band_bytes)
        loose = None
        if estimate.loose_image is not None:
            loose = np.where(busy[..., None], image, estimate.loose_image)
        estimate = BackgroundEstimate(image, estimate.free_frames, loose, estimate.loose_free_frames)
    return ForegroundResult(estimate, busy, share)
