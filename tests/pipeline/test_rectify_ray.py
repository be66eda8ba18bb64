"""The ray transfer (``--height-mode ray``): objects slide along their viewing rays onto the new ground."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.boxes import box_corners
from sgv3d_data.pipeline.rectify import ray_boxes_to_camera, rectify_arrays, shift_boxes_to_camera
from sgv3d_data.sample import Objects
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .test_rectify import BOXES, COLOURS, OTHER, cam
from .toy_world import CAM, ToyCamera, iou, psnr, render, toy_sample

#: 1.5 m above CAM (6.0 m), pitched and zoomed differently: far beyond shift mode's gate.
HIGH = ToyCamera(**{**OTHER.__dict__, "height_m": 7.5})


def objects_of(boxes) -> Objects:
    n = len(boxes)
    return Objects(category=["car"] * n, source_category=["Car"] * n, boxes=boxes, score=np.ones(n),
                   box2d=np.zeros((n, 4)), truncated=np.zeros(n), occluded=np.zeros(n))


def test_ray_boxes_by_hand():
    # Bottom of the car at 0.0 m, of the truck at 0.0 m: t = 7.5 / 6.0 for both.
    boxes, t = ray_boxes_to_camera(BOXES, cam(CAM), cam(HIGH))
    assert np.allclose(t, 1.25)
    assert np.allclose(boxes[:, :2], BOXES[:, :2] * 1.25) and np.allclose(boxes[:, 2:], BOXES[:, 2:])
    # A box floating 1 m above the road: t = (7.5 - 1) / (6 - 1).
    floating = BOXES[:1] + [0, 0, 1.0, 0, 0, 0, 0]
    _, t = ray_boxes_to_camera(floating, cam(CAM), cam(HIGH))
    assert t[0] == pytest.approx(6.5 / 5.0)
    _, t = ray_boxes_to_camera(BOXES[:1] + [0, 0, 6.0, 0, 0, 0, 0], cam(CAM), cam(HIGH))
    assert np.isnan(t[0])  # its bottom is above the source camera: no ray reaches it from above


def test_ray_transfer_round_trip_and_keeps_the_viewing_direction():
    there, _ = ray_boxes_to_camera(BOXES, cam(CAM), cam(HIGH))
    back, _ = ray_boxes_to_camera(there, cam(HIGH), cam(CAM))
    assert np.allclose(back, BOXES, atol=1e-12)
    # Bottom centres relative to each camera centre (shared ground axes): the same direction.
    half_height = np.c_[np.zeros((2, 2)), BOXES[:, 5] / 2]
    old = BOXES[:, :3] - half_height - [0, 0, CAM.height_m]
    new = there[:, :3] - half_height - [0, 0, HIGH.height_m]
    cos = (old * new).sum(1) / np.linalg.norm(old, axis=1) / np.linalg.norm(new, axis=1)
    assert np.allclose(cos, 1.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(new, axis=1) / np.linalg.norm(old, axis=1), 1.25)


def test_ray_rectified_objects_match_a_render_from_the_higher_camera_better_than_shift():
    src_img, src_inst = render(CAM, BOXES, COLOURS)
    objects = objects_of(BOXES)
    results = {}
    # The truth: the same road users standing on the road (by hand: ray mode moves them 1.25x as far), seen from HIGH.
    truth_boxes = {"shift": BOXES, "ray": BOXES * [1.25, 1.25, 1, 1, 1, 1, 1]}
    for mode in ("shift", "ray"):
        rect = rectify_arrays(src_img, np.ones(src_img.shape[:2], bool), src_inst, objects, cam(CAM), cam(HIGH),
                              height_mode=mode, content="instances")
        grounded = truth_boxes[mode]
        truth_img, truth_inst = render(HIGH, grounded, COLOURS)
        uv, _ = cam(HIGH).project_ground(box_corners(rect.objects.boxes))
        uv_true, _ = cam(HIGH).project_ground(box_corners(grounded))
        union = (rect.instance > 0) | (truth_inst > 0)
        pasted = np.where((rect.instance > 0)[..., None], rect.image, render(HIGH)[0])
        results[mode] = (np.abs(uv - uv_true).max(), psnr(pasted, truth_img, union),
                         min(iou(rect.instance == k, truth_inst == k) for k in (1, 2)))
    # Measured: ray 0 px, 24.3 dB, IoU 0.955; shift 22.5 px, 11.7 dB, IoU 0.24.
    corner_shift, psnr_shift, iou_shift = results["shift"]
    corner_ray, psnr_ray, iou_ray = results["ray"]
    assert corner_ray < 1e-9 and corner_shift > 10  # 1.5 m of float is many pixels
    assert iou_ray > 0.85 > iou_shift
    assert psnr_ray > 22 and psnr_ray > psnr_shift + 8


def test_ray_mode_needs_instance_masks():
    img, _ = render(CAM, BOXES, COLOURS)
    with pytest.raises(ValueError, match="ssdg segment"):
        rectify_arrays(img, np.ones(img.shape[:2], bool), None, objects_of(BOXES), cam(CAM), cam(HIGH),
                       height_mode="ray")


def test_rectify_command_in_ray_mode_uses_every_source(tmp_path):
    sources = write_shard_set(tmp_path / "src", [toy_sample("s0", CAM, BOXES, COLOURS, with_instance_mask=True)])
    backgrounds = write_shard_set(tmp_path / "bg", [
        toy_sample("background@high", HIGH, [], [], camera_id="high", kind="background")])
    runner = CliRunner()
    res = runner.invoke(ssdg, ["rectify", str(sources), str(backgrounds), str(tmp_path / "shift"),
                               "--height-mode", "shift", "--quiet"])
    assert res.exit_code == 1 and "nothing produced" in res.output and "1 differ in camera height" in res.output
    res = runner.invoke(ssdg, ["rectify", str(sources), str(backgrounds), str(tmp_path / "ray"),
                               "--height-mode", "ray", "--json", "--quiet"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["rows"] == 1 and summary["skipped_height"] == 0
    (row,) = ShardSet(tmp_path / "ray")
    assert row.provenance["height_mode"] == "ray"
    assert np.allclose(row.objects.boxes, ray_boxes_to_camera(BOXES, cam(CAM), cam(HIGH))[0], atol=1e-5)
    assert not np.allclose(row.objects.boxes, shift_boxes_to_camera(BOXES, cam(CAM), cam(HIGH)), atol=0.1)
