"""3D boxes in a ground frame G: ``(x, y, z, l, w, h, yaw)`` arrays of shape (N, 7).

``(x, y, z)`` is the geometric centre (metres), ``l`` runs along the heading, ``w``
across it, ``h`` along +z; ``yaw`` turns about +z from +x toward +y (radians,
wrapped to [-pi, pi))::

        +x (heading at yaw = 0)
         ^        corner order (top view, bottom 0-3, top 4-7 above them)
         |          3 ---- 0      0 = (+l/2, +w/2)   1 = (+l/2, -w/2)
    +y <-+          |  ->  |      2 = (-l/2, -w/2)   3 = (-l/2, +w/2)
                    2 ---- 1

Worked example: a 4 x 2 x 1.5 m car centred at (10, 2, 0.75) with yaw = pi/2 faces +y;
its corner 0 is at (10 - 1, 2 + 2, 0) = (9, 4, 0).

>>> import numpy as np
>>> box_corners(np.array([[10, 2, 0.75, 4, 2, 1.5, np.pi / 2]]))[0, 0].round(6).tolist()
[9.0, 4.0, 0.0]
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.checks import as_array

# Unit-box corner signs (l, w, h) in the order drawn above: bottom 0-3, top 4-7.
_CORNER_SIGNS = np.array(
    [[1, 1, -1], [1, -1, -1], [-1, -1, -1], [-1, 1, -1], [1, 1, 1], [1, -1, 1], [-1, -1, 1], [-1, 1, 1]],
    dtype=np.float64,
) / 2.0

#: The 12 edges of a box as pairs of corner indices (bottom ring, top ring, pillars).
BOX_EDGES = np.array(
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4], [0, 4], [1, 5], [2, 6], [3, 7]]
)


def wrap_angle(angle):
    """Wrap radians to [-pi, pi)."""
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi


def rotation_z(yaw) -> np.ndarray:
    """(N, 3, 3) rotations about +z by ``yaw`` (N,) radians, counter-clockwise seen from above."""
    yaw = np.atleast_1d(np.asarray(yaw, dtype=np.float64))
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.zeros(yaw.shape + (3, 3))
    rot[..., 0, 0], rot[..., 0, 1] = c, -s
    rot[..., 1, 0], rot[..., 1, 1] = s, c
    rot[..., 2, 2] = 1.0
    return rot


def box_corners(boxes) -> np.ndarray:
    """Corners (N, 8, 3) of boxes (N, 7) in the boxes' own frame, order as in the module docstring."""
    boxes = as_array(boxes, "boxes", (-1, 7))
    local = _CORNER_SIGNS[None] * boxes[:, None, 3:6]  # (N, 8, 3)
    return np.einsum("nij,nkj->nki", rotation_z(boxes[:, 6]), local) + boxes[:, None, :3]


def bev_footprints(boxes) -> np.ndarray:
    """Ground footprints (N, 4, 2): the (x, y) of bottom corners 0-3, counter-clockwise."""
    corners = box_corners(boxes)
    return corners[:, [2, 1, 0, 3], :2]


def bottom_centres(boxes) -> np.ndarray:
    """(N, 3) centres of the box bottoms: the geometric centre lowered by h/2 along +z."""
    boxes = as_array(boxes, "boxes", (-1, 7))
    out = boxes[:, :3].copy()
    out[:, 2] -= boxes[:, 5] / 2.0
    return out


def validate_boxes(boxes) -> np.ndarray:
    """Return boxes (N, 7) as float64, raising ValueError on NaN/inf or non-positive sizes."""
    boxes = as_array(boxes, "boxes", (-1, 7))
    bad = ~np.isfinite(boxes).all(axis=1)
    if bad.any():
        raise DataError(f"box {int(np.flatnonzero(bad)[0])} has NaN or infinite values")
    small = (boxes[:, 3:6] <= 0).any(axis=1)
    if small.any():
        i = int(np.flatnonzero(small)[0])
        raise DataError(f"box {i} has a non-positive size (l, w, h) = {tuple(boxes[i, 3:6])}")
    return boxes
