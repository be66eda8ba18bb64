"""Sun shadows: the box shadow's geometry against hand-computed numbers and against the synthetic
renderer's own shadows, the estimate from rendered frames against the scene's true sun, and
compose casting them (or not, as the paper)."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.geometry.boxes import box_corners
from sgv3d_data.pipeline.compose import ComposeConfig
from sgv3d_data.pipeline.shadows import (ShadowAccumulator, ShadowEstimateConfig, ShadowModel, cast_shadows,
                                         shadow_mask, shadow_polygon, shadow_ratio)
from sgv3d_data.pipeline.traffic_map import group_index
from sgv3d_data.synth import SceneRenderer, make_scene
from sgv3d_data.synth.render import sun_shadow
from sgv3d_data.synth.traffic import TrafficConfig


def _area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def true_model(scene) -> ShadowModel:
    """The scene's sun as a shadow model in its main view's ground frame (which is W)."""
    direction, length, factor = sun_shadow(scene.look)
    return ShadowModel(direction, length, (factor,) * 3)


def test_a_box_shadow_is_its_footprint_stretched_by_height_times_length():
    # 4 x 2 x 1.5 m box centred at (10, 0, 0.75), heading +x; sun shadow along +x, 2 m per metre of height:
    # the top corners land 3 m past the front, so the shadow is x in [8, 15], y in [-1, 1]: 14 m^2
    polygon = shadow_polygon([10, 0, 0.75, 4, 2, 1.5, 0.0], ShadowModel(0.0, 2.0, (0.7, 0.7, 0.7)))
    assert polygon[:, 0].min() == pytest.approx(8.0) and polygon[:, 0].max() == pytest.approx(15.0)
    assert np.abs(polygon[:, 1]).max() == pytest.approx(1.0)
    assert _area(polygon) == pytest.approx(14.0, abs=1e-4)
    # sideways (+y, 1 m per metre): y in [-1, 2.5] over the 4 m length: 14 m^2 again
    side = shadow_polygon([10, 0, 0.75, 4, 2, 1.5, 0.0], ShadowModel(np.pi / 2, 1.0, (0.7, 0.7, 0.7)))
    assert side[:, 1].max() == pytest.approx(2.5) and _area(side) == pytest.approx(14.0, abs=1e-4)


def test_the_shadow_mask_matches_the_renderers_shadow_of_the_same_box():
    scene = make_scene(2, domain="target", seed=0, width=320, height=180, frames=2)
    renderer = SceneRenderer(scene)
    box = np.array([18.0, -1.5, 0.75, 4.4, 1.8, 1.5, 0.4])
    truth = renderer._shadow_mask([box_corners(box[None])[0]])  # the renderer's own shadow of the box's corners
    mine = shadow_mask(renderer.camera, box[None], true_model(scene))
    assert truth.sum() > 100
    assert (truth & mine).sum() / (truth | mine).sum() > 0.95


@pytest.fixture(scope="module")
def target_frames():
    """20 rendered frames of a target-domain scene (low sun, long shadows) and their plain median."""
    scene = make_scene(2, domain="target", seed=0, width=480, height=270, frames=20,
                       traffic=TrafficConfig(frame_interval_s=10.0))
    renderer = SceneRenderer(scene)
    frames = [renderer.render(t) for t in range(20)]
    background = np.median(np.stack([f.image for f in frames]), axis=0).astype(np.uint8)
    return scene, renderer, frames, background


def test_the_estimate_finds_the_scenes_sun(target_frames):
    scene, renderer, frames, background = target_frames
    acc = ShadowAccumulator(renderer.camera)
    for f in frames:
        boxes = np.array([o.box for o in f.objects]).reshape(-1, 7)
        foreground = np.abs(f.image.astype(int) - background.astype(int)).max(axis=-1) > 30
        acc.add(f.image, background, boxes[:, :2], group_index([o.category for o in f.objects]), foreground)
    got, truth = acc.finish(), true_model(scene)
    assert got is not None
    turn = np.degrees(abs((got.direction - truth.direction + np.pi) % (2 * np.pi) - np.pi))
    assert turn < 20.0
    assert 0.65 < got.length_per_m / truth.length_per_m < 1.35
    assert np.allclose(got.factor, truth.factor, atol=0.04)
    assert got.score > 1.5 * got.baseline


def test_frames_without_shadows_give_no_model(target_frames):
    _, renderer, frames, background = target_frames
    acc = ShadowAccumulator(renderer.camera)
    for f in frames:  # only brighter than the background: nothing darkens as a shadow does
        image = np.maximum(f.image, background)
        boxes = np.array([o.box for o in f.objects]).reshape(-1, 7)
        acc.add(image, background, boxes[:, :2], group_index([o.category for o in f.objects]),
                (image != background).any(axis=-1))
    assert acc.finish() is None


def test_shadow_ratio_keeps_only_even_darkening():
    background = np.full((1, 4, 3), 200, np.uint8)
    frame = np.array([[[140, 140, 140], [140, 60, 140], [198, 198, 198], [230, 230, 230]]], np.uint8)
    ratio = shadow_ratio(frame, background, ShadowEstimateConfig())
    assert ratio[0, 0] == pytest.approx(0.7) and np.isnan(ratio[0, 1:]).all()


def test_cast_shadows_darkens_only_the_allowed_ground_by_the_factor():
    scene = make_scene(2, domain="target", seed=0, width=320, height=180, frames=2)
    camera = SceneRenderer(scene).camera
    image = np.full((180, 320, 3), 100, np.uint8)
    model = ShadowModel(0.5, 2.0, (0.5, 0.6, 0.7))
    box = np.array([[20.0, 0.0, 0.75, 4.4, 1.8, 1.5, 0.0]])
    out, mask = cast_shadows(image, camera, box, model)
    assert mask.any() and (out[mask] == (50, 60, 70)).all() and (out[~mask] == 100).all()
    allowed = np.zeros((180, 320), bool)
    allowed[:, :160] = True
    out, part = cast_shadows(image, camera, box, model, allowed)
    assert (part == (mask & allowed)).all() and (image == 100).all()  # the input is untouched


def test_compose_validates_the_shadow_option():
    assert ComposeConfig().shadow == "none" and ComposeConfig(shadow="cast").shadow == "cast"
    with pytest.raises(ValueError, match="shadow must be one of cast, none"):
        ComposeConfig(shadow="soft")


def test_a_model_survives_its_array_and_no_model_is_none():
    model = ShadowModel(1.0, 2.5, (0.7, 0.72, 0.75), 0.4, 0.1)
    back = ShadowModel.from_array(model.as_array())
    assert back.length_per_m == pytest.approx(2.5) and back.factor == pytest.approx(model.factor)
    assert ShadowModel.from_array(np.full(7, np.nan)) is None
