from dataclasses import replace

import numpy as np
import pytest
import torch

from sgv3d_det.config import EfficientNetLite0Backbone, config_from_dict, config_to_dict
from sgv3d_det.data.dataset import ShardDataset, collate
from sgv3d_det.model.build import build_detector
from sgv3d_det.presets import PRESETS, tiny
from tests.det.fixtures import synthetic_shards


def small(bsm=True):
    cfg = tiny()
    return replace(cfg, image=replace(cfg.image, height=96, width=160), bsm=replace(cfg.bsm, enabled=bsm),
                   backbone=EfficientNetLite0Backbone(pretrained=False))


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_round_trip_through_dicts(name):
    cfg = PRESETS[name]()
    assert config_from_dict(config_to_dict(cfg)) == cfg


@pytest.mark.parametrize("bsm", [True, False])
def test_forward_loss_decode(tmp_path, bsm):
    torch.manual_seed(0)
    cfg = small(bsm)
    model = build_detector(config=cfg).train()
    assert (model.bsm is None) != bsm
    batch = collate([ShardDataset(synthetic_shards(tmp_path / "s", 2, (160, 96)), cfg, train=True)[i] for i in (0, 1)])
    out = model(**model.training_inputs(batch))
    assert out.head["heatmap"].shape == (2, 6, 104, 96) and out.head["regression"].shape == (2, 8, 104, 96)
    losses = model.loss(out, batch)
    assert ("segmentation" in losses) == bsm and torch.isfinite(losses["total"])
    losses["total"].backward()
    assert model.head.heatmap[-1].weight.grad is not None
    model.eval()
    with torch.no_grad():
        dets = model.decode(model(batch["image"], batch["K"], batch["cam_from_ground"], batch["input_from_image"]),
                            score_threshold=0.0)
    assert len(dets) == 2 and dets[0].boxes.shape[1] == 7


def test_predict_notebook_api_checks_shapes():
    model = build_detector(config=small())
    img = np.zeros((96, 160, 3), np.uint8)
    from tests.det.fixtures import camera
    K, T = camera(size=(160, 96), focal=130.0)
    pred = model.predict(img, K, T, score_threshold=0.0)
    assert pred.boxes.shape[1] == 7 and len(pred.categories) == len(pred.scores)
    assert all(c in model.classes for c in pred.categories)
    with pytest.raises(ValueError, match=r"K must have shape \(3, 3\)"):
        model.predict(img, K.reshape(-1), T)


def test_focal_two_scale_segmentation_loss_trains_the_coarse_head(tmp_path):
    torch.manual_seed(0)
    cfg = small()
    cfg = replace(cfg, bsm=replace(cfg.bsm, seg_loss="focal", seg_loss_weight=500.0, seg_scales=2))
    model = build_detector(config=cfg).train()
    batch = collate([ShardDataset(synthetic_shards(tmp_path / "s", 1, (160, 96)), cfg, train=True)[0]])
    losses = model.loss(model(**model.training_inputs(batch)), batch)
    losses["total"].backward()
    assert torch.isfinite(losses["segmentation"]) and model.bsm.coarse_seg.weight.grad.abs().sum() > 0
    assert int(model.bsm.supervised_steps) == 1  # the detector counts its own supervised steps


def test_teacher_forced_rule_passes_the_truth_gate_in_training_only(tmp_path):
    cfg = small()
    forced = replace(cfg, bsm=replace(cfg.bsm, rule="teacher_forced"))
    batch = collate([ShardDataset(synthetic_shards(tmp_path / "s", 1, (160, 96)), cfg, train=True)[0]])
    assert "truth_fg" not in build_detector(config=cfg).training_inputs(batch)
    model = build_detector(config=forced)
    inputs = model.training_inputs(batch)
    assert inputs["truth_fg"].shape == (1, 1, 6, 10) and inputs["truth_fg"].sum() > 0
    assert model.seg_loss.min_fg_fraction == 0.25 and build_detector(config=cfg).seg_loss.min_fg_fraction == 0.0
    with pytest.raises(ValueError, match="bsm rule"):
        replace(cfg.bsm, rule="always")
