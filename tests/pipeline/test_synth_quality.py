"""Quality bounds of the SSDG steps on the synthetic world (the figures of docs/ssdg.md).

Small renders (320x180) keep this under a minute; ``bench/ssdg_quality.py`` measures
the figures of docs/ssdg.md on a 640x360 world, running every step as its command.
"""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from sgv3d_data.geometry.boxes import bev_footprints, box_corners
from sgv3d_data.imageio import decode_rgb, decode_valid_mask
from sgv3d_data.pipeline.background import BackgroundConfig, FrameStack, temporal_median
from sgv3d_data.pipeline.background_fill import fill_ghosts
from sgv3d_data.pipeline.background_step import object_pixels, shadow_band
from sgv3d_data.pipeline.compose import ComposeConfig, SourceLayer, compose_layers
from sgv3d_data.pipeline.masks import hull_masks, object_depths
from sgv3d_data.pipeline.overlap import box_iou, footprints_overlap
from sgv3d_data.pipeline.rectify import RectifyConfig, dst_pix_from_src_pix, rectify_arrays
from sgv3d_data.pipeline.rectify_step import rectify_sample
from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import create_segmenter
from sgv3d_data.synth import SceneRenderer, TrafficConfig, make_scene

from .synth_frames import background_sample, frame_sample, turned_view
from .toy_world import iou, psnr

W, H, FRAMES = 320, 180, 24


def median_background(frames, mask_objects=True):
    samples = [frame_sample(f, f"f{t}", "scene0") for t, f in enumerate(frames)]
    with FrameStack(len(frames), H, W, with_masks=mask_objects) as stack:
        for t, (f, s) in enumerate(zip(frames, samples)):
            stack.put(t, f.image, object_pixels(s, 3) if mask_objects else None)
        return temporal_median(stack, use_masks=mask_objects)


@pytest.fixture(scope="module")
def traffic():
    scene = make_scene(0, domain="source", seed=0, width=W, height=H, frames=FRAMES)
    renderer = SceneRenderer(scene)
    return renderer, [renderer.render(t) for t in range(FRAMES)]


def test_background_psnr_with_moving_traffic(traffic):
    renderer, frames = traffic
    truth = renderer.background.image(renderer.scene.look)
    assert psnr(median_background(frames).image, truth) >= 35


def test_masked_median_removes_a_vehicle_stopped_for_70_percent_of_the_frames():
    # World seed 2, scene 1: its parked car is large in view (1,782 px at 320x180).
    scene = make_scene(1, domain="source", seed=2, width=W, height=H, frames=FRAMES,
                       traffic=TrafficConfig(stopped_vehicle_fraction=0.7))
    renderer = SceneRenderer(scene)
    frames = [renderer.render(t) for t in range(FRAMES)]
    parked = scene.traffic.parked
    held = int(round(0.7 * FRAMES))
    pixels = np.zeros((H, W), bool)  # where the parked vehicle is seen while it is parked
    for f in frames[:held]:
        pixels |= np.isin(f.instance, [k + 1 for k, o in enumerate(f.objects) if o.track_id == parked])
    assert pixels.sum() > 300
    truth = renderer.background.image(scene.look).astype(int)
    burnt = lambda img: (np.abs(img.astype(int) - truth).max(-1) > 25)[pixels].mean()  # noqa: E731
    assert burnt(median_background(frames, mask_objects=False).image) > 0.3  # the plain median keeps it
    assert burnt(median_background(frames).image) < 0.01


@pytest.mark.parametrize("name, bound", [("bgdiff", 0.8), ("hull", 0.65), ("grabcut", 0.7)])
def test_segmenter_mean_iou_on_unoccluded_objects(traffic, name, bound):
    renderer, frames = traffic
    background = median_background(frames).image
    ious = []
    for f in frames:
        s = frame_sample(f, "x", "scene0")
        instance, _, _ = segment_arrays(create_segmenter(name), f.image, s.objects, f.camera, background)
        for k, o in enumerate(f.objects):
            if o.occlusion == 0 and o.truncation == 0 and o.visible_pixels >= 150:
                ious.append(iou(instance == k + 1, f.instance == k + 1))
    assert len(ious) >= 10
    assert np.mean(ious) >= bound, (name, np.mean(ious))


def rotated_pair(t=5):
    scene = make_scene(0, domain="source", seed=0, width=W, height=H, frames=FRAMES)
    K2 = scene.view.K @ np.diag([1.15, 1.12, 1.0])  # other focal lengths and principal point
    K2[:2, 2] += (7.3, -4.1)
    view2 = turned_view(scene.view, K2, pitch_deg=3.0, roll_deg=-1.5, width=W + 32, height=H + 8)
    first, second = SceneRenderer(scene), SceneRenderer(scene, view2)
    return first, second, first.render(t), second.render(t)


def test_rectified_render_matches_the_rotated_camera_render():
    first, second, a, b = rotated_pair()
    src, dst = frame_sample(a, "a", "scene0"), frame_sample(b, "b", "rotated")
    assert abs(src.camera_height - dst.camera_height) < 1e-9
    rect = rectify_sample(src, background_sample(b.image, b, "rotated"), RectifyConfig(height_mode="shift"))
    image, valid = decode_rgb(rect.image), decode_valid_mask(rect.valid_mask)
    assert valid.mean() > 0.5
    # The second render is a fresh frame (its own sensor noise, its own sampling of edges).
    assert psnr(image, b.image, valid) >= 30
    # Labels: the shifted boxes' projected corners land on the warped source pixels.
    h = dst_pix_from_src_pix(src.camera, dst.camera)
    uv_src, _ = src.camera.project_ground(box_corners(src.objects.boxes))
    warped = np.concatenate([uv_src, np.ones(uv_src.shape[:-1] + (1,))], -1) @ h.T
    kept = [int(o.split("#")[1]) for o in rect.objects.origin]
    uv_dst, _ = dst.camera.project_ground(box_corners(rect.objects.boxes))
    assert len(kept) >= 3
    assert np.abs(warped[kept, :, :2] / warped[kept, :, 2:] - uv_dst).max() < 0.5


def test_compose_invariants_on_synth(traffic):
    renderer, frames = traffic
    first, second, _, b = rotated_pair()
    background = second.background.image(second.scene.look)
    layers = []
    frame_bg = median_background(frames).image
    for f in frames[::4]:
        s = frame_sample(f, "x", "scene0")
        instance, objects, _ = segment_arrays(create_segmenter("bgdiff"), f.image, s.objects, f.camera, frame_bg)
        rect = rectify_arrays(f.image, np.ones((H, W), bool), instance, objects, f.camera, b.camera)
        layers.append(SourceLayer(rect.image, rect.valid, rect.instance, rect.objects,
                                  object_depths(b.camera, rect.objects.boxes)))
    config = ComposeConfig(t_iou=0.25)
    comp = compose_layers(background, layers, config, np.random.default_rng(0), b.camera)
    assert len(comp.objects) >= 4
    feet = bev_footprints(comp.objects.boxes)
    hulls = hull_masks(b.camera, comp.objects.boxes)
    for k in range(len(comp.objects)):
        others = [j for j in range(len(comp.objects)) if j != k]
        assert not footprints_overlap(feet[k], feet[others]).any()
        mine = comp.instance == k + 1
        grown = cv2.dilate(hulls[k].astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # HULL_TOLERANCE_PX
        assert mine.any() and not (mine & ~grown).any()  # inside its projected 3D box
    placed_boxes = np.array([layers[j].objects.box2d[o] for j, o in comp.placed])
    for k in range(len(placed_boxes)):
        assert (box_iou(placed_boxes[k], np.delete(placed_boxes, k, 0)) < config.t_iou).all()
    untouched = comp.instance == 0
    assert np.array_equal(comp.image[untouched], background[untouched])


def test_filled_background_removes_a_vehicle_that_never_moves_and_its_shadow():
    # The parked car stands through every frame: the masked median keeps it (never free), the fill removes it.
    scene = make_scene(1, domain="source", seed=2, width=W, height=H, frames=FRAMES,
                       traffic=TrafficConfig(stopped_vehicle_fraction=1.0))
    renderer = SceneRenderer(scene)
    frames = [renderer.render(t) for t in range(FRAMES)]
    truth = renderer.background.image(scene.look).astype(int)
    car = np.zeros((H, W), bool)
    for f in frames:
        car |= np.isin(f.instance, [k + 1 for k, o in enumerate(f.objects) if o.track_id == scene.traffic.parked])
    band_px = BackgroundConfig().shadow_band_px(W)
    with FrameStack(len(frames), H, W, with_masks=True) as stack:
        for t, f in enumerate(frames):
            mask = object_pixels(frame_sample(f, f"f{t}", "scene1"), 3)
            stack.put(t, f.image, mask, shadow_band(mask, band_px))
        estimate = temporal_median(stack)
    filled = fill_ghosts(estimate)
    # Measured: car pixels more than 60 levels off 96 % -> 6 %, their PSNR 8.1 -> 19.3 dB (the car
    # stands over kerb, pavement and grass, which inpainting blends), the whole image 23.7 -> 31.6 dB.
    ghost = {name: (np.abs(image.astype(int) - truth).max(-1) > 60)[car].mean() for name, image in
             (("median", estimate.image), ("filled", filled.image))}
    assert ghost["median"] > 0.9 and ghost["filled"] < 0.1
    truth = truth.astype(np.uint8)
    assert psnr(filled.image, truth, car) > psnr(estimate.image, truth, car) + 8
    assert psnr(filled.image, truth) > psnr(estimate.image, truth) + 5
    assert filled.filled[car].mean() > 0.9 and filled.filled_fraction < 0.1
