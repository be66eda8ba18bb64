"""``ssdg extract-bg``: one ``kind=background`` row per camera from a shard set of frames.

Work item = one camera with its frame locations (:class:`CameraFrames`). Its frames
(sorted by sample id) are sampled evenly, decoded once into a
:class:`~sgv3d_data.pipeline.background.FrameStack` with each frame's object mask and
shadow band, reduced by the (masked) temporal median, masked again with the frames' own foreground
(:mod:`~sgv3d_data.pipeline.background_foreground`), and its ghosts (never-free pixels,
shadows of standing objects) filled by
:func:`~sgv3d_data.pipeline.background_fill.fill_ghosts`. The mean colour of the frames'
road users against it goes to the provenance (``foreground_rgb``, the new camera's light
for ``ssdg compose``, :mod:`~sgv3d_data.pipeline.lighting`). A PNG of each background goes
to ``OUT/_previews/<camera>.png``. The same frames, against the finished background,
build the camera's traffic map (:mod:`~sgv3d_data.pipeline.traffic_map`), written to
``OUT/_traffic/<camera>.npz`` with its picture ``OUT/_previews/<camera>_traffic.png``.
"""
from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.atomic import write_bytes_atomic
from sgv3d_data.imageio import encode_rgb
from sgv3d_data.errors import DataError, Rejected
from sgv3d_data.jobs import JobOptions, JobResult, ItemContext, run_shard_job
from sgv3d_data.outdir import file_stem
from sgv3d_data.pipeline.background import (
    BackgroundConfig,
    BackgroundEstimate,
    FrameStack,
    evenly_sampled,
    temporal_median,
)
from sgv3d_data.pipeline.background_fill import fill_ghosts
from sgv3d_data.pipeline.background_foreground import refine_with_foreground
from sgv3d_data.pipeline.lighting import foreground_colour
from sgv3d_data.pipeline.masks import hull_masks
from sgv3d_data.pipeline.traffic_map import (
    GROUPS,
    TrafficAccumulator,
    TrafficMap,
    save_traffic_map,
    traffic_map_path,
    traffic_picture,
)
from sgv3d_data.pipeline.rows import (
    RowLocation,
    decoded_image,
    decoded_instance_mask,
    decoded_valid_mask,
    read_row,
    row_index,
)
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.shards.reader import ShardSet

COMMAND = "ssdg extract-bg"
#: Preview PNGs live here inside OUT: shard readers (pyarrow, DuckDB, HF datasets) skip "_" folders.
PREVIEW_DIR = "_previews"


def object_pixels(sample: Sample, dilate_px: int, min_score: float = 0.0) -> np.ndarray:
    """(H, W) bool pixels of ``sample`` not to use for its background.

    The union of the projected-cuboid hulls of its objects scoring at least ``min_score``,
    their pixels in its instance mask (when stored) and its invalid (rectified-border)
    pixels, grown by ``dilate_px``.
    """
    h, w = sample.height, sample.width
    chosen = np.flatnonzero(np.asarray(sample.objects.score) >= min_score)
    boxes = np.asarray(sample.objects.boxes).reshape(-1, 7)[chosen]
    mask = hull_masks(sample.camera, boxes).any(axis=0) if len(boxes) else np.zeros((h, w), bool)
    instance = decoded_instance_mask(sample)
    if instance is not None:
        mask |= np.isin(instance, chosen + 1)
    mask |= ~decoded_valid_mask(sample)
    if dilate_px > 0 and mask.any():
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate_px + 1, 2 * dilate_px + 1))
        mask = cv2.dilate(mask.astype(np.uint8), kernel) > 0
    return mask


def shadow_band(mask: np.ndarray, width_px: int) -> np.ndarray:
    """(H, W) bool pixels within ``width_px`` (Euclidean) of ``mask`` (H, W) bool, outside it."""
    if width_px <= 0 or not mask.any():
        return np.zeros_like(mask)
    dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 5)  # distance to the nearest mask pixel
    return (dist <= width_px) & ~mask


def map_background(median: BackgroundEstimate, background: np.ndarray, refined: bool, fill: bool) -> np.ndarray:
    """(H, W, 3) uint8 background the traffic map's foreground is taken against: the plain median's.

    ``median`` is the first temporal median, ``background`` the finished one; with the
    foreground rounds (``refined``) the map uses the median before them (filled like the
    background when ``fill``). Those rounds put the road under a queue that stands in most
    frames, against which the stopped cars are foreground in most frames. On the
    synthetic world (``docs/ssdg.md``, the new camera) the map against the masked
    background lost lanes (489 busy vehicle cells against 651), and traffic placement put
    70.2 % of the objects on the traffic area and 47.0 % of the vehicles with their lane,
    against 94.4 % and 93.7 % with the map of the plain median.
    """
    if not refined:
        return background
    return fill_ghosts(median).image if fill else median.image


def camera_background(frames: list[RowLocation], config: BackgroundConfig) -> tuple[Sample, TrafficMap | None]:
    """The background row of one camera's frames and its traffic map (None when not configured).

    With ``config.fill`` (and masks), never-free pixels and shadows next to objects are
    filled from the surrounding road; the filled share goes to the provenance. The
    traffic map is built from the same frames against the plain median (:func:`map_background`).
    """
    chosen = [frames[i] for i in evenly_sampled(len(frames), config.max_frames)]
    first = read_row(chosen[0])
    h, w = first.height, first.width
    for loc in chosen:
        if (loc.width, loc.height) != (w, h):
            raise Rejected(loc.sample_id, f"frame is {loc.width}x{loc.height} but camera {first.camera_id!r} "
                           f"frame {first.sample_id!r} is {w}x{h}")
    fill = config.mask_objects and config.fill
    band_px = config.shadow_band_px(w) if fill else 0
    objects = []
    with FrameStack(len(chosen), h, w, with_masks=config.mask_objects or config.foreground_iterations > 0) as stack:
        for t, loc in enumerate(chosen):
            sample = read_row(loc)
            try:
                image = decoded_image(sample)
                mask = object_pixels(sample, config.dilate_px, config.mask_score) if config.mask_objects else None
            except DataError as err:
                raise Rejected(loc.sample_id, str(err)) from None
            stack.put(t, image, mask, shadow_band(mask, band_px) if band_px else None)
            objects.append(sample.objects)
        estimate = temporal_median(stack, use_masks=config.mask_objects, band_bytes=config.band_bytes)
        median = estimate
        refined = None
        if config.foreground_iterations:
            refined = refine_with_foreground(stack, estimate, config.foreground_iterations, config.busy_share,
                                             config.band_bytes)
            estimate = refined.estimate
        filled = fill_ghosts(estimate) if fill else None
        background = estimate.image if filled is None else filled.image
        colour_total, colour_pixels = foreground_colour(stack, background)
        tmap = None
        if config.traffic_map is not None:
            traffic = TrafficAccumulator(first.camera_id, first.camera, config.traffic_map)
            against = map_background(median, background, refined is not None, fill)
            for t, boxes in enumerate(objects):
                image, _ = stack.frame(t)
                known = hull_masks(first.camera, boxes.boxes).any(axis=0) if len(boxes) else None
                traffic.add(image, against, boxes, known)
            tmap = traffic.finish()
    row = Sample(
        sample_id=f"background@{first.camera_id}",
        camera_id=first.camera_id,
        kind="background",
        image=encode_rgb(background, "png"),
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
            "mask_score": config.mask_score,
            "fill": fill,
            "shadow_band_px": band_px,
            "never_free_fraction": estimate.never_free_fraction,
            "filled_fraction": 0.0 if filled is None else filled.filled_fraction,
            "loose_median_fraction": 0.0 if filled is None else float(filled.from_loose.mean()),
            "foreground_iterations": config.foreground_iterations,
            "busy_share": config.busy_share,
            "busy_fraction": 0.0 if refined is None else float(refined.busy.mean()),
            "foreground_rgb": (colour_total / colour_pixels).tolist() if colour_pixels else None,
            "foreground_pixels": colour_pixels,
            "traffic_map": None if tmap is None else {
                "file": traffic_map_path("", first.camera_id).as_posix(), "sha256": tmap.sha256, **tmap.provenance,
                "per_frame": dict(zip(GROUPS, tmap.per_frame.round(3).tolist()))},
        },
    )
    return row, tmap


@dataclass(frozen=True)
class CameraFrames:
    """One work item: a camera and its frames, sorted by sample id."""

    camera_id: str
    frames: tuple[RowLocation, ...]


@dataclass(frozen=True)
class BackgroundWork:
    """The per-item work of ``ssdg extract-bg``: one camera's background row and preview PNG."""

    config: BackgroundConfig
    out: Path

    def __call__(self, item: CameraFrames, ctx: ItemContext) -> list[Sample]:
        row, tmap = camera_background(list(item.frames), self.config)
        preview = Path(self.out) / PREVIEW_DIR
        preview.mkdir(exist_ok=True)
        write_bytes_atomic(preview / f"{file_stem(item.camera_id)}.png", row.image)
        if tmap is not None:
            save_traffic_map(traffic_map_path(self.out, item.camera_id), tmap)
            picture = traffic_picture(tmap, decoded_image(row), row.camera)
            write_bytes_atomic(preview / f"{file_stem(item.camera_id)}_traffic.png", encode_rgb(picture, "png"))
        return [row]

    def describe(self, item: CameraFrames) -> str:
        return f"camera {item.camera_id}"


def extract_backgrounds(shards, out, config: BackgroundConfig, options: JobOptions) -> JobResult:
    """Write one background row per camera of ``shards`` to the shard set ``out``.

    Also writes ``out/_previews/<camera>.png``. Returns the job's result.
    """
    by_camera: dict[str, list[RowLocation]] = defaultdict(list)
    for loc in row_index(ShardSet(shards)):
        by_camera[loc.camera_id].append(loc)
    items = [CameraFrames(cam, tuple(sorted(by_camera[cam], key=lambda loc: loc.sample_id)))
             for cam in sorted(by_camera)]
    work = BackgroundWork(config, Path(out))
    arguments = {"shards": str(shards), "max_frames": config.max_frames, "mask_objects": config.mask_objects,
                 "dilate_px": config.dilate_px, "mask_score": config.mask_score, "fill": config.fill,
                 "shadow_band": config.shadow_band, "foreground_iterations": config.foreground_iterations,
                 "busy_share": config.busy_share, "traffic_map": config.traffic_map is not None}
    return run_shard_job(out, items, work, options=options, command=COMMAND, arguments=arguments,
                         describe=work.describe)
