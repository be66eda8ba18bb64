"""``sgv3d predict MODEL SHARDS|VIDEO|FRAME_DIR OUT``: detect objects, write KITTI labels or a shard
set; on a video or frame folder (with ``--calib``) also an annotated MP4."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import device_option, guarded, job_options, job_options_from, report
from sgv3d_cli.predict_video import VideoPredictConfig, predict_video
from sgv3d_cli.predictions import FORMATS, PredictConfig, predict_rows
from sgv3d_data.calibration.file import CalibrationFileError
from sgv3d_data.video import VideoError, is_frame_source
from sgv3d_det.export.extra import OnnxUnavailable
from sgv3d_det.export.onnx_detector import OnnxModelError
from sgv3d_det.train.checkpoint import CheckpointError


@click.command("predict")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.argument("shards", metavar="SHARDS|VIDEO", type=click.Path(exists=True))
@click.argument("out", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="kitti", show_default=True,
              help="kitti: OUT/<sample_id>.txt with a score column; shards: a shard set of predicted rows.")
@click.option("--viz", is_flag=True, help="Also write OUT/viz/<id>.png (boxes on the image) and <id>_bev.png.")
@click.option("--score-threshold", type=click.FloatRange(0, 1), default=None,
              help="Keep boxes with a score above this [default: the model's, 0.1 for the presets].")
@click.option("--fine-classes", is_flag=True, help="KITTI types as canonical fine names (car, van, ...).")
@click.option("--calib", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Video / frame folder input: the camera's calibration file (`ssdg calibrate`) [default: none].")
@click.option("--every", "every_s", type=click.FloatRange(min=0, min_open=True), default=None, metavar="SECONDS",
              help="Video input: seconds between predicted frames [default: every frame].")
@click.option("--max-frames", type=click.IntRange(min=1), default=None,
              help="Video input: at most this many frames, spread over the video [default: no limit].")
@click.option("--fps", "folder_fps", type=click.FloatRange(min=0, min_open=True), default=1.0, show_default=True,
              help="Frame-folder input: its frame rate.")
@click.option("--video", "video_out", type=click.Path(dir_okay=False), default=None,
              help="Video input: where the annotated video goes (.mp4 or .avi) [default: OUT/predictions.mp4].")
@device_option
@job_options
@guarded(out="out", inputs=("model", "shards", "calib"),
         input_errors=(CheckpointError, OnnxModelError, VideoError, CalibrationFileError))
def command(model, shards, out, fmt, viz, score_threshold, fine_classes, calib, every_s, max_frames, folder_fps,
            video_out, device, **kwargs):
    """Predict 3D boxes for every row of SHARDS, or every frame of a VIDEO, with MODEL into OUT.

    MODEL is a training checkpoint (RUN/checkpoints/last.pt) or an ONNX file written by
    `sgv3d export-onnx` (run with onnxruntime; needs `pip install 'sgv3d[onnx]'`). Rows
    that cannot be predicted are listed in OUT/_rejected.jsonl (exit 1); an interrupted
    run resumes when rerun with the same arguments.

    A video file or a folder of frames (anything but a shard set) needs --calib: OUT gets
    one KITTI label file per frame and predictions.mp4, the frames with their 3D boxes
    (class and score) and a bird's-eye-view inset.
    """
    if is_frame_source(Path(shards)):
        if calib is None:
            raise click.UsageError(f"{shards} is not a shard set; a video or frame folder needs --calib CALIB.json")
        if fmt != "kitti" or viz:
            raise click.UsageError("a video input writes KITTI labels and an annotated video: "
                                   "--format shards and --viz are for shard sets")
        options, json_mode = job_options_from(kwargs)
        config = VideoPredictConfig(model=str(model), calib=str(calib), every_s=every_s, max_frames=max_frames,
                                    folder_fps=folder_fps, score_threshold=score_threshold,
                                    fine_classes=fine_classes, device=device, video=video_out)
        try:
            summary = predict_video(Path(shards), Path(out), config, overwrite=options.overwrite,
                                    progress=options.progress)
        except OnnxUnavailable as err:
            raise click.UsageError(str(err)) from None
        report(summary, 0, json_mode)
    if calib is not None or video_out is not None:
        raise click.UsageError("--calib and --video are for a video or frame-folder input")
    options, json_mode = job_options_from(kwargs)
    config = PredictConfig(model=str(model), format=fmt, score_threshold=score_threshold, fine_classes=fine_classes,
                           viz=viz, device=device)
    try:
        result, boxes = predict_rows(Path(shards), Path(out), config, options)
    except OnnxUnavailable as err:
        raise click.UsageError(str(err)) from None
    summary = dict(result.summary, format=fmt, boxes=boxes)
    if boxes is not None:
        summary["extra"] = f"{boxes} boxes"
    report(summary, result.exit_code, json_mode)
