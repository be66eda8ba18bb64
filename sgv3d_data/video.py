"""Frames of one fixed camera over time: a video file (what OpenCV's backend reads: MP4/H.264,
AVI/MJPG, ...) or a folder of frames (``*.jpg`` / ``*.png``, in file-name order; a single
picture is a folder of one frame).

A :class:`FrameSource` is probed once (:func:`open_source`): frame count, rate and size.
Frame ``k`` is at ``k / fps`` seconds (a folder's rate is given by the user).
:func:`sample_times` picks the frames ``every_s`` seconds apart and, when more than
``max_frames`` would be taken, spreads ``max_frames`` of them over the whole duration (so
traffic lights cycle and a queue does not stand in every sampled frame). Frames are read
as (H, W, 3) uint8 RGB by :meth:`FrameSource.read` (one frame) or
:meth:`FrameSource.frames` (in order, decoding sequentially).
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.atomic import temp_path_for
from sgv3d_data.errors import DataError
from sgv3d_data.pipeline.background import evenly_sampled
from sgv3d_data.shards.schema import MANIFEST_NAME

FRAME_SUFFIXES = (".jpg", ".jpeg", ".png")
#: The codec written per container: MPEG-4 part 2 and Motion-JPEG, which every OpenCV build with
#: FFmpeg writes (H.264 needs a system encoder).
CODECS = {"mp4": "mp4v", "avi": "MJPG"}
#: Frames skipped by decoding rather than by a seek (seeks are slow and inexact for some codecs).
_MAX_SKIP = 250


class VideoError(DataError):
    """A video or frame folder that cannot be read; the message names the file."""


@dataclass(frozen=True)
class FrameTime:
    """Frame ``index`` of a source, ``time_s`` seconds after its first frame."""

    index: int
    time_s: float


@dataclass(frozen=True)
class FrameSource:
    """A probed video file or frame folder.

    Attributes:
        path: the video file or the folder.
        fps: frames per second (a folder's: given by the user).
        count: number of frames (a video's: as its container says).
        width, height: frame size (pixels).
        files: a folder's frame files in order (empty for a video).
    """

    path: Path
    fps: float
    count: int
    width: int
    height: int
    files: tuple[Path, ...] = ()

    @property
    def is_folder(self) -> bool:
        return bool(self.files)

    @property
    def duration_s(self) -> float:
        return self.count / self.fps

    def where(self, index: int) -> str:
        """The file (and frame) that ``index`` names, for messages."""
        return str(self.files[index]) if self.is_folder else f"{self.path}#frame{index}"

    def read(self, index: int) -> np.ndarray:
        """Frame ``index`` (H, W, 3) uint8 RGB; VideoError naming the file when it cannot be decoded."""
        if self.is_folder:
            return _read_image(self.files[index], (self.width, self.height))
        return _open_reader(self).read(index)

    def frames(self, indices) -> Iterator[tuple[int, np.ndarray]]:
        """``(index, frame)`` for increasing ``indices``, decoding the video once from start to end."""
        if self.is_folder:
            for index in indices:
                yield index, self.read(index)
            return
        reader = _Reader(self)
        try:
            for index in indices:
                yield index, reader.read(index)
        finally:
            reader.close()


def _read_image(path: Path, size: tuple[int, int] | None) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise VideoError(f"{path}: cannot decode this image")
    if size is not None and (bgr.shape[1], bgr.shape[0]) != tuple(size):
        raise VideoError(f"{path}: frame is {bgr.shape[1]}x{bgr.shape[0]}, the folder's first frame {size[0]}x{size[1]}")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


class _Reader:
    """One open ``cv2.VideoCapture`` that remembers its position: reading ahead decodes
    forward, reading back (or far ahead) seeks."""

    def __init__(self, source: FrameSource):
        self.source = source
        self.capture = cv2.VideoCapture(str(source.path))
        self.next = 0

    def read(self, index: int) -> np.ndarray:
        if not self.next <= index < self.next + _MAX_SKIP:
            self.capture.set(cv2.CAP_PROP_POS_FRAMES, index)
            self.next = index
        while self.next < index:
            if not self.capture.grab():
                break
            self.next += 1
        ok, bgr = self.capture.read() if self.next == index else (False, None)
        self.next = index + 1 if ok else -1  # after a failure, seek next time
        if not ok or bgr is None:
            raise VideoError(f"{self.source.path}: cannot decode frame {index} of {self.source.count}")
        if (bgr.shape[1], bgr.shape[0]) != (self.source.width, self.source.height):
            raise VideoError(f"{self.source.path}: frame {index} is {bgr.shape[1]}x{bgr.shape[0]}, the video says "
                             f"{self.source.width}x{self.source.height}")
        return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        self.capture.release()


@lru_cache(maxsize=2)
def _open_reader(source: FrameSource) -> _Reader:
    """This process's reader of ``source``, kept open between work items (they come in order)."""
    return _Reader(source)


def is_frame_source(path: Path) -> bool:
    """True for a file (a video or a picture) or a folder holding frame images and no shard-set manifest."""
    path = Path(path)
    if path.is_file():
        return True
    return path.is_dir() and not (path / MANIFEST_NAME).exists() and any(
        p.suffix.lower() in FRAME_SUFFIXES for p in path.iterdir())


def open_source(path: Path, folder_fps: float = 1.0) -> FrameSource:
    """Probe the video file or frame folder ``path``; VideoError naming it when unreadable or empty."""
    path = Path(path)
    if not path.exists():
        raise VideoError(f"{path}: no such video file or frame folder")
    if path.is_dir() or path.suffix.lower() in FRAME_SUFFIXES:  # a folder, or one picture
        files = (path,) if path.is_file() else tuple(sorted(
            p for p in path.iterdir() if p.suffix.lower() in FRAME_SUFFIXES and p.is_file()))
        if not files:
            raise VideoError(f"{path}: frame folder holds no {'/'.join(FRAME_SUFFIXES)} file")
        if not folder_fps > 0:
            raise ValueError(f"folder_fps must be > 0, got {folder_fps}")
        first = _read_image(files[0], None)
        return FrameSource(path, float(folder_fps), len(files), first.shape[1], first.shape[0], files)
    capture = cv2.VideoCapture(str(path))
    try:
        if not capture.isOpened():
            raise VideoError(f"{path}: OpenCV cannot open this video (unknown container or codec, or not a video)")
        count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        fps = float(capture.get(cv2.CAP_PROP_FPS))
        ok, frame = capture.read()
    finally:
        capture.release()
    if not ok or frame is None or count <= 0:
        raise VideoError(f"{path}: the video holds no frame (zero length or undecodable)")
    if not np.isfinite(fps) or fps <= 0:
        raise VideoError(f"{path}: the video gives no frame rate")
    return FrameSource(path, fps, count, frame.shape[1], frame.shape[0])


def sample_times(source: FrameSource, every_s: float, max_frames: int | None = None) -> list[FrameTime]:
    """Frames ``every_s`` seconds apart from the first (at least one frame apart); with more than
    ``max_frames`` of them, ``max_frames`` spread evenly over all of them, first and last kept.

    >>> src = FrameSource(Path("v.mp4"), fps=25.0, count=1000, width=64, height=48)
    >>> [(t.index, t.time_s) for t in sample_times(src, every_s=10.0)]
    [(0, 0.0), (250, 10.0), (500, 20.0), (750, 30.0)]
    >>> [t.index for t in sample_times(src, every_s=1.0, max_frames=3)]
    [0, 500, 975]
    """
    if not every_s > 0:
        raise ValueError(f"every_s must be > 0, got {every_s}")
    step = max(1, int(round(every_s * source.fps)))
    indices = np.arange(0, source.count, step)
    if max_frames is not None:
        indices = indices[evenly_sampled(len(indices), max_frames)]
    return [FrameTime(int(i), float(i / source.fps)) for i in indices]


@contextmanager
def video_writer(path: Path, fps: float, size: tuple[int, int]) -> Iterator[cv2.VideoWriter]:
    """A ``cv2.VideoWriter`` for ``path`` (``.mp4`` or ``.avi``, :data:`CODECS`) of ``size`` =
    (width, height) frames in BGR, writing under a hidden temporary name that becomes ``path``
    only when the block ends without an error; otherwise nothing is left behind.
    DataError when this OpenCV build cannot write that container.
    """
    path = Path(path)
    codec = CODECS.get(path.suffix[1:].lower())
    if codec is None:
        raise DataError(f"{path}: videos are written as {', '.join('.' + s for s in CODECS)}")
    reserved = temp_path_for(path)
    tmp = reserved.with_suffix(path.suffix)  # the writer picks the container from the suffix
    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*codec), fps, size)
    try:
        if not writer.isOpened():
            raise DataError(f"{path}: this OpenCV build cannot write {codec} {path.suffix} video")
        yield writer
        writer.release()
        os.replace(tmp, path)
    finally:
        writer.release()
        tmp.unlink(missing_ok=True)
        reserved.unlink(missing_ok=True)
