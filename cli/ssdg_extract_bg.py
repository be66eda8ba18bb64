"""``ssdg extract-bg SHARDS OUT``: one background per camera by temporal median."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import guarded, job_options, job_options_from, report
from sgv3d_data.pipeline.background import BackgroundConfig
from sgv3d_data.pipeline.background_step import extract_backgrounds


@click.command("extract-bg")
@click.argument("shards", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@click.option("--max-frames", type=click.IntRange(min=1), default=200, show_default=True,
              help="At most this many frames per camera, sampled evenly.")
@click.option("--mask-objects/--no-mask-objects", default=True, show_default=True,
              help="Leave pixels inside labelled or pseudo-labelled objects out of the median.")
@click.option("--dilate-px", type=click.IntRange(min=0), default=3, show_default=True,
              help="Grow object masks by this many pixels.")
@click.option("--mask-score", type=click.FloatRange(0.0, 1.0), default=0.0, show_default=True,
              help="Mask only objects scoring at least this (e.g. a teacher's detections below T_conf too, "
                   "from `sgv3d predict --format shards`).")
@click.option("--fill/--no-fill", default=True, show_default=True,
              help="Fill never-free pixels and shadows next to objects from the surrounding road.")
@click.option("--shadow-band", type=click.FloatRange(0.0, 0.5, max_open=True), default=0.03, show_default=True,
              help="Width of the shadow band around objects, as a fraction of the image width.")
@click.option("--foreground-iterations", type=click.IntRange(min=0), default=2, show_default=True,
              help="Rounds of masking the median with the frames' own foreground (0: the teacher's objects only, "
                   "as in the paper).")
@click.option("--busy-share", type=click.FloatRange(0.0, 1.0, min_open=True), default=0.25, show_default=True,
              help="Pixels foreground in at least this share of the frames get the road seen around them.")
@job_options
@guarded(out="out", inputs=("shards",))
def command(shards, out, max_frames, mask_objects, dilate_px, mask_score, fill, shadow_band, foreground_iterations,
            busy_share, **kwargs):
    """Extract the empty background of each camera in SHARDS into the shard set OUT.

    Each background is the per-pixel temporal median of up to --max-frames frames;
    with --mask-objects, pixels inside objects (projected 3D boxes, instance masks)
    are left out of their pixel's median, and with --fill, pixels never free and
    shadows next to objects are filled from the surrounding road. With
    --foreground-iterations, the median is masked again with each frame's own
    foreground (no teacher needed), and pixels busy in --busy-share of the frames
    take the frames that agree with the road around them. Previews go to
    OUT/_previews/<camera>.png (a folder that shard readers skip).
    """
    options, json_mode = job_options_from(kwargs)
    config = BackgroundConfig(max_frames=max_frames, mask_objects=mask_objects, dilate_px=dilate_px,
                              mask_score=mask_score, fill=fill, shadow_band=shadow_band,
                              foreground_iterations=foreground_iterations, busy_share=busy_share)
    result = extract_backgrounds(shards, out, config, options)
    report(result.summary, result.exit_code, json_mode)
