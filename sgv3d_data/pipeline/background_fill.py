"""Backgrounds without ghosts: fill what the masked median cannot see from the surrounding road.

Two kinds of ghost survive a masked temporal median (:mod:`~sgv3d_data.pipeline.background`):

* **never-free pixels**: a queue standing through every frame covers them in every
  frame, so the median falls back to the plain median and keeps the vehicle;
* **shadows**: no object mask covers a vehicle's shadow on the road, so a vehicle that
  stands for most frames leaves its shadow in the median.

:func:`fill_ghosts` combines the median that leaves objects out (``image``) with the
looser one that also leaves out a *shadow band* around each object (``loose_image``)::

    base     = loose median where the pixel was free of objects and bands at least once, else the median
    band     = pixels never free of objects and bands (shadows of standing objects can only be here)
    standing = the connected parts of ``band`` that hold a never-free pixel (a queue that never left)
    road     = base inpainted over ``band`` (OpenCV Telea: from the surrounding road)
    shadow   = standing pixels darker than ``road`` in every channel (< SHADOW_RATIO x), grown by GROW_PX in band
    filled   = (never-free pixels | shadow) inpainted from the rest of ``base``

Chosen by measurement on the synthetic world (``ssdg synth --scenes 3 --frames 30 --size
640x360 --seed 5``, new camera, truth as pseudo-labels; ``docs/ssdg.md``): the median
alone 33.9 dB against the rendered empty road, inpainting never-free pixels 39.3 dB,
adding the loose median and the shadow test 41.0 dB; inpainting the whole band instead
(or masks grown on the ground plane) blurs lane markings and loses (39.2 dB and below).
The shadow test only looks next to never-free pixels: applied to the whole band it also
takes dark static road next to markings for shadows (a labelled camera with busy traffic
and no standing queue: 45.5 dB without it, 38.3 dB with it). ``cv2.xphoto``'s FSR and
shift-map inpainting measured no better than Telea and 50-1000x slower.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sgv3d_data.pipeline.background import BackgroundEstimate

#: A band pixel darker than the road inpainted around it by this factor in every channel is a shadow.
SHADOW_RATIO = 0.85
#: Detected shadow pixels are grown by this many pixels (inside the band) before filling.
GROW_PX = 2
#: Radius (pixels) of the neighbourhood Telea inpainting draws each pixel from.
INPAINT_RADIUS_PX = 5


@dataclass(frozen=True)
class FilledBackground:
    """A background with its ghosts filled.

    Attributes:
        image: (H, W, 3) uint8 RGB.
        filled: (H, W) bool pixels taken from the inpainting.
        from_loose: (H, W) bool pixels taken from the median that leaves shadow bands out.
    """

    image: np.ndarray
    filled: np.ndarray
    from_loose: np.ndarray

    @property
    def filled_fraction(self) -> float:
        """Share of pixels filled from the surrounding road."""
        return float(self.filled.mean())


def _inpaint(image: np.ndarray, region: np.ndarray) -> np.ndarray:
    if not region.any():
        return image.copy()
    return cv2.inpaint(image, region.astype(np.uint8) * 255, INPAINT_RADIUS_PX, cv2.INPAINT_TELEA)


def fill_ghosts(estimate: BackgroundEstimate) -> FilledBackground:
    """Fill the never-free pixels and the shadows of standing objects of a masked ``estimate``.

    ``estimate`` must come from a masked median (``free_frames`` counts free frames); without
    a loose median (no shadow bands) only never-free pixels are filled. When no pixel
    needs filling, the median is returned unchanged.
    """
    never_free = estimate.free_frames == 0
    if estimate.loose_image is None:
        return FilledBackground(_inpaint(estimate.image, never_free), never_free, np.zeros_like(never_free))
    from_loose = estimate.loose_free_frames > 0
    base = np.where(from_loose[..., None], estimate.loose_image, estimate.image)  # (H, W, 3)
    band = ~from_loose
    shadow = np.zeros_like(band)
    if never_free.any():
        _, parts = cv2.connectedComponents(band.astype(np.uint8), connectivity=8)
        standing_parts = np.unique(parts[never_free])
        standing = np.isin(parts, standing_parts[standing_parts > 0])
        road = _inpaint(base, band).astype(np.float32)
        shadow = (base.astype(np.float32) < SHADOW_RATIO * road).all(axis=-1) & standing
    if GROW_PX and shadow.any():
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * GROW_PX + 1, 2 * GROW_PX + 1))
        shadow = (cv2.dilate(shadow.astype(np.uint8), kernel) > 0) & band
    filled = never_free | shadow
    return FilledBackground(_inpaint(base, filled), filled, from_loose & ~filled)
