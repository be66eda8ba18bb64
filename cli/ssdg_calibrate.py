"""``ssdg calibrate IMAGE POINTS.csv CALIB.json``: a user's camera from ground control points."""
from __future__ import annotations

import json
from pathlib import Path

import click

from sgv3d_cli.options import guarded, json_option, overwrite_option
from sgv3d_data.calibration.run import CalibrateConfig, calibrate_image, overlay_path


def _pair(value: str | None, what: str) -> tuple[float, float] | None:
    """``"F"`` -> (F, F); ``"FX,FY"`` -> (FX, FY)."""
    if value is None:
        return None
    try:
        numbers = [float(v) for v in value.split(",")]
    except ValueError:
        raise click.BadParameter(f"{value!r} is not a number or two numbers A,B", param_hint=what) from None
    if len(numbers) not in (1, 2) or not all(n == n for n in numbers):
        raise click.BadParameter(f"{value!r}: one number or two, A,B", param_hint=what)
    return (numbers[0], numbers[-1])


@click.command("calibrate")
@click.argument("image", type=click.Path(exists=True, path_type=Path))
@click.argument("points", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.argument("out", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--focal", default=None, metavar="PX[,PY]",
              help="Focal length in pixels (fx, or fx,fy) [default: fitted, with square pixels].")
@click.option("--principal-point", default=None, metavar="CX,CY",
              help="Principal point in pixels [default: the image centre].")
@click.option("--K", "k_file", type=click.Path(exists=True, dir_okay=False), default=None,
              help="File with the full K: nine numbers, or JSON with a 'K' entry (e.g. another calibration file) "
                   "[default: none].")
@overwrite_option
@json_option
@guarded(out="out", inputs=("image", "points"))
def command(image, points, out, focal, principal_point, k_file, overwrite, json_mode):
    """Fit K and the pose over the road of the camera that took IMAGE, from POINTS; write OUT.

    IMAGE is a picture, a video or a frame folder (its first frame). POINTS is a CSV with
    the header u,v,x,y: pixel position and road position in metres, in any right-handed
    frame on the road, at least 4 points, no three on a line when there are 4. OUT (JSON)
    is what `ssdg import-video --calib` reads; OUT with .png shows the 5 m road grid and
    the points (circle: given, cross: fitted) over the image.
    """
    if k_file and (focal or principal_point):
        raise click.UsageError("give --K, or --focal (and --principal-point), not both")
    config = CalibrateConfig(K_file=k_file, focal_px=_pair(focal, "--focal"),
                             principal_point=_pair(principal_point, "--principal-point"))
    calib, pts = calibrate_image(image, points, out, config, overwrite=overwrite)
    pitch, roll = calib.pitch_roll_deg
    summary = {"command": "ssdg calibrate", "out": str(out), "overlay": str(overlay_path(out)),
               "camera_height": calib.camera_height, "pitch_deg": pitch, "roll_deg": roll, "rms_px": calib.rms_px,
               "fx": calib.K[0, 0], "fy": calib.K[1, 1], "focal_fitted": calib.focal_fitted,
               "residuals_px": dict(zip(pts.names, calib.residuals_px.tolist()))}
    if json_mode:
        click.echo(json.dumps(summary, indent=2))
        return
    for name, residual in zip(pts.names, calib.residuals_px):
        click.echo(f"  {name}: {residual:.2f} px")
    focal_note = "fitted" if calib.focal_fitted else "given"
    click.echo(f"ssdg calibrate: height {calib.camera_height:.3f} m, pitch {pitch:.2f} deg, roll {roll:.2f} deg, "
               f"focal {calib.K[0, 0]:.1f} px ({focal_note}), rms {calib.rms_px:.2f} px over {len(pts)} points "
               f"-> {out} (picture: {overlay_path(out)})")
