"""Accuracy of ``ssdg calibrate`` on the synthetic world's cameras (the figures of docs/own_camera.md).

For each camera of ``ssdg synth`` (default world: 3 scenes, 960x540, seed 0; scene2 is the
new camera), each number of control points (4, 6, 10) and each way of giving the
intrinsics, ``--draws`` times: pick that many road points seen in the lower part of the
image (up to 60 m away, no three nearly on a line), project them with the true camera, add
N(0, 1 px) noise to the pixels, express the road points in a user frame turned by a random
yaw and shifted, fit, and compare camera height, pitch and roll with the truth. Printed:
the median absolute errors over the draws, per camera and in the worst camera, then the
table of docs/own_camera.md (scene1 is the camera with square pixels).

Methods:
  K known        the true K (``--K``)
  focal known    the true fx, fy, principal point at the image centre (``--focal FX,FY``)
  focal unknown  ``ssdg calibrate`` without intrinsics (focal from the homography, then LM)
  calibrateCamera  plain ``cv2.calibrateCamera`` with the same assumptions (its own
                 initialisation; principal point at the centre, fx = fy, no distortion)

    nice .venv/bin/python bench/calibrate_accuracy.py [--draws 200] [--json docs/results/calibrate_accuracy.json]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys

import cv2
import numpy as np

from sgv3d_data.calibration.fit import CalibrationInputError, ControlPoints, calibrate, check_points
from sgv3d_data.geometry.ground import camera_pitch_roll_deg, plane_in_cam_from_cam_from_ground, plane_in_cam_from_pose
from sgv3d_data.synth import SynthConfig
from sgv3d_data.synth.writer import world_scene

METHODS = ("K known", "focal known", "focal unknown", "calibrateCamera")
POINT_COUNTS = (4, 6, 10)
MAX_RANGE_M = 60.0


def draw_points(camera, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) road points in G seen in the image's lower 60 % within MAX_RANGE_M, well spread."""
    while True:
        uv = np.column_stack([rng.uniform(0.05, 0.95, 4 * n) * camera.width,
                              rng.uniform(0.4, 0.97, 4 * n) * camera.height])
        ground, ok = camera.ground_points_of_pixels(uv)
        ground = ground[ok & (np.linalg.norm(ground[:, :2], axis=1) < MAX_RANGE_M)][:n]
        if len(ground) < n:
            continue
        try:
            uv_true, _ = camera.project_ground(ground)
            check_points(ControlPoints(uv_true, ground[:, :2], tuple(map(str, range(n)))), camera.width, camera.height)
        except CalibrationInputError:
            continue
        return ground


def plain_calibrate_camera(points: ControlPoints, width: int, height: int) -> np.ndarray:
    """cam_from_user (4, 4) of plain cv2.calibrateCamera (fx = fy, centre principal point, no distortion)."""
    flags = (cv2.CALIB_FIX_PRINCIPAL_POINT | cv2.CALIB_FIX_ASPECT_RATIO | cv2.CALIB_ZERO_TANGENT_DIST
             | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3)
    obj = [np.column_stack([points.xy, np.zeros(len(points))]).astype(np.float32)]
    _, K, _, rvecs, tvecs = cv2.calibrateCamera(obj, [points.uv.astype(np.float32)], (width, height), np.eye(3),
                                                np.zeros(5), flags=flags)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cv2.Rodrigues(rvecs[0])[0], tvecs[0].ravel()
    return T


def errors_of(camera, plane, truth) -> tuple[float, float, float]:
    """|height|, |pitch|, |roll| errors (m, deg, deg) of a fitted plane (a, b, c, d) in C."""
    pitch, roll = camera_pitch_roll_deg(plane)
    return abs(plane[3] - truth[0]), abs(pitch - truth[1]), abs(roll - truth[2])


def one_draw(camera, method: str, n: int, rng: np.random.Generator):
    ground = draw_points(camera, n, rng)
    uv, _ = camera.project_ground(ground)
    yaw = rng.uniform(-np.pi, np.pi)
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    xy_user = ground[:, :2] @ rot.T + rng.uniform(-500, 500, 2)
    points = ControlPoints(uv + rng.normal(0.0, 1.0, uv.shape), xy_user, tuple(f"point {k + 1}" for k in range(n)))
    truth_plane = plane_in_cam_from_cam_from_ground(camera.cam_from_ground)
    truth = (truth_plane[3], *camera_pitch_roll_deg(truth_plane))
    try:
        if method == "calibrateCamera":
            plane = plane_in_cam_from_pose(plain_calibrate_camera(points, camera.width, camera.height),
                                           [0.0, 0.0, 1.0, 0.0])
            return errors_of(camera, plane, truth)
        kwargs = {"K known": {"K": camera.K}, "focal known": {"focal_px": (camera.K[0, 0], camera.K[1, 1])},
                  "focal unknown": {}}[method]
        calib = calibrate(points, camera.width, camera.height, **kwargs)
    except (CalibrationInputError, cv2.error):
        return None
    return errors_of(camera, calib.denorm, truth)


def markdown_table(rows: list[dict], summary: list[dict], square: str = "scene1") -> str:
    """The docs' table: worst camera per method and point count, and the square-pixel camera."""
    lines = ["| intrinsics | points | height (m) | pitch (deg) | roll (deg) | square-pixel camera (scene1): height, pitch |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for s in summary:
        sq = next(r for r in rows if r["camera"] == square and r["method"] == s["method"] and r["points"] == s["points"])
        lines.append(f"| {s['method']} | {s['points']} | {s['worst_height_m']:.3f} | {s['worst_pitch_deg']:.2f} | "
                     f"{s['worst_roll_deg']:.2f} | {sq['height_m']:.3f} m, {sq['pitch_deg']:.2f} deg |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--size", default="960x540")
    ap.add_argument("--seed", type=int, default=0, help="world seed")
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args(argv)
    width, height = (int(v) for v in args.size.split("x"))
    world = SynthConfig(scenes=3, heldout_scenes=1, frames=1, width=width, height=height, seed=args.seed)
    cameras = {}
    for i in range(world.scenes):
        scene = world_scene(world, i)
        cameras[scene.name] = scene.view.camera
    rows = []
    for name, camera in cameras.items():
        plane = plane_in_cam_from_cam_from_ground(camera.cam_from_ground)
        pitch, roll = camera_pitch_roll_deg(plane)
        print(f"{name}: height {camera.height_m:.2f} m, pitch {pitch:.2f} deg, roll {roll:.2f} deg, "
              f"fx {camera.K[0, 0]:.1f} fy {camera.K[1, 1]:.1f} px, principal point off the centre by "
              f"({camera.K[0, 2] - (width - 1) / 2:+.1f}, {camera.K[1, 2] - (height - 1) / 2:+.1f}) px")
        for method in METHODS:
            for n in POINT_COUNTS:
                rng = np.random.default_rng([args.seed, n, METHODS.index(method), int(name[-1])])
                results = [one_draw(camera, method, n, rng) for _ in range(args.draws)]
                ok = np.array([r for r in results if r is not None])
                med = np.median(ok, axis=0) if len(ok) else np.full(3, np.nan)
                rows.append({"camera": name, "method": method, "points": n, "draws": args.draws,
                             "failed": args.draws - len(ok), "height_m": med[0], "pitch_deg": med[1],
                             "roll_deg": med[2]})
    print(f"\nmedian absolute error over {args.draws} draws of points with 1 px noise "
          "(per camera: scene0 / scene1 / scene2; worst)")
    print(f"{'method':<16} {'points':>6}  {'height (m)':<28} {'pitch (deg)':<28} {'roll (deg)':<28}")
    summary = []
    for method in METHODS:
        for n in POINT_COUNTS:
            sel = [r for r in rows if r["method"] == method and r["points"] == n]
            cells = []
            for key in ("height_m", "pitch_deg", "roll_deg"):
                vals = [r[key] for r in sel]
                cells.append(" / ".join(f"{v:.3f}" for v in vals) + f"; {max(vals):.3f}")
            failed = sum(r["failed"] for r in sel)
            print(f"{method:<16} {n:>6}  {cells[0]:<28} {cells[1]:<28} {cells[2]:<28}"
                  + (f" ({failed} fits failed)" if failed else ""))
            summary.append({"method": method, "points": n, "worst_height_m": max(r["height_m"] for r in sel),
                            "worst_pitch_deg": max(r["pitch_deg"] for r in sel),
                            "worst_roll_deg": max(r["roll_deg"] for r in sel)})
    print("\n" + markdown_table(rows, summary))
    if args.json:
        doc = {"benchmark": "calibrate_accuracy", "command": "bench/calibrate_accuracy.py " + " ".join(argv or sys.argv[1:]),
               "world": {"scenes": world.scenes, "size": args.size, "seed": args.seed}, "noise_px": 1.0,
               "machine": platform.platform(), "rows": rows, "summary": summary}
        with open(args.json, "w") as fh:
            json.dump(doc, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
