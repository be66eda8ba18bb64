"""ssdg calibrate's fit: known values, the user frame -> G round trip, noise, refusals."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.calibration.fit import CalibrationInputError, ControlPoints, calibrate
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import cam_from_ground_from_plane, camera_pitch_roll_deg
from tests.conftest import pitched_camera_plane

W, H = 1920, 1080
K_TRUE = np.array([[1000.0, 0.0, (W - 1) / 2], [0.0, 1000.0, (H - 1) / 2], [0.0, 0.0, 1.0]])
YAW_DEG, SHIFT = 30.0, np.array([100.0, -40.0])  # the user's frame: turned and shifted (asymmetric)
GROUND_XY = np.array([[12.0, 3.0], [15.0, -4.5], [22.0, 6.0], [30.0, -2.0], [45.0, 8.0], [60.0, -7.0],
                      [18.0, 0.5], [25.0, -9.0], [35.0, 2.5], [50.0, -1.0]])  # in G, metres


def truth_camera(height=6.0, pitch=12.0, roll=1.5) -> Camera:
    return Camera(K_TRUE, cam_from_ground_from_plane(pitched_camera_plane(height, pitch, roll)), W, H)


def user_from_ground_xy(xy_ground: np.ndarray) -> np.ndarray:
    """G -> U by hand: ``p_U = Rz(YAW_DEG) p_G + SHIFT`` (the user's frame of the test)."""
    c, s = np.cos(np.deg2rad(YAW_DEG)), np.sin(np.deg2rad(YAW_DEG))
    return xy_ground @ np.array([[c, -s], [s, c]]).T + SHIFT


def points_of(camera: Camera, n: int, noise_px: float = 0.0, seed: int = 0) -> ControlPoints:
    g = np.column_stack([GROUND_XY[:n], np.zeros(n)])
    uv, _ = camera.project_ground(g)
    uv = uv + np.random.default_rng(seed).normal(0.0, noise_px, uv.shape)
    return ControlPoints(uv, user_from_ground_xy(GROUND_XY[:n]), tuple(f"point {k + 1}" for k in range(n)))


@pytest.mark.parametrize("given", ["K", "focal", "none"])
def test_noise_free_points_give_the_camera_back(given):
    camera = truth_camera()
    kwargs = {"K": {"K": K_TRUE}, "focal": {"focal_px": (1000.0, 1000.0)}, "none": {}}[given]
    calib = calibrate(points_of(camera, 6), W, H, **kwargs)
    assert calib.camera_height == pytest.approx(6.0, abs=1e-5)
    np.testing.assert_allclose(calib.pitch_roll_deg, camera_pitch_roll_deg(pitched_camera_plane(6.0, 12.0, 1.5)),
                               atol=1e-5)
    np.testing.assert_allclose(calib.cam_from_ground, camera.cam_from_ground, atol=1e-6)
    np.testing.assert_allclose(calib.K, K_TRUE, atol=1e-3)
    assert calib.rms_px < 1e-4 and calib.focal_fitted == (given == "none")


def test_pitch_and_roll_are_the_cameras_own():
    """Against first principles: pitched_camera_plane builds the camera by rotations."""
    calib = calibrate(points_of(truth_camera(5.0, 15.0, -2.0), 6), W, H, K=K_TRUE)
    assert calib.pitch_roll_deg[0] == pytest.approx(15.0, abs=1e-5)
    assert abs(calib.pitch_roll_deg[1]) == pytest.approx(2.0, abs=1e-5)
    assert calib.camera_height == pytest.approx(5.0, abs=1e-5)


def test_user_frame_round_trip():
    """ground_from_user removes the yaw and shift the user's frame was built with."""
    calib = calibrate(points_of(truth_camera(), 6), W, H, K=K_TRUE)
    c, s = np.cos(np.deg2rad(YAW_DEG)), np.sin(np.deg2rad(YAW_DEG))
    user_from_ground = np.eye(4)
    user_from_ground[:2, :2] = [[c, -s], [s, c]]
    user_from_ground[:2, 3] = SHIFT
    np.testing.assert_allclose(calib.ground_from_user, np.linalg.inv(user_from_ground), atol=1e-6)
    # a user point maps onto its G position, and the camera foot is G's origin
    p_user = np.array([*user_from_ground_xy(np.array([[22.0, 6.0]]))[0], 0.0, 1.0])
    np.testing.assert_allclose((calib.ground_from_user @ p_user)[:3], [22.0, 6.0, 0.0], atol=1e-6)


def test_one_pixel_noise_stays_within_the_tolerance():
    camera = truth_camera()
    errors = []
    for seed in range(15):
        calib = calibrate(points_of(camera, 6, noise_px=1.0, seed=seed), W, H, K=K_TRUE)
        pitch, roll = calib.pitch_roll_deg
        errors.append([abs(calib.camera_height - 6.0), *np.abs(np.subtract((pitch, roll),
                       camera_pitch_roll_deg(pitched_camera_plane(6.0, 12.0, 1.5))))])
    height, pitch, roll = np.median(errors, axis=0)
    assert height < 0.05 and pitch < 0.2 and roll < 0.2
    assert 0.2 < calib.rms_px < 2.0  # the residuals measure the noise


def test_more_points_fit_better():
    camera = truth_camera()
    err = {n: np.median([abs(calibrate(points_of(camera, n, 1.0, seed), W, H, K=K_TRUE).camera_height - 6.0)
                         for seed in range(15)]) for n in (4, 10)}
    assert err[10] < err[4]


def refusal(points: ControlPoints, **kwargs) -> str:
    with pytest.raises(CalibrationInputError) as info:
        calibrate(points, W, H, **kwargs)
    return str(info.value)


def test_refuses_fewer_than_four_points():
    assert "at least 4" in refusal(points_of(truth_camera(), 3))


def test_refuses_collinear_points_naming_them():
    pts = points_of(truth_camera(), 6)
    line = ControlPoints(pts.uv, np.column_stack([np.arange(6.0), 2 * np.arange(6.0) + 1]), pts.names)
    assert "one line" in refusal(line) and "point 6" in refusal(line)
    four = points_of(truth_camera(), 4)
    xy = four.xy.copy()
    xy[2] = (xy[0] + xy[1]) / 2  # points 1, 2, 3 on one line
    message = refusal(ControlPoints(four.uv, xy, four.names))
    assert "point 1, point 2, point 3 lie on one line" in message


def test_refuses_a_point_off_the_image_naming_it():
    pts = points_of(truth_camera(), 6)
    uv = pts.uv.copy()
    uv[4] = [W + 3.0, 500.0]
    assert refusal(ControlPoints(uv, pts.xy, pts.names)).startswith("point 5: pixel (1923, 500) is off the 1920x1080")


@pytest.mark.parametrize("given", [{"K": K_TRUE}, {}])
def test_refuses_left_handed_axes(given):
    pts = points_of(truth_camera(), 6)
    mirrored = ControlPoints(pts.uv, pts.xy * [1.0, -1.0], pts.names)
    assert "left-handed" in refusal(mirrored, **given)
