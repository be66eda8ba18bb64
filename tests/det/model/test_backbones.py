import pytest
import torch

from sgv3d_det.model.backbones.efficientnet_lite import EfficientNetLite0
from sgv3d_det.model.backbones.resnet import ResNet, load_torchvision_weights
from sgv3d_det.model.fpn import FPN

# A few parameter names from torchvision's resnet state dicts (torchvision/models/resnet.py).
TORCHVISION_KEYS = {
    18: ["conv1.weight", "bn1.running_var", "layer1.0.conv2.weight", "layer2.0.downsample.0.weight",
         "layer2.0.downsample.1.bias", "layer4.1.bn2.weight"],
    50: ["layer1.0.conv3.weight", "layer1.0.downsample.1.running_mean", "layer3.5.bn3.weight",
         "layer4.2.conv3.weight"],
}
NUM_TENSORS = {18: 122 - 2, 34: 218 - 2, 50: 320 - 2, 101: 626 - 2}  # torchvision totals minus fc


@pytest.mark.parametrize("depth", [18, 34, 50, 101])
def test_resnet_names_match_torchvision(depth):
    model = ResNet(depth)
    keys = set(model.state_dict())
    assert len(keys) == NUM_TENSORS[depth]
    assert set(TORCHVISION_KEYS.get(depth, [])) <= keys


def test_resnet_loads_a_torchvision_format_file(tmp_path):
    src = ResNet(18)
    state = dict(src.state_dict())
    state["fc.weight"], state["fc.bias"] = torch.zeros(1000, 512), torch.zeros(1000)
    torch.save(state, tmp_path / "r18.pth")
    dst = ResNet(18)
    load_torchvision_weights(dst, str(tmp_path / "r18.pth"))
    assert torch.equal(dst.conv1.weight, src.conv1.weight)
    with pytest.raises(ValueError, match="does not fit a torchvision ResNet-50: 165 missing"):
        load_torchvision_weights(ResNet(50), str(tmp_path / "r18.pth"))


def test_resnet_strides_and_frozen_bn():
    model = ResNet(18).train()
    c16, c32 = model(torch.randn(1, 3, 64, 96))
    assert c16.shape == (1, 256, 4, 6) and c32.shape == (1, 512, 2, 3)
    assert not model.bn1.training


def test_efficientnet_lite0_loads_the_pretrained_file_strictly():
    model = EfficientNetLite0(pretrained=True)  # strict load: every key and shape must match
    c16, c32 = model.eval()(torch.randn(1, 3, 64, 96))
    assert c16.shape == (1, 112, 4, 6) and c32.shape == (1, 320, 2, 3)
    fpn = FPN(model.out_channels, 32)
    assert fpn(c16, c32).shape == (1, 32, 4, 6)


def test_efficientnet_lite0_pretrained_features_respond_to_content():
    # Pretrained weights: a structured image gives stronger activations than a flat one.
    model = EfficientNetLite0(pretrained=True).eval()
    flat = torch.full((1, 3, 64, 64), 0.5)
    stripes = flat.clone()
    stripes[..., ::8, :] = 1.0
    with torch.no_grad():
        norm = lambda x: ((x - 127 / 255) / (128 / 255))  # noqa: E731
        assert model(norm(stripes))[0].std() > model(norm(flat))[0].std()


def test_both_backbones_keep_batch_norm_frozen_but_train_everything_else():
    for model in (ResNet(18), EfficientNetLite0(pretrained=False)):
        model.train()
        assert model.training
        norms = [m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)]
        assert norms and not any(m.training for m in norms)
