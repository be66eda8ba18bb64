"""Evaluation inputs: KITTI label directories and shard sets, read into :class:`EvalFrame`.

Every frame is kept in KITTI camera-frame columns (the reference evaluator's form):
``hwl_xyz_ry`` (N, 7) is ``h w l x y z ry`` with ``(x, y, z)`` the box's bottom centre in
the camera frame C (OpenCV: x right, y down, z forward), ``ry`` the rotation about
camera y (``geometry/kitti_label.py``). ``cam_from_ground`` (4, 4), when known, gives the
frame's ground frame G (for ``--frame ground`` and the Rope3D ground-point term).

Sources, detected by :func:`load_frames`:

* a shard set (a directory with ``_manifest.json``): one frame per row, id = ``sample_id``;
  objects are ground-frame boxes, converted with ``kitti_from_ground_boxes``;
* a KITTI directory: ``DIR/label_2/*.txt`` (then ``DIR/denorm/``), the root of a
  KITTI-with-denorm dataset (``DIR/training/label_2``, as ``ssdg export-kitti`` and
  ``ssdg synth`` write it) or a directory of ``*.txt`` label files (then ``denorm/``
  beside it); one frame per file, id = file stem. A ``denorm/<id>.txt`` file holds the
  ground plane ``a b c d`` in C; a ground-truth ``calib/<id>.txt`` (``P2:`` line) gives
  the frame's intrinsics, read only when asked (the ROI-mask filter needs them).

A KITTI prediction folder written by ``sgv3d predict`` keeps its bookkeeping in
``_job/`` and gets ``_finished.json`` once every label file is in place; such a folder
without it (the run was interrupted or is still running) is refused unless
``allow_partial``, and so is a prediction shard set still being written.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.ground import GroundPlaneError, cam_from_ground_from_plane
from sgv3d_data.geometry.kitti_label import (
    LabelFormatError,
    alpha_from_ry,
    kitti_from_ground_boxes,
    read_kitti_label_file,
)
from sgv3d_data.readers.frames import FrameError
from sgv3d_data.readers.labels import read_p2_matrix
from sgv3d_data.jobs import JOB_FILE, finished_so_far
from sgv3d_data.shards import MANIFEST_NAME, METADATA_COLUMNS, ShardSet


class EvalInputError(DataError):
    """Unreadable evaluation input; the message names the file and the problem."""


class EvalInputSetError(EvalInputError):
    """An evaluation input that cannot be read at all (no label files, no ROI masks, an
    unfinished prediction folder)."""


#: Bookkeeping folder of a KITTI prediction folder written by ``sgv3d predict``.
PREDICT_JOB_DIR = "_job"
#: Written last into such a folder, once every label file is in place.
PREDICT_FINISHED_NAME = "_finished.json"


def refuse_unfinished_predictions(root, partial_option: str | None = None) -> None:
    """EvalInputSetError when ``root`` is a prediction folder whose writer did not finish: a
    KITTI folder of ``sgv3d predict`` without ``_finished.json``, or a shard set still being
    written (``_job.json`` but no manifest); the message offers ``partial_option`` (the
    command's way to take it anyway)."""
    root = Path(root)
    if (root / PREDICT_JOB_DIR).is_dir() and not (root / PREDICT_FINISHED_NAME).exists():
        missing = PREDICT_FINISHED_NAME
    elif (root / JOB_FILE).is_file() and not (root / MANIFEST_NAME).exists():
        missing = MANIFEST_NAME
    else:
        return
    anyway = f", or pass {partial_option} to use the frames it has" if partial_option else ""
    raise EvalInputSetError(
        f"{root}: unfinished prediction folder (its writer was interrupted or is still running; no {missing}): "
        f"rerun the same command to finish it{anyway}")


@dataclass
class EvalFrame:
    """The labelled or detected objects of one image.

    Attributes:
        frame_id: file stem or shard ``sample_id``.
        source: where the frame came from (file path, or ``set#sample_id``), for messages.
        names: (N,) class names as stored (mapped per protocol later).
        truncated: (N,) truncation (KITTI column 1).
        occluded: (N,) occlusion level 0/1/2.
        alpha: (N,) observation angle (rad).
        box2d: (N, 4) ``xmin ymin xmax ymax`` (px).
        hwl_xyz_ry: (N, 7) KITTI camera-frame box columns (m, rad).
        score: (N,) confidences; ones for ground truth.
        cam_from_ground: (4, 4) or None when the source has no ground plane.
        K: (3, 3) intrinsics (px) or None when the source has none (prediction files).
    """

    frame_id: str
    source: str
    names: list
    truncated: np.ndarray
    occluded: np.ndarray
    alpha: np.ndarray
    box2d: np.ndarray
    hwl_xyz_ry: np.ndarray
    score: np.ndarray
    cam_from_ground: np.ndarray | None = None
    K: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.names)


def _frame_from_rows(frame_id, source, names, rows, scores, cam_from_ground, K=None) -> EvalFrame:
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, 14)
    return EvalFrame(
        frame_id=frame_id,
        source=source,
        names=list(names),
        truncated=rows[:, 0],
        occluded=rows[:, 1].astype(np.int64),
        alpha=rows[:, 2],
        box2d=rows[:, 3:7],
        hwl_xyz_ry=rows[:, 7:14],
        score=np.asarray(scores, dtype=np.float64).reshape(len(names)),
        cam_from_ground=cam_from_ground,
        K=K,
    )


def read_denorm(path: Path) -> np.ndarray:
    """``cam_from_ground`` (4, 4) from a ``denorm`` file (``a b c d``, the ground plane in C)."""
    try:
        values = [float(v) for v in Path(path).read_text().split()]
    except ValueError:
        raise EvalInputError(f"{path}: denorm must be 4 numbers 'a b c d'") from None
    if len(values) != 4 or not np.all(np.isfinite(values)):
        raise EvalInputError(f"{path}: denorm must be 4 finite numbers 'a b c d', got {values}")
    try:
        return cam_from_ground_from_plane(values)
    except GroundPlaneError as err:
        raise EvalInputError(f"{path}: {err}") from None


def read_label_file(path: Path, *, predictions: bool, cam_from_ground=None, K=None) -> EvalFrame:
    """One KITTI label file: 15 columns (ground truth) or 16 with a score (predictions).

    Ground-truth lines that are Rope3D's 2D-only annotations (all-zero size and
    location) are dropped, as every converter of that dataset does.
    """
    path = Path(path)
    names, rows, scores = [], [], []
    try:
        labels = read_kitti_label_file(path, require_score=predictions)
    except LabelFormatError as err:
        raise EvalInputError(str(err)) from None
    for _, label in labels:
        if not predictions and label.is_2d_only:
            continue
        names.append(label.type)
        rows.append([label.truncated, label.occluded, label.alpha, *label.box2d, *label.hwl_xyz_ry])
        scores.append(label.score if predictions else 1.0)
    return _frame_from_rows(path.stem, str(path), names, rows, scores, cam_from_ground, K)


def label_dir_of(root: Path) -> Path:
    """The folder holding ``root``'s label files: ``root/label_2``, ``root/training/label_2``
    (a KITTI-with-denorm dataset root) or ``root`` itself."""
    for labels in (root / "label_2", root / "training" / "label_2"):
        if labels.is_dir():
            return labels
    return root


def _no_labels_message(root: Path) -> str:
    """Why ``root`` holds no label files, and where labels were seen one or two levels down."""
    nearby = sorted(p.parent for p in (*root.glob("*/label_2"), *root.glob("*/*/label_2")) if p.is_dir())
    hint = f"; point --gt at {nearby[0]}" + (f" (or one of {len(nearby)} such folders)" if len(nearby) > 1 else "") \
        if nearby else " (expected label_2/<frame>.txt, training/label_2/<frame>.txt or <frame>.txt)"
    return f"{root}: no *.txt label files{hint}"


def read_calib_K(path: Path) -> np.ndarray:
    """K (3, 3): the left 3x3 block of the ``P2:`` line of a KITTI calib file."""
    try:
        return read_p2_matrix(path)[:, :3]
    except FrameError as err:
        raise EvalInputError(str(err)) from None


def load_kitti_dir(root, *, predictions: bool, intrinsics: bool = False) -> dict[str, EvalFrame]:
    """Frames of a KITTI label directory (see the module docstring for the layouts).

    ``intrinsics``: read each ground-truth frame's ``calib/<id>.txt`` into ``K`` (a
    missing file is an error); otherwise calib files are not opened.
    """
    root = Path(root)
    labels = label_dir_of(root)
    denorm_dir, calib_dir = labels.parent / "denorm", labels.parent / "calib"
    files = sorted(labels.glob("*.txt"))
    if not files and not predictions:
        raise EvalInputSetError(_no_labels_message(root))
    frames = {}
    for path in files:
        denorm, calib = denorm_dir / path.name, calib_dir / path.name
        cam_from_ground = read_denorm(denorm) if denorm.is_file() else None
        if intrinsics and not predictions and not calib.is_file():
            raise EvalInputError(f"{calib}: missing calibration file (the ROI-mask filter needs each frame's fx)")
        K = read_calib_K(calib) if intrinsics and not predictions else None
        frames[path.stem] = read_label_file(path, predictions=predictions, cam_from_ground=cam_from_ground, K=K)
    return frames


def frame_from_sample(sample, *, predictions: bool, source: str | None = None) -> EvalFrame:
    """An :class:`EvalFrame` from an in-memory :class:`~sgv3d_data.sample.Sample`.

    Ground-frame boxes become KITTI camera-frame columns (``kitti_from_ground_boxes``),
    ``alpha`` is computed from ``ry``; scores are kept for predictions, ones otherwise.
    """
    source = source or sample.sample_id
    obj = sample.objects
    if not np.all(np.isfinite(obj.boxes)) or not np.all(np.isfinite(obj.score)) or not np.all(np.isfinite(obj.box2d)):
        raise EvalInputError(f"{source}: an object has NaN or infinite values")
    hwl_xyz_ry = kitti_from_ground_boxes(obj.boxes, sample.cam_from_ground)
    alpha = alpha_from_ry(hwl_xyz_ry[:, 6], hwl_xyz_ry[:, 3], hwl_xyz_ry[:, 5])
    rows = np.column_stack([obj.truncated, obj.occluded, alpha, obj.box2d, hwl_xyz_ry])
    scores = obj.score if predictions else np.ones(len(obj))
    return _frame_from_rows(sample.sample_id, source, obj.category, rows, scores, sample.cam_from_ground,
                            np.asarray(sample.K, dtype=np.float64).reshape(3, 3))


def load_shard_set(root, *, predictions: bool, partial: bool = False) -> dict[str, EvalFrame]:
    """Frames of a shard set: one per row, objects converted to KITTI camera-frame columns.

    An incomplete or damaged set raises ShardSetError (an unreadable input set, exit 2);
    with ``partial``, a set still being written gives the rows of its finished parts.
    """
    root = Path(root)
    unfinished = partial and not (root / MANIFEST_NAME).exists() and (root / JOB_FILE).is_file()
    shards = ShardSet(root, finished_so_far(root)) if unfinished else ShardSet(root)
    frames = {}
    for sample in shards.iter_samples(columns=METADATA_COLUMNS):
        source = f"{root}#{sample.sample_id}"
        if sample.sample_id in frames:
            raise EvalInputError(f"{source}: sample_id appears twice in the shard set")
        frames[sample.sample_id] = frame_from_sample(sample, predictions=predictions, source=source)
    return frames


def load_frames(root, *, predictions: bool, intrinsics: bool = False,
                allow_partial: bool = False) -> dict[str, EvalFrame]:
    """Frames of a shard set or a KITTI label directory, keyed by frame id.

    ``intrinsics``: also read ground-truth calib files (KITTI; shard rows always carry K).
    ``allow_partial``: score what an unfinished prediction folder holds (its label files,
    or the finished parts of a shard set; :func:`refuse_unfinished_predictions` otherwise).
    """
    root = Path(root)
    if not root.is_dir():
        raise EvalInputError(f"{root}: not a directory")
    if predictions and not allow_partial:
        refuse_unfinished_predictions(root, "--allow-partial")
    if (root / MANIFEST_NAME).exists() or any(root.glob("part-*.parquet")):
        return load_shard_set(root, predictions=predictions, partial=predictions and allow_partial)
    return load_kitti_dir(root, predictions=predictions, intrinsics=intrinsics)


def read_frame_list(path) -> list[str]:
    """Frame ids of a split file (one per line, as KITTI ``ImageSets/*.txt``; blank lines skipped)."""
    path = Path(path)
    ids = [line.strip() for line in path.read_text().splitlines() if line.strip()]
    if not ids:
        raise EvalInputError(f"{path}: split file lists no frame")
    return ids


def restrict_frames(gt: dict, pred: dict, frame_ids, *, split_source: str) -> tuple[dict, dict]:
    """Keep only ``frame_ids`` on both sides; a listed frame missing from the ground truth is an error.

    Predictions for ground-truth frames outside the list are dropped; predictions for
    frames the ground truth does not have are kept, so :func:`evaluate` still reports them.
    """
    wanted = list(dict.fromkeys(frame_ids))
    absent = [f for f in wanted if f not in gt]
    if absent:
        raise EvalInputError(f"{split_source}: {len(absent)} listed frame(s) not in the ground truth, e.g. {absent[0]!r}")
    keep = set(wanted)
    return {f: gt[f] for f in wanted}, {f: p for f, p in pred.items() if f in keep or f not in gt}
