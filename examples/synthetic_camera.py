"""Stand-ins for a user's own camera, made from a synthetic world's new camera (examples/own_camera.md).

    python examples/synthetic_camera.py WORLD OUT [--format mp4|avi]

``WORLD`` is the output of ``ssdg synth``; its last scene is the held-out, new camera.
Writes what a user of a real camera would have:

* ``OUT/camera.mp4`` (or ``.avi``): that camera's frames as a video (``cv2.VideoWriter``,
  codec mp4v or MJPG), one frame per simulated frame interval;
* ``OUT/points.csv``: eight ground control points (header ``u,v,x,y``): road points seen
  in the lower part of the image, their pixels as a person would click them (to 0.1 px)
  and their positions in a local survey frame (turned 25 deg and shifted, to 1 cm);
* ``OUT/focal.txt``: the focal lengths ``fx,fy`` in pixels, as from the lens's spec sheet.

Everything comes from the world's truth (``truth/scenes.json``); nothing here is fitted.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from sgv3d_data.geometry.camera import Camera

CODECS = {"mp4": "mp4v", "avi": "MJPG"}
SURVEY_YAW_DEG, SURVEY_SHIFT_M = 25.0, (350.0, 120.0)
# Where the control points are, as fractions of the image (u, v): two rows across the road.
POINT_SPOTS = [(0.2, 0.62), (0.45, 0.6), (0.7, 0.64), (0.9, 0.7), (0.15, 0.85), (0.4, 0.92), (0.65, 0.88),
               (0.85, 0.95)]


def new_camera(world: Path) -> tuple[dict, list[Path]]:
    """The last scene's truth record and its frame files, in time order."""
    truth = json.loads((world / "truth" / "scenes.json").read_text())
    name = sorted(truth["scenes"], key=lambda s: int(s.removeprefix("scene")))[-1]
    scene = truth["scenes"][name]
    images = world / "training" / "image_2"
    files = [next(images.glob(f"{fid}.*")) for fid in scene["frames"]]
    return scene, files


def write_video(files: list[Path], path: Path, fps: float) -> None:
    first = cv2.imread(str(files[0]))
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*CODECS[path.suffix[1:]]), fps,
                             (first.shape[1], first.shape[0]))
    if not writer.isOpened():
        raise SystemExit(f"this OpenCV build cannot write {path.suffix} videos")
    for file in files:
        writer.write(cv2.imread(str(file)))
    writer.release()


def control_points(camera: Camera) -> np.ndarray:
    """(8, 4) rows ``u, v, x, y``: clicked pixels and surveyed positions of road points."""
    uv = np.array(POINT_SPOTS) * [camera.width - 1, camera.height - 1]
    ground, valid = camera.ground_points_of_pixels(uv)
    if not valid.all():
        raise SystemExit("some control-point spots lie above the horizon")
    survey = np.round(ground[:, :2], 2)  # surveyed to 1 cm, in G
    clicked, _ = camera.project_ground(np.column_stack([survey, np.zeros(len(survey))]))
    yaw = np.deg2rad(SURVEY_YAW_DEG)
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    return np.column_stack([np.round(clicked, 1), np.round(survey @ rot.T + SURVEY_SHIFT_M, 2)])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("world", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--format", choices=sorted(CODECS), default="mp4")
    args = ap.parse_args(argv)
    scene, files = new_camera(args.world)
    width, height = scene["image_size"]
    camera = Camera(np.array(scene["K"]), np.array(scene["cam_from_ground"]), width, height)
    args.out.mkdir(parents=True, exist_ok=True)
    write_video(files, args.out / f"camera.{args.format}", fps=1.0 / scene["frame_interval_s"])
    rows = control_points(camera)
    (args.out / "points.csv").write_text("u,v,x,y\n" + "".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))
    (args.out / "focal.txt").write_text(f"{camera.K[0, 0]:.2f},{camera.K[1, 1]:.2f}\n")
    print(f"{len(files)} frames -> {args.out / f'camera.{args.format}'}; {len(rows)} control points -> "
          f"{args.out / 'points.csv'}; true height {camera.height_m:.3f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
