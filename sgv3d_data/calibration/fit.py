"""Calibrate a fixed camera from ground control points: K (focal when unknown) and its pose
over the road plane, with OpenCV.

Input: N >= 4 points with pixel ``(u, v)`` (pixel frame of ``docs/conventions.md``: origin
at the top-left pixel's centre) and road-plane coordinates ``(x, y)`` in metres, in any
right-handed ground frame U the user likes (+z up, so +y is 90 deg counter-clockwise
from +x seen from above; e.g. x east, y north). Output: ``cam_from_user`` and, from it,
the project's ground frame G::

    U (user's road frame)            G (the camera's own ground frame)
      y ^                               +z up, origin at the camera's foot,
        |   o camera foot               +x = optical axis on the ground
        |  /                          ground_from_user = rotation about +z + shift in (x, y):
        +-----> x                     the user's frame's yaw and origin removed

Method (chosen by measurement, ``bench/calibrate_accuracy.py``):

* focal known (``K`` given, or ``fx, fy`` with the principal point at the image centre):
  ``cv2.solvePnPGeneric`` with IPPE (both solutions of the planar pose), each refined by
  ``cv2.solvePnPRefineLM``; of those with the camera above the road, the one with the
  lower reprojection error.
* focal unknown (square pixels, principal point at the image centre unless given): the
  pose above for each focal length of a scan, the best one refined by golden-section
  search on the reprojection error: the least-squares fit of focal and pose together.
  (``cv2.calibrateCamera`` with these assumptions minimises the same error by LM; from
  its own start it ends in worse minima with few points, measured in the bench.)

Worked example (``tests/calibration/test_fit.py``): a camera 6 m up, pitched 12 deg down,
rolled 1.5 deg, fx = fy = 1000 px, 1920x1080, sees six road points; given in a user frame
turned 30 deg and shifted by (100, -40) m, without noise, they give back the height,
pitch and roll to 1e-5 and ``ground_from_user`` as that turn and shift, inverted.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import cv2
import numpy as np

from sgv3d_data.errors import DataError
from sgv3d_data.geometry.camera import validate_intrinsics
from sgv3d_data.geometry.ground import (
    cam_from_ground_from_plane,
    camera_height,
    camera_pitch_roll_deg,
    plane_in_cam_from_pose,
)

MIN_POINTS = 4
#: Focal lengths scanned (times the image width) when the focal is fitted, and the
#: golden-section steps that refine the best of them (to ~1e-6 of the focal).
FOCAL_SEARCH = np.geomspace(0.25, 6.0, 64)
GOLDEN_STEPS = 30
#: Points closer than this fraction of their spread to one line count as collinear.
COLLINEAR_TOLERANCE = 1e-3


LEFT_HANDED = ("the fit puts the camera below the road: the (x, y) axes of the points are left-handed (y clockwise "
               "from x seen from above); negate y (or swap x and y) and run again")


class CalibrationInputError(DataError):
    """Control points or intrinsics that cannot calibrate a camera; the message names the point."""


@dataclass(frozen=True)
class ControlPoints:
    """N ground control points: ``uv`` (N, 2) pixels, ``xy`` (N, 2) metres on the road in U.

    ``names`` (N,) say how a message refers to each point (e.g. ``"point 3 (line 4)"``).
    """

    uv: np.ndarray
    xy: np.ndarray
    names: tuple[str, ...]

    def __post_init__(self):
        uv = np.asarray(self.uv, np.float64).reshape(-1, 2)
        xy = np.asarray(self.xy, np.float64).reshape(-1, 2)
        if len(uv) != len(xy) or len(self.names) != len(uv):
            raise ValueError("uv, xy and names must have one entry per point")
        object.__setattr__(self, "uv", uv)
        object.__setattr__(self, "xy", xy)
        object.__setattr__(self, "names", tuple(self.names))

    def __len__(self) -> int:
        return len(self.uv)


@dataclass(frozen=True)
class Calibration:
    """A fitted camera.

    Attributes:
        K: (3, 3) intrinsics (pixels).
        cam_from_ground: (4, 4) ``p_C = cam_from_ground @ p_G`` (G of ``docs/conventions.md``).
        ground_from_user: (4, 4) ``p_G = ground_from_user @ p_U``: a rotation about +z and a
            shift in (x, y) (the user's road frame U, z = 0 on the road).
        width, height: image size (pixels).
        residuals_px: (N,) reprojection error of each control point (pixels).
        focal_fitted: True when the focal length was estimated, not given.
    """

    K: np.ndarray
    cam_from_ground: np.ndarray
    ground_from_user: np.ndarray
    width: int
    height: int
    residuals_px: np.ndarray
    focal_fitted: bool

    @property
    def camera_height(self) -> float:
        """Camera height above the road (m)."""
        return camera_height(self.cam_from_ground)

    @property
    def denorm(self) -> np.ndarray:
        """The road plane ``(a, b, c, d)`` in C: upward unit normal, ``d`` = camera height."""
        n = self.cam_from_ground[:3, 2]
        return np.concatenate([n, [self.camera_height]])

    @property
    def pitch_roll_deg(self) -> tuple[float, float]:
        """``(pitch down, roll)`` in degrees (:func:`~sgv3d_data.geometry.ground.camera_pitch_roll_deg`)."""
        return camera_pitch_roll_deg(self.denorm)

    @property
    def rms_px(self) -> float:
        """Root-mean-square reprojection error of the control points (pixels)."""
        return float(np.sqrt(np.mean(self.residuals_px ** 2)))


def check_points(points: ControlPoints, width: int, height: int) -> None:
    """Refuse points that cannot give a pose; CalibrationInputError names the point(s).

    Fewer than :data:`MIN_POINTS`, a non-finite value, a pixel outside the image
    ``[-0.5, W - 0.5] x [-0.5, H - 0.5]``, two points at the same place (road or image),
    all points on one line, or (with four points) three of them on one line.
    """
    if len(points) < MIN_POINTS:
        raise CalibrationInputError(f"need at least {MIN_POINTS} control points, got {len(points)}")
    for name, uv, xy in zip(points.names, points.uv, points.xy):
        if not (np.all(np.isfinite(uv)) and np.all(np.isfinite(xy))):
            raise CalibrationInputError(f"{name}: non-finite value")
        if not (-0.5 <= uv[0] <= width - 0.5 and -0.5 <= uv[1] <= height - 0.5):
            raise CalibrationInputError(
                f"{name}: pixel ({uv[0]:g}, {uv[1]:g}) is off the {width}x{height} image")
    for coords, where, unit in ((points.xy, "road", 1e-3), (points.uv, "image", 1e-3)):
        for i in range(len(points)):
            for j in range(i):
                if np.linalg.norm(coords[i] - coords[j]) < unit:
                    raise CalibrationInputError(f"{points.names[j]} and {points.names[i]} are at the same {where} position")
    spread = _line_spread(points.xy)
    if spread < COLLINEAR_TOLERANCE:
        raise CalibrationInputError(
            f"all {len(points)} points ({', '.join(points.names)}) lie on one line on the road: "
            "add points off that line")
    if len(points) == MIN_POINTS:
        for drop in range(MIN_POINTS):
            three = [i for i in range(MIN_POINTS) if i != drop]
            if _line_spread(points.xy[three]) < COLLINEAR_TOLERANCE:
                raise CalibrationInputError(
                    f"{', '.join(points.names[i] for i in three)} lie on one line on the road: with four points, "
                    "no three may be collinear")


def is_left_handed(points: ControlPoints) -> bool:
    """True when the points' road frame is left-handed as seen by a camera above the road.

    Looking down at the road, image (u, -v) is a right-handed view of it (v points down),
    so a camera above a right-handed road frame shows every triangle of road points with
    its orientation reversed: the signed areas of a triangle on the road and in the image
    have opposite signs. Decided by the vote of every triple weighted by its image area,
    so noise that flips a thin triangle does not decide.
    """
    triples = np.array(list(combinations(range(len(points)), 3)))  # (T, 3)

    def signed_areas(p):  # p (N, 2) -> (T,)
        a, b, c = p[triples[:, 0]], p[triples[:, 1]], p[triples[:, 2]]
        return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])

    image, road = signed_areas(points.uv), signed_areas(points.xy)
    return float(np.sum(np.abs(image) * np.sign(image * road))) > 0


def _line_spread(xy: np.ndarray) -> float:
    """Smallest over largest singular value of the centred points: 0 for points on one line."""
    s = np.linalg.svd(xy - xy.mean(axis=0), compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def intrinsics(width: int, height: int, focal_px: tuple[float, float], principal_point=None) -> np.ndarray:
    """K (3, 3) of focal lengths ``(fx, fy)`` px; principal point ``(cx, cy)``, default the
    image centre ``((W - 1) / 2, (H - 1) / 2)`` (pixel centres at integers)."""
    cx, cy = principal_point if principal_point is not None else ((width - 1) / 2, (height - 1) / 2)
    return validate_intrinsics([[focal_px[0], 0.0, cx], [0.0, focal_px[1], cy], [0.0, 0.0, 1.0]])


def _object_points(points: ControlPoints) -> np.ndarray:
    return np.column_stack([points.xy, np.zeros(len(points))]).astype(np.float64)


def _camera_above_road(rvec, tvec) -> bool:
    """True when the camera centre lies on the +z side of the road plane z = 0 of U."""
    rot = cv2.Rodrigues(rvec)[0]
    return float(-(rot.T @ np.ravel(tvec))[2]) > 0


def _reprojection_rms(points: ControlPoints, K: np.ndarray, rvec, tvec) -> float:
    projected, _ = cv2.projectPoints(_object_points(points), rvec, tvec, K, None)
    return float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - points.uv) ** 2, axis=1))))


def _pose_known_k(points: ControlPoints, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rvec, tvec)`` of cam_from_user by IPPE + LM refinement.

    IPPE gives the two poses a planar view allows; each is refined, and the one with the
    lower reprojection error among those with the camera above the road is kept (with
    few noisy points the mirror-like second pose can fit slightly better). Raises
    CalibrationInputError when both put the camera under the road (left-handed axes).
    """
    obj, img = _object_points(points), points.uv.astype(np.float64)
    count, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, K, None, flags=cv2.SOLVEPNP_IPPE)
    if not count:
        raise CalibrationInputError("OpenCV found no camera pose for these points")
    poses = [cv2.solvePnPRefineLM(obj, img, K, None, r.copy(), t.copy()) for r, t in zip(rvecs, tvecs)]
    above = [pose for pose in poses if _camera_above_road(*pose)]
    if not above:
        raise CalibrationInputError(LEFT_HANDED)
    return min(above, key=lambda pose: _reprojection_rms(points, K, *pose))


def _profile_rms(points: ControlPoints, width: int, height: int, pp, focal: float):
    """``(rms px, pose)`` of the best pose for the square-pixel focal length ``focal``, or (inf, None)."""
    K = intrinsics(width, height, (focal, focal), pp)
    try:
        pose = _pose_known_k(points, K)
    except CalibrationInputError:
        return np.inf, None
    return _reprojection_rms(points, K, *pose), pose


def _fit_focal(points: ControlPoints, width: int, height: int, principal_point) -> tuple[np.ndarray, np.ndarray,
                                                                                      np.ndarray]:
    """``(K, rvec, tvec)`` with the focal length (fx = fy) fitted, principal point fixed.

    The reprojection error minimised over the pose is a function of the focal length
    alone; it is scanned over :data:`FOCAL_SEARCH` and its best bracket refined by a
    golden-section search in log focal (a joint least-squares fit of focal and pose, with
    no LM step that can run off to a negative focal from a poor start).
    """
    pp = principal_point if principal_point is not None else ((width - 1) / 2, (height - 1) / 2)
    grid = FOCAL_SEARCH * width
    scores = [_profile_rms(points, width, height, pp, f)[0] for f in grid]
    best = int(np.argmin(scores))
    if not np.isfinite(scores[best]):
        raise CalibrationInputError(LEFT_HANDED)  # IPPE always gives poses: none above the road
    lo, hi = np.log(grid[max(best - 1, 0)]), np.log(grid[min(best + 1, len(grid) - 1)])
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = (_profile_rms(points, width, height, pp, np.exp(v))[0] for v in (a, b))
    for _ in range(GOLDEN_STEPS):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = _profile_rms(points, width, height, pp, np.exp(a))[0]
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = _profile_rms(points, width, height, pp, np.exp(b))[0]
    focal = float(np.exp((lo + hi) / 2))
    rms, pose = _profile_rms(points, width, height, pp, focal)
    if pose is None or rms > scores[best]:
        focal, pose = float(grid[best]), _profile_rms(points, width, height, pp, grid[best])[1]
    return intrinsics(width, height, (focal, focal), pp), *pose


def calibrate(points: ControlPoints, width: int, height: int, *, K=None, focal_px: tuple[float, float] | None = None,
              principal_point: tuple[float, float] | None = None) -> Calibration:
    """Fit the camera that sees the road points ``points`` in a ``width`` x ``height`` image.

    Give ``K`` (3, 3), or ``focal_px = (fx, fy)`` (principal point ``principal_point``,
    default the image centre), or neither (focal fitted, square pixels). Raises
    CalibrationInputError for unusable points (:func:`check_points`) or when every pose
    puts the camera under the road (the user's axes left-handed).
    """
    check_points(points, width, height)
    if is_left_handed(points):
        raise CalibrationInputError(LEFT_HANDED)
    focal_fitted = K is None and focal_px is None
    if K is not None and focal_px is not None:
        raise ValueError("give K or focal_px, not both")
    if K is not None:
        K = validate_intrinsics(K)
    elif focal_px is not None:
        K = intrinsics(width, height, focal_px, principal_point)
    if focal_fitted:
        K, rvec, tvec = _fit_focal(points, width, height, principal_point)
    else:
        rvec, tvec = _pose_known_k(points, K)
    cam_from_user = np.eye(4)
    cam_from_user[:3, :3] = cv2.Rodrigues(rvec)[0]
    cam_from_user[:3, 3] = np.ravel(tvec)
    plane = plane_in_cam_from_pose(cam_from_user, [0.0, 0.0, 1.0, 0.0])  # d > 0: the pose is above the road
    cam_from_ground = cam_from_ground_from_plane(plane)
    ground_from_user = np.linalg.inv(cam_from_ground) @ cam_from_user
    projected, _ = cv2.projectPoints(_object_points(points), rvec, tvec, K, None)
    residuals = np.linalg.norm(projected.reshape(-1, 2) - points.uv, axis=1)  # (N,) px
    return Calibration(K=K, cam_from_ground=cam_from_ground, ground_from_user=ground_from_user, width=int(width),
                       height=int(height), residuals_px=residuals, focal_fitted=focal_fitted)
