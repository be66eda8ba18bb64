"""``ssdg preview``: one PNG per sample showing its stored labels, plus a contact sheet.

Each preview is the camera image with, drawn in the stored calibration: the
valid-mask shading (rectified borders), the instance-mask overlay, thin 2D boxes and
the projected 3D boxes coloured by class; next to it the BEV plot with the camera's
field of view; above both a title line (sample id, camera, kind, objects, height).
A person checks a data set by looking (STYLE item 15).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.imageio import decode_instance_mask, decode_rgb, decode_valid_mask
from sgv3d_data.jobs import RejectLog
from sgv3d_data.outdir import file_stem, staged_output_dir
from sgv3d_data.progress import Progress
from sgv3d_data.sample import Sample
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import REJECTED_NAME
from sgv3d_data.viz.bev import bev_plot
from sgv3d_data.viz.boxes import draw_boxes_2d, draw_boxes_3d
from sgv3d_data.viz.layout import contact_sheet, resize_to_height, side_by_side, with_title
from sgv3d_data.viz.masks import overlay_instance_mask, shade_invalid
from sgv3d_data.viz.png import save_png

CONTACT_SHEET_NAME = "contact_sheet.png"


def preview_title(sample: Sample) -> str:
    """``<id> | camera <cam> | <kind> | <n> objects | H 6.00 m``."""
    return (
        f"{sample.sample_id} | camera {sample.camera_id} | {sample.kind} | "
        f"{len(sample.objects)} objects | H {sample.camera_height:.2f} m"
    )


def render_preview(sample: Sample, *, max_height: int = 720, bev_range=((0.0, 102.4), (-51.2, 51.2))) -> np.ndarray:
    """The preview image (H', W', 3) uint8 RGB of one sample (see the module docstring).

    Drawing happens at the stored resolution, then the camera view is shrunk to at most
    ``max_height`` rows; the BEV plot (``bev_range`` = x and y ranges in G, metres) is
    rendered at that height. Scores are printed when any object has a score below 1.
    Raises DataError (GeometryError, ImageDecodeError) on a bad calibration or image.
    """
    camera = sample.camera
    image = decode_rgb(sample.image)
    if sample.valid_mask is not None:
        image = shade_invalid(image, decode_valid_mask(sample.valid_mask))
    if sample.instance_mask is not None:
        image = overlay_instance_mask(image, decode_instance_mask(sample.instance_mask))
    objects = sample.objects
    image = draw_boxes_2d(image, objects.box2d, objects.category, thickness=1)
    scores = objects.score if (objects.score < 1.0).any() else None
    image = draw_boxes_3d(image, camera, objects.boxes, objects.category, scores=scores, thickness=2)
    image = resize_to_height(image, min(max_height, image.shape[0]))
    (x_range, y_range) = bev_range
    bev = bev_plot(
        objects.boxes, objects.category, camera, x_range=x_range, y_range=y_range,
        px_per_m=image.shape[0] / (x_range[1] - x_range[0]),
    )
    return with_title(side_by_side([image, bev]), preview_title(sample))


def _selected_samples(shards: ShardSet, limit: int, sample_ids):
    """Samples to preview: those named in ``sample_ids`` (all must exist), else the first ``limit``."""
    if not sample_ids:
        for k, sample in enumerate(shards):
            if k >= limit:
                return
            yield sample
        return
    wanted = set(sample_ids)
    missing = wanted - {sid for sid, _, _ in shards.sample_index()}
    if missing:
        raise KeyError(f"sample ids not in {shards.path}: {sorted(missing)[:5]}")
    for sample in shards:
        if sample.sample_id in wanted:
            yield sample


def write_previews(
    shards_path,
    out_dir,
    *,
    limit: int = 16,
    sample_ids=None,
    overwrite: bool = False,
    progress: bool = True,
) -> dict:
    """Write ``OUT_DIR/<sample_id>.png`` per selected sample and ``OUT_DIR/contact_sheet.png``.

    Samples whose image or calibration cannot be drawn are listed in
    ``OUT_DIR/_rejected.jsonl`` (empty when none). Raises ShardSetError for an incomplete shard set,
    KeyError for unknown ``sample_ids``, OutputExistsError when ``out_dir`` exists and
    not ``overwrite``. Returns the summary ``{"command", "out", "items", "rows", "rejected"}``
    (``rows`` = previews written).
    """
    shards = ShardSet(shards_path)
    total = len(set(sample_ids)) if sample_ids else min(limit, len(shards))
    rejects = RejectLog()
    thumbs, names = [], []
    with (staged_output_dir(out_dir, overwrite=overwrite, command="ssdg preview") as tmp,
          Progress(total, "ssdg preview", progress) as bar):
        for sample in _selected_samples(shards, limit, sample_ids):
            try:
                path = Path(tmp) / f"{file_stem(sample.sample_id)}.png"
                preview = render_preview(sample)
            except DataError as err:
                rejects.add(sample.sample_id, str(shards.path), f"{type(err).__name__}: {err}")
            else:
                save_png(path, preview)
                thumbs.append(resize_to_height(preview, min(preview.shape[0], 360)))
                names.append(sample.sample_id)
            bar.update()
        if thumbs:
            save_png(Path(tmp) / CONTACT_SHEET_NAME, contact_sheet(thumbs, cols=4, labels=names))
        rejects.write(Path(tmp) / REJECTED_NAME)
    return {
        "command": "ssdg preview",
        "out": str(out_dir),
        "items": total,
        "rows": len(names),
        "rejected": len(rejects),
    }
