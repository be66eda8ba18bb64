import numpy as np
import pytest
import torch

from sgv3d_det.config import Augment
from sgv3d_det.data.augment import random_input_from_image, resize_matrix, warp
from sgv3d_det.model.lift import CalibrationError, check_sees_ground, feature_pixel_centres, get_geometry
from tests.det.fixtures import camera


def _lift_pixel(uv, heights, K, T, A):
    pixels = torch.tensor([[[uv[0], uv[1], 1.0]]], dtype=torch.float64)  # (1, 1, 3)
    pts, valid = get_geometry(torch.tensor(heights, dtype=torch.float64), pixels,
                              torch.tensor(K)[None], torch.tensor(T)[None], torch.tensor(A)[None])
    return pts[0, :, 0, 0].numpy(), valid[0, :, 0, 0].numpy()


def test_known_value_45_degree_ray():
    # Camera 6 m up pitched 45 deg: the principal ray meets z = 0 at x = 6 and z = 1 at x = 5.
    K, T = camera(height_m=6.0, pitch_deg=45.0, size=(640, 360))
    pts, valid = _lift_pixel(K[:2, 2], [0.0, 1.0], K, T, np.eye(3))
    assert valid.all()
    np.testing.assert_allclose(pts, [[6.0, 0.0, 0.0], [5.0, 0.0, 1.0]], atol=1e-9)


def test_pixel_left_of_centre_lands_at_positive_y():
    # Asymmetric check: image left (small u) is +y (left) in G.
    K, T = camera()
    pts, _ = _lift_pixel((100.0, 300.0), [0.0], K, T, np.eye(3))
    assert pts[0, 1] > 0 and pts[0, 0] > 0


def test_rays_above_horizon_are_dropped():
    K, T = camera(pitch_deg=10.0)
    _, valid = _lift_pixel((320.0, 5.0), [0.0, 1.0], K, T, np.eye(3))  # top row looks at the sky
    assert not valid.any()


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_augmented_pixel_lifts_to_the_same_ground_point(seed):
    K, T = camera()
    rng = np.random.default_rng(seed)
    A = random_input_from_image(rng, (360, 640), (320, 576), Augment(0.8, 1.2, 10.0, True, 20))
    image = np.zeros((360, 640), np.float32)
    image[:] = np.add.outer(np.arange(360.0), 2 * np.arange(640.0))  # smooth, asymmetric ramp
    warped = warp(image, A, (320, 576))
    for p in ([400.0, 300.0], [150.0, 250.0], [320.0, 200.0]):
        q = A @ np.array([p[0], p[1], 1.0])
        ref, _ = _lift_pixel(p, [0.0, 1.2], K, T, np.eye(3))
        aug, _ = _lift_pixel(q[:2], [0.0, 1.2], K, T, A)
        np.testing.assert_allclose(aug, ref, atol=1e-6)
        # ...and the augmented image shows the same content at q.
        qi = np.round(q[:2]).astype(int)
        if 0 <= qi[0] < 576 and 0 <= qi[1] < 320:
            p_back = np.linalg.inv(A) @ np.array([qi[0], qi[1], 1.0])
            assert abs(warped[qi[1], qi[0]] - (p_back[1] + 2 * p_back[0])) < 0.5


def test_resize_keeps_pixel_centres():
    A = resize_matrix((360, 640), (180, 320))
    np.testing.assert_allclose(A @ [0.5, 0.5, 1], [0, 0, 1])  # the 2x2 block's centre -> pixel 0


def test_feature_centres():
    c = feature_pixel_centres((2, 3), 16)
    assert c.shape == (2, 3, 3)
    assert c[1, 2, 0] == 2 * 16 + 7.5 and c[1, 2, 1] == 16 + 7.5


def test_calibration_above_horizon_is_refused():
    K, T = camera(pitch_deg=12.0)
    check_sees_ground(K, T, 640, 360)
    K_up, T_up = camera(pitch_deg=-40.0)  # camera looking 40 deg up: the whole image is sky
    with pytest.raises(CalibrationError, match="above the horizon"):
        check_sees_ground(K_up, T_up, 640, 360)


def test_inverse_3x3_matches_linalg_inv_and_round_trips():
    from sgv3d_det.model.lift import inverse_3x3
    g = torch.Generator().manual_seed(0)
    m = torch.randn(5, 3, 3, generator=g, dtype=torch.float64) + 3 * torch.eye(3, dtype=torch.float64)
    inv = inverse_3x3(m)
    assert torch.allclose(inv, torch.linalg.inv(m), atol=1e-12)
    assert torch.allclose(m @ inv, torch.eye(3, dtype=torch.float64).expand(5, 3, 3), atol=1e-12)
    # Known value: an intrinsics matrix inverts to (1/f, -c/f) by hand.
    K = torch.tensor([[500.0, 0.0, 320.0], [0.0, 400.0, 180.0], [0.0, 0.0, 1.0]], dtype=torch.float64)
    want = torch.tensor([[1 / 500, 0.0, -320 / 500], [0.0, 1 / 400, -180 / 400], [0.0, 0.0, 1.0]], dtype=torch.float64)
    assert torch.allclose(inverse_3x3(K), want, atol=1e-15)
