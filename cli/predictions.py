"""Predictions as a job: a detector (checkpoint or ONNX file) over every row of a shard set.

Work item = one shard row; the shared job runner (``sgv3d_data.jobs``) gives workers,
``--num-shards`` pieces, resume of an interrupted run, one part file per chunk (memory
stays bounded) and ``_rejected.jsonl`` for rows that cannot be predicted (undecodable
image, a camera that sees no ground, an id unusable as a file name). Layout of ``OUT``::

    --format shards   a shard set: each input row with the predicted boxes as its objects
                      (scores kept, 2D box and truncation from the projection, no mask)
    --format kitti    OUT/<sample_id>.txt: one 16-column KITTI line per box, score last
                      (Rope3D convention; classes Car/Pedestrian/Cyclist, or the fine
                      names with fine_classes); the runner's bookkeeping in OUT/_job/;
                      OUT/_finished.json once every file is in place
    both              OUT/_rejected.jsonl; OUT/viz/<id>.png and <id>_bev.png with viz

Nothing half-done is visible: label files and pictures are written under a hidden
staging folder (``_job/_staged/`` for kitti, ``_staged/`` in a shard set) and moved into
``OUT`` only once every chunk has finished, so an interrupted run leaves no label file
that ``sgv3d eval`` could take for a finished prediction; the same command rerun
completes it.

The label lines come from ``sgv3d_data.export_kitti.label_texts``, as ``ssdg export-kitti``
writes them. The per-item work :class:`PredictRow` is a picklable object holding its
config; the model is loaded once per process (:func:`load_model`).
"""
from __future__ import annotations

import json
import operator
import shutil
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.atomic import write_bytes_atomic, write_text_atomic
from sgv3d_data.evaluation.inputs import PREDICT_FINISHED_NAME, PREDICT_JOB_DIR
from sgv3d_data.export_kitti import label_texts
from sgv3d_data.geometry.camera import Camera, GeometryError
from sgv3d_data.geometry.ground import GroundPlaneError
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.imageio import ImageDecodeError
from sgv3d_data.jobs import JOB_FILE, ItemContext, JobOptions, JobResult, OutputExistsError, Rejected, run_shard_job
from sgv3d_data.outdir import file_stem
from sgv3d_data.output_guard import OWNER_MARKERS, check_removable, refuse_overlap
from sgv3d_data.pipeline.rows import RowLocation, decoded_image, read_row, row_index
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import REJECTED_NAME
from sgv3d_det.draw import draw, draw_bev
from sgv3d_det.model.detector import Detector
from sgv3d_det.model.lift import CalibrationError
from sgv3d_det.predict import Prediction, predict_image

COMMAND = "sgv3d predict"
FORMATS = ("kitti", "shards")
JOB_DIR = PREDICT_JOB_DIR
VIZ_DIR = "viz"
STAGED_DIR = "_staged"


@dataclass(frozen=True)
class PredictConfig:
    """What ``sgv3d predict`` computes.

    Attributes:
        model: a training checkpoint (``*.pt``) or a file of ``sgv3d export-onnx`` (``*.onnx``).
        format: ``kitti`` (label files) or ``shards`` (a shard set), see the module docstring.
        score_threshold: drop boxes scoring below this (None: the model's own threshold).
        fine_classes: KITTI types as canonical fine names (car, van, ...) instead of Car/Pedestrian/Cyclist.
        viz: also draw each prediction on its image and in bird's-eye view.
        device: torch device of a checkpoint (None: CUDA when available, else CPU).
    """

    model: str
    format: str = "kitti"
    score_threshold: float | None = None
    fine_classes: bool = False
    viz: bool = False
    device: str | None = None

    def __post_init__(self):
        if self.format not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {self.format!r}")
        if self.score_threshold is not None and not 0.0 <= self.score_threshold <= 1.0:
            raise ValueError(f"score_threshold must be in [0, 1], got {self.score_threshold}")

    @property
    def arguments(self) -> dict:
        """The fields that decide the output (JSON-able; the job's fingerprint)."""
        return {"model": str(self.model), "format": self.format, "score_threshold": self.score_threshold,
                "fine_classes": self.fine_classes, "viz": self.viz}


@lru_cache(maxsize=2)
def load_model(path: str, device: str | None = None):
    """The detector in ``path``, loaded once per process: ``*.onnx`` runs with onnxruntime
    (:meth:`Detector.from_onnx`), anything else is a checkpoint on ``device``.

    Raises CheckpointError / OnnxModelError for an unusable file, OnnxUnavailable when
    the ``[onnx]`` extra is not installed.
    """
    if Path(path).suffix.lower() == ".onnx":
        return Detector.from_onnx(path)
    return Detector.from_checkpoint(path, device=device)


def predicted_objects(prediction: Prediction, camera: Camera) -> Objects:
    """A prediction as objects of ``camera``'s image: 2D boxes and truncation from the
    projection (all zero for a box out of view), occlusion unknown (0)."""
    proj = project_boxes(camera, prediction.boxes)
    n = len(prediction.boxes)
    return Objects(category=prediction.categories, source_category=prediction.categories, boxes=prediction.boxes,
                   score=prediction.scores, box2d=np.nan_to_num(proj.box2d), truncated=proj.truncation,
                   occluded=np.zeros(n))


class PredictRow:
    """Per-item work: one shard row -> its predicted sample (``shards``) or label file (``kitti``).

    Holds only its config and staging folder (label files and pictures go there until the
    job has finished, :func:`publish`), so it pickles; the model comes from
    :func:`load_model` (once per process).
    """

    def __init__(self, config: PredictConfig, staged: Path):
        self.config, self.out = config, Path(staged)

    def __call__(self, location: RowLocation, ctx: ItemContext) -> list[Sample]:
        cfg = self.config
        model = load_model(cfg.model, cfg.device)
        sample = read_row(location)
        try:
            stem = file_stem(sample.sample_id)
        except ValueError as err:  # an id that cannot name a file
            raise Rejected(sample.sample_id, str(err)) from None
        try:
            camera = sample.camera
            image = decoded_image(sample)
        except (ImageDecodeError, GeometryError, GroundPlaneError) as err:
            raise Rejected(sample.sample_id, f"{type(err).__name__}: {err}") from None
        except ValueError as err:  # the decoded image's size disagrees with the row
            raise Rejected(sample.sample_id, str(err)) from None
        try:
            prediction = predict_image(model, image, sample.K, sample.cam_from_ground, cfg.score_threshold)
        except CalibrationError as err:
            raise Rejected(sample.sample_id, f"{type(err).__name__}: {err}") from None
        predicted = sample.with_changes(objects=predicted_objects(prediction, camera), instance_mask=None,
                                        provenance={"command": COMMAND, "parents": [sample.sample_id],
                                                    **cfg.arguments})
        if cfg.viz:
            self._write_viz(stem, image, predicted, model.bev)
        if cfg.format == "shards":
            return [predicted]
        fine, evaluated = label_texts(predicted, camera, scores=True)
        self.out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self.out / f"{stem}.txt", fine if cfg.fine_classes else evaluated)
        return []

    def _write_viz(self, stem: str, image: np.ndarray, sample: Sample, grid) -> None:
        folder = self.out / VIZ_DIR
        folder.mkdir(parents=True, exist_ok=True)
        objects = sample.objects
        picture = draw(image, objects.boxes, sample.K, sample.cam_from_ground, labels=objects.category,
                       scores=objects.score)
        bev = draw_bev(grid, [(objects.boxes, (0, 255, 0))])
        for name, rgb in ((f"{stem}.png", picture), (f"{stem}_bev.png", bev)):
            write_bytes_atomic(folder / name, cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes())


def publish(staged: Path, out: Path) -> None:
    """Move every file under ``staged`` to the same place under ``out`` (renames; folders
    made as needed), then remove ``staged`` (with any hidden temporary file a stopped writer
    left). Rerun after an interruption, it moves the rest."""
    if not staged.is_dir():
        return
    for path in sorted(p for p in staged.rglob("*") if p.is_file() and not p.name.startswith(".")):
        target = out / path.relative_to(staged)
        target.parent.mkdir(parents=True, exist_ok=True)
        path.replace(target)
    shutil.rmtree(staged)


def count_boxes(out: Path, fmt: str) -> int:
    """Boxes written to a finished output ``out`` (label lines, or objects of the shard set)."""
    if fmt == "kitti":
        return sum(len(p.read_text().splitlines()) for p in Path(out).glob("*.txt"))
    return ShardSet(out).num_objects()


def predict_rows(shards, out, config: PredictConfig, options: JobOptions) -> tuple[JobResult, int | None]:
    """Predict every row of the shard set ``shards`` into ``out`` (layout in the module docstring).

    Returns the job result (``rows`` = predicted rows of this piece, ``set_rows`` of the
    whole output once complete) and the number of boxes written (None until every piece
    has finished). Raises ShardSetError for an unreadable input set, CheckpointError /
    OnnxModelError / OnnxUnavailable for the model, OutputExistsError when ``out`` holds
    something else and not ``overwrite``, UnsafeOutputError when ``out`` overlaps an input
    or ``overwrite`` would remove a folder sgv3d did not write.
    """
    shards, out = Path(shards), Path(out)
    refuse_overlap(out, [shards, config.model])
    if out.exists() and options.overwrite:  # before the model is read or anything removed
        check_removable(out, (*OWNER_MARKERS, f"{JOB_DIR}/{JOB_FILE}"))
    load_model(config.model, config.device)  # a bad model fails before any output exists
    items = row_index(ShardSet(shards))
    describe = operator.attrgetter("sample_id")
    arguments = {"shards": str(shards), **config.arguments}
    if config.format == "shards":
        result = run_shard_job(out, items, PredictRow(config, out / STAGED_DIR), options=options, command=COMMAND,
                               arguments=arguments, describe=describe)
        if result.complete:
            publish(out / STAGED_DIR, out)
    else:
        if out.exists() and options.overwrite:
            shutil.rmtree(out)
        elif out.exists() and not (out / JOB_DIR / JOB_FILE).exists():
            raise OutputExistsError(f"{out} exists and was not written by {COMMAND}; pass --overwrite to replace it")
        job = run_shard_job(out / JOB_DIR, items, PredictRow(config, out / JOB_DIR / STAGED_DIR),
                            options=replace(options, overwrite=False), command=COMMAND, arguments=arguments,
                            describe=describe)
        set_rows = None
        if job.complete:
            publish(out / JOB_DIR / STAGED_DIR, out)
            write_text_atomic(out / REJECTED_NAME, (out / JOB_DIR / REJECTED_NAME).read_text())
            set_rows = sum(1 for _ in out.glob("*.txt"))
            write_text_atomic(out / PREDICT_FINISHED_NAME,
                              json.dumps({"command": COMMAND, "frames": set_rows}, sort_keys=True) + "\n")
        result = replace(job, out=out, rows=job.items - len(job.rejected), set_rows=set_rows)
    return result, count_boxes(out, config.format) if result.complete else None
