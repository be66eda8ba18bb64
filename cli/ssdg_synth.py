"""``ssdg synth OUT``: render the synthetic roadside world (KITTI-with-denorm layout + truth)."""
from __future__ import annotations

import click

from sgv3d_cli.options import guarded, json_option, overwrite_option, quiet_option, report, seed_option
from sgv3d_data.synth import SynthConfig, TrafficConfig, generate


class ImageSize(click.ParamType):
    """``WIDTHxHEIGHT`` in pixels, e.g. ``960x540``."""

    name = "WxH"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            w, h = (int(v) for v in str(value).lower().split("x"))
        except ValueError:
            self.fail(f"{value!r} is not WIDTHxHEIGHT (e.g. 960x540)", param, ctx)
        if w < 16 or h < 16:
            self.fail(f"{value!r}: width and height must be at least 16", param, ctx)
        return w, h


@click.command("synth")
@click.argument("out", type=click.Path(file_okay=False))
@click.option("--scenes", type=click.IntRange(min=1), default=3, show_default=True, help="Scenes (fixed cameras).")
@click.option("--heldout-scenes", type=click.IntRange(min=0), default=1, show_default=True,
              help="Last scenes held out (other camera poses, looks and light): unlabeled + val splits.")
@click.option("--frames", type=click.IntRange(min=1), default=40, show_default=True, help="Frames per scene.")
@click.option("--size", type=ImageSize(), default="960x540", show_default=True, help="Image size WIDTHxHEIGHT.")
@seed_option
@click.option("--image-format", type=click.Choice(["jpeg", "png"]), default="jpeg", show_default=True,
              help="Frame encoding (instance masks and backgrounds are always PNG).")
@click.option("--frame-interval", type=click.FloatRange(min=0.05), default=1.0, show_default=True,
              help="Simulated seconds between frames.")
@click.option("--density", type=click.FloatRange(min=0.0), default=TrafficConfig().density, show_default=True,
              help="Traffic density factor.")
@click.option("--stopped-vehicle", type=click.FloatRange(0.0, 1.0), default=0.0, show_default=True,
              help="Park one vehicle in view of every scene for this fraction of its frames.")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Render scenes in this many processes (same output bytes).")
@overwrite_option
@quiet_option
@json_option
@guarded()
def command(out, scenes, heldout_scenes, frames, size, seed, image_format, frame_interval, density,
            stopped_vehicle, workers, overwrite, quiet, json_mode):
    """Render OUT: fixed roadside cameras watching traffic, with exact truth.

    Writes training/{image_2,calib,denorm,label_2}, ImageSets/{train,unlabeled,val}.txt and
    camera_ids.json (readable by `ssdg import OUT ... --format auto`), plus truth/ (instance
    masks, empty backgrounds, cameras and every road user's box and track id). The first
    SCENES - HELDOUT scenes form the train split; each held-out scene's first two thirds
    are unlabeled, the rest val. OUT appears only when complete.
    """
    if heldout_scenes > scenes:
        raise click.BadParameter(f"must not exceed --scenes ({scenes})", param_hint="--heldout-scenes")
    traffic = TrafficConfig(frame_interval_s=frame_interval, density=density, stopped_vehicle_fraction=stopped_vehicle)
    try:
        config = SynthConfig(scenes=scenes, heldout_scenes=heldout_scenes, frames=frames, width=size[0],
                             height=size[1], seed=seed, image_format=image_format, traffic=traffic)
    except ValueError as err:
        raise click.UsageError(str(err)) from None
    summary = generate(out, config, overwrite=overwrite, progress=not quiet, workers=workers)
    report(summary, 0, json_mode)
