"""``ssdg segment SHARDS OUT [--segmenter NAME]``: box-prompted instance masks."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import (
    device_option,
    guarded,
    job_options,
    job_options_from,
    report,
    segmenter_name,
    segmenter_option,
)
from sgv3d_data.pipeline.segment_step import segment_shards
from sgv3d_data.pipeline.segmenters import SegmenterError, SegmenterOptions, available_segmenters, create_segmenter


@click.command("segment")
@click.argument("shards", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@segmenter_option
@click.option("--backgrounds", type=click.Path(exists=True, file_okay=False, path_type=Path), default=None,
              help="Background shard set from `ssdg extract-bg` (needed by bgdiff) [default: none].")
@click.option("--sam-checkpoint", type=click.Path(path_type=Path), default=None,
              help="Local segment-anything checkpoint (vit_b / vit_l / vit_h; needed by sam) [default: none].")
@device_option
@job_options
@guarded(out="out", inputs=("shards", "backgrounds", "sam_checkpoint"))
def command(shards, out, segmenter, backgrounds, sam_checkpoint, device, **kwargs):
    """Segment every object of SHARDS with the chosen segmenter into the shard set OUT.

    Masks are clipped to each object's 2D box; where masks overlap the nearer object
    wins, so the stored instance mask is what is visible of each object.
    """
    options, json_mode = job_options_from(kwargs)
    name = segmenter_name(segmenter, backgrounds is not None)
    try:
        segmenter = create_segmenter(name, SegmenterOptions(sam_checkpoint=sam_checkpoint, device=device))
    except SegmenterError as err:
        raise click.BadParameter(f"{err} (available: {', '.join(available_segmenters())})",
                                 param_hint="--segmenter") from None
    result = segment_shards(shards, out, segmenter, options, backgrounds)
    report(result.summary, result.exit_code, json_mode)
