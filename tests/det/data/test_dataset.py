from dataclasses import replace

import numpy as np
import pytest
import torch

from sgv3d_det.config import Augment
from sgv3d_det.data.dataset import ShardDataset, collate, head_labels
from sgv3d_det.data.targets import semantic_map, seg_labels_at_stride
from sgv3d_det.model.lift import CalibrationError
from sgv3d_det.presets import tiny
from tests.det.fixtures import camera, make_row, random_boxes, synthetic_shards, write_shards


def small_config(**train):
    cfg = tiny()
    return replace(cfg, image=replace(cfg.image, height=96, width=160), train=replace(cfg.train, **train))


def test_item_shapes_and_targets(tmp_path):
    cfg = small_config()
    ds = ShardDataset(synthetic_shards(tmp_path / "s", n_images=2, size=(160, 96)), cfg, train=True)
    item = ds[0]
    assert item["image"].shape == (3, 96, 160) and item["image"].dtype == torch.float32
    assert item["semantic"].shape == (96, 160) and set(item["semantic"].unique().tolist()) <= {0, 1}
    assert cfg.bev.shape == (104, 96)  # x [0, 83.2] by y [-38.4, 38.4] at 0.8 m
    assert item["heatmap"].shape == (6, 104, 96) and int((item["mask"] == 1).sum()) == 3  # one centre cell each
    batch = collate([ds[0], ds[1]])
    assert batch["K"].shape == (2, 3, 3) and batch["sample_id"] == ["s0000", "s0001"]


def test_augmentation_is_a_function_of_seed_epoch_index(tmp_path):
    cfg = replace(small_config(), augment=Augment())  # tiny itself trains without augmentation
    ds = ShardDataset(synthetic_shards(tmp_path / "s", n_images=2, size=(160, 96)), cfg, train=True)
    a = ds[1]["input_from_image"]
    assert torch.equal(a, ds[1]["input_from_image"])
    ds.set_epoch(1)
    assert not torch.equal(a, ds[1]["input_from_image"])


def test_rows_without_masks_warn_once_and_are_ignored_by_seg(tmp_path):
    ds = ShardDataset(synthetic_shards(tmp_path / "s", n_images=2, size=(160, 96), with_masks=False),
                      small_config(), train=True)
    with pytest.warns(UserWarning, match="no instance_mask") as record:
        items = [ds[0], ds[1]]
    assert len([r for r in record if "instance_mask" in str(r.message)]) == 1
    assert (items[0]["semantic"] == -1).all() and not items[0]["has_mask"]


def test_unexpected_image_size_is_resized_with_geometry(tmp_path):
    # A 4:3 image for a 16:10 input: warned, resized, and the matrix carries the resize.
    ds = ShardDataset(synthetic_shards(tmp_path / "s", n_images=1, size=(128, 96)), small_config(), train=False)
    with pytest.warns(UserWarning, match="different aspect ratio"):
        item = ds[0]
    assert item["image"].shape == (3, 96, 160)
    np.testing.assert_allclose(item["input_from_image"][0, 0], 160 / 128)


def test_sky_only_calibration_is_refused(tmp_path):
    K, T = camera(size=(64, 48), focal=52.0, pitch_deg=-45.0)
    boxes, cats = random_boxes(np.random.default_rng(0), 1)
    row = make_row("sky", np.zeros((48, 64, 3), np.uint8), K, T, boxes, cats, None)
    ds = ShardDataset(write_shards(tmp_path / "s", [row]), small_config(), train=False)
    with pytest.raises(CalibrationError, match="above the horizon"):
        ds[0]


def test_semantic_classes_and_stride_targets():
    inst = np.zeros((32, 32), np.uint16)
    inst[:16, :16] = 1
    inst[16:, 16:] = 2
    sem = semantic_map(inst, np.array([1, 6]))
    assert sem[0, 0] == 1 and sem[31, 31] == 6 and sem[0, 31] == 0
    assert seg_labels_at_stride(torch.from_numpy(sem)[None], 16, 7).tolist() == [[[1, 0], [0, 6]]]
    assert head_labels(["car", "tricyclist", "barrow"], tiny().head.classes).tolist() == [0, 5, -1]


def test_stride_labels_any_pixel_rule_dominant_class_and_unknown():
    sem = torch.zeros(1, 16, 32, dtype=torch.long)
    sem[0, 0, 0] = 5  # a single pedestrian pixel: the cell is foreground
    sem[0, :, 16:20] = 3  # right cell: 4 truck columns ...
    sem[0, :2, 20:22] = 6  # ... and a few cyclist pixels: the most frequent class wins
    assert seg_labels_at_stride(sem, 16, 7).tolist() == [[[5, 3]]]
    sem[0, 5, 5] = -1  # any unknown pixel makes the cell unknown
    assert seg_labels_at_stride(sem, 16, 7).tolist() == [[[-1, 3]]]


def test_pose_params_are_drawn_in_training_only(tmp_path):
    shards = synthetic_shards(tmp_path / "s", n_images=1, size=(160, 96))
    train_item = ShardDataset(shards, small_config(), train=True)[0]
    eval_item = ShardDataset(shards, small_config(), train=False)[0]
    assert train_item["pose_params"].shape == (6,)
    assert eval_item["pose_params"].tolist() == [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
