"""The new camera's light: a per-channel gain for pasted instances.

A road user pasted from a source camera keeps the source's light: under a warmer, dimmer
sun it stands out brighter and bluer than the new camera's own traffic. Both cameras
watch the same kind of road users, so the mean colour of their road users differs by
the light (and the sensor), not by what the road users are. The gain per channel c::

    gain_c = mean_c(foreground pixels of the new camera's frames)
             / mean_c(instance pixels of the source camera's instances)

The new camera's side needs no label: its foreground is where its frames differ from
its background (:func:`foreground_mask`, stored by ``ssdg extract-bg`` as
``foreground_rgb``). The source side is the labelled (or segmented) instance pixels of
the rectified rows (``ssdg rectify`` stores each object's sum as ``instance_rgb_sums``;
:func:`object_colours` reads them, :func:`pooled_colours` pools them per source camera).
Colour values are display values (0-255 RGB); a display-space gain is a linear-light
gain under any power-law response. The foreground threshold (16 levels) and closing
(0.03 of the width) were chosen on the synthetic world, where the new camera's road
users' mean colour comes out within 3 % of the mean over their true masks
(``bench/ssdg_quality.py``).

Which source instances: how much a new sun brightens a road user depends on which of
its faces the camera sees and how they turn to the sun, so a camera's road users as a
whole (``--light match``) are lit otherwise than the ones placed on the new camera's
traffic, a selection by heading, range and viewing angle. ``--light placed`` (the
default) pools each source camera's instances weighted by how often compose places them
on this background (the new camera's traffic), so both sides of the ratio are road
users seen as the new camera sees its own.

Not the road's colour: the road of another place has another surface (asphalt here,
concrete there), so a gain from road to road transfers the surface's colour too.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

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
#: placed: the gain over the instances compose places (the default); match: over all of a source
#: camera's instances; none: colours unchanged (the paper).
LIGHT_MODES = ("placed", "match", "none")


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


def instance_colours(image: np.ndarray, instance: np.ndarray, ids) -> dict:
    """``{"instance_rgb_sums": [[r, g, b], ...], "instance_pixel_counts": [n, ...]}``: per object,
    the RGB sum and the number of its pixels.

    ``image`` (H, W, 3) uint8, ``instance`` (H, W) uint16 (0 = no object), ``ids`` (N,) the
    mask value of each object (a rectified row's objects: their source ids).

    >>> image = np.zeros((2, 3, 3), np.uint8); image[0] = 10; image[1] = 20
    >>> instance_colours(image, np.array([[1, 1, 0], [2, 0, 0]], np.uint16), [2, 1])
    {'instance_rgb_sums': [[20, 20, 20], [20, 20, 20]], 'instance_pixel_counts': [1, 2]}
    """
    ids = np.asarray(ids, np.int64).reshape(-1)
    flat = instance.ravel().astype(np.int64)
    size = max(int(flat.max(initial=0)), int(ids.max(initial=0))) + 1
    counts = np.bincount(flat, minlength=size)
    sums = np.stack([np.bincount(flat, weights=image[..., c].ravel(), minlength=size) for c in range(3)], axis=1)
    return {"instance_rgb_sums": np.round(sums[ids]).astype(np.int64).tolist(),
            "instance_pixel_counts": counts[ids].tolist()}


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


@dataclass(frozen=True)
class RowColours:
    """The instance colours of one rectified row: its source camera, and per object (N,) the
    RGB sum ``sums`` (N, 3) and pixel count ``counts`` (N,) in its source frame."""

    camera: str
    sums: np.ndarray
    counts: np.ndarray


def object_colours(rectified) -> dict[str, RowColours]:
    """The :class:`RowColours` of each row of a rectified shard set (path), by sample id.

    From the ``instance_rgb_sums`` / ``instance_pixel_counts`` that ``ssdg rectify`` stores
    in each row's provenance. A row written before rectify stored them per object has only
    its total (``instance_rgb_sum`` / ``instance_pixels``), shared out equally among its
    objects; a row with neither is left out.
    """
    out = {}
    for row in ShardSet(rectified).iter_samples(columns=METADATA_COLUMNS):
        p, n = row.provenance, len(row.objects)
        if "instance_pixel_counts" in p:
            sums, counts = np.asarray(p["instance_rgb_sums"], np.float64).reshape(-1, 3), p["instance_pixel_counts"]
        elif p.get("instance_pixels") and n:
            sums = np.tile(np.asarray(p["instance_rgb_sum"], np.float64) / n, (n, 1))
            counts = [p["instance_pixels"] / n] * n
        else:
            continue
        out[row.sample_id] = RowColours(p["source_camera"], sums, np.asarray(counts, np.float64))
    return out


def pooled_colours(colours: Mapping[str, RowColours],
                   weights: Mapping[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Mean RGB (3,) of the instance pixels per source camera, each object's pixels weighted.

    ``weights[sample_id]`` (N,): the weight of each object of that row (rows not in it
    count 0); None: every object counts once (a camera's instances as a whole).

    >>> c = {"a": RowColours("cam", np.array([[10.0, 10, 10], [90, 90, 90]]), np.array([1.0, 1.0]))}
    >>> pooled_colours(c)["cam"].tolist(), pooled_colours(c, {"a": np.array([0.0, 1.0])})["cam"].tolist()
    ([50.0, 50.0, 50.0], [90.0, 90.0, 90.0])
    """
    sums: dict[str, np.ndarray] = {}
    pixels: dict[str, float] = {}
    for sid, row in colours.items():
        w = np.broadcast_to(np.asarray(1.0 if weights is None else weights.get(sid, 0.0), np.float64),
                            row.counts.shape)
        if np.any(w * row.counts > 0):
            sums[row.camera] = sums.get(row.camera, np.zeros(3)) + (w[:, None] * row.sums).sum(axis=0)
            pixels[row.camera] = pixels.get(row.camera, 0.0) + float((w * row.counts).sum())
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

    ``source_rgb``: the mean instance colour (3,) per source camera that this background's
    gains compare with (:func:`pooled_colours`). None (colours unchanged) for a source from
    the background's own camera, or when the background has no ``foreground_rgb`` or
    ``source_rgb`` no colour of the source's camera.
    """
    camera = source.provenance.get("source_camera")
    new_rgb = background.provenance.get("foreground_rgb")
    if camera == background.camera_id or new_rgb is None or camera not in source_rgb:
        return None
    return light_gain(new_rgb, source_rgb[camera])
