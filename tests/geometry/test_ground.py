"""Ground planes and ground frames, checked against first-principles numbers."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.ground import (
    GroundPlaneError,
    cam_from_ground_from_plane,
    camera_height,
    fit_plane_robust,
    plane_in_cam_from_cam_from_ground,
    plane_in_cam_from_pose,
)
from tests.conftest import pitched_camera_plane


def test_pitched_camera_ground_point_matches_trigonometry():
    H, pitch = 6.0, np.deg2rad(12.0)
    T = cam_from_ground_from_plane(pitched_camera_plane(H, 12.0))
    p_cam = (T @ [20.0, 0.0, 0.0, 1.0])[:3]
    # A road point 20 m ahead of the camera's foot: forward 20 m and H below the camera.
    expected = [0.0, H * np.cos(pitch) - 20 * np.sin(pitch), 20 * np.cos(pitch) + H * np.sin(pitch)]
    np.testing.assert_allclose(p_cam, expected, atol=1e-12)
    assert camera_height(T) == pytest.approx(H)


def test_rolled_camera_axes_left_is_plus_y_and_up_is_plus_z():
    T = cam_from_ground_from_plane(pitched_camera_plane(5.0, 15.0, roll_deg=2.0))
    rot = T[:3, :3]
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    # G's +x is the optical axis on the ground: its camera-frame direction has zero G-y.
    optical_in_g = rot.T @ [0.0, 0.0, 1.0]
    assert abs(optical_in_g[1]) < 1e-12 and optical_in_g[0] > 0.9
    K = np.array([[1000.0, 0, 960], [0, 1000, 540], [0, 0, 1]])
    cam = Camera(K, T, 1920, 1080)
    (u_left, _), (u_right, _) = cam.project_ground(np.array([[30.0, 5.0, 0.0], [30.0, -5.0, 0.0]]))[0]
    assert u_left < 960 < u_right  # +y is to the left in the image
    (_, v_top), (_, v_ground) = cam.project_ground(np.array([[30.0, 0.0, 3.0], [30.0, 0.0, 0.0]]))[0]
    assert v_top < v_ground  # +z is up in the image


def test_rope3d_sample_denorm_height_pitch_and_round_trip():
    denorm = np.array([-0.01091203, -0.9771157, -0.2124285, 7.0043797493])  # Rope3D's sample frame
    T = cam_from_ground_from_plane(denorm)
    assert camera_height(T) == pytest.approx(7.0044, abs=1e-3)
    pitch = np.degrees(np.arcsin(-denorm[2] / np.linalg.norm(denorm[:3])))
    assert pitch == pytest.approx(12.3, abs=0.05)
    back = plane_in_cam_from_cam_from_ground(T)
    np.testing.assert_allclose(back, denorm / np.linalg.norm(denorm[:3]), atol=1e-12)


def test_camera_below_plane_and_degenerate_planes_are_refused():
    with pytest.raises(GroundPlaneError, match="below"):
        cam_from_ground_from_plane([0.0, -1.0, 0.0, -2.0])
    with pytest.raises(GroundPlaneError, match="zero normal"):
        cam_from_ground_from_plane([0.0, 0.0, 0.0, 5.0])
    with pytest.raises(GroundPlaneError, match="perpendicular"):
        cam_from_ground_from_plane([0.0, 0.0, -1.0, 5.0])  # looking straight down
    with pytest.raises(ValueError, match="NaN"):
        cam_from_ground_from_plane([np.nan, -1.0, 0.0, 5.0])


def test_plane_from_pose_matches_denorm():
    # World: z up, ground at z = 0.3; camera 6.3 m above world origin, level, looking along world +y.
    world_from_cam = np.eye(4)
    world_from_cam[:3, :3] = np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]])  # cam x->world x, cam z->world y, cam y->-z
    world_from_cam[:3, 3] = [2.0, -1.0, 6.3]
    plane = plane_in_cam_from_pose(np.linalg.inv(world_from_cam), [0.0, 0.0, 1.0, -0.3])
    np.testing.assert_allclose(plane, [0.0, -1.0, 0.0, 6.0], atol=1e-12)


def test_robust_plane_fit_ignores_outliers():
    rng = np.random.default_rng(3)
    xy = rng.uniform(-30, 30, (200, 2))
    z = -1.7 + 0.01 * xy[:, 0] - 0.02 * xy[:, 1] + rng.normal(0, 0.02, 200)
    pts = np.c_[xy, z]
    pts[:20, 2] += rng.uniform(1.0, 3.0, 20)  # 10 % of boxes on a bridge or mislabelled
    plane, inliers = fit_plane_robust(pts)
    n_true = np.array([-0.01, 0.02, 1.0]) / np.linalg.norm([-0.01, 0.02, 1.0])
    assert np.degrees(np.arccos(plane[:3] @ n_true)) < 0.3
    assert -plane[3] / plane[2] == pytest.approx(-1.7, abs=0.02)
    assert not inliers[:20].any() and inliers[20:].mean() > 0.95
