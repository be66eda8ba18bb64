"""``ssdg compose RECTIFIED BACKGROUNDS OUT``: paste rectified instances onto backgrounds (Eq. 13-15)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import (
    guarded,
    image_format_option,
    images_per_background_option,
    job_options,
    job_options_from,
    placement_option,
    report,
    shadow_option,
    seed_option,
    sources_per_image_option,
    t_iou_option,
)
from sgv3d_data.pipeline.compose import MAX_DENSITY, MAX_FEATHER_PX, MAX_STEP_ERROR_LIMIT_PX, ComposeConfig
from sgv3d_data.pipeline.completeness import skipped_counts
from sgv3d_data.pipeline.lighting import LIGHT_MODES
from sgv3d_data.pipeline.compose_step import compose_shards


@click.command("compose")
@click.argument("rectified", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("backgrounds", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@t_iou_option
@placement_option
@click.option("--density", type=click.FloatRange(0.0, MAX_DENSITY, min_open=True), default=ComposeConfig().density,
              show_default=True,
              help="With --placement traffic: objects per image relative to the road users per frame of the map.")
@click.option("--max-step-error", "max_step_error_px", type=click.FloatRange(0.0, MAX_STEP_ERROR_LIMIT_PX),
              default=ComposeConfig().max_step_error_px, show_default=True,
              help="With --placement traffic: the largest label-corner error (px) that moving an instance along "
                   "its ray toward a spot may leave (0: turns only, which are exact).")
@sources_per_image_option
@images_per_background_option
@click.option("--feather-px", type=click.IntRange(0, MAX_FEATHER_PX), default=0, show_default=True,
              help="Soft inner edge of pasted instances.")
@click.option("--light", type=click.Choice(LIGHT_MODES), default="placed", show_default=True,
              help="Scale pasted colours to the new camera's light: its road users' mean colour against the "
                   "source instances' (placed: those compose places on its traffic; match: all of a source "
                   "camera's); none: paste them unchanged, as the paper.")
@shadow_option
@click.option("--whole-instances/--allow-incomplete", default=True, show_default=True,
              help="Paste only whole instances: none cut by a source border inside the image, none without "
                   "its source occluder (--allow-incomplete: every accepted instance, as the paper).")
@image_format_option
@seed_option
@job_options
@guarded(out="out", inputs=("rectified", "backgrounds"))
def command(rectified, backgrounds, out, t_iou, placement, density, max_step_error_px, sources_per_image,
            images_per_background,
            feather_px, light, shadow, whole_instances, image_format, seed, **kwargs):
    """Compose images from the RECTIFIED instances of each camera in BACKGROUNDS; write OUT.

    With --placement traffic (the default) each image's objects stand on spots of the
    background's traffic map, as many and of the classes its own frames show (times
    --density), each a source instance of close range and viewing angle turned about
    the camera's vertical (labels stay exact), behind the scenery the map found in front
    of the traffic. Instances are accepted when their 2D IoU with every placed box is
    below --t-iou and their BEV footprint overlaps no placed object; with
    --whole-instances only those pasted whole are kept (counted in the summary); they
    are pasted far to near, after their sun shadows (--shadow cast) darken the ground.
    Rectified rows without objects are left out (counted in the summary).
    Deterministic from --seed and each image's index.
    """
    options, json_mode = job_options_from(kwargs, seed=seed)
    config = ComposeConfig(t_iou=t_iou, sources_per_image=sources_per_image,
                           images_per_background=images_per_background, feather_px=feather_px,
                           light=light, shadow=shadow, image_format=image_format, whole_instances=whole_instances,
                           placement=placement, density=density, max_step_error_px=max_step_error_px)
    result, plan = compose_shards(rectified, backgrounds, out, config, options)
    summary = dict(result.summary, sources_without_objects=plan.sources_without_objects)
    extra = [f"{plan.sources_without_objects} sources without objects left out"] if plan.sources_without_objects else []
    if summary.get("complete", True) and summary.get("set_rows", summary.get("rows", 0)):
        summary.update(skipped_counts(out))
        if summary["skipped_cut"] or summary["skipped_hole"]:
            extra.append(f"{summary['skipped_cut']} cut and {summary['skipped_hole']} occluded instances left out")
    if extra:
        summary["extra"] = ", ".join(extra)
    report(summary, result.exit_code, json_mode)
