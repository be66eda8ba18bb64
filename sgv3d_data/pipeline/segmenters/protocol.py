"""The ``Segmenter`` contract: box-prompted instance masks.

Inputs (torchvision ``ops/boxes.py`` style):

* ``image``: (H, W, 3) uint8 **RGB**.
* ``boxes``: (N, 4) float ``(xmin, ymin, xmax, ymax)`` in pixels (pixel centres at
  integers), ``0 <= xmin <= xmax < W``, ``0 <= ymin <= ymax < H``.
* ``boxes3d`` (optional): (N, 7) ground-frame boxes of the same objects, with ``camera``.
* ``background`` (optional): (H, W, 3) uint8 RGB empty view of the same camera.

Output: :class:`Segmentation` with ``masks`` (N, H, W) bool (mask k belongs to box k;
pixels may lie anywhere, callers clip them to the box) and ``scores`` (N,) float in
[0, 1]. Masks are the object's whole silhouette; occlusion between objects is
resolved by the caller (nearer wins).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.camera import Camera


class SegmenterError(DataError):
    """A segmenter that cannot run (missing input or backend) or returned a malformed result."""


@dataclass(frozen=True)
class Segmentation:
    """Masks (N, H, W) bool and scores (N,) float of one image."""

    masks: np.ndarray
    scores: np.ndarray


@runtime_checkable
class Segmenter(Protocol):
    """Anything with a ``name``, ``needs_background`` and a :meth:`segment` method."""

    name: str
    needs_background: bool

    def segment(
        self,
        image: np.ndarray,
        boxes: np.ndarray,
        *,
        boxes3d: np.ndarray | None = None,
        camera: Camera | None = None,
        background: np.ndarray | None = None,
    ) -> Segmentation:
        ...


def checked_segmentation(result, n: int, height: int, width: int, name: str) -> Segmentation:
    """Return ``result`` as a :class:`Segmentation` after checking shapes and values.

    Raises SegmenterError naming the segmenter and what is wrong, e.g.
    ``segmenter 'x' returned masks of shape (2, 10, 10), expected (3, 48, 64)``.
    """
    masks = getattr(result, "masks", None)
    scores = getattr(result, "scores", None)
    if masks is None or scores is None:
        raise SegmenterError(f"segmenter {name!r} returned {type(result).__name__}, expected a Segmentation")
    masks, scores = np.asarray(masks), np.asarray(scores, dtype=np.float64)
    if masks.shape != (n, height, width):
        raise SegmenterError(f"segmenter {name!r} returned masks of shape {masks.shape}, expected {(n, height, width)}")
    if scores.shape != (n,):
        raise SegmenterError(f"segmenter {name!r} returned scores of shape {scores.shape}, expected {(n,)}")
    if not np.isfinite(scores).all():
        raise SegmenterError(f"segmenter {name!r} returned non-finite scores")
    return Segmentation(masks.astype(bool), scores)
