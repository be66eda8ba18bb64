"""KITTI/Rope3D and DAIR-V2X-I box conversions: round trips and independent constructions."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sgv3d_data.geometry.boxes import box_corners, wrap_angle
from sgv3d_data.geometry.dair import ground_boxes_from_lidar, ground_from_lidar, lidar_boxes_from_ground
from sgv3d_data.geometry.ground import cam_from_ground_from_plane
from sgv3d_data.geometry.kitti_label import (
    LabelFormatError,
    format_kitti_line,
    ground_boxes_from_kitti,
    kitti_from_ground_boxes,
    parse_kitti_line,
)
from tests.conftest import pitched_camera_plane
from tests.readers.fake_datasets import dair_cam_from_lidar


def rope3d_world_corners(hwl_xyz_ry, denorm):
    """Camera-frame corners of a Rope3D label built as docs/datasets.md states, from scratch.

    Up = the ground normal; heading = (cos ry, 0, -sin ry) projected on the ground plane;
    the box spans [0, h] above its bottom centre. Returns (8, 3) in no particular order.
    """
    h, w, l, x, y, z, ry = hwl_xyz_ry
    up = np.asarray(denorm[:3]) / np.linalg.norm(denorm[:3])
    d = np.array([np.cos(ry), 0.0, -np.sin(ry)])
    fwd = d - (d @ up) * up
    fwd /= np.linalg.norm(fwd)
    side = np.cross(up, fwd)
    bottom = np.array([x, y, z])
    return np.array([bottom + a * l / 2 * fwd + b * w / 2 * side + c * h * up
                     for a in (-1, 1) for b in (-1, 1) for c in (0, 1)])


def _same_point_sets(a, b, atol):
    a, b = np.asarray(a), np.asarray(b)
    dist = np.linalg.norm(a[:, None] - b[None], axis=-1)
    assert dist.min(axis=1).max() < atol and dist.min(axis=0).max() < atol


DENORM = pitched_camera_plane(6.0, 12.0, roll_deg=1.5)  # roll and pitch make every shortcut visible


def test_worked_example_from_conventions_doc():
    """docs/conventions.md: camera 6 m up, pitch 12 deg; a car 30 m ahead, 3 m left, heading 30 deg left."""
    T = cam_from_ground_from_plane(pitched_camera_plane(6.0, 12.0))
    g = np.array([[30.0, 3.0, 0.75, 4.5, 1.8, 1.5, np.deg2rad(30.0)]])
    kitti = kitti_from_ground_boxes(g, T)[0]
    p = np.deg2rad(12.0)
    # Bottom centre (30, 3, 0) in C, by hand: x_C = -3; y_C = 6 cos p - 30 sin p; z_C = 30 cos p + 6 sin p.
    np.testing.assert_allclose(kitti[3:6], [-3.0, 6 * np.cos(p) - 30 * np.sin(p), 30 * np.cos(p) + 6 * np.sin(p)])
    np.testing.assert_allclose(kitti[:3], [1.5, 1.8, 4.5])
    # (cos ry, 0, -sin ry) has G coordinates (-sin ry cos p, -cos ry): yaw 30 deg needs
    # tan(30 deg) = cos ry / (sin ry cos p) with both negative, ry = -(pi/2 + atan(tan(30 deg) cos p)).
    assert kitti[6] == pytest.approx(-(np.pi / 2 + np.arctan(np.tan(np.deg2rad(30.0)) * np.cos(p))))


def test_kitti_to_ground_matches_rope3d_construction():
    T = cam_from_ground_from_plane(DENORM)
    lab = np.array([[1.6, 1.9, 4.6, -3.0, 4.4, 31.0, 0.7], [1.7, 0.6, 0.5, 5.0, 3.0, 18.0, -2.5],
                    [3.2, 2.5, 11.0, 9.0, 2.0, 60.0, 2.9]])
    g = ground_boxes_from_kitti(lab, T)
    corners_c = box_corners(g) @ T[:3, :3].T + T[:3, 3]
    for i in range(len(lab)):
        _same_point_sets(corners_c[i], rope3d_world_corners(lab[i], DENORM), atol=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(-30, 30), y=st.floats(-20, 20), l=st.floats(0.3, 15), w=st.floats(0.3, 3), h=st.floats(0.5, 4),
    yaw=st.floats(-np.pi, np.pi), pitch=st.floats(5, 25), roll=st.floats(-3, 3),
)
def test_kitti_round_trip(x, y, l, w, h, yaw, pitch, roll):
    T = cam_from_ground_from_plane(pitched_camera_plane(5.5, pitch, roll))
    g = np.array([[x + 40, y, h / 2, l, w, h, yaw]])
    back = ground_boxes_from_kitti(kitti_from_ground_boxes(g, T), T)
    np.testing.assert_allclose(back[0, :6], g[0, :6], atol=1e-9)
    assert abs(wrap_angle(back[0, 6] - g[0, 6])) < 1e-9


def test_label_line_format_and_parse():
    line = format_kitti_line("car", 0.25, 1, [10, 20, 110, 90.5], [1.5, 1.8, 4.2, 1.0, 5.5, 30.0, -1.2], score=0.93)
    lab = parse_kitti_line(line)
    assert lab.type == "car" and lab.occluded == 1 and lab.score == pytest.approx(0.93)
    np.testing.assert_allclose(lab.hwl_xyz_ry, [1.5, 1.8, 4.2, 1.0, 5.5, 30.0, -1.2], atol=1e-6)
    assert lab.alpha == pytest.approx(-1.2 - np.arctan2(1.0, 30.0), abs=1e-6)
    with pytest.raises(LabelFormatError, match="columns"):
        parse_kitti_line("car 0 0 0 1 2 3")
    with pytest.raises(LabelFormatError, match="NaN"):
        parse_kitti_line("car 0 0 0 1 2 3 4 nan 1 1 1 1 1 1")
    with pytest.raises(LabelFormatError, match="16"):
        parse_kitti_line("car 0 0 0 1 2 3 4 1 1 1 1 1 1 1", require_score=True)


def _lidar_setup():
    """A DAIR-like rig: road 1.8 m below L's z = 0, tilted 1 deg; camera 7 m above the road."""
    tilt = np.deg2rad(1.0)
    n_l = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    plane_l = np.concatenate([n_l, [1.8]])  # n . p + 1.8 = 0: z ~ -1.8
    return plane_l, dair_cam_from_lidar(yaw_deg=20.0, pitch_deg=14.0, height_m=5.2)


def test_dair_round_trip_and_height():
    plane_l, cam_from_lidar = _lidar_setup()
    T = ground_from_lidar(plane_l, cam_from_lidar)
    # The camera sits at L (0, 0, 5.2): its height above the road is the distance to the plane.
    camera_in_g = T @ np.linalg.inv(cam_from_lidar) @ [0, 0, 0, 1]
    assert camera_in_g[2] == pytest.approx(5.2 * np.cos(np.deg2rad(1.0)) + 1.8, abs=1e-9)
    np.testing.assert_allclose(camera_in_g[:2], 0.0, atol=1e-9)
    boxes_l = np.array([[30.0, 12.0, -1.0, 4.5, 1.9, 1.6, 0.3], [55.0, -8.0, -0.9, 12.0, 2.6, 3.4, -2.0]])
    g = ground_boxes_from_lidar(boxes_l, T)
    np.testing.assert_allclose(lidar_boxes_from_ground(g, T), boxes_l, atol=1e-9)
    # Independent check of the centre: a plain 4x4 product.
    np.testing.assert_allclose(g[:, :3], (boxes_l[:, :3] @ T[:3, :3].T) + T[:3, 3], atol=1e-12)
    # Heading: L's yaw is measured from L's x; G's x is the camera's ground-projected axis (20 deg off).
    assert g[0, 6] == pytest.approx(wrap_angle(0.3 - np.deg2rad(20.0)), abs=np.deg2rad(0.1))
