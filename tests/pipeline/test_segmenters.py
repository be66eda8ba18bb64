"""Segmenters (protocol, registry, built-ins, SAM adapter) and the segment step."""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.imageio import decode_instance_mask
from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import (
    Segmentation,
    SegmenterError,
    available_segmenters,
    checked_segmentation,
    create_segmenter,
    registry,
)
from sgv3d_data.pipeline.segmenters.sam import SamSegmenter, load_sam_predictor, model_type_from_checkpoint
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .toy_world import CAM, iou, render, toy_sample

CAMERA = Camera(CAM.K, CAM.cam_from_ground, CAM.width, CAM.height)
BOXES = np.array([
    [16.0, 2.5, 0.75, 4.3, 1.9, 1.5, 0.4],
    [24.0, -3.0, 1.6, 9.0, 2.5, 3.2, -0.2],
    [13.0, -0.9, 0.85, 0.6, 0.6, 1.7, 1.0],
    [21.0, 3.6, 0.75, 4.0, 1.8, 1.5, 0.1],   # partly behind the first car
])
COLOURS = [(200, 30, 30), (40, 60, 200), (230, 220, 30), (20, 160, 60)]


def scene(noise: float = 3.0):
    image, truth = render(CAM, BOXES, COLOURS)
    background, _ = render(CAM)
    rng = np.random.default_rng(0)
    noisy = np.clip(image + rng.normal(0, noise, image.shape), 0, 255).astype(np.uint8)
    sample = toy_sample("s", CAM, BOXES, COLOURS)
    return noisy, background, truth, sample.objects


def mean_iou(name, background=None):
    image, bg, truth, objects = scene()
    instance, out, scores = segment_arrays(create_segmenter(name), image, objects, CAMERA,
                                           bg if background is None else background)
    ious = [iou(instance == k + 1, truth == k + 1) for k in range(len(objects))]
    unoccluded = [i for i in range(len(objects)) if (truth == i + 1).sum() >= 150 and out.occluded[i] == 0]
    return np.mean([ious[i] for i in unoccluded]), ious, out, scores


def test_hull_segmenter_reproduces_the_rendered_instance_mask():
    miou, ious, out, scores = mean_iou("hull")
    assert min(ious) > 0.97 and np.all(scores == 1)
    assert out.occluded[3] >= 1 and out.occluded[0] == 0  # the car behind is partly hidden


def test_bgdiff_segmenter_quality():
    miou, ious, out, scores = mean_iou("bgdiff")
    assert miou >= 0.8, ious
    assert ((scores > 0) & (scores <= 1)).all()


def test_grabcut_segmenter_quality():
    miou, ious, _, _ = mean_iou("grabcut")
    assert miou >= 0.6, ious


def test_bgdiff_needs_a_background():
    image, _, _, objects = scene()
    with pytest.raises(SegmenterError, match="needs the camera's background"):
        create_segmenter("bgdiff").segment(image, objects.box2d)


def test_checked_segmentation_names_the_problem():
    good = Segmentation(np.zeros((2, 4, 5), bool), np.ones(2))
    assert checked_segmentation(good, 2, 4, 5, "x").masks.shape == (2, 4, 5)
    with pytest.raises(SegmenterError, match=r"'x' returned masks of shape \(2, 5, 4\), expected \(2, 4, 5\)"):
        checked_segmentation(Segmentation(np.zeros((2, 5, 4), bool), np.ones(2)), 2, 4, 5, "x")
    with pytest.raises(SegmenterError, match="scores of shape"):
        checked_segmentation(Segmentation(np.zeros((2, 4, 5), bool), np.ones(3)), 2, 4, 5, "x")
    with pytest.raises(SegmenterError, match="expected a Segmentation"):
        checked_segmentation(np.zeros((2, 4, 5)), 2, 4, 5, "x")


class FakeTransform:
    """SAM's ResizeLongestSide for boxes: scale so the long side is 1024."""

    def __init__(self, calls):
        self.calls = calls

    def apply_boxes_torch(self, boxes, original_size):
        self.calls.append(("transform", boxes.clone(), tuple(original_size)))
        return boxes * (1024 / max(original_size))


class FakePredictor:
    """A SamPredictor double: masks are the prompted boxes (undoing the transform), at ``scale`` resolution."""

    device = torch.device("cpu")

    def __init__(self, scale: float = 1.0):
        self.calls = []
        self.transform = FakeTransform(self.calls)
        self.scale = scale

    def set_image(self, image, image_format="RGB"):
        self.calls.append(("set_image", image.shape, image_format))
        self.size = image.shape[:2]

    def predict_torch(self, point_coords, point_labels, boxes, multimask_output):
        self.calls.append(("predict", len(boxes), multimask_output, point_coords))
        h, w = (int(round(s * self.scale)) for s in self.size)
        edge = boxes.numpy() / (1024 / max(self.size)) * self.scale  # pixel-edge boxes at mask scale
        v, u = np.mgrid[0:h, 0:w] + 0.5  # pixel centres in edge coordinates
        masks = np.stack([(u >= b[0]) & (u < b[2]) & (v >= b[1]) & (v < b[3]) for b in edge])[:, None]
        return torch.from_numpy(masks), torch.full((len(boxes), 1), 0.9), None


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_sam_adapter_batches_all_boxes_in_one_call(scale):
    predictor = FakePredictor(scale)
    image = np.zeros((40, 60, 3), np.uint8)
    boxes = np.array([[2.0, 3.0, 11.0, 9.0], [20.0, 10.0, 39.0, 29.0], [50.0, 0.0, 59.0, 39.0]])
    result = SamSegmenter(predictor).segment(image, boxes)
    kinds = [c[0] for c in predictor.calls]
    assert kinds == ["set_image", "transform", "predict"]
    assert predictor.calls[0] == ("set_image", (40, 60, 3), "RGB")
    assert predictor.calls[1][1].tolist() == [[2, 3, 12, 10], [20, 10, 40, 30], [50, 0, 60, 40]]  # + 1 on max
    assert predictor.calls[1][2] == (40, 60)
    assert predictor.calls[2][:3] == ("predict", 3, False)
    assert result.masks.shape == (3, 40, 60) and np.allclose(result.scores, 0.9)
    for b, m in zip(boxes.astype(int), result.masks):
        expected = np.zeros((40, 60), bool)
        expected[b[1]:b[3] + 1, b[0]:b[2] + 1] = True
        assert iou(m, expected) > (0.99 if scale == 1 else 0.8)


def test_sam_missing_package_or_checkpoint_gives_clear_errors(tmp_path):
    with pytest.raises(SegmenterError, match="--sam-checkpoint"):
        load_sam_predictor(None)
    try:
        import segment_anything  # noqa: F401
    except ImportError:
        with pytest.raises(SegmenterError, match=r"pip install 'sgv3d\[sam\]'"):
            load_sam_predictor(tmp_path / "sam_vit_b_01ec64.pth")
    assert model_type_from_checkpoint("x/sam_vit_h_4b8939.pth") == "vit_h"
    with pytest.raises(SegmenterError, match="model type"):
        model_type_from_checkpoint("model.pth")


def test_registry_lists_builtins_and_rejects_unknown_names():
    assert {"hull", "bgdiff", "grabcut", "sam"} <= set(available_segmenters())
    with pytest.raises(SegmenterError, match="unknown segmenter 'nope'; available: .*bgdiff"):
        create_segmenter("nope")


class WrongShape:
    """A plug-in that returns masks of half the image height for images with 3 or more objects."""

    name = "wrongshape"
    needs_background = False

    def segment(self, image, boxes, *, boxes3d=None, camera=None, background=None):
        h, w = image.shape[:2]
        h = h // 2 if len(boxes) >= 3 else h
        return Segmentation(np.ones((len(boxes), h, w), bool), np.ones(len(boxes)))


@pytest.fixture
def plugin(monkeypatch):
    entry = SimpleNamespace(name="wrongshape", value="tests.pipeline:WrongShape", load=lambda: lambda opts: WrongShape())
    broken = SimpleNamespace(name="broken", value="nowhere:thing", load=lambda: (_ for _ in ()).throw(ImportError("x")))
    monkeypatch.setattr(registry, "entry_points",
                        lambda group: [entry, broken] if group == registry.ENTRY_POINT_GROUP else [])


def test_plugins_come_from_entry_points(plugin):
    assert "wrongshape" in available_segmenters()
    assert isinstance(create_segmenter("wrongshape"), WrongShape)
    with pytest.raises(SegmenterError, match="plug-in 'broken' .* failed to load"):
        create_segmenter("broken")


def test_segment_command_rejects_a_segmenter_returning_a_wrong_shape(tmp_path, plugin):
    shards = write_shard_set(tmp_path / "in", [toy_sample("three", CAM, BOXES[:3], COLOURS[:3]),
                                               toy_sample("two", CAM, BOXES[:2], COLOURS[:2])])
    out = tmp_path / "out"
    res = CliRunner().invoke(ssdg, ["segment", str(shards), str(out), "--segmenter", "wrongshape", "--quiet"])
    assert res.exit_code == 1, res.output
    (rejected,) = [json.loads(x) for x in (out / "_rejected.jsonl").read_text().splitlines()]
    assert rejected["where"] == "three"
    assert "'wrongshape' returned masks of shape (3, 68, 240), expected (3, 136, 240)" in rejected["reason"]
    assert [s.sample_id for s in ShardSet(out)] == ["two"]


def test_segment_command_with_bgdiff_and_backgrounds(tmp_path):
    image, _, truth, _ = scene()
    shards = write_shard_set(tmp_path / "in", [toy_sample("s", CAM, BOXES, COLOURS),
                                               toy_sample("other", CAM, BOXES[:1], COLOURS[:1], camera_id="nobg")])
    bg = write_shard_set(tmp_path / "bg", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    out = tmp_path / "out"
    runner = CliRunner()
    res = runner.invoke(ssdg, ["segment", str(shards), str(out), "--segmenter", "bgdiff", "--quiet"])
    assert res.exit_code == 2 and "--backgrounds" in res.output
    res = runner.invoke(ssdg, ["segment", str(shards), str(out), "--segmenter", "bgdiff", "--backgrounds", str(bg),
                               "--quiet", "--json"])
    assert res.exit_code == 1, res.output
    (rejected,) = [json.loads(x) for x in (out / "_rejected.jsonl").read_text().splitlines()]
    assert rejected["where"] == "other" and "no background for camera 'nobg'" in rejected["reason"]
    (row,) = list(ShardSet(out))
    inst = decode_instance_mask(row.instance_mask)
    assert np.mean([iou(inst == k, truth == k) for k in (1, 2, 3)]) > 0.8
    assert row.provenance["segment"]["segmenter"] == "bgdiff" and len(row.provenance["segment"]["scores"]) == 4
    res = runner.invoke(ssdg, ["segment", str(shards), str(tmp_path / "x"), "--segmenter", "nope"])
    assert res.exit_code == 2 and "unknown segmenter" in res.output
