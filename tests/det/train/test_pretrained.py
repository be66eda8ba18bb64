"""Pretrained backbone weights: torchvision-layout files load strictly, are recorded, or are required."""
import hashlib
from dataclasses import replace

import pytest
import torch

from sgv3d_det.config import ResNetBackbone
from sgv3d_det.model.backbones.resnet import ResNet, WeightsError
from sgv3d_det.model.build import build_detector
from sgv3d_det.model.pretrained import MissingWeightsError, from_scratch, with_backbone_weights
from sgv3d_det.presets import r50, r101
from sgv3d_det.train.checkpoint import last_checkpoint, read_checkpoint
from sgv3d_det.train.loop import train
from tests.det.fixtures import synthetic_shards
from tests.det.train.helpers import micro_config


def torchvision_file(path, depth: int, seed: int = 0):
    """A state dict in torchvision's key layout (``conv1.weight`` ... ``fc.bias``), no
    ``num_batches_tracked`` (as older torchvision files)."""
    torch.manual_seed(seed)
    state = {k: v for k, v in ResNet(depth).state_dict().items() if not k.endswith("num_batches_tracked")}
    state["fc.weight"], state["fc.bias"] = torch.randn(1000, 512 * (4 if depth >= 50 else 1)), torch.zeros(1000)
    torch.save(state, path)
    return state


def resnet_config(**kw):
    cfg = micro_config(epochs=1, **kw)
    return replace(cfg, backbone=ResNetBackbone(depth=18, expects_pretrained=True))


def test_paper_presets_expect_pretrained_weights():
    assert r50().backbone.expects_pretrained and r101().backbone.expects_pretrained
    assert not from_scratch(r50()).backbone.expects_pretrained


def test_training_refuses_to_start_without_the_weights(tmp_path):
    shards = synthetic_shards(tmp_path / "s", n_images=2, size=(96, 64))
    with pytest.raises(MissingWeightsError, match="--backbone-weights PATH .* or --from-scratch"):
        train([shards], tmp_path / "run", resnet_config(), progress=False)
    assert not (tmp_path / "run").exists()


def test_a_torchvision_file_is_loaded_and_its_sha256_is_in_the_checkpoint(tmp_path):
    state = torchvision_file(tmp_path / "resnet18.pth", 18)
    cfg = with_backbone_weights(resnet_config(), tmp_path / "resnet18.pth")
    digest = hashlib.sha256((tmp_path / "resnet18.pth").read_bytes()).hexdigest()
    assert cfg.backbone.weights_sha256 == digest
    model = build_detector(config=cfg)
    assert torch.equal(model.backbone.layer4[1].conv2.weight, state["layer4.1.conv2.weight"])
    shards = synthetic_shards(tmp_path / "s", n_images=2, size=(96, 64))
    train([shards], tmp_path / "run", cfg, progress=False)
    assert read_checkpoint(last_checkpoint(tmp_path / "run"))["config"]["backbone"]["weights_sha256"] == digest


def test_a_file_of_another_depth_or_format_is_refused_naming_it(tmp_path):
    torchvision_file(tmp_path / "resnet18.pth", 18)
    cfg = replace(resnet_config(), backbone=ResNetBackbone(depth=34, expects_pretrained=True))
    with pytest.raises(WeightsError, match=r"resnet18.pth does not fit a torchvision ResNet-34: \d+ missing"):
        with_backbone_weights(cfg, tmp_path / "resnet18.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a state dict")
    with pytest.raises(WeightsError, match="junk.pth is not a readable torchvision state dict"):
        with_backbone_weights(resnet_config(), tmp_path / "junk.pth")
    with pytest.raises(WeightsError, match="for ResNet backbones"):
        with_backbone_weights(micro_config(), tmp_path / "resnet18.pth")
