"""``ssdg rectify SHARDS... BACKGROUNDS OUT``: sources seen from each background camera (Eq. 10-11)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import fail_on_existing_output, job_options, job_options_from, report
from sgv3d_data.errors import DataError
from sgv3d_data.pipeline.rectify import CONTENTS, HEIGHT_MODES, RectifyConfig
from sgv3d_data.pipeline.rectify_step import rectify_shards


@click.command("rectify")
@click.argument("shards", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("backgrounds", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@click.option("--height-mode", type=click.Choice(HEIGHT_MODES), default="shift", show_default=True,
              help="shift: z += H_bg - H_src (Eq. 11, gated by --max-height-diff); ray: slide each object along "
                   "its viewing ray onto the new ground (every source usable).")
@click.option("--max-height-diff", type=click.FloatRange(min=0.0), default=0.3, show_default=True,
              help="Shift mode: skip sources whose camera height differs from the target's by more (m).")
@click.option("--include-own-camera", is_flag=True, help="Also rectify each source into its own camera.")
@click.option("--image-format", type=click.Choice(["jpeg", "png"]), default="jpeg", show_default=True,
              help="Rectified images as JPEG (quality 98) or lossless PNG (slower).")
@click.option("--content", type=click.Choice(CONTENTS), default="instances", show_default=True,
              help="Store only the objects' pixels (what compose pastes) or the whole warped image.")
@job_options
@fail_on_existing_output
def command(shards, backgrounds, out, height_mode, max_height_diff, include_own_camera, image_format, content,
            **kwargs):
    """Rectify every row of the shard sets SHARDS into every camera of BACKGROUNDS; write OUT.

    Images warp with dst_pix_from_src_pix = K_bg R_bg R_src^T K_src^-1. With
    --height-mode shift objects keep x, y and get z += H_bg - H_src; with ray they
    move along their viewing ray to stand on the new ground (x, y scaled by
    (H_bg - z_b) / (H_src - z_b)) and their pixels shrink or grow to match.
    Objects out of view are dropped.
    """
    options, json_mode = job_options_from(kwargs)
    config = RectifyConfig(height_mode=height_mode, max_height_diff=max_height_diff,
                           include_own_camera=include_own_camera, image_format=image_format, content=content)
    try:
        result, plan = rectify_shards(list(shards), backgrounds, out, config, options)
    except DataError as err:
        raise click.UsageError(str(err)) from None
    summary = dict(result.summary, skipped_height=plan.skipped_height)
    if plan.skipped_height:
        summary["extra"] = f"{plan.skipped_height} pairs skipped (|H_bg - H_src| > {max_height_diff} m)"
    report(summary, result.exit_code, json_mode)
