"""``ssdg import-video``: frames of one fixed camera (video or frame folder) -> an unlabelled shard set.

Work item = one sampled frame (:func:`sgv3d_data.video.sample_times`); the shared job
runner (``sgv3d_data.jobs``) gives progress, resume of an interrupted run, workers and
``_rejected.jsonl`` (a frame that cannot be decoded). Every row carries the camera of
the calibration file (``ssdg calibrate``) and, in its provenance, the frame's index and
time in the video (``frame_index``, ``time_s``). Sample ids are
``<camera_id>_<time in ms, 9 digits>``, so they sort by time.
"""
from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path

from sgv3d_data.calibration.file import read_calibration
from sgv3d_data.errors import DataError
from sgv3d_data.imageio import encode_rgb
from sgv3d_data.jobs import ItemContext, JobOptions, JobResult, Rejected, run_shard_job
from sgv3d_data.sample import Sample
from sgv3d_data.video import FrameSource, FrameTime, VideoError, open_source, sample_times

COMMAND = "ssdg import-video"


@dataclass(frozen=True)
class ImportVideoConfig:
    """What ``ssdg import-video`` samples and how it stores it.

    Attributes:
        calib: the calibration file of the camera (``ssdg calibrate``).
        every_s: seconds between sampled frames.
        max_frames: at most this many frames, spread over the whole video (None: no limit).
        folder_fps: frames per second of a frame folder (a video's own rate is used otherwise).
        camera_id: the rows' camera id (None: the video's or folder's name).
        split: the rows' split.
        image_format: ``jpeg`` (quality 95) or ``png`` (lossless) for the stored frames.
    """

    calib: str
    every_s: float = 10.0
    max_frames: int | None = None
    folder_fps: float = 1.0
    camera_id: str | None = None
    split: str = "unlabeled"
    image_format: str = "jpeg"

    def __post_init__(self):
        if not self.every_s > 0 or not self.folder_fps > 0:
            raise ValueError("every_s and folder_fps must be > 0")
        if self.max_frames is not None and self.max_frames < 1:
            raise ValueError(f"max_frames must be at least 1, got {self.max_frames}")
        if self.image_format not in ("jpeg", "png"):
            raise ValueError(f"image_format must be jpeg or png, got {self.image_format!r}")


@dataclass(frozen=True)
class ReadFrame:
    """Per-item work: one sampled frame -> one unlabelled row of the calibrated camera."""

    source: FrameSource
    template: Sample  # camera id, size, K and cam_from_ground of every row
    config: ImportVideoConfig

    def __call__(self, frame: FrameTime, ctx: ItemContext) -> list[Sample]:
        try:
            image = self.source.read(frame.index)
        except VideoError as err:
            raise Rejected(self.source.where(frame.index), str(err)) from None
        provenance = {"command": COMMAND, "source": str(self.source.path), "frame_index": frame.index,
                      "time_s": frame.time_s, "calib": str(self.config.calib)}
        if self.source.is_folder:
            provenance["frame_file"] = self.source.files[frame.index].name
        return [Sample.in_camera_of(self.template, sample_id=f"{self.template.camera_id}_{round(frame.time_s * 1000):09d}",
                                    kind="unlabeled", split=self.config.split,
                                    image=encode_rgb(image, self.config.image_format),
                                    image_format=self.config.image_format, provenance=provenance)]

    def describe(self, frame: FrameTime) -> str:
        """The file and frame that ``frame`` names (``_rejected.jsonl``)."""
        return self.source.where(frame.index)


def import_video(video: Path, out: Path, config: ImportVideoConfig, options: JobOptions) -> JobResult:
    """Import the sampled frames of ``video`` (a file or a frame folder) into the shard set ``out``.

    Raises VideoError (unreadable or empty video), CalibrationFileError, or DataError when
    the calibration's image size is not the video's; each names the file.
    """
    video = Path(video)
    source = open_source(video, config.folder_fps)
    camera = read_calibration(Path(config.calib)).camera
    if (camera.width, camera.height) != (source.width, source.height):
        raise DataError(f"{config.calib}: calibration is for {camera.width}x{camera.height} images, "
                        f"{video} has {source.width}x{source.height} frames; calibrate on a frame of this video")
    camera_id = config.camera_id or video.stem
    template = Sample(sample_id="", camera_id=camera_id, kind="unlabeled", image=b"", image_format="jpeg",
                      width=camera.width, height=camera.height, K=camera.K, cam_from_ground=camera.cam_from_ground)
    frames = sample_times(source, config.every_s, config.max_frames)
    arguments = {"video": str(video.resolve()), **asdict(config), "calib": str(Path(config.calib).resolve()),
                 "calib_sha256": hashlib.sha256(Path(config.calib).read_bytes()).hexdigest(),
                 "frames": source.count, "fps": source.fps}
    work = ReadFrame(source, template, config)
    return run_shard_job(out, frames, work, options=options, command=COMMAND, arguments=arguments,
                         describe=work.describe)
