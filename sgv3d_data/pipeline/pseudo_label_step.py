"""``ssdg pseudo-label``: ``kind=pseudo`` rows from frames and a teacher's predictions (Eq. 9).

Work item = one frame with its own predictions (:class:`PseudoItem`). A frame without a prediction is rejected with that reason (not
silently dropped); a frame whose predictions are all below T_conf becomes a pseudo row
with no objects. Instance masks are removed (they described the old objects).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError, Rejected
from sgv3d_data.evaluation.inputs import refuse_unfinished_predictions
from sgv3d_data.geometry.kitti_label import LabelFormatError
from sgv3d_data.jobs import ItemContext, JobOptions, JobResult, run_shard_job
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig, confident, objects_from_kitti_file, with_projection
from sgv3d_data.pipeline.rows import RowLocation, read_row, row_index
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import MANIFEST_NAME

COMMAND = "ssdg pseudo-label"


@dataclass(frozen=True)
class Predictions:
    """Where each sample's predictions are: KITTI files by stem, or rows of a shard set.

    Attributes:
        path: the predictions folder or shard set.
        kitti_files: ``{sample_id: label file}`` (a folder of KITTI files).
        shard_rows: ``{sample_id: row location}`` (a shard set).
        shard_set: whether ``path`` is a shard set.
    """

    path: Path
    kitti_files: dict[str, Path]
    shard_rows: dict[str, RowLocation]
    shard_set: bool = False

    @staticmethod
    def open(path) -> "Predictions":
        """A shard set when ``path`` has a manifest or part files (an incomplete set is refused),
        else a folder of ``<sample_id>.txt`` KITTI files."""
        path = Path(path)
        if (path / MANIFEST_NAME).exists() or any(path.glob("part-*.parquet")):
            return Predictions(path, {}, {loc.sample_id: loc for loc in row_index(ShardSet(path))}, True)
        if not path.is_dir():
            raise DataError(f"{path}: predictions must be a folder of KITTI label files or a shard set")
        refuse_unfinished_predictions(path)
        return Predictions(path, {p.stem: p for p in sorted(path.glob("*.txt"))}, {})

    @property
    def sample_ids(self) -> set[str]:
        return set(self.kitti_files) | set(self.shard_rows)

    def of(self, sample_id: str) -> "Predictions":
        """Only ``sample_id``'s predictions (what its work item carries)."""
        def one(found: dict) -> dict:
            return {sample_id: found[sample_id]} if sample_id in found else {}

        return Predictions(self.path, one(self.kitti_files), one(self.shard_rows), self.shard_set)


def pseudo_sample(sample: Sample, predictions: Predictions, config: PseudoLabelConfig) -> Sample:
    """``sample`` as a ``kind=pseudo`` row with its confident predictions as objects."""
    camera = sample.camera
    if sample.sample_id in predictions.kitti_files:
        path = predictions.kitti_files[sample.sample_id]
        try:
            objects = objects_from_kitti_file(path, camera)
        except LabelFormatError as err:
            raise Rejected(err.where or str(path), err.reason) from None
        except DataError as err:
            raise Rejected(str(path), str(err)) from None
        source = str(path)
    elif sample.sample_id in predictions.shard_rows:
        pred = read_row(predictions.shard_rows[sample.sample_id])
        if not np.allclose(pred.cam_from_ground, sample.cam_from_ground, atol=1e-6):
            raise Rejected(sample.sample_id, "prediction row has another calibration than the frame")
        objects = with_projection(pred.objects, camera)
        source = f"{predictions.path}:{pred.sample_id}"
    else:
        what = "row" if predictions.shard_set else "file"
        raise Rejected(sample.sample_id, f"no prediction {what} for this sample in {predictions.path}")
    try:
        kept = confident(objects, config)
    except DataError as err:  # scores outside [0, 1] in a prediction row
        raise Rejected(source, str(err)) from None
    provenance = {"command": COMMAND, "parents": [sample.sample_id], "predictions": source,
                  "t_conf": config.t_conf, "predicted": len(objects), "kept": len(kept),
                  "source_provenance": sample.provenance}
    return sample.with_changes(kind="pseudo", objects=kept, instance_mask=None, provenance=provenance)


@dataclass(frozen=True)
class PseudoItem:
    """One work item: a frame and its own predictions."""

    frame: RowLocation
    predictions: Predictions


@dataclass(frozen=True)
class PseudoLabelWork:
    """The per-item work of ``ssdg pseudo-label``: one frame's pseudo row."""

    config: PseudoLabelConfig

    def __call__(self, item: PseudoItem, ctx: ItemContext) -> list[Sample]:
        return [pseudo_sample(read_row(item.frame), item.predictions, self.config)]

    def describe(self, item: PseudoItem) -> str:
        return item.frame.sample_id


def count_predictions(predictions_path) -> int:
    """Predicted boxes in a prediction folder (label lines) or shard set (objects)."""
    predictions = Predictions.open(predictions_path)
    if predictions.shard_set:
        return ShardSet(predictions_path).num_objects()
    return sum(1 for path in predictions.kitti_files.values() for line in path.read_text().splitlines() if line.strip())


def pseudo_label_shards(shards, predictions_path, out, config: PseudoLabelConfig,
                        options: JobOptions) -> tuple[JobResult, int]:
    """Write pseudo rows for every frame of ``shards``; returns the result and the number of unmatched predictions."""
    frames = row_index(ShardSet(shards))
    predictions = Predictions.open(predictions_path)
    unmatched = len(predictions.sample_ids - {loc.sample_id for loc in frames})
    items = [PseudoItem(loc, predictions.of(loc.sample_id)) for loc in frames]
    work = PseudoLabelWork(config)
    arguments = {"shards": str(shards), "predictions": str(predictions_path), "t_conf": config.t_conf}
    result = run_shard_job(out, items, work, options=options, command=COMMAND, arguments=arguments,
                           describe=work.describe)
    return result, unmatched
