"""``ssdg compose RECTIFIED BACKGROUNDS OUT``: paste rectified instances onto backgrounds (Eq. 13-15)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import fail_on_existing_output, job_options, job_options_from, report
from sgv3d_data.errors import DataError
from sgv3d_data.pipeline.compose import MAX_FEATHER_PX, ComposeConfig
from sgv3d_data.pipeline.compose_step import compose_shards


@click.command("compose")
@click.argument("rectified", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("backgrounds", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@click.option("--t-iou", type=click.FloatRange(0.0, 1.0, min_open=True), default=0.25, show_default=True,
              help="Accept an instance only when its 2D IoU with every placed box is below this.")
@click.option("--sources-per-image", type=click.IntRange(min=1), default=3, show_default=True,
              help="Rectified sources drawn per image (N_s).")
@click.option("--images-per-background", type=click.IntRange(min=1), default=None,
              help="Images per background camera [default: one per N_s sources].")
@click.option("--feather-px", type=click.IntRange(0, MAX_FEATHER_PX), default=0, show_default=True,
              help="Soft inner edge of pasted instances.")
@click.option("--harmonise", is_flag=True, help="Match each source's colour histogram to the background.")
@click.option("--image-format", type=click.Choice(["png", "jpeg"]), default="png", show_default=True)
@job_options
@fail_on_existing_output
def command(rectified, backgrounds, out, t_iou, sources_per_image, images_per_background, feather_px, harmonise,
            image_format, **kwargs):
    """Compose images from the RECTIFIED instances of each camera in BACKGROUNDS; write OUT.

    Instances are accepted when their 2D IoU with every placed box is below --t-iou
    and their BEV footprint overlaps no placed object; they are pasted far to near.
    Rectified rows without objects are left out (counted in the summary).
    Deterministic from --seed and each image's index.
    """
    options, json_mode = job_options_from(kwargs)
    config = ComposeConfig(t_iou=t_iou, sources_per_image=sources_per_image,
                           images_per_background=images_per_background, feather_px=feather_px,
                           harmonise=harmonise, image_format=image_format)
    try:
        result, plan = compose_shards(rectified, backgrounds, out, config, options)
    except DataError as err:
        raise click.UsageError(str(err)) from None
    summary = dict(result.summary, sources_without_objects=plan.sources_without_objects)
    if plan.sources_without_objects:
        summary["extra"] = f"{plan.sources_without_objects} sources without objects left out"
    report(summary, result.exit_code, json_mode)
