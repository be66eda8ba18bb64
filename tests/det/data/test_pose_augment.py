"""Camera-pose augmentation: the warped image and mask agree with the augmented camera."""
import cv2
import numpy as np
import torch

from sgv3d_det.config import Augment, PoseAugment
from sgv3d_det.data.augment import random_input_from_image, resize_matrix, warp
from sgv3d_det.data.pose_augment import apply_pose_augment, rotation_delta, sample_pose_params
from sgv3d_det.model.lift import rays_in_ground
from tests.det.fixtures import camera, corners, project, render

SIZE = (320, 180)  # source image (W, H)
INPUT_HW = (96, 176)  # network input (H, W): another size and aspect, so input_from_image is not the identity
IMAGE_VIEW = Augment(scale_min=0.9, scale_max=1.1, rotate_deg=4.0, flip=False, crop_jitter_px=6)


def _batch(image, labels, K, T, A, params):
    """A collated batch of one sample (float32 tensors as the loader gives them)."""
    return {"image": torch.from_numpy(image).permute(2, 0, 1).float()[None] / 255.0,
            "semantic": torch.from_numpy(labels.astype(np.int64))[None],
            "has_mask": torch.tensor([True]),
            "K": torch.from_numpy(K).float()[None], "cam_from_ground": torch.from_numpy(T).float()[None],
            "input_from_image": torch.from_numpy(A).float()[None],
            "pose_params": torch.tensor([params], dtype=torch.float32)}


def _params(focal=1.18, roll_deg=3.0, pitch_deg=-1.5):
    return [1.0, focal, np.deg2rad(roll_deg), np.deg2rad(pitch_deg), 0.0, 0.0]


def _input_frame(box, A):
    """Render one object, warp image and instance mask into the network input by A."""
    K, T = camera(size=SIZE, focal=260.0, height_m=6.0, pitch_deg=14.0)
    image, mask = render(box[None], K, T, SIZE)
    return K, T, warp(image, A, INPUT_HW), warp(mask, A, INPUT_HW, nearest=True)


def _boundary_error_px(mask: np.ndarray, box, K, T, A) -> float:
    """Mean distance (px) between a mask and the silhouette of the projected cuboid:
    |mask XOR silhouette| / silhouette perimeter (the silhouette of a convex box is the
    convex hull of its projected corners)."""
    uv, _ = project(corners(box), K, T)
    q = np.c_[uv, np.ones(8)] @ A.T
    hull = cv2.convexHull((q[:, :2] / q[:, 2:]).astype(np.float32))
    silhouette = np.zeros_like(mask, np.uint8)
    cv2.fillPoly(silhouette, [np.round(hull * 16).astype(np.int32)], 1, shift=4)
    return float(np.logical_xor(mask > 0, silhouette > 0).sum() / cv2.arcLength(hull, True))


def test_projected_corners_fit_the_warped_mask_to_half_a_pixel():
    # Measured: 0.21-0.32 px with the augmented camera, 1.7-3.7 px with the stale one.
    rng = np.random.default_rng(3)
    errors, unaugmented = [], []
    for n in range(4):
        A = random_input_from_image(rng, SIZE[::-1], INPUT_HW, IMAGE_VIEW)
        box = np.array([rng.uniform(14, 24), rng.uniform(-3, 3), 0.75, 4.2, 1.8, 1.5, rng.uniform(-np.pi, np.pi)])
        K, T, image, mask = _input_frame(box, A)
        params = _params(focal=1.0 + 0.1 * (n - 1.5), roll_deg=2.5 * (-1) ** n, pitch_deg=1.2 * (-1) ** n)
        out = apply_pose_augment(_batch(image, mask, K, T, A, params))
        warped = out["semantic"][0].numpy()
        K_aug, T_aug = out["K"][0].double().numpy(), out["cam_from_ground"][0].double().numpy()
        errors.append(_boundary_error_px(warped, box, K_aug, T_aug, A))
        unaugmented.append(_boundary_error_px(warped, box, K, T, A))  # the camera not updated
        assert _boundary_error_px(mask, box, K, T, A) < 0.5  # the rasterised source itself fits
    assert max(errors) <= 0.5, errors
    assert min(unaugmented) > 1.5, unaugmented  # the check can fail: a stale camera misses by pixels


def test_a_ground_pixel_lifted_through_the_augmented_camera_lands_on_the_same_ground_point():
    K, T = camera(size=SIZE, focal=260.0, height_m=6.0, pitch_deg=14.0)
    A = resize_matrix(SIZE[::-1], INPUT_HW)
    ground = np.array([18.0, 2.5, 0.0])
    uv, _ = project(ground[None], K, T)
    q = A @ np.array([*uv[0], 1.0])
    # A Gaussian dot on the ground point's input pixel; the warp moves it where the
    # augmented camera sees that point, found back as the dot's sub-pixel centroid.
    vv, uu = np.mgrid[0:INPUT_HW[0], 0:INPUT_HW[1]]
    dot = np.exp(-((uu - q[0]) ** 2 + (vv - q[1]) ** 2) / (2 * 1.5 ** 2))
    image = np.repeat((255 * dot)[..., None], 3, axis=2).astype(np.float32)
    batch = _batch(image, np.zeros(INPUT_HW), K, T, A, _params())
    batch["image"] = torch.from_numpy(image).permute(2, 0, 1)[None] / 255.0
    out = apply_pose_augment(batch)
    w = out["image"][0, 0].double().numpy()
    q_aug = np.array([(w * uu).sum() / w.sum(), (w * vv).sum() / w.sum(), 1.0])
    assert np.hypot(*(q_aug - q)[:2]) > 3  # the dot did move
    origin, dirs = rays_in_ground(torch.from_numpy(q_aug)[None, None], out["K"].double(),
                                  out["cam_from_ground"].double(), out["input_from_image"].double())
    t = -origin[0, 2] / dirs[0, 0, 0, 2]
    landed = (origin[0] + t * dirs[0, 0, 0]).numpy()
    np.testing.assert_allclose(landed, ground, atol=0.05)  # 5 cm at 18 m (the centroid is sub-pixel)


def test_the_rotation_is_about_the_camera_centre_and_orthonormal():
    K, T = camera(size=SIZE, focal=260.0)
    r = rotation_delta(torch.tensor([0.03], dtype=torch.float64), torch.tensor([-0.01], dtype=torch.float64))[0]
    np.testing.assert_allclose((r @ r.T).numpy(), np.eye(3), atol=1e-12)
    A = np.eye(3)
    out = apply_pose_augment(_batch(np.zeros((180, 320, 3), np.uint8), np.zeros((180, 320)), K, T, A, _params()))
    T_aug = out["cam_from_ground"][0].double().numpy()
    centre = lambda M: -M[:3, :3].T @ M[:3, 3]  # noqa: E731
    np.testing.assert_allclose(centre(T_aug), centre(T), atol=1e-5)
    assert out["K"][0, 0, 2] == K[0, 2] and abs(out["K"][0, 0, 0] - 1.18 * K[0, 0]) < 1e-3


def test_samples_without_flags_are_untouched_and_rows_without_masks_stay_unknown():
    K, T = camera(size=SIZE, focal=260.0)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (180, 320, 3)).astype(np.uint8)
    off = _batch(image, np.ones((180, 320)), K, T, np.eye(3), [0.0, 1.3, 0.1, 0.1, 0.0, 0.5])
    out = apply_pose_augment(off)
    for key in ("image", "semantic", "K", "cam_from_ground"):
        assert torch.equal(out[key], off[key]), key
    no_mask = _batch(image, -np.ones((180, 320)), K, T, np.eye(3), _params())
    no_mask["has_mask"] = torch.tensor([False])
    assert (apply_pose_augment(no_mask)["semantic"] == -1).all()


def test_brightness_follows_the_official_rule():
    K, T = camera(size=SIZE, focal=260.0)
    image = np.full((180, 320, 3), 40, np.uint8)  # grey 40: beta = u * (100 - 40), at most 50
    out = apply_pose_augment(_batch(image, np.zeros((180, 320)), K, T, np.eye(3), [0, 1, 0, 0, 1.0, 0.5]))
    np.testing.assert_allclose(out["image"].mean().item() * 255, 40 + 0.5 * 60, atol=1e-3)
    out = apply_pose_augment(_batch(image, np.zeros((180, 320)), K, T, np.eye(3), [0, 1, 0, 0, 1.0, 0.99]))
    np.testing.assert_allclose(out["image"].mean().item() * 255, 40 + 50, atol=1e-3)


def test_sampled_parameters_follow_the_config():
    rng = np.random.default_rng(0)
    draws = np.array([sample_pose_params(rng, PoseAugment()) for _ in range(4000)])
    assert abs(draws[:, 0].mean() - 0.5) < 0.03 and abs(draws[:, 4].mean() - 0.3) < 0.03
    assert abs(draws[:, 1].std() - 0.2) < 0.01 and abs(np.rad2deg(draws[:, 2]).std() - 2.0) < 0.1
    assert abs(np.rad2deg(draws[:, 3]).std() - 0.67) < 0.03
    off = np.array([sample_pose_params(rng, PoseAugment(p=0.0, brightness_p=0.0)) for _ in range(100)])
    assert off[:, 0].sum() == 0 and off[:, 4].sum() == 0
