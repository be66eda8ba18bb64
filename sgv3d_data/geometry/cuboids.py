"""Oriented cuboids (OpenLABEL ``shape3D``) -> ground-frame boxes.

A cuboid is 10 numbers ``[x, y, z, qx, qy, qz, qw, l, w, h]`` in a source frame S (e.g. a
LiDAR): its geometric centre, its orientation as a **scalar-last** unit quaternion
(``R_box`` maps the box's own axes into S), and its size, ``l`` along the box's +x,
``w`` along +y, ``h`` along +z::

          box +z (h)
            ^   box +x (l, the heading)
            |  /
            | /
            o-----> box +y (w)

In a ground frame G (``docs/conventions.md``) the box keeps its centre (mapped by
``ground_from_src``) and size; its yaw is the direction of its +x axis projected onto
G's x-y plane, measured from G's +x toward +y. A box that is tilted against the ground
(its S has roll or pitch) therefore keeps its heading exactly, as DAIR's yaw-only boxes
do in ``geometry/dair.py``.

Worked example: a quarter turn about S's +z is ``q = (0, 0, sin 45deg, cos 45deg)``; its +x
axis points along S's +y, so with ``G = S`` the yaw is pi/2.

>>> import numpy as np
>>> s = np.sin(np.pi / 4)
>>> (rotation_from_quaternion_xyzw([[0.0, 0.0, s, s]])[0] @ [1.0, 0.0, 0.0]).round(6) + 0.0
array([0., 1., 0.])
>>> ground_boxes_from_cuboids([[10, 2, 0.75, 0, 0, s, s, 4.0, 1.8, 1.5]], np.eye(4)).round(4).tolist()
[[10.0, 2.0, 0.75, 4.0, 1.8, 1.5, 1.5708]]
"""
from __future__ import annotations

import numpy as np

from sgv3d_data.geometry.boxes import wrap_angle
from sgv3d_data.geometry.checks import as_array

#: A quaternion may differ from unit length by this much (label files store rounded numbers).
QUATERNION_NORM_TOL = 1e-2


def rotation_from_quaternion_xyzw(quaternions) -> np.ndarray:
    """(N, 3, 3) rotations of (N, 4) scalar-last quaternions ``(qx, qy, qz, qw)`` (normalised here).

    The same convention as ``scipy.spatial.transform.Rotation.from_quat``.
    """
    q = as_array(quaternions, "quaternions", (-1, 4))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
    ], axis=1)


def cuboid_bottoms(cuboids) -> np.ndarray:
    """(N, 3) centres of the cuboids' bottom faces in their frame: centre - h/2 along the box's +z."""
    c = as_array(cuboids, "cuboids", (-1, 10))
    up = rotation_from_quaternion_xyzw(c[:, 3:7])[:, :, 2]
    return c[:, :3] - up * c[:, 9:10] / 2.0


def ground_boxes_from_cuboids(cuboids, ground_from_src) -> np.ndarray:
    """(N, 10) cuboids in S -> (N, 7) G boxes ``(x, y, z, l, w, h, yaw)`` (geometric centres)."""
    c = as_array(cuboids, "cuboids", (-1, 10))
    T = as_array(ground_from_src, "ground_from_src", (4, 4))
    centre = c[:, :3] @ T[:3, :3].T + T[:3, 3]
    heading = rotation_from_quaternion_xyzw(c[:, 3:7])[:, :, 0] @ T[:3, :3].T  # box +x in G, (N, 3)
    yaw = np.arctan2(heading[:, 1], heading[:, 0])
    return np.column_stack([centre, c[:, 7:10], wrap_angle(yaw)])
