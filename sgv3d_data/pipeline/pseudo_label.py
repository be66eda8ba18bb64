"""Pseudo-labels (paper Eq. 9): predictions with score > T_conf become a sample's objects.

Predictions come either as KITTI label files with a 16th score column (Rope3D
convention, one ``<sample_id>.txt`` per sample, read with that sample's own
calibration) or as a shard set whose rows carry scored objects under the same
sample ids. 2D-only lines (all-zero dimensions and location) carry no 3D box and are
skipped. Kept objects get their 2D box and truncation from their projection;
objects whose projection misses the image are dropped.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.categories import canonical_category
from sgv3d_data.geometry.boxes import validate_boxes
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.kitti_label import LabelFormatError, ground_boxes_from_kitti, read_kitti_label_file
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.sample import Objects


@dataclass(frozen=True)
class PseudoLabelConfig:
    """How ``ssdg pseudo-label`` turns predictions into objects.

    Attributes:
        t_conf: keep predictions with score strictly above this (Eq. 9).
    """

    t_conf: float = 0.7

    def __post_init__(self):
        if not 0.0 <= self.t_conf <= 1.0:
            raise ValueError(f"t_conf must be in [0, 1], got {self.t_conf}")


def objects_from_kitti_file(path: Path, camera: Camera) -> Objects:
    """All 3D predictions of a KITTI label file with scores, as ground-frame objects of ``camera``.

    Raises LabelFormatError naming the file and line for a malformed line (wrong column
    count, non-numeric, NaN), a non-positive size or a score outside [0, 1].
    """
    category, source, rows, scores, occluded = [], [], [], [], []
    for number, label in read_kitti_label_file(path, require_score=True):
        if label.is_2d_only:
            continue
        if min(label.hwl_xyz_ry[:3]) <= 0:
            raise LabelFormatError(f"non-positive size h w l = {label.hwl_xyz_ry[:3]}", where=f"{path}:{number}")
        if not 0.0 <= label.score <= 1.0:
            raise LabelFormatError(f"score {label.score:g} is outside [0, 1] (column 16 is the confidence)",
                                   where=f"{path}:{number}")
        category.append(canonical_category(label.type))
        source.append(label.type)
        rows.append(label.hwl_xyz_ry)
        scores.append(label.score)
        occluded.append(min(max(label.occluded, 0), 2))
    boxes = ground_boxes_from_kitti(np.array(rows).reshape(-1, 7), camera.cam_from_ground)
    return with_projection(Objects(category=category, source_category=source, boxes=boxes, score=scores,
                                   box2d=np.zeros((len(rows), 4)), truncated=np.zeros(len(rows)), occluded=occluded),
                           camera)


def with_projection(objects: Objects, camera: Camera) -> Objects:
    """``objects`` in view of ``camera``, with 2D boxes and truncation from their projection."""
    validate_boxes(objects.boxes)
    proj = project_boxes(camera, objects.boxes)
    return objects.select(proj.visible).replace(box2d=proj.box2d[proj.visible],
                                                truncated=proj.truncation[proj.visible])


def confident(objects: Objects, config: PseudoLabelConfig) -> Objects:
    """The objects with ``score > t_conf``; scores must be finite and in [0, 1]."""
    if not (np.isfinite(objects.score).all() and ((objects.score >= 0) & (objects.score <= 1)).all()):
        raise DataError(f"prediction scores must be finite and in [0, 1], got {objects.score.tolist()}")
    return objects.select(objects.score > config.t_conf)
