"""Rectification (Eq. 10-11) against two independent ray-cast renders of one scene."""
from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.boxes import box_corners
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.imageio import decode_instance_mask, decode_rgb, decode_valid_mask
from sgv3d_data.pipeline.rectify import (
    RectifyConfig, dst_pix_from_src_pix, rectify_arrays, shift_boxes_to_camera, source_pixel_boxes,
)
from sgv3d_data.pipeline.rectify_step import EncodedValidMasks, rectify_sample
from sgv3d_data.sample import Objects
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .toy_world import CAM, ToyCamera, psnr, render, toy_sample

# The same centre, rotated (pitch, roll) and with other intrinsics and size.
OTHER = ToyCamera(width=256, height=144, fx=250.0, fy=247.0, cx=131.0, cy=70.4, height_m=6.0, pitch_deg=17.0,
                  roll_deg=-2.0)
BOXES = np.array([[17.0, 2.0, 0.75, 4.3, 1.9, 1.5, 0.4], [26.0, -3.5, 1.6, 9.0, 2.5, 3.2, -0.2]])
COLOURS = [(210, 40, 40), (40, 60, 200)]


def cam(toy: ToyCamera) -> Camera:
    return Camera(toy.K, toy.cam_from_ground, toy.width, toy.height)


def test_homography_of_a_camera_to_itself_is_the_identity():
    assert np.allclose(dst_pix_from_src_pix(cam(CAM), cam(CAM)), np.eye(3), atol=1e-12)


def test_homography_maps_rays_by_hand():
    # A ground point seen by both cameras: its pixels must be related by the homography.
    point = np.array([14.0, -2.2, 0.4])
    uv_src, _ = cam(CAM).project_ground(point)
    uv_dst, _ = cam(OTHER).project_ground(point)
    h = dst_pix_from_src_pix(cam(CAM), cam(OTHER)) @ np.append(uv_src, 1.0)
    assert np.allclose(h[:2] / h[2], uv_dst, atol=1e-9)


def test_rectified_image_matches_the_second_render():
    src_img, src_inst = render(CAM, BOXES, COLOURS)
    dst_img, dst_inst = render(OTHER, BOXES, COLOURS)
    objects = Objects(category=["car", "truck"], source_category=["Car", "Truck"], boxes=BOXES, score=[1, 1],
                      box2d=np.zeros((2, 4)), truncated=[0, 0], occluded=[0, 0])
    rect = rectify_arrays(src_img, np.ones(src_img.shape[:2], bool), src_inst, objects, cam(CAM), cam(OTHER))
    assert rect.image.shape == dst_img.shape and rect.valid.shape == dst_img.shape[:2]
    assert 0.5 < rect.valid.mean() < 1.0  # the rotated view sees beyond the source on some sides
    # Compare away from object edges, where bilinear sampling of a hard edge differs from a fresh render.
    edges = np.zeros_like(rect.valid)
    for k in (1, 2):
        m = dst_inst == k
        grown = np.zeros_like(m)
        for dv in (-1, 0, 1):
            for du in (-1, 0, 1):
                grown |= np.roll(np.roll(m, dv, 0), du, 1)
        edges |= grown & ~m
    assert psnr(rect.image, dst_img, rect.valid & ~edges) >= 30
    assert psnr(rect.image, dst_img, rect.valid) >= 25  # edges included
    agree = (rect.instance == dst_inst)[rect.valid].mean()
    assert agree > 0.99
    assert np.array_equal(rect.kept, [0, 1])
    assert np.allclose(rect.objects.boxes, BOXES)  # same height: no shift


@pytest.mark.parametrize("dz", [0.25, -0.18])
def test_shifted_labels_land_on_the_warped_source_pixels(dz):
    other_height = ToyCamera(**{**OTHER.__dict__, "height_m": 6.0 + dz})
    src, dst = cam(CAM), cam(other_height)
    shifted = shift_boxes_to_camera(BOXES, src, dst)
    assert np.allclose(shifted[:, 2] - BOXES[:, 2], dz) and np.allclose(shifted[:, [0, 1, 3, 4, 5, 6]],
                                                                         BOXES[:, [0, 1, 3, 4, 5, 6]])
    uv_src, _ = src.project_ground(box_corners(BOXES))  # (2, 8, 2)
    uv_dst, _ = dst.project_ground(box_corners(shifted))
    h = dst_pix_from_src_pix(src, dst)
    warped = np.concatenate([uv_src, np.ones(uv_src.shape[:-1] + (1,))], -1) @ h.T
    assert np.abs(warped[..., :2] / warped[..., 2:] - uv_dst).max() < 0.5


def test_objects_out_of_view_are_dropped_and_boxes_come_from_the_warped_mask():
    boxes = np.vstack([BOXES, [[-8.0, 0.0, 0.75, 4.0, 1.8, 1.5, 0.0]], [[18.0, 40.0, 0.75, 4.0, 1.8, 1.5, 0.0]]])
    img, inst = render(CAM, boxes[:2], COLOURS)
    objects = Objects(category=["car"] * 4, source_category=["Car"] * 4, boxes=boxes, score=np.ones(4),
                      box2d=np.zeros((4, 4)), truncated=np.zeros(4), occluded=np.zeros(4),
                      origin=[None] * 4)
    rect = rectify_arrays(img, np.ones(img.shape[:2], bool), inst, objects, cam(CAM), cam(OTHER))
    assert rect.kept.tolist() == [0, 1]
    for k in range(2):
        v, u = np.nonzero(rect.instance == k + 1)
        assert rect.objects.box2d[k].tolist() == [u.min(), v.min(), u.max(), v.max()]


def test_rectify_command(tmp_path):
    low = ToyCamera(**{**OTHER.__dict__, "height_m": 6.2})
    high = ToyCamera(**{**OTHER.__dict__, "height_m": 7.0})
    sources = write_shard_set(tmp_path / "src", [
        toy_sample("s0", CAM, BOXES, COLOURS, with_instance_mask=True),
        toy_sample("s1", CAM, BOXES[:1], COLOURS[:1], with_instance_mask=False),
    ])
    bg = []
    for cam_id, toy in (("cam0", CAM), ("low", low), ("high", high)):
        row = toy_sample(f"background@{cam_id}", toy, [], [], camera_id=cam_id, kind="background")
        bg.append(row)
    backgrounds = write_shard_set(tmp_path / "bg", bg)
    out = tmp_path / "rect"
    res = CliRunner().invoke(ssdg, ["rectify", str(sources), str(backgrounds), str(out), "--height-mode", "shift",
                                    "--json", "--quiet"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["rows"] == 2 and summary["skipped_height"] == 2  # 'high' is 1 m above
    rows = {s.sample_id: s for s in ShardSet(out)}
    assert sorted(rows) == ["s0@low", "s1@low"]
    r = rows["s0@low"]
    assert r.kind == "rectified" and r.camera_id == "low" and (r.width, r.height) == (low.width, low.height)
    assert r.objects.origin == ["s0#0", "s0#1"]
    assert np.allclose(r.objects.boxes[:, 2], BOXES[:, 2] + 0.2)
    assert r.provenance["parents"] == ["s0", "background@low"]
    inst = decode_instance_mask(r.instance_mask)
    assert set(np.unique(inst)) == {0, 1, 2}
    assert decode_valid_mask(r.valid_mask).mean() < 1.0
    assert rows["s1@low"].instance_mask is None
    assert decode_rgb(r.image).shape == (low.height, low.width, 3)


def test_cached_valid_masks_equal_freshly_encoded_ones():
    background = toy_sample("background@other", OTHER, [], [], camera_id="other", kind="background")
    cache = EncodedValidMasks(capacity=1)
    config = RectifyConfig(content="full")  # the valid mask of a whole warped image depends on the cameras only
    for i in range(3):
        source = toy_sample(f"s{i}", CAM, BOXES[:1 + i % 2], COLOURS[:1 + i % 2], with_instance_mask=True)
        fresh = rectify_sample(source, background, config)
        cached = rectify_sample(source, background, config, cache)
        assert np.array_equal(decode_valid_mask(fresh.valid_mask), decode_valid_mask(cached.valid_mask))
    assert len(cache.entries) == 1


def test_rectify_command_takes_several_source_sets(tmp_path):
    """Labelled sources into a new camera plus that camera's own pseudo-labelled frames."""
    new = ToyCamera(**{**OTHER.__dict__, "height_m": 6.1})
    labeled = write_shard_set(tmp_path / "labeled", [toy_sample("l0", CAM, BOXES, COLOURS, with_instance_mask=True)])
    pseudo = write_shard_set(tmp_path / "pseudo", [
        toy_sample("p0", new, BOXES[:1], COLOURS[:1], camera_id="new", kind="pseudo", with_instance_mask=True)])
    backgrounds = write_shard_set(tmp_path / "bg", [
        toy_sample("background@new", new, [], [], camera_id="new", kind="background")])
    out = tmp_path / "rect"
    res = CliRunner().invoke(ssdg, ["rectify", str(labeled), str(pseudo), str(backgrounds), str(out),
                                    "--height-mode", "shift", "--include-own-camera", "--image-format", "png", "--json", "--quiet"])
    assert res.exit_code == 0, res.output
    rows = {s.sample_id: s for s in ShardSet(out)}
    assert sorted(rows) == ["l0@new", "p0@new"]
    # Into its own camera the pseudo frame is unchanged: same boxes, same object pixels, nothing else stored.
    own = rows["p0@new"]
    assert np.allclose(own.objects.boxes, BOXES[:1]) and own.provenance["height_shift_m"] == 0.0
    src = next(iter(ShardSet(pseudo)))
    objects = decode_instance_mask(src.instance_mask) > 0
    assert np.array_equal(decode_instance_mask(own.instance_mask), decode_instance_mask(src.instance_mask))
    assert np.array_equal(decode_valid_mask(own.valid_mask), objects)
    assert np.array_equal(decode_rgb(own.image)[objects], decode_rgb(src.image)[objects])
    assert not decode_rgb(own.image)[~objects].any()
    assert np.allclose(rows["l0@new"].objects.boxes[:, 2], BOXES[:, 2] + 0.1)


def test_rectify_refuses_a_sample_id_in_two_source_sets(tmp_path):
    a = write_shard_set(tmp_path / "a", [toy_sample("s0", CAM, BOXES, COLOURS)])
    b = write_shard_set(tmp_path / "b", [toy_sample("s0", CAM, BOXES, COLOURS)])
    backgrounds = write_shard_set(tmp_path / "bg", [
        toy_sample("background@other", OTHER, [], [], camera_id="other", kind="background")])
    res = CliRunner().invoke(ssdg, ["rectify", str(a), str(b), str(backgrounds), str(tmp_path / "out"), "--quiet"])
    assert res.exit_code == 2 and "s0" in res.output


def test_source_pixel_boxes_use_the_stored_boxes_only_when_they_hold_every_pixel():
    instance = np.zeros((20, 30), np.uint16)
    instance[2:6, 3:9] = 1
    instance[10:15, 20:28] = 2
    tight = np.array([[3, 2, 8, 5], [20, 10, 27, 14]], float)
    loose = tight + [[-2, -1, 2, 1], [0, 0, 1, 1]]
    assert np.array_equal(source_pixel_boxes(instance, loose), loose)  # they hold every pixel: kept as stored
    wrong = np.array([[3, 2, 8, 5], [20, 10, 24, 14]], float)          # misses columns 25-27 of object 2
    assert np.array_equal(source_pixel_boxes(instance, wrong), tight)
    assert np.array_equal(source_pixel_boxes(instance, np.full((2, 4), np.nan)), tight)


def test_rectified_objects_stored_as_jpeg_stay_within_45_db_of_the_lossless_ones():
    source = toy_sample("s0", CAM, BOXES, COLOURS, with_instance_mask=True)
    background = toy_sample("background@other", OTHER, [], [], camera_id="other", kind="background")
    png = rectify_sample(source, background, RectifyConfig(image_format="png"))
    jpeg = rectify_sample(source, background, RectifyConfig())  # the default
    assert (png.image_format, jpeg.image_format) == ("png", "jpeg")
    objects = decode_instance_mask(png.instance_mask) > 0
    assert np.array_equal(decode_instance_mask(jpeg.instance_mask) > 0, objects)
    assert psnr(decode_rgb(jpeg.image), decode_rgb(png.image), objects) > 45


def test_objects_only_valid_mask_equals_the_warped_valid_mask_on_the_objects():
    # One object well inside the source, one cut by its left edge (bilinear taps off the image there),
    # into a camera with its principal point moved, so both stay in view.
    near = ToyCamera(**{**CAM.__dict__, "cx": 120.6})  # shifted by 3.3 px: edge pixels sample x = -0.3
    boxes = np.vstack([BOXES[:1], [[14.0, 9.5, 0.75, 4.2, 1.8, 1.5, 0.2]]])
    source = toy_sample("s0", CAM, boxes, COLOURS, with_instance_mask=True)
    img, inst = decode_rgb(source.image), decode_instance_mask(source.instance_mask)
    assert (inst[:, 0] > 0).any()  # the second object touches the border
    rect = rectify_arrays(img, np.ones(inst.shape, bool), inst, source.objects, cam(CAM), cam(near),
                          content="instances")
    assert rect.kept.tolist() == [0, 1]
    full = np.full(inst.shape, 255, np.uint8)
    warped_valid = cv2.warpPerspective(full, dst_pix_from_src_pix(cam(CAM), cam(near)), (near.width, near.height),
                                       flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0) == 255
    assert np.array_equal(rect.valid, warped_valid & (rect.instance > 0))
    assert (rect.instance > 0).sum() > rect.valid.sum()  # some border pixels of the cut object are not valid
