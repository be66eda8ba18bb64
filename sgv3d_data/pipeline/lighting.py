"""The new camera's light: a per-channel gain for pasted instances.

A road user pasted from a source camera keeps the source's light: under a warmer, dimmer
sun it stands out brighter and bluer than the new camera's own traffic. Both cameras
watch the same kind of road users, so the mean colour of their road users differs by
the light (and the sensor), not by what the road users are. The gain per channel c::

    gain_c = mean_c(foreground pixels of the new camera's frames)
             / mean_c(instance pixels of the source camera's frames)

The new camera's side needs no label: its foreground is where its frames differ from
its background (:func:`foreground_mask`, stored by ``ssdg extract-bg`` as
``foreground_rgb``). The source side is the labelled (or segmented) instance pixels of
its rows (``ssdg rectify`` stores each row's sum as ``instance_rgb_sum``;
:func:`source_colours` pools them per source camera). Colour values are display values
(0-255 RGB); a display-space gain is a linear-light gain under any power-law response.
The foreground threshold (16 levels) and closing (0.03 of the width) were chosen on the
synthetic world, where the new camera's road users' mean colour comes out within 3 % of
the mean over their true masks (``bench/ssdg_quality.py``).

Not the road's colour: the road of another place has another surface (asphalt here,
concrete there), so a gain from road to road transfers the surface's colour too
(``docs/ssdg.md`` compares both with the true light ratio on the synthetic world).
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.shards import METADATA_COLUMNS, ShardSet

#: A frame pixel is foreground when some channel differs from the background by more than this.
FOREGROUND_LEVELS = 16
#: Foreground blobs are closed by a disk this wide, as a share of the image width (19 px at 640),
#: and their holes filled: the parts of a road user that look like the road count too.
CLOSE_SHARE = 0.03
#: The gain is kept within [1 / MAX_GAIN, MAX_GAIN] per channel.
MAX_GAIN = 3.0
LIGHT_MODES = ("match", "none")


def _filled(mask: np.ndarray) -> np.ndarray:
    """(H, W) bool ``mask`` with its holes (regions not connected to the image border) filled."""
    h, w = mask.shape
    flood = np.pad(mask.astype(np.uint8), 1)
    cv2.floodFill(flood, np.zeros((h + 4, w + 4), np.uint8), (0, 0), 1)
    return mask | (flood[1:-1, 1:-1] == 0)


def foreground_mask(frame: np.ndarray, background: np.ndarray) -> np.ndarray:
    """(H, W) bool road users of ``frame`` (H, W, 3) uint8 against its camera's ``background``.

    Pixels more than ``FOREGROUND_LEVELS`` off in some channel, opened by 3 x 3 (noise),
    closed by a disk ``CLOSE_SHARE`` of the width wide, holes filled.

    >>> bg = np.full((40, 60, 3), 100, np.uint8); frame = bg.copy()
    >>> frame[10:30, 10:30] = 200; frame[15:25, 15:25] = 100   # a road user with a road-coloured middle
    >>> int(foreground_mask(frame, bg).sum())
    400
    """
    diff = np.abs(frame.astype(np.int16) - background.astype(np.int16)).max(axis=-1) > FOREGROUND_LEVELS
    blobs = cv2.morphologyEx(diff.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    size = max(3, int(round(CLOSE_SHARE * frame.shape[1])) | 1)
    blobs = cv2.morphologyEx(blobs, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    return _filled(blobs > 0)


def colour_sum(image: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, int]:
    """``(sum (3,) float64, pixels)`` of the RGB values of ``image`` (H, W, 3) where ``mask`` (H, W) is True."""
    return image[mask].sum(axis=0, dtype=np.float64), int(mask.sum())


def instance_colour(image: np.ndarray, instance: np.ndarray) -> dict:
    """``{"instance_rgb_sum": [r, g, b], "instance_pixels": n}`` of the object pixels of a source row.

    ``image`` (H, W, 3) uint8, ``instance`` (H, W) uint16 (0 = no object).
    """
    total, n = colour_sum(image, instance > 0)
    return {"instance_rgb_sum": total.tolist(), "instance_pixels": n}


def foreground_colour(stack, background: np.ndarray) -> tuple[np.ndarray, int]:
    """``(sum (3,), pixels)`` of the :func:`foreground_mask` pixels of every frame of ``stack`` (a FrameStack).

    One frame at a time, so memory stays one frame.
    """
    total, count = np.zeros(3), 0
    for t in range(stack.shape[0]):
        frame, _ = stack.frame(t)
        s, n = colour_sum(frame, foreground_mask(frame, background))
        total += s
        count += n
    return total, count


def source_colours(rectified) -> dict[str, np.ndarray]:
    """Mean RGB (3,) of the instance pixels per source camera of a rectified shard set (path).

    Pools the ``instance_rgb_sum`` / ``instance_pixels`` that ``ssdg rectify`` stores in
    each row's provenance (rows written before it stored them contribute nothing).
    """
    sums: dict[str, np.ndarray] = {}
    pixels: dict[str, int] = {}
    for row in ShardSet(rectified).iter_samples(columns=METADATA_COLUMNS):
        p = row.provenance
        if p.get("instance_pixels"):
            cam = p["source_camera"]
            sums[cam] = sums.get(cam, np.zeros(3)) + np.asarray(p["instance_rgb_sum"], np.float64)
            pixels[cam] = pixels.get(cam, 0) + int(p["instance_pixels"])
    return {cam: sums[cam] / pixels[cam] for cam in sums}


def light_gain(new_rgb, source_rgb) -> np.ndarray:
    """(3,) per-channel gain taking the source's mean road-user colour to the new camera's.

    >>> light_gain([90.0, 80.0, 70.0], [100.0, 100.0, 100.0]).tolist()
    [0.9, 0.8, 0.7]
    """
    new, src = np.asarray(new_rgb, np.float64), np.asarray(source_rgb, np.float64)
    return np.clip(new / np.maximum(src, 1.0), 1.0 / MAX_GAIN, MAX_GAIN)


def with_gain(image: np.ndarray, gain) -> np.ndarray:
    """(H, W, 3) uint8 ``image`` times ``gain`` (3,) per channel, rounded and clipped.

    >>> with_gain(np.full((1, 1, 3), 100, np.uint8), [0.9, 1.0, 3.0]).tolist()
    [[[90, 100, 255]]]
    """
    return np.clip(np.round(image.astype(np.float32) * np.asarray(gain, np.float32)), 0, 255).astype(np.uint8)


def layer_gain(background, source, source_rgb: dict) -> np.ndarray | None:
    """The gain (3,) for a rectified row ``source`` pasted onto the background row ``background``.

    None (colours unchanged) for a source from the background's own camera, or when the
    background has no ``foreground_rgb`` or ``source_rgb`` no colour of the source's camera.
    """
    camera = source.provenance.get("source_camera")
    new_rgb = background.provenance.get("foreground_rgb")
    if camera == background.camera_id or new_rgb is None or camera not in source_rgb:
        return None
    return light_gain(new_rgb, source_rgb[camera])
