import pytest
import torch

from sgv3d_det.model.detector import Detector
from sgv3d_det.train.checkpoint import CheckpointError, load_detector
from sgv3d_det.train.loop import train
from tests.det.fixtures import synthetic_shards
from tests.det.train.helpers import micro_config


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    root = tmp_path_factory.mktemp("ckpt")
    train([synthetic_shards(root / "s", 2, (96, 64))], root / "run", micro_config(epochs=1), progress=False)
    return root / "run" / "checkpoints" / "last.pt"


def test_loads_for_prediction(checkpoint):
    model = Detector.from_checkpoint(checkpoint, device="cpu")
    assert not model.training and model.input_hw == (64, 96)


def test_other_preset_is_refused(checkpoint):
    with pytest.raises(CheckpointError, match="preset 'tiny', not 'r50'"):
        load_detector(checkpoint, preset="r50")


def test_mismatching_weights_are_refused(checkpoint, tmp_path):
    state = torch.load(checkpoint, weights_only=False)
    state["config"]["context_channels"] = 24  # weights no longer fit the config
    torch.save(state, tmp_path / "bad.pt")
    with pytest.raises(CheckpointError, match="does not match its stored config"):
        load_detector(tmp_path / "bad.pt")


def test_other_version_warns_and_foreign_file_fails(checkpoint, tmp_path):
    state = torch.load(checkpoint, weights_only=False)
    state["version"] = "0.0.1"
    torch.save(state, tmp_path / "old.pt")
    with pytest.warns(UserWarning, match="written by sgv3d_det 0.0.1"):
        load_detector(tmp_path / "old.pt")
    torch.save({"weights": 1}, tmp_path / "foreign.pt")
    with pytest.raises(CheckpointError, match="not an sgv3d_det checkpoint"):
        load_detector(tmp_path / "foreign.pt")


def test_a_checkpoint_from_an_earlier_config_is_refused_with_the_reason(checkpoint, tmp_path):
    state = torch.load(checkpoint, weights_only=False)
    state["config"]["head"]["nms_distance_m"] = 1.0  # a field of the earlier config
    torch.save(state, tmp_path / "old.pt")
    with pytest.raises(CheckpointError, match="stored config does not fit this version.*nms_distance_m"):
        load_detector(tmp_path / "old.pt")
