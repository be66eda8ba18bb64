"""A synthetic world's new camera as a user of a real camera would have it (``ssdg synth-camera``).

``world`` is the output of ``ssdg synth``; its last scene is the held-out, new camera.
:func:`write_own_camera` writes, from the world's truth (``truth/scenes.json``; nothing
is fitted):

* ``OUT/camera.mp4`` (or ``.avi``): that camera's frames as a video (``cv2.VideoWriter``,
  codec mp4v or MJPG), one frame per simulated frame interval;
* ``OUT/points.csv``: eight ground control points (header ``u,v,x,y``): road points seen
  in the lower part of the image, their pixels as a person would click them (to 0.1 px)
  and their positions in a local survey frame (turned 25 deg and shifted, to 1 cm);
* ``OUT/focal.txt``: the focal lengths ``fx,fy`` in pixels, as a lens's spec sheet gives;
* ``OUT/K.txt``: the full K (nine numbers), as a checkerboard calibration gives.

``examples/own_camera.md`` and the README use it as the stand-in for a user's inputs.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.errors import DataError
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.jobs import OutputExistsError
from sgv3d_data.video import CODECS, video_writer

SURVEY_YAW_DEG, SURVEY_SHIFT_M = 25.0, (350.0, 120.0)
#: Where the control points are, as fractions of the image (u, v): two rows across the road.
POINT_SPOTS = ((0.2, 0.62), (0.45, 0.6), (0.7, 0.64), (0.9, 0.7), (0.15, 0.85), (0.4, 0.92), (0.65, 0.88),
               (0.85, 0.95))


@dataclass(frozen=True)
class OwnCamera:
    """What :func:`write_own_camera` wrote: the video, the points, the frame count and the true height (m)."""

    video: Path
    points: Path
    frames: int
    height_m: float


def new_camera(world: Path) -> tuple[Camera, list[Path], float]:
    """The last scene's camera, its frame files in time order and its frame interval (s)."""
    try:
        truth = json.loads((Path(world) / "truth" / "scenes.json").read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise DataError(f"{world}: not a world of `ssdg synth` (truth/scenes.json: {err})") from None
    name = sorted(truth["scenes"], key=lambda s: int(s.removeprefix("scene")))[-1]
    scene = truth["scenes"][name]
    images = Path(world) / "training" / "image_2"
    files = [next(images.glob(f"{fid}.*")) for fid in scene["frames"]]
    width, height = scene["image_size"]
    camera = Camera(np.array(scene["K"]), np.array(scene["cam_from_ground"]), width, height)
    return camera, files, float(scene["frame_interval_s"])


def control_points(camera: Camera) -> np.ndarray:
    """(8, 4) rows ``u, v, x, y``: clicked pixels and surveyed positions of road points."""
    uv = np.array(POINT_SPOTS) * [camera.width - 1, camera.height - 1]
    ground, valid = camera.ground_points_of_pixels(uv)
    if not valid.all():
        raise DataError("some control-point spots lie above the horizon")
    survey = np.round(ground[:, :2], 2)  # surveyed to 1 cm, in G
    clicked, _ = camera.project_ground(np.column_stack([survey, np.zeros(len(survey))]))
    yaw = np.deg2rad(SURVEY_YAW_DEG)
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    return np.column_stack([np.round(clicked, 1), np.round(survey @ rot.T + SURVEY_SHIFT_M, 2)])


def _write_video(files: list[Path], path: Path, fps: float) -> None:
    """Write ``files`` as the video ``path``, under a hidden temporary name first."""
    first = cv2.imread(str(files[0]))
    with video_writer(path, fps, (first.shape[1], first.shape[0])) as writer:
        for file in files:
            writer.write(cv2.imread(str(file)))


def write_own_camera(world: Path, out: Path, video_format: str = "mp4", overwrite: bool = False) -> OwnCamera:
    """Write the new camera of ``world`` into ``out`` (layout in the module docstring).

    An existing ``out`` is refused (OutputExistsError) unless ``overwrite``, which replaces
    the files named above and nothing else.
    """
    if video_format not in CODECS:
        raise ValueError(f"video_format must be one of {sorted(CODECS)}, got {video_format!r}")
    camera, files, interval_s = new_camera(world)
    out = Path(out)
    if out.exists() and not overwrite:
        raise OutputExistsError(f"{out} exists; pass --overwrite to replace its camera files")
    out.mkdir(parents=True, exist_ok=True)
    video = out / f"camera.{video_format}"
    _write_video(files, video, fps=1.0 / interval_s)
    rows = control_points(camera)
    write_text_atomic(out / "points.csv", "u,v,x,y\n" + "".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))
    write_text_atomic(out / "focal.txt", f"{camera.K[0, 0]:.2f},{camera.K[1, 1]:.2f}\n")
    write_text_atomic(out / "K.txt", " ".join(f"{v:.6f}" for v in camera.K.ravel()) + "\n")
    return OwnCamera(video, out / "points.csv", len(files), camera.height_m)
