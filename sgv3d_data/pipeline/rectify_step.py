"""``ssdg rectify``: every source row rectified into every background camera (Eq. 10-11).

Work item = (source row, background camera). In ``shift`` mode, pairs whose camera
heights differ by more than ``max_height_diff`` are not made (their objects would float
or sink) and are counted in :class:`RectifyPlan`; ``ray`` mode makes every pair.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError, Rejected
from sgv3d_data.imageio import encode_instance_mask, encode_rgb, encode_valid_mask
from sgv3d_data.jobs import ItemContext, JobOptions, JobResult, run_shard_job
from sgv3d_data.pipeline.lighting import instance_colours
from sgv3d_data.pipeline.rectify import RectifyConfig, rectify_arrays
from sgv3d_data.pipeline.rows import (
    BackgroundRows,
    RowLocation,
    decoded_image,
    decoded_instance_mask,
    decoded_valid_mask,
    read_row,
    row_index,
)
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet

COMMAND = "ssdg rectify"

#: JPEG quality of rectified images (no chroma subsampling): the pasted pixels keep 48.4 dB PSNR
#: against lossless ones (47.2 dB worst of 12 synthetic 960x540 frames; q95: 44.3 dB), see docs/ssdg.md.
JPEG_QUALITY = 98


@dataclass(frozen=True)
class RectifyPlan:
    """The (source, target camera) pairs to make, and why the others were not made.

    Attributes:
        pairs: (source row, target camera id) in work order.
        skipped_height: pairs left out by ``max_height_diff``.
        skipped_own_camera: pairs of a source with its own camera, left out without
            ``include_own_camera``.
        source_cameras, background_cameras: the camera ids on either side (sorted).
    """

    pairs: list[tuple[RowLocation, str]]
    skipped_height: int
    skipped_own_camera: int = 0
    source_cameras: tuple[str, ...] = ()
    background_cameras: tuple[str, ...] = ()

    def why_empty(self, config: RectifyConfig) -> str:
        """One sentence on why no pair was made (for a step that produced nothing)."""
        return (f"no (source, background camera) pair to rectify between source cameras "
                f"{', '.join(self.source_cameras) or '(none)'} and background cameras "
                f"{', '.join(self.background_cameras) or '(none)'}: {self.skipped_own_camera} pairs are a source's own "
                f"camera (pass --include-own-camera to make them), {self.skipped_height} differ in camera height by "
                f"more than --max-height-diff {config.max_height_diff} m")


def plan_pairs(sources: list[RowLocation], backgrounds: BackgroundRows, config: RectifyConfig) -> RectifyPlan:
    """Pairs in a deterministic order: sources in shard order, cameras sorted."""
    pairs, skipped, own = [], 0, 0
    for loc in sources:
        for cam in sorted(backgrounds):
            if cam == loc.camera_id and not config.include_own_camera:
                own += 1
                continue
            if (config.height_mode == "shift"
                    and abs(backgrounds[cam].camera_height - loc.camera_height) > config.max_height_diff):
                skipped += 1
                continue
            pairs.append((loc, cam))
    return RectifyPlan(pairs, skipped, own, tuple(sorted({loc.camera_id for loc in sources})),
                       tuple(sorted(backgrounds)))


class EncodedValidMasks:
    """Encoded valid masks of fully valid sources, per (source camera, target camera) pair.

    Such a source's warped valid mask depends only on the two cameras, so each worker
    encodes it once per pair (PNG encoding is a third of the time per row at full HD).
    """

    def __init__(self, capacity: int = 16):
        self.capacity = capacity
        self.entries: dict[bytes, bytes] = {}

    def get(self, source: Sample, background: Sample, valid) -> bytes:
        key = b"".join(np.ascontiguousarray(a, dtype=np.float64).tobytes() for a in (
            source.K, source.cam_from_ground, background.K, background.cam_from_ground,
            [source.width, source.height, background.width, background.height]))
        if key not in self.entries:
            if len(self.entries) >= self.capacity:
                self.entries.pop(next(iter(self.entries)))
            self.entries[key] = encode_valid_mask(valid)
        return self.entries[key]


def rectify_sample(source: Sample, background: Sample, config: RectifyConfig,
                   valid_masks: EncodedValidMasks | None = None) -> Sample:
    """The ``kind=rectified`` row of ``source`` seen by ``background``'s camera.

    ``valid_masks`` caches the encoded valid masks of sources without one (whole warped
    images only: with ``content="instances"`` the valid mask is the objects' pixels).
    """
    image = decoded_image(source)
    instance = decoded_instance_mask(source)
    rect = rectify_arrays(image, decoded_valid_mask(source), instance, source.objects, source.camera,
                          background.camera, config.height_mode, config.content)
    whole = config.content == "full" or instance is None
    cached = valid_masks is not None and source.valid_mask is None and whole
    objects = rect.objects.replace(origin=[f"{source.sample_id}#{int(i)}" for i in rect.kept])
    return Sample.in_camera_of(
        background,
        sample_id=f"{source.sample_id}@{background.camera_id}",
        kind="rectified",
        split=source.split,
        image=encode_rgb(rect.image, config.image_format, JPEG_QUALITY, sparse=not whole),
        image_format=config.image_format,
        objects=objects,
        instance_mask=None if rect.instance is None else encode_instance_mask(rect.instance),
        valid_mask=valid_masks.get(source, background, rect.valid) if cached else encode_valid_mask(rect.valid),
        provenance={
            "command": COMMAND,
            "parents": [source.sample_id, background.sample_id],
            "source_camera": source.camera_id,
            "height_mode": config.height_mode,
            "height_shift_m": background.camera_height - source.camera_height,
            "max_height_diff": config.max_height_diff,
            "content": "full" if whole else "instances",
            "dropped_objects": len(source.objects) - len(objects),
            **({} if rect.cut is None else {"occluders": rect.occluders, "cut": rect.cut.tolist()}),
            **({} if instance is None else instance_colours(image, instance, rect.kept + 1)),
        },
    )


@dataclass(frozen=True)
class RectifyWork:
    """The per-item work of ``ssdg rectify``: one (source row, background camera) pair.

    ``valid_masks`` is a memo of encoded valid masks, per process (not configuration).
    """

    backgrounds: BackgroundRows
    config: RectifyConfig
    valid_masks: EncodedValidMasks = field(default_factory=EncodedValidMasks, compare=False, repr=False)

    def __call__(self, pair: tuple[RowLocation, str], ctx: ItemContext) -> list[Sample]:
        loc, cam = pair
        try:
            return [rectify_sample(read_row(loc), self.backgrounds.row(cam), self.config, self.valid_masks)]
        except DataError as err:
            raise Rejected(loc.sample_id, f"into camera {cam!r}: {err}") from None

    def describe(self, pair: tuple[RowLocation, str]) -> str:
        return f"{pair[0].sample_id} -> {pair[1]}"


def rectify_shards(shards, backgrounds_path, out, config: RectifyConfig, options: JobOptions) -> tuple[JobResult, RectifyPlan]:
    """Rectify every row of the shard sets ``shards`` (one path or a list) into each camera
    of ``backgrounds_path``; write ``out``. Sample ids must be unique across the sets."""
    shards = [shards] if isinstance(shards, (str, Path)) else list(shards)
    backgrounds = BackgroundRows.open(backgrounds_path)
    sources = [loc for path in shards for loc in row_index(ShardSet(path))]
    duplicated = sorted(sid for sid, n in Counter(loc.sample_id for loc in sources).items() if n > 1)
    if duplicated:
        raise DataError(f"sample ids occur in more than one source set: {', '.join(duplicated[:5])}")
    plan = plan_pairs(sources, backgrounds, config)
    work = RectifyWork(backgrounds, config)
    arguments = {"shards": [str(p) for p in shards], "backgrounds": str(backgrounds_path),
                 "height_mode": config.height_mode, "max_height_diff": config.max_height_diff,
                 "include_own_camera": config.include_own_camera, "image_format": config.image_format,
                 "content": config.content}
    result = run_shard_job(out, plan.pairs, work, options=options, command=COMMAND, arguments=arguments,
                           describe=work.describe)
    return result, plan
