"""KITTI / Rope3D label lines <-> ground-frame boxes.

A label line (15 columns, or 16 with a score)::

    type truncated occluded alpha xmin ymin xmax ymax h w l x y z ry [score]

``x y z`` is the box's **bottom centre** in the camera frame C, ``h w l`` its height,
width and length (m), ``ry`` the rotation about camera y. As in Rope3D (verified on its
sample frame, ``docs/datasets.md``) the box stands on the ground: its up axis is the
ground normal, and its heading is the ground projection of the camera-frame vector
``(cos ry, 0, -sin ry)``. This module converts exactly between that and the ground-frame
box ``(x, y, z, l, w, h, yaw)`` with a geometric centre (``boxes.py``).

Worked example (camera 6 m up, pitch 0): a car 20 m ahead whose heading points along the
optical axis has ``ry = -pi/2`` and yaw 0 in G.

>>> import numpy as np
>>> from sgv3d_data.geometry.ground import cam_from_ground_from_plane
>>> T = cam_from_ground_from_plane([0, -1, 0, 6.0])
>>> g = ground_boxes_from_kitti(np.array([[1.5, 1.8, 4.2, 0.0, 6.0, 20.0, -np.pi / 2]]), T)
>>> g.round(6).tolist()
[[20.0, 0.0, 0.75, 4.2, 1.8, 1.5, 0.0]]
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.boxes import wrap_angle
from sgv3d_data.geometry.checks import as_array
from sgv3d_data.geometry.heading import theta_for_ground_yaw, yaw_in_ground


def _heading_basis(cam_from_ground: np.ndarray):
    """G-frame vectors a, b with ``(cos ry, 0, -sin ry)_C = cos(ry) a + sin(ry) b``."""
    rot = np.asarray(cam_from_ground, dtype=np.float64)[:3, :3]
    return rot.T @ np.array([1.0, 0.0, 0.0]), rot.T @ np.array([0.0, 0.0, -1.0])


def ground_boxes_from_kitti(hwl_xyz_ry, cam_from_ground) -> np.ndarray:
    """(N, 7) KITTI ``h w l x y z ry`` (bottom centre in C) -> (N, 7) ground boxes."""
    lab = as_array(hwl_xyz_ry, "hwl_xyz_ry", (-1, 7))
    T = as_array(cam_from_ground, "cam_from_ground", (4, 4))
    rot, t = T[:3, :3], T[:3, 3]
    bottom_g = (lab[:, 3:6] - t) @ rot  # R^T (p - t)
    h, w, length = lab[:, 0], lab[:, 1], lab[:, 2]
    yaw = yaw_in_ground(lab[:, 6], *_heading_basis(T))
    centre = bottom_g + np.stack([np.zeros_like(h), np.zeros_like(h), h / 2.0], axis=1)
    return np.column_stack([centre, length, w, h, wrap_angle(yaw)])


def kitti_from_ground_boxes(boxes, cam_from_ground) -> np.ndarray:
    """(N, 7) ground boxes -> (N, 7) KITTI ``h w l x y z ry``; ``ry`` wrapped to [-pi, pi)."""
    boxes = as_array(boxes, "boxes", (-1, 7))
    T = as_array(cam_from_ground, "cam_from_ground", (4, 4))
    bottom_g = boxes[:, :3].copy()
    bottom_g[:, 2] -= boxes[:, 5] / 2.0
    bottom_c = bottom_g @ T[:3, :3].T + T[:3, 3]
    ry = theta_for_ground_yaw(boxes[:, 6], *_heading_basis(T))
    return np.column_stack([boxes[:, 5], boxes[:, 4], boxes[:, 3], bottom_c, wrap_angle(ry)])


def alpha_from_ry(ry, x, z) -> np.ndarray:
    """KITTI observation angle ``alpha = ry - atan2(x, z)``, wrapped to [-pi, pi)."""
    return wrap_angle(np.asarray(ry) - np.arctan2(x, z))


@dataclass(frozen=True)
class KittiLabel:
    """One parsed label line; numbers in the file's own columns (camera frame)."""

    type: str
    truncated: float
    occluded: int
    alpha: float
    box2d: tuple[float, float, float, float]
    hwl_xyz_ry: tuple[float, float, float, float, float, float, float]
    score: float | None

    @property
    def is_2d_only(self) -> bool:
        """Rope3D's 2D-only annotations: all-zero dimensions and location."""
        return abs(sum(self.hwl_xyz_ry[:3])) < 1e-9 and abs(sum(self.hwl_xyz_ry[3:6])) < 1e-9


class LabelFormatError(DataError):
    """A label line that is not a KITTI line (wrong column count, not numbers, NaN).

    ``where`` (``"<file>:<line>"``, or None for a bare line) and ``reason`` are kept apart
    so that callers can report them in their own format.
    """

    def __init__(self, reason: str, where: str | None = None):
        super().__init__(f"{where}: {reason}" if where else reason)
        self.reason, self.where = reason, where


def parse_kitti_line(line: str, *, require_score: bool = False) -> KittiLabel:
    """Parse one 15- or 16-column KITTI label line; raise LabelFormatError when malformed."""
    cols = line.split()
    if len(cols) not in (15, 16) or (require_score and len(cols) != 16):
        want = "16 (with score)" if require_score else "15 or 16"
        raise LabelFormatError(f"expected {want} columns, got {len(cols)}")
    try:
        nums = [float(c) for c in cols[1:]]
    except ValueError:
        raise LabelFormatError(f"non-numeric value in {line.strip()!r}") from None
    if not np.all(np.isfinite(nums)):
        raise LabelFormatError(f"NaN or infinite value in {line.strip()!r}")
    return KittiLabel(
        type=cols[0],
        truncated=nums[0],
        occluded=int(round(nums[1])),
        alpha=nums[2],
        box2d=tuple(nums[3:7]),
        hwl_xyz_ry=tuple(nums[7:14]),
        score=nums[14] if len(nums) == 15 else None,
    )


def read_kitti_label_file(path, *, require_score: bool = False) -> list[tuple[int, KittiLabel]]:
    """``(line number, label)`` for every non-empty line of a KITTI label file, in order.

    Raises LabelFormatError ``"<path>:<line>: <reason>"`` at the first malformed line.
    """
    out = []
    for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            out.append((number, parse_kitti_line(line, require_score=require_score)))
        except LabelFormatError as err:
            raise LabelFormatError(err.reason, where=f"{path}:{number}") from None
    return out


def format_kitti_line(
    type_name: str,
    truncated: float,
    occluded: int,
    box2d,
    hwl_xyz_ry,
    score: float | None = None,
) -> str:
    """One KITTI label line (no newline); alpha is computed from ``ry`` and the location."""
    h, w, length, x, y, z, ry = (float(v) for v in hwl_xyz_ry)
    alpha = float(alpha_from_ry(ry, x, z))
    fields = [type_name, f"{truncated:.4f}", str(int(occluded)), f"{alpha:.6f}"]
    fields += [f"{float(v):.4f}" for v in box2d]
    fields += [f"{v:.6f}" for v in (h, w, length, x, y, z, ry)]
    if score is not None:
        fields.append(f"{float(score):.6f}")
    return " ".join(fields)
