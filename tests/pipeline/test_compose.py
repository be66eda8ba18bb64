"""Composition (Eq. 13-15): gates, far-to-near pasting, recomputed labels, bad inputs."""
from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.boxes import bev_footprints
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.imageio import decode_instance_mask, decode_rgb
from sgv3d_data.pipeline.compose import ComposeConfig, SourceLayer, accept_instances, compose_layers
from sgv3d_data.pipeline.masks import object_depths
from sgv3d_data.pipeline.overlap import box_iou
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .toy_world import CAM, ToyCamera, render, silhouette, silhouette_box2d, toy_sample

CAMERA = Camera(CAM.K, CAM.cam_from_ground, CAM.width, CAM.height)
# Three sources with one or two objects each; s1's car overlaps s0's car in BEV.
SOURCES = {
    "s0": ([[16.0, 2.5, 0.75, 4.3, 1.9, 1.5, 0.4]], [(220, 30, 30)]),
    "s1": ([[16.8, 3.2, 0.75, 4.3, 1.9, 1.5, 0.0], [30.0, -4.0, 1.6, 9.0, 2.5, 3.2, -0.2]], [(30, 200, 30), (30, 30, 220)]),
    "s2": ([[22.0, 0.2, 0.85, 0.6, 0.6, 1.7, 1.0], [12.0, -1.5, 0.75, 4.0, 1.8, 1.5, 1.2]], [(240, 240, 0), (0, 230, 230)]),
}


def layer(boxes, colours):
    image, instance = render(CAM, boxes, colours, ground=False)
    sample = toy_sample("x", CAM, boxes, colours)
    return SourceLayer(image, np.ones(instance.shape, bool), instance, sample.objects,
                       object_depths(CAMERA, sample.objects.boxes))


def test_accept_instances_gates_in_order():
    boxes2d = np.array([[0, 0, 10, 10], [5, 0, 15, 10], [20, 0, 30, 10], [40, 0, 50, 10], [7, 0, 12, 10]])
    feet = bev_footprints(np.array([[0, 0, 0, 2, 2, 1, 0], [10, 0, 0, 2, 2, 1, 0], [20, 0, 0, 2, 2, 1, 0],
                                    [0.5, 0.5, 0, 2, 2, 1, 0.3], [30, 0, 0, 2, 2, 1, 0]], dtype=float))
    accepted, n_iou, n_bev = accept_instances(boxes2d, feet, 0.25)
    # 1: IoU 1/3 with 0 -> refused; 3: overlaps 0 in BEV -> refused; 4: IoU 0.2 with 0 and 0.5 ... refused
    assert accepted.tolist() == [0, 2]
    assert (n_iou, n_bev) == (2, 1)


def test_compose_layers_invariants():
    background, _ = render(CAM)
    layers = [layer(*SOURCES[k]) for k in ("s0", "s1", "s2")]
    comp = compose_layers(background, layers, ComposeConfig(t_iou=0.25))
    n = len(comp.objects)
    assert n >= 3 and comp.rejected_iou + comp.rejected_bev >= 1
    assert not {(0, 0), (1, 0)} <= set(comp.placed)  # s1's first car cannot share the road with s0's
    feet = bev_footprints(comp.objects.boxes)
    for i in range(n):
        for j in range(i + 1, n):
            area, _ = cv2.intersectConvexConvex(feet[i].astype(np.float32), feet[j].astype(np.float32))
            assert area < 1e-6
    pasted = comp.instance > 0
    assert np.array_equal(comp.image[~pasted], background[~pasted])  # background untouched elsewhere
    for k, (j, o) in enumerate(comp.placed):
        mine = comp.instance == k + 1
        assert mine.any()
        assert np.array_equal(comp.image[mine], layers[j].image[mine])
        v, u = np.nonzero(mine)
        assert comp.objects.box2d[k].tolist() == [u.min(), v.min(), u.max(), v.max()]
        full = silhouette_box2d(silhouette(CAM, comp.objects.boxes[k]))
        assert (comp.objects.box2d[k][:2] >= full[:2]).all() and (comp.objects.box2d[k][2:] <= full[2:]).all()


def test_nearer_instances_occlude_farther_ones_and_hidden_ones_are_dropped():
    background, _ = render(CAM)
    far = layer([[30.0, 0.0, 1.6, 9.0, 2.5, 3.2, 0.0]], [(0, 0, 255)])
    near = layer([[20.0, 0.3, 0.75, 4.2, 1.8, 1.5, 0.0]], [(255, 0, 0)])
    tiny_far = layer([[40.0, 0.35, 0.5, 0.6, 0.6, 1.0, 0.0]], [(0, 255, 0)])  # fully behind the truck
    config = ComposeConfig(t_iou=1.0)  # let boxes overlap in 2D
    comp = compose_layers(background, [near, far, tiny_far], config)
    truth_img, truth_inst = render(CAM, [[20.0, 0.3, 0.75, 4.2, 1.8, 1.5, 0.0], [30.0, 0.0, 1.6, 9.0, 2.5, 3.2, 0.0],
                                         [40.0, 0.35, 0.5, 0.6, 0.6, 1.0, 0.0]],
                                   [(255, 0, 0), (0, 0, 255), (0, 255, 0)])
    visible_ids = sorted(set(np.unique(truth_inst)) - {0})
    assert len(comp.objects) == len(visible_ids) == 2  # the little one is hidden by the truck: dropped
    near_k = [k for k, (j, _) in enumerate(comp.placed) if j == 0][0]
    assert comp.objects.occluded[near_k] == 0
    far_k = [k for k, (j, _) in enumerate(comp.placed) if j == 1][0]
    assert (comp.instance == far_k + 1).sum() < (far.instance == 1).sum()
    assert np.array_equal(comp.image[comp.instance > 0], truth_img[comp.instance > 0])


def test_bev_gate_refuses_a_pedestrian_standing_inside_a_placed_car():
    background, _ = render(CAM)
    car = layer([[16.0, 2.5, 0.75, 4.3, 1.9, 1.5, 0.0]], [(220, 30, 30)])
    ped = layer([[17.2, 2.9, 0.85, 0.6, 0.6, 1.7, 0.0]], [(240, 240, 0)])
    assert box_iou(car.objects.box2d[0], ped.objects.box2d)[0] < 0.25
    comp = compose_layers(background, [car, ped], ComposeConfig())
    assert comp.placed == [(0, 0)] and comp.rejected_bev == 1 and comp.rejected_iou == 0


def test_masks_are_clipped_to_the_projected_box_when_the_camera_is_given():
    background, _ = render(CAM)
    box = [[16.0, 2.5, 0.75, 4.3, 1.9, 1.5, 0.4]]
    fat = layer(box, [(220, 30, 30)])
    v, u = np.nonzero(fat.instance == 1)
    grown = fat.instance.copy()
    grown[max(v.min() - 4, 0):v.max() + 5, max(u.min() - 4, 0):u.max() + 5] = 1  # a sloppy mask: its whole box + 4 px
    sloppy_box = fat.objects.replace(box2d=[[u.min() - 4, v.min() - 4, u.max() + 4, v.max() + 4]])
    sloppy = SourceLayer(fat.image, fat.valid, grown, sloppy_box, fat.depths)
    loose = compose_layers(background, [sloppy], ComposeConfig())
    tight = compose_layers(background, [sloppy], ComposeConfig(), camera=CAMERA)
    hull = cv2.dilate(silhouette(CAM, box[0]).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert ((loose.instance == 1) & ~hull).sum() > 100
    assert not ((tight.instance == 1) & ~hull).any() and (tight.instance == 1).sum() > 0.9 * (fat.instance == 1).sum()


def test_feathering_stays_inside_the_instance():
    background, _ = render(CAM)
    comp = compose_layers(background, [layer(*SOURCES["s0"])], ComposeConfig(feather_px=2))
    outside = comp.instance == 0
    assert np.array_equal(comp.image[outside], background[outside])
    assert not np.array_equal(comp.image[~outside], background[~outside])


def test_compose_config_validates():
    with pytest.raises(ValueError, match="feather_px"):
        ComposeConfig(feather_px=4)
    with pytest.raises(ValueError, match="t_iou"):
        ComposeConfig(t_iou=0.0)


def rectified_rows(with_masks=True):
    rows = []
    for sid, (boxes, colours) in SOURCES.items():
        row = toy_sample(sid, CAM, boxes, colours, kind="rectified", with_instance_mask=with_masks, ground=False)
        objects = row.objects.replace(origin=[f"{sid}#{k}" for k in range(len(boxes))])
        rows.append(row.with_changes(objects=objects))
    return rows


def test_compose_command_is_deterministic_and_records_provenance(tmp_path):
    rect = write_shard_set(tmp_path / "rect", rectified_rows())
    bg = write_shard_set(tmp_path / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    outs = []
    for name, workers in (("a", 1), ("b", 2)):
        out = tmp_path / name
        res = CliRunner().invoke(ssdg, ["compose", str(rect), str(bg), str(out), "--images-per-background", "4",
                                        "--seed", "3", "--workers", str(workers), "--quiet", "--json"])
        assert res.exit_code == 0, res.output
        assert json.loads(res.output)["rows"] == 4
        outs.append(sorted(ShardSet(out), key=lambda s: s.sample_id))
    for a, b in zip(*outs):
        assert a.sample_id == b.sample_id and a.image == b.image and a.objects.origin == b.objects.origin
    background, _ = render(CAM)
    for row in outs[0]:
        assert row.kind == "composed" and row.provenance["t_iou"] == 0.25
        assert set(row.provenance["sources"]) <= set(SOURCES)
        inst = decode_instance_mask(row.instance_mask)
        image = decode_rgb(row.image)
        assert np.array_equal(image[inst == 0], background[inst == 0])
        assert all(o.split("#")[0] in row.provenance["sources"] for o in row.objects.origin)
        assert set(np.unique(inst)) - {0} == set(range(1, len(row.objects) + 1))


def test_compose_rejects_bad_inputs_and_finishes_the_rest(tmp_path):
    small = ToyCamera(width=120, height=68, fx=105, fy=102, cx=58.6, cy=33.0, height_m=6.0, pitch_deg=13.0)
    rows = rectified_rows()
    rows.append(rectified_rows(with_masks=False)[0].with_changes(sample_id="nomask"))
    rows.append(toy_sample("wrongsize", small, [], [], kind="rectified", with_instance_mask=True))
    rect = write_shard_set(tmp_path / "rect", rows)
    bg = write_shard_set(tmp_path / "bg", [
        toy_sample("background@cam0", CAM, [], [], kind="background"),
        toy_sample("background@lonely", CAM, [], [], kind="background", camera_id="lonely"),
    ])
    out = tmp_path / "out"
    res = CliRunner().invoke(ssdg, ["compose", str(rect), str(bg), str(out), "--images-per-background", "2",
                                    "--quiet"])
    assert res.exit_code == 1, res.output
    rejected = {r["where"]: r["reason"] for r in map(json.loads, (out / "_rejected.jsonl").read_text().splitlines())}
    assert set(rejected) == {"nomask", "wrongsize", "background@lonely"}
    assert "no instance masks" in rejected["nomask"] and "ssdg segment" in rejected["nomask"]
    assert "120x68" in rejected["wrongsize"] and "240x136" in rejected["wrongsize"]
    assert "no usable rectified sources" in rejected["background@lonely"]
    composed = list(ShardSet(out))
    assert len(composed) == 2
    assert not any(o.startswith(("nomask", "wrongsize")) for s in composed for o in s.objects.origin)


def test_compose_plans_only_sources_with_objects(tmp_path):
    rows = rectified_rows()
    empty = [toy_sample(f"empty{i}", CAM, [], [], kind="rectified", with_instance_mask=True) for i in range(5)]
    rect = write_shard_set(tmp_path / "rect", rows + empty)
    bg = write_shard_set(tmp_path / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    out = tmp_path / "out"
    res = CliRunner().invoke(ssdg, ["compose", str(rect), str(bg), str(out), "--images-per-background", "6",
                                    "--quiet", "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["sources_without_objects"] == 5 and summary["rows"] == 6
    for row in ShardSet(out):
        assert not any(s.startswith("empty") for s in row.provenance["sources"])
        assert len(row.objects) > 0
