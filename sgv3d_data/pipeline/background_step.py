"""``ssdg extract-bg``: one ``kind=background`` row per camera from a shard set of frames.

Work item = one camera. Its frames (sorted by sample id) are sampled evenly, decoded
once into a :class:`~sgv3d_data.pipeline.background.FrameStack` and reduced by the
(masked) temporal median. A PNG of each background goes to ``OUT/_previews/<camera>.png``.
"""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.atomic import write_bytes_atomic
from sgv3d_data.imageio import encode_rgb
from sgv3d_data.jobs import JobOptions, JobResult, Rejected, run_shard_job
from sgv3d_data.pipeline.background import BackgroundConfig, FrameStack, evenly_sampled, temporal_median
from sgv3d_data.pipeline.common import decoded_image, decoded_instance_mask, decoded_valid_mask, safe_file_stem
from sgv3d_data.pipeline.masks import hull_masks
from sgv3d_data.pipeline.rows import RowLocation, read_row, row_index
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.shards.reader import ShardSet

COMMAND = "ssdg extract-bg"
#: Preview PNGs live here inside OUT: shard readers (pyarrow, DuckDB, HF datasets) skip "_" folders.
PREVIEW_DIR = "_previews"


def object_pixels(sample: Sample, dilate_px: int) -> np.ndarray:
    """(H, W) bool pixels of ``sample`` not to use for its background.

    The union of its objects' projected-cuboid hulls, its instance mask (when stored)
    and its invalid (rectified-border) pixels, grown by ``dilate_px``.
    """
    h, w = sample.height, sample.width
    mask = hull_masks(sample.camera, sample.objects.boxes).any(axis=0) if len(sample.objects) else np.zeros((h, w), bool)
    instance = decoded_instance_mask(sample)
    if instance is not None:
        mask |= instance > 0
    mask |= ~decoded_valid_mask(sample)
    if dilate_px > 0 and mask.any():
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate_px + 1, 2 * dilate_px + 1))
        mask = cv2.dilate(mask.astype(np.uint8), kernel) > 0
    return mask


def camera_background(frames: list[RowLocation], config: BackgroundConfig) -> tuple[Sample, float]:
    """The background row of one camera's frames and the share of pixels never free of objects."""
    chosen = [frames[i] for i in evenly_sampled(len(frames), config.max_frames)]
    first = read_row(chosen[0])
    h, w = first.height, first.width
    for loc in chosen:
        if (loc.width, loc.height) != (w, h):
            raise Rejected(loc.sample_id, f"frame is {loc.width}x{loc.height} but camera {first.camera_id!r} "
                           f"frame {first.sample_id!r} is {w}x{h}")
    with FrameStack(len(chosen), h, w, with_masks=config.mask_objects) as stack:
        for t, loc in enumerate(chosen):
            sample = read_row(loc)
            try:
                image = decoded_image(sample)
                mask = object_pixels(sample, config.dilate_px) if config.mask_objects else None
            except ValueError as err:
                raise Rejected(loc.sample_id, str(err)) from None
            stack.put(t, image, mask)
        estimate = temporal_median(stack, use_masks=config.mask_objects, band_bytes=config.band_bytes)
    row = Sample(
        sample_id=f"background@{first.camera_id}",
        camera_id=first.camera_id,
        kind="background",
        image=encode_rgb(estimate.image, "png"),
        image_format="png",
        width=w,
        height=h,
        K=first.K,
        cam_from_ground=first.cam_from_ground,
        objects=Objects(),
        provenance={
            "command": COMMAND,
            "frames": [loc.sample_id for loc in chosen],
            "max_frames": config.max_frames,
            "mask_objects": config.mask_objects,
            "dilate_px": config.dilate_px,
            "never_free_fraction": estimate.never_free_fraction,
        },
    )
    return row, estimate.never_free_fraction


def extract_backgrounds(shards, out, config: BackgroundConfig, options: JobOptions) -> JobResult:
    """Write one background row per camera of ``shards`` to the shard set ``out``.

    Also writes ``out/_previews/<camera>.png``. Returns the job's result.
    """
    by_camera: dict[str, list[RowLocation]] = defaultdict(list)
    for loc in row_index(ShardSet(shards)):
        by_camera[loc.camera_id].append(loc)
    cameras = sorted(by_camera)
    for cam in cameras:
        by_camera[cam].sort(key=lambda loc: loc.sample_id)
    out = Path(out)

    def process(camera_id: str, ctx) -> list[Sample]:
        row, _ = camera_background(by_camera[camera_id], config)
        (out / PREVIEW_DIR).mkdir(exist_ok=True)
        write_bytes_atomic(out / PREVIEW_DIR / f"{safe_file_stem(camera_id)}.png", row.image)
        return [row]

    arguments = {"shards": str(shards), "max_frames": config.max_frames, "mask_objects": config.mask_objects,
                 "dilate_px": config.dilate_px}
    return run_shard_job(out, cameras, process, options=options, command=COMMAND, arguments=arguments,
                         describe=lambda cam: f"camera {cam}")
