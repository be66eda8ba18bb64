"""``ssdg import-video VIDEO OUT --calib CALIB.json``: a calibrated camera's video into unlabelled shards."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import guarded, job_options, job_options_from, report
from sgv3d_data.import_video import ImportVideoConfig, import_video
from sgv3d_data.video import VideoError


@click.command("import-video")
@click.argument("video", type=click.Path(exists=True, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@click.option("--calib", type=click.Path(exists=True, dir_okay=False, path_type=Path), required=True,
              help="Calibration file of the camera (written by `ssdg calibrate`).")
@click.option("--every", "every_s", type=click.FloatRange(min=0, min_open=True), default=10.0, show_default=True,
              metavar="SECONDS", help="Seconds between sampled frames.")
@click.option("--max-frames", type=click.IntRange(min=1), default=None,
              help="At most this many frames, spread over the whole video [default: no limit].")
@click.option("--fps", "folder_fps", type=click.FloatRange(min=0, min_open=True), default=1.0, show_default=True,
              help="Frame rate of a frame folder (a video's own rate is used for a video).")
@click.option("--camera-id", default=None, help="Camera id of the rows [default: the video's name].")
@click.option("--split", default="unlabeled", show_default=True, help="Split of the rows.")
@click.option("--image-format", type=click.Choice(["jpeg", "png"]), default="jpeg", show_default=True,
              help="Encoding of the stored frames (jpeg: quality 95).")
@job_options
@guarded(out="out", inputs=("video", "calib"), input_errors=(VideoError,))
def command(video, out, calib, every_s, max_frames, folder_fps, camera_id, split, image_format, **kwargs):
    """Sample the frames of VIDEO (a video file or a folder of frames) into the unlabelled shard set OUT.

    Frames are taken every --every seconds; with --max-frames they are spread over the
    whole video, so traffic lights cycle and queues move between them. Each row holds the
    camera of --calib and, in its provenance, the frame's index and time (time_s). A frame
    that cannot be decoded is listed in OUT/_rejected.jsonl (exit 1); an unreadable or
    empty video, or a calibration of another image size, stops with exit 2.
    """
    options, json_mode = job_options_from(kwargs)
    config = ImportVideoConfig(calib=str(calib), every_s=every_s, max_frames=max_frames, folder_fps=folder_fps,
                               camera_id=camera_id, split=split, image_format=image_format)
    result = import_video(video, out, config, options)
    report(result.summary, result.exit_code, json_mode)
