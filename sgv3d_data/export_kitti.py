"""``ssdg export-kitti``: a shard set as the KITTI-with-denorm layout of Rope3D / SGV3D tools.

Layout written (SGV3D's ``rope2kitti.py`` output; file formats in ``docs/datasets.md``)::

    OUT/training/image_2/<id>.jpg|png   the stored image bytes, not re-encoded
    OUT/training/calib/<id>.txt         P2 first (K | 0), then P0 P1 P3 R0_rect Tr_velo_to_cam Tr_imu_to_velo
    OUT/training/denorm/<id>.txt        a b c d: the ground plane in the camera frame
    OUT/training/label_2/<id>.txt       fine classes (Rope3D lower-case names)
    OUT/training/label_eval/<id>.txt    evaluation classes only: Car, Pedestrian, Cyclist
    OUT/ImageSets/all.txt, <split>.txt  sample ids, one per line, in shard order
    OUT/camera_ids.json                 {sample id: camera id}
    OUT/_rejected.jsonl                 samples that could not be exported, with the reason

``Tr_velo_to_cam`` is ``cam_from_ground`` (3 x 4): the "velo" frame of this layout is
the ground frame G (as in rope2kitti, whose ego frame stands on the ground under the
camera). Label lines follow ``geometry/kitti_label.py``: bottom centre in the camera
frame, box up axis = ground normal; ``truncated`` is the stored fraction in [0, 1].
Scores are not written (the files are ground truth). The folder is built under a
temporary sibling and renamed into place at the end.
"""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.categories import EVAL_CLASS, canonical_category
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import plane_in_cam_from_cam_from_ground
from sgv3d_data.geometry.kitti_label import format_kitti_line, kitti_from_ground_boxes
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.jobs import RejectLog
from sgv3d_data.outdir import file_stem, staged_output_dir
from sgv3d_data.progress import Progress
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import REJECTED_NAME

SUBDIRS = ("image_2", "calib", "denorm", "label_2", "label_eval")
IMAGE_SUFFIX = {"jpeg": ".jpg", "png": ".png"}
CAMERA_IDS_NAME = "camera_ids.json"


def _matrix_line(name: str, matrix) -> str:
    return f"{name}: " + " ".join(f"{v:.12e}" for v in np.asarray(matrix, dtype=np.float64).reshape(-1))


def calib_text(K, cam_from_ground) -> str:
    """The calib file: ``P2: fx 0 cx 0 0 fy cy 0 0 0 1 0`` first, then rope2kitti's other lines."""
    p2 = np.hstack([np.asarray(K, dtype=np.float64).reshape(3, 3), np.zeros((3, 1))])
    lines = [
        _matrix_line("P2", p2),
        _matrix_line("P0", np.zeros((3, 4))),
        _matrix_line("P1", np.zeros((3, 4))),
        _matrix_line("P3", np.zeros((3, 4))),
        _matrix_line("R0_rect", np.eye(3)),
        _matrix_line("Tr_velo_to_cam", np.asarray(cam_from_ground, dtype=np.float64).reshape(4, 4)[:3]),
        _matrix_line("Tr_imu_to_velo", np.zeros((3, 4))),
    ]
    return "\n".join(lines) + "\n"


def denorm_text(cam_from_ground) -> str:
    """``a b c d`` of the ground plane in the camera frame (``docs/datasets.md``)."""
    return " ".join(f"{v:.10f}" for v in plane_in_cam_from_cam_from_ground(cam_from_ground)) + "\n"


def label_type(category: str, source_category: str) -> str:
    """The ``label_2`` class name: the source name when it is a Rope3D-style lower-case name
    of the same canonical category, else the canonical category.

    >>> label_type("other", "unknown_unmovable"), label_type("car", "Car"), label_type("van", "car")
    ('unknown_unmovable', 'car', 'van')
    """
    src = (source_category or "").strip()
    rope3d_style = src and src == src.lower() and " " not in src
    return src if rope3d_style and canonical_category(src) == category else category


def label_texts(sample: Sample, camera: Camera, *, scores: bool = False) -> tuple[str, str]:
    """``(label_2 text, label_eval text)`` of a sample's objects, one KITTI line per object.

    A stored 2D box with NaN (never written by this package's steps) is replaced by the
    clipped projection of the 3D box through ``camera``, as the schema defines it.
    ``scores`` appends each object's score as a 16th column (predictions, Rope3D style).
    """
    objects = sample.objects
    if len(objects) == 0:
        return "", ""
    hwl_xyz_ry = kitti_from_ground_boxes(objects.boxes, sample.cam_from_ground)  # (N, 7) in C
    box2d = objects.box2d
    if not np.isfinite(box2d).all():
        box2d = np.where(np.isfinite(box2d), box2d, project_boxes(camera, objects.boxes).box2d)
        box2d = np.nan_to_num(box2d)
    fine, evaluated = [], []
    for i, category in enumerate(objects.category):
        args = (float(objects.truncated[i]), int(objects.occluded[i]), box2d[i], hwl_xyz_ry[i],
                float(objects.score[i]) if scores else None)
        fine.append(format_kitti_line(label_type(category, objects.source_category[i]), *args))
        if category in EVAL_CLASS:
            evaluated.append(format_kitti_line(EVAL_CLASS[category], *args))
    return "".join(line + "\n" for line in fine), "".join(line + "\n" for line in evaluated)


def write_sample_files(training: Path, sample: Sample) -> None:
    """Write the five files of ``sample`` under ``training/``; ValueError when it cannot be exported."""
    stem = file_stem(sample.sample_id)
    if sample.image_format not in IMAGE_SUFFIX:
        raise DataError(f"image_format {sample.image_format!r} is not one of {sorted(IMAGE_SUFFIX)}")
    camera = sample.camera  # validates K and cam_from_ground (GeometryError, GroundPlaneError)
    fine, evaluated = label_texts(sample, camera)
    (training / "image_2" / f"{stem}{IMAGE_SUFFIX[sample.image_format]}").write_bytes(sample.image)
    (training / "calib" / f"{stem}.txt").write_text(calib_text(sample.K, sample.cam_from_ground))
    (training / "denorm" / f"{stem}.txt").write_text(denorm_text(sample.cam_from_ground))
    (training / "label_2" / f"{stem}.txt").write_text(fine)
    (training / "label_eval" / f"{stem}.txt").write_text(evaluated)


def export_kitti(shards_path, out, *, overwrite: bool = False, progress: bool = True) -> dict:
    """Export the shard set at ``shards_path`` to ``out`` (layout in the module docstring).

    Samples with a duplicate id, an id or split unusable as a file name, or a bad
    calibration are skipped and listed in ``_rejected.jsonl``. Raises ShardSetError for
    an incomplete set and OutputExistsError when ``out`` exists and not ``overwrite``.
    Returns ``{"command", "out", "items", "rows", "rejected", "splits"}``.
    """
    shards = ShardSet(shards_path)
    rejects = RejectLog()
    camera_ids: dict[str, str] = {}
    splits: dict[str, list[str]] = defaultdict(list)
    bar = Progress(len(shards), "ssdg export-kitti", progress)
    with staged_output_dir(out, overwrite=overwrite, command="ssdg export-kitti") as tmp, bar:
        training = tmp / "training"
        for name in SUBDIRS:
            (training / name).mkdir(parents=True)
        for sample in shards:
            try:
                if sample.sample_id in camera_ids:
                    raise DataError(f"duplicate sample id {sample.sample_id!r}")
                split = file_stem(sample.split) if sample.split is not None else None
                write_sample_files(training, sample)
            except DataError as err:
                rejects.add(sample.sample_id, str(shards.path), f"{type(err).__name__}: {err}")
            else:
                camera_ids[sample.sample_id] = sample.camera_id
                if split is not None:
                    splits[split].append(sample.sample_id)
            bar.update()
        image_sets = tmp / "ImageSets"
        image_sets.mkdir()
        for name, ids in {"all": list(camera_ids), **splits}.items():
            write_text_atomic(image_sets / f"{name}.txt", "".join(i + "\n" for i in ids))
        write_text_atomic(tmp / CAMERA_IDS_NAME, json.dumps(camera_ids, indent=1) + "\n")
        rejects.write(tmp / REJECTED_NAME)
    return {
        "command": "ssdg export-kitti",
        "out": str(out),
        "items": len(shards),
        "rows": len(camera_ids),
        "rejected": len(rejects),
        "splits": {name: len(ids) for name, ids in sorted(splits.items())},
    }
