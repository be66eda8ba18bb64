"""``ssdg synth-camera WORLD OUT``: a synthetic world's new camera as a user's video, control points and focal."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import guarded, overwrite_option
from sgv3d_data.synth.own_camera import CODECS, write_own_camera


@click.command("synth-camera")
@click.argument("world", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(file_okay=False, path_type=Path))
@click.option("--format", "video_format", type=click.Choice(sorted(CODECS)), default="mp4", show_default=True,
              help="Video container: mp4 (MPEG-4) or avi (MJPG).")
@overwrite_option
@guarded(out="out", inputs=("world",))
def command(world, out, video_format, overwrite):
    """Write the new (last) camera of the `ssdg synth` world WORLD as a user of a real camera has it.

    OUT gets camera.mp4 (its frames as a video), points.csv (eight road control points,
    u,v,x,y, in a local survey frame), focal.txt (fx,fy in pixels) and K.txt, all from the
    world's truth: the inputs of `ssdg calibrate` and `ssdg import-video` for trying them.
    """
    own = write_own_camera(world, out, video_format, overwrite=overwrite)
    click.echo(f"ssdg synth-camera: {own.frames} frames -> {own.video}; 8 control points -> {own.points}; "
               f"true camera height {own.height_m:.3f} m")
