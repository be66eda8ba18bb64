"""``sgv3d predict MODEL VIDEO|FRAME_DIR OUT --calib CALIB.json``: watch a detector on a calibrated camera.

The frames are sampled as ``ssdg import-video`` samples them (:func:`sgv3d_data.video.sample_times`;
by default every frame) and go, in order, through the model (checkpoint or ONNX, as for
shard sets). Layout of ``OUT``::

    OUT/<camera_id>_<ms>.txt   KITTI label lines with a score column (as `sgv3d predict` on shards;
                               the ids are import-video's, so a shard set of the same frames lines up)
    OUT/predictions.mp4        the annotated video (or --video PATH): 3D boxes with class and
                               score over each frame, colour by class, and a bird's-eye-view
                               inset (top right) of the same boxes on the model's BEV grid

Frames are decoded one after the other (never all in memory). The video is written under
a temporary name and renamed when complete; a Ctrl-C removes it, and a rerun redoes the
run (it is one sequential pass).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sgv3d_cli.predictions import load_model, predicted_objects
from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.calibration.file import read_calibration
from sgv3d_data.errors import DataError
from sgv3d_data.export_kitti import label_texts
from sgv3d_data.jobs import OutputExistsError, prepare_output_dir
from sgv3d_data.progress import Progress
from sgv3d_data.sample import Sample
from sgv3d_data.video import CODECS, open_source, sample_times, video_writer
from sgv3d_data.viz.palette import category_color
from sgv3d_det.draw import draw, draw_bev
from sgv3d_det.predict import predict_image

COMMAND = "sgv3d predict"
VIDEO_NAME = "predictions.mp4"
INSET_SHARE = 0.4  # BEV inset height as a share of the frame height


@dataclass(frozen=True)
class VideoPredictConfig:
    """What ``sgv3d predict`` on a video computes.

    Attributes:
        model: a training checkpoint or an ONNX file of ``sgv3d export-onnx``.
        calib: the camera's calibration file (``ssdg calibrate``).
        every_s: seconds between predicted frames (None: every frame).
        max_frames: at most this many frames, spread over the video (None: no limit).
        folder_fps: frame rate of a frame folder.
        camera_id: id of the frames (None: the video's name).
        score_threshold: drop boxes below this score (None: the model's own).
        fine_classes: KITTI types as canonical fine names instead of Car/Pedestrian/Cyclist.
        device: torch device of a checkpoint (None: CUDA when available, else CPU).
        video: path of the annotated video (None: ``OUT/predictions.mp4``).
    """

    model: str
    calib: str
    every_s: float | None = None
    max_frames: int | None = None
    folder_fps: float = 1.0
    camera_id: str | None = None
    score_threshold: float | None = None
    fine_classes: bool = False
    device: str | None = None
    video: str | None = None


def annotate(image: np.ndarray, sample: Sample, grid) -> np.ndarray:
    """(H, W, 3) RGB frame with its predicted boxes (class, score; colour by class) and a BEV inset."""
    objects = sample.objects
    picture = image
    bev_sets = []
    for category in sorted(set(objects.category)):
        keep = [i for i, c in enumerate(objects.category) if c == category]
        colour = category_color(category)
        picture = draw(picture, objects.boxes[keep], sample.K, sample.cam_from_ground,
                       labels=[category] * len(keep), scores=objects.score[keep], colour=colour)
        bev_sets.append((objects.boxes[keep], colour))
    bev = draw_bev(grid, bev_sets)
    h = max(16, int(image.shape[0] * INSET_SHARE))
    w = min(image.shape[1], max(16, int(round(bev.shape[1] * h / bev.shape[0]))))
    inset = cv2.resize(bev, (w, h), interpolation=cv2.INTER_AREA)
    out = np.ascontiguousarray(picture.copy())
    out[:h, -w:] = inset
    cv2.rectangle(out, (out.shape[1] - w, 0), (out.shape[1] - 1, h - 1), (255, 255, 255), 1)
    return out


def predict_video(video: Path, out: Path, config: VideoPredictConfig, *, overwrite: bool = False,
                  progress: bool = True) -> dict:
    """Predict the sampled frames of ``video`` into ``out`` (layout in the module docstring); returns the summary.

    Raises VideoError / CalibrationFileError / DataError (size mismatch) naming the file,
    CheckpointError / OnnxModelError for the model, OutputExistsError for an output that
    holds something else and not ``overwrite``.
    """
    video, out = Path(video), Path(out)
    source = open_source(video, config.folder_fps)
    camera = read_calibration(Path(config.calib)).camera
    if (camera.width, camera.height) != (source.width, source.height):
        raise DataError(f"{config.calib}: calibration is for {camera.width}x{camera.height} images, "
                        f"{video} has {source.width}x{source.height} frames")
    model = load_model(config.model, config.device)
    frames = sample_times(source, config.every_s or 1.0 / source.fps, config.max_frames)
    fingerprint = {"command": COMMAND, "video": str(video.resolve()), "model": str(Path(config.model).resolve()),
                   "calib": str(Path(config.calib).resolve())}
    video_path = Path(config.video) if config.video else out / VIDEO_NAME
    if video_path.suffix[1:].lower() not in CODECS:
        raise DataError(f"{video_path}: the annotated video is written as {' or '.join('.' + c for c in CODECS)}")
    if config.video and video_path.exists() and not overwrite:
        raise OutputExistsError(f"{video_path} exists; pass --overwrite to replace it")
    prepare_output_dir(out, overwrite=overwrite, fingerprint=fingerprint)
    step_s = frames[1].time_s - frames[0].time_s if len(frames) > 1 else 1.0
    camera_id = config.camera_id or video.stem
    boxes = 0
    with video_writer(video_path, 1.0 / step_s, (source.width, source.height)) as writer, \
            Progress(len(frames), COMMAND, progress) as bar:
        times = {f.index: f.time_s for f in frames}
        for index, image in source.frames([f.index for f in frames]):
            prediction = predict_image(model, image, camera.K, camera.cam_from_ground, config.score_threshold)
            sample = Sample(sample_id=f"{camera_id}_{round(times[index] * 1000):09d}", camera_id=camera_id,
                            kind="pseudo", image=b"", image_format="jpeg", width=camera.width,
                            height=camera.height, K=camera.K, cam_from_ground=camera.cam_from_ground,
                            objects=predicted_objects(prediction, camera))
            fine, evaluated = label_texts(sample, camera, scores=True)
            write_text_atomic(out / f"{sample.sample_id}.txt", fine if config.fine_classes else evaluated)
            writer.write(cv2.cvtColor(annotate(image, sample, model.bev), cv2.COLOR_RGB2BGR))
            boxes += len(prediction.boxes)
            bar.update()
    return {"command": COMMAND, "out": str(out), "items": len(frames), "rows": len(frames), "rejected": 0,
            "boxes": boxes, "video": str(video_path), "extra": f"{boxes} boxes, video {video_path}"}
