"""``ssdg rectify SHARDS... BACKGROUNDS OUT``: sources seen from each background camera (Eq. 10-11)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import (
    guarded,
    image_format_option,
    job_options,
    job_options_from,
    max_height_diff_option,
    report,
)
from sgv3d_data.pipeline.rectify import RectifyConfig
from sgv3d_data.pipeline.rectify_step import rectify_shards


@click.command("rectify")
@click.argument("shards", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("backgrounds", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@max_height_diff_option
@click.option("--include-own-camera", is_flag=True, help="Also rectify each source into its own camera.")
@image_format_option
@job_options
@guarded(out="out", inputs=("shards", "backgrounds"))
def command(shards, backgrounds, out, max_height_diff, include_own_camera, image_format, **kwargs):
    """Rectify every row of the shard sets SHARDS into every camera of BACKGROUNDS; write OUT.

    Images warp with dst_pix_from_src_pix = K_bg R_bg R_src^T K_src^-1, objects keep
    x, y and get z += H_bg - H_src; objects out of view are dropped.
    """
    options, json_mode = job_options_from(kwargs)
    config = RectifyConfig(max_height_diff=max_height_diff, include_own_camera=include_own_camera,
                           image_format=image_format)
    result, plan = rectify_shards(list(shards), backgrounds, out, config, options)
    summary = dict(result.summary, skipped_height=plan.skipped_height)
    if plan.skipped_height:
        summary["extra"] = f"{plan.skipped_height} pairs skipped (|H_bg - H_src| > {max_height_diff} m)"
    if not plan.pairs:
        summary["nothing_because"] = plan.why_empty(config)
    report(summary, result.exit_code, json_mode)
