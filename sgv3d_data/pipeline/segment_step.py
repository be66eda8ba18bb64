"""``ssdg segment``: instance masks for every row's objects with a chosen segmenter.

Work item = one row, segmented by :func:`~sgv3d_data.pipeline.segment.segment_arrays`
(against its camera's background when the segmenter needs one); the stored 16-bit
instance mask is the visible part of each object. Scores go to the provenance.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from sgv3d_data.errors import DataError, Rejected
from sgv3d_data.imageio import decode_rgb, encode_instance_mask
from sgv3d_data.jobs import ItemContext, JobOptions, JobResult, run_shard_job
from sgv3d_data.pipeline.rows import BackgroundRows, RowLocation, decoded_image, read_row, row_index
from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import Segmenter, SegmenterError, SegmenterOptions, create_segmenter
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet

COMMAND = "ssdg segment"


@dataclass(frozen=True)
class SegmentConfig:
    """Which segmenter ``ssdg segment`` runs.

    Attributes:
        segmenter: a built-in (hull, bgdiff, grabcut, sam) or an installed plug-in.
        options: what its factory may use (SAM checkpoint, device).
    """

    segmenter: str = "bgdiff"
    options: SegmenterOptions = field(default_factory=SegmenterOptions)

    def create(self) -> Segmenter:
        """The segmenter (SegmenterError when it is unknown or its backend is missing)."""
        return create_segmenter(self.segmenter, self.options)


def segment_sample(sample: Sample, segmenter: Segmenter, background: Sample | None) -> Sample:
    """``sample`` with an instance mask from ``segmenter`` (and, for ``bgdiff``, its camera's background)."""
    image = decoded_image(sample)
    bg_image = None
    if background is not None:
        bg_image = decode_rgb(background.image)
        if bg_image.shape != image.shape:
            raise DataError(f"background {background.sample_id!r} is {bg_image.shape[1]}x{bg_image.shape[0]}, "
                             f"image is {image.shape[1]}x{image.shape[0]}")
    instance, objects, scores = segment_arrays(segmenter, image, sample.objects, sample.camera, bg_image)
    provenance = dict(sample.provenance)
    provenance["segment"] = {"command": COMMAND, "segmenter": segmenter.name,
                             "background": None if background is None else background.sample_id,
                             "scores": [round(float(s), 4) for s in scores]}
    return sample.with_changes(objects=objects, instance_mask=encode_instance_mask(instance), provenance=provenance)


@dataclass(frozen=True)
class SegmentWork:
    """The per-item work of ``ssdg segment``: one row with its instance mask.

    Attributes:
        segmenter: the mask maker (picklable: built-ins hold only their settings).
        backgrounds: the cameras' background rows, or None when none were given.
    """

    segmenter: Segmenter
    backgrounds: BackgroundRows | None = None

    def __call__(self, loc: RowLocation, ctx: ItemContext) -> list[Sample]:
        background = None
        if self.backgrounds is not None and loc.camera_id in self.backgrounds:
            background = self.backgrounds.row(loc.camera_id)
        elif self.segmenter.needs_background:
            where = None if self.backgrounds is None else self.backgrounds.path
            raise Rejected(loc.sample_id, f"no background for camera {loc.camera_id!r} in {where}")
        try:
            return [segment_sample(read_row(loc), self.segmenter, background)]
        except DataError as err:
            raise Rejected(loc.sample_id, str(err)) from None

    def describe(self, loc: RowLocation) -> str:
        return loc.sample_id


def segment_shards(shards, out, segmenter: Segmenter, options: JobOptions, backgrounds_path=None) -> JobResult:
    """Segment every row of ``shards`` into the shard set ``out``."""
    backgrounds = BackgroundRows.open(backgrounds_path) if backgrounds_path else None
    if segmenter.needs_background and not backgrounds:
        raise SegmenterError(f"segmenter {segmenter.name!r} needs --backgrounds (a shard set from `ssdg extract-bg`)")
    items = row_index(ShardSet(shards))
    work = SegmentWork(segmenter, backgrounds)
    arguments = {"shards": str(shards), "segmenter": segmenter.name,
                 "backgrounds": None if backgrounds_path is None else str(backgrounds_path)}
    return run_shard_job(out, items, work, options=options, command=COMMAND, arguments=arguments,
                         describe=work.describe)
