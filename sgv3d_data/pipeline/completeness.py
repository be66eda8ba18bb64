"""Whole instances only: which rectified objects would be pasted with a hole or a cut edge.

An object's pixels in its source frame are what was visible there. Two things make them
less than the whole object, and both show when the object is pasted elsewhere:

* **a hole**: something nearer hid part of it. When that occluder is another object of
  the same frame, pasting both together keeps the scene whole; pasted alone, the hidden
  part is a hole in the road user. When the label says the object is occluded
  (``occluded`` >= 1: a fifth or more hidden), scenery or an unlabelled road user may
  hide part of it, which cannot be pasted with it (the pixels do not say which): such an
  object is not pasted. On the synthetic world (``docs/ssdg.md``), of the 187 pastes still
  with a hole (>= 5 % hidden) when only object occluders were checked, scenery had hidden
  176, and 120 of those were labelled occluded.
* **a cut edge**: the object runs off the source image (or into the invalid border of an
  already rectified source). When that edge lands inside the new image, the object is
  pasted with a straight cut through it.

:func:`source_occluders` and :func:`cut_inside_target` compute both at rectification
(``ssdg rectify`` stores them in each row's provenance as ``occluders`` and ``cut``);
:func:`whole_picks` drops, at composition, the accepted instances that are cut or whose
occluders are not pasted with them, until every pasted instance is whole.

Pixel frame as in ``docs/conventions.md`` (pixel centres at integer (u, v)).

Worked example (two cars of one frame, B in front of A's right half, A's left end off
the image's left border)::

    +---------------------        A: occluders [B]; cut where the border lands inside
    |AAAAAAABBBBB                    the new image
    |AAAAAAABBBBB                 B: occluders [], not cut
    +---------------------        pasted: B alone is whole; A only with B and not cut
"""
from __future__ import annotations

import cv2
import numpy as np

from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.pipeline.masks import box_window, grown_hull_in_window, object_depths
from sgv3d_data.sample import Objects
from sgv3d_data.shards import METADATA_COLUMNS, ShardSet

#: An occluder's pixels must lie within this many pixels of the occluded object's own.
TOUCH_PX = 2
#: A source-border pixel of an object that maps at least this far inside the new image cuts it there.
INSIDE_MARGIN_PX = 1.5
#: Marks an occluder that cannot be pasted (scenery, an unlabelled road user, a dropped object).
UNPASTEABLE = -1


def source_occluders(instance: np.ndarray, objects: Objects, camera: Camera, pixel_boxes) -> list[list[int]]:
    """Per object of a source frame, the indices of the objects that hide part of it.

    ``instance`` (H, W) uint16 (k = ``objects[k - 1]``), boxes in ``camera``'s ground frame,
    ``pixel_boxes`` (N, 4) the bounds of each object's pixels (NaN: none).
    Object j occludes k when j is nearer (box centre distance from the camera) and some of
    j's pixels lie inside k's projected hull (grown by 1 px) within ``TOUCH_PX`` of k's
    pixels. An object labelled occluded (``occluded`` >= 1) also gets ``UNPASTEABLE``.
    """
    h, w = instance.shape
    n = len(objects)
    depths = object_depths(camera, objects.boxes)
    proj = project_boxes(camera, objects.boxes)
    kernel = np.ones((2 * TOUCH_PX + 1, 2 * TOUCH_PX + 1), np.uint8)
    out: list[list[int]] = []
    for k in range(n):
        rows, cols = box_window(pixel_boxes[k], h, w, TOUCH_PX + 1)
        crop = instance[rows, cols]
        mine = crop == k + 1
        found: list[int] = []
        if mine.any():
            near_me = cv2.dilate(mine.astype(np.uint8), kernel) > 0
            if np.isfinite(proj.corners_uv[k]).all():
                near_me &= grown_hull_in_window(proj.corners_uv[k], rows, cols, 1)
            ids = np.unique(crop[near_me & (crop > 0) & ~mine]) - 1
            found = [int(j) for j in ids if depths[j] < depths[k]]
        if int(objects.occluded[k]) >= 1:  # hidden by a fifth or more: scenery may take part, unseen
            found = [UNPASTEABLE] + found
        out.append(found)
    return out


def border_pixels(valid: np.ndarray) -> np.ndarray:
    """(H, W) bool valid pixels with a 4-neighbour outside the image or invalid.

    >>> border_pixels(np.ones((3, 4), bool)).astype(int).tolist()
    [[1, 1, 1, 1], [1, 0, 0, 1], [1, 1, 1, 1]]
    """
    padded = np.pad(valid, 1, constant_values=False).astype(np.uint8)
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    inner = cv2.erode(padded, cross, borderType=cv2.BORDER_CONSTANT, borderValue=0)[1:-1, 1:-1] > 0
    return valid & ~inner


def cut_inside_target(instance: np.ndarray, valid: np.ndarray, homographies: np.ndarray, indices,
                      width: int, height: int) -> np.ndarray:
    """(len(indices),) bool: object k's source pixels reach the source's edge where it lands inside the target.

    ``instance`` (H, W) uint16 and ``valid`` (H, W) bool of the source; ``homographies``
    (N, 3, 3) each object's source -> target pixel map; the target is ``width`` x ``height``.
    An object is cut when one of its pixels on the source's edge (:func:`border_pixels`)
    maps at least ``INSIDE_MARGIN_PX`` inside the target (a cut that lands on the target's
    own border is a truncation there, as real frames have).
    """
    edge = border_pixels(valid) & (instance > 0)
    out = np.zeros(len(indices), bool)
    if not edge.any():
        return out
    vs, us = np.nonzero(edge)
    ids = instance[vs, us].astype(np.int64) - 1
    for i, k in enumerate(indices):
        on = ids == k
        if not on.any() or not np.isfinite(homographies[k]).all():
            continue
        p = np.column_stack([us[on], vs[on], np.ones(on.sum())]) @ homographies[k].T
        ahead = p[:, 2] > 0
        uv = p[ahead, :2] / p[ahead, 2:]
        m = INSIDE_MARGIN_PX
        out[i] = bool(((uv[:, 0] >= m) & (uv[:, 0] <= width - 1 - m)
                       & (uv[:, 1] >= m) & (uv[:, 1] <= height - 1 - m)).any())
    return out


def kept_occluders(occluders: list[list[int]], kept) -> list[list[int]]:
    """``occluders`` of the kept source objects, renumbered to their place in ``kept``.

    An occluder that was not kept becomes ``UNPASTEABLE``.

    >>> kept_occluders([[], [0], [2], [-1]], [1, 3])
    [[-1], [-1]]
    >>> kept_occluders([[], [0], [2], [-1]], [0, 1])
    [[], [0]]
    """
    place = {int(k): i for i, k in enumerate(kept)}
    return [sorted({place.get(j, UNPASTEABLE) for j in occluders[int(k)]}) for k in kept]


def whole_picks(picks: list[tuple[int, int]], occluders: list[list[list[int]] | None],
                cut: list[np.ndarray | None]) -> tuple[list[int], int, int]:
    """Positions in ``picks`` of the instances pasted whole, and how many were dropped as cut / with a hole.

    ``picks``: (layer, object) of each accepted instance. ``occluders[layer]`` and
    ``cut[layer]`` (None: unknown, taken as whole) come from the rectified rows. An
    instance is dropped when it is cut, or when one of its occluders is not among the
    kept picks; dropping one can drop those it occluded, so this runs to a fixed point.

    >>> whole_picks([(0, 0), (0, 1), (1, 0)], [[[], [0]], [[-1]]], [np.array([False, False]), None])
    ([0, 1], 0, 1)
    >>> whole_picks([(0, 1)], [[[], [0]]], [np.array([True, False])])
    ([], 0, 1)
    """
    keep = []
    n_cut = 0
    for p, (layer, k) in enumerate(picks):
        if cut[layer] is not None and cut[layer][k]:
            n_cut += 1
        else:
            keep.append(p)
    n_hole = 0
    while True:
        present = {picks[p] for p in keep}
        whole = [p for p in keep
                 if occluders[picks[p][0]] is None
                 or all((picks[p][0], j) in present for j in occluders[picks[p][0]][picks[p][1]])]
        if len(whole) == len(keep):
            return keep, n_cut, n_hole
        n_hole += len(keep) - len(whole)
        keep = whole


def skipped_counts(composed) -> dict:
    """``{"skipped_cut", "skipped_hole"}``: instances left out over a composed shard set (path), from its rows' provenance."""
    counts = {"skipped_cut": 0, "skipped_hole": 0}
    for row in ShardSet(composed).iter_samples(columns=METADATA_COLUMNS):
        for key in counts:
            counts[key] += int(row.provenance.get(key, 0))
    return counts
