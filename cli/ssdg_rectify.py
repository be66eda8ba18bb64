"""``ssdg rectify SHARDS... BACKGROUNDS OUT``: sources seen from each background camera (Eq. 10-11)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import (
    guarded,
    height_mode_option,
    job_options,
    job_options_from,
    max_height_diff_option,
    report,
)
from sgv3d_data.pipeline.rectify import CONTENTS, RectifyConfig
from sgv3d_data.pipeline.rectify_step import rectify_shards


@click.command("rectify")
@click.argument("shards", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("backgrounds", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@height_mode_option
@max_height_diff_option
@click.option("--include-own-camera", is_flag=True, help="Also rectify each source into its own camera.")
@click.option("--image-format", type=click.Choice(["jpeg", "png"]), default=RectifyConfig().image_format,
              show_default=True, help="Rectified images as JPEG (quality 98, no chroma subsampling) or lossless PNG.")
@click.option("--content", type=click.Choice(CONTENTS), default=RectifyConfig().content, show_default=True,
              help="Store only the objects' pixels (what compose pastes) or the whole warped image.")
@job_options
@guarded(out="out", inputs=("shards", "backgrounds"))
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
    result, plan = rectify_shards(list(shards), backgrounds, out, config, options)
    summary = dict(result.summary, skipped_height=plan.skipped_height)
    if plan.skipped_height:
        summary["extra"] = f"{plan.skipped_height} pairs skipped (|H_bg - H_src| > {max_height_diff} m)"
    if not plan.pairs:
        summary["nothing_because"] = plan.why_empty(config)
    report(summary, result.exit_code, json_mode)
