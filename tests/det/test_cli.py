"""``sgv3d train`` and ``sgv3d predict`` through click's CliRunner (tiny preset, one step)."""
import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.sgv3d_train import build_config
from tests.det.fixtures import synthetic_shards


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    shards = synthetic_shards(root / "shards", n_images=2, size=(160, 90))
    res = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(root / "run"), "--epochs", "1", "--batch-size", "2",
                                     "--quiet", "--json"])
    assert res.exit_code == 0, res.output
    return root, shards, json.loads(res.output)


def test_train_summary_and_files(trained):
    root, _, summary = trained
    assert summary["steps"] == 1 and summary["epochs"] == 1
    assert (root / "run" / "checkpoints" / "last.pt").is_file() and (root / "run" / "loss.png").is_file()


def test_train_refuses_existing_run_and_resume_rules(trained):
    root, shards, _ = trained
    res = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(root / "run"), "--quiet"])
    assert res.exit_code == 2 and "--resume" in res.output
    res = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(root / "run"), "--resume", "--preset", "r50"])
    assert res.exit_code == 2 and "preset 'tiny', not 'r50'" in res.output
    res = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(root / "run"), "--resume", "--lr", "1"])
    assert res.exit_code == 2


def test_train_refuses_incomplete_shards(tmp_path):
    (tmp_path / "s").mkdir()
    res = CliRunner().invoke(sgv3d, ["train", str(tmp_path / "s"), "--out", str(tmp_path / "run")])
    assert res.exit_code == 2 and "_manifest.json" in res.output


def test_predict_kitti_and_viz(trained, tmp_path):
    root, shards, _ = trained
    out = tmp_path / "pred"
    res = CliRunner().invoke(sgv3d, ["predict", str(root / "run" / "checkpoints" / "last.pt"), str(shards), str(out),
                                     "--viz", "--score-threshold", "0.0", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["rows"] == 2
    lines = (out / "s0000.txt").read_text().splitlines()
    assert lines and all(len(line.split()) == 16 for line in lines)
    assert {line.split()[0] for line in lines} <= {"Car", "Pedestrian", "Cyclist"}
    assert (out / "viz" / "s0000.png").is_file() and (out / "viz" / "s0000_bev.png").is_file()
    res = CliRunner().invoke(sgv3d, ["predict", str(root / "run" / "checkpoints" / "last.pt"), str(shards), str(out)])
    assert res.exit_code == 2 and "--overwrite" in res.output


def test_predict_shards_format_reads_back(trained, tmp_path):
    from sgv3d_det.data.shards import ShardReader
    root, shards, _ = trained
    out = tmp_path / "pred"
    res = CliRunner().invoke(sgv3d, ["predict", str(root / "run" / "checkpoints" / "last.pt"), str(shards), str(out),
                                     "--format", "shards", "--score-threshold", "0.0", "--quiet"])
    assert res.exit_code == 0, res.output
    reader = ShardReader(out)
    assert len(reader) == 2
    rec = reader.record(0)
    assert rec["sample_id"] == "s0000" and all(0 <= o["score"] <= 1 for o in rec["objects"])
    assert np.isfinite([o["x"] for o in rec["objects"]]).all()


def test_train_config_overrides():
    cfg = build_config("tiny", 5, 2, 3, 1e-4, False, 0.4)
    assert (cfg.train.epochs, cfg.train.seed, cfg.train.batch_size, cfg.train.lr) == (5, 2, 3, 1e-4)
    assert cfg.bsm.enabled and cfg.bsm.fg_threshold == 0.4
    assert build_config("tiny", None, None, None, None, False).bsm.fg_threshold == 0.55
    assert not build_config("tiny", None, None, None, None, True).bsm.enabled


def test_paper_preset_without_weights_exits_2_naming_the_option(tmp_path):
    shards = synthetic_shards(tmp_path / "s", n_images=1, size=(160, 90))
    res = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(tmp_path / "run"), "--preset", "r50"])
    assert res.exit_code == 2 and "--backbone-weights" in res.output and "--from-scratch" in res.output
    assert "Traceback" not in res.output and not (tmp_path / "run").exists()


def test_weights_of_another_depth_exit_2_naming_the_file(tmp_path):
    from tests.det.train.test_pretrained import torchvision_file
    shards = synthetic_shards(tmp_path / "s", n_images=1, size=(160, 90))
    torchvision_file(tmp_path / "resnet18.pth", 18)
    res = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(tmp_path / "run"), "--preset", "r50",
                                     "--backbone-weights", str(tmp_path / "resnet18.pth")])
    assert res.exit_code == 2 and "does not fit a torchvision ResNet-50" in res.output


def test_from_scratch_and_ablation_options_reach_the_config():
    cfg = build_config("r50", None, None, None, None, False, scratch=True, seg_loss="focal", pose_aug=False)
    assert not cfg.backbone.expects_pretrained
    assert (cfg.bsm.seg_loss, cfg.bsm.seg_loss_weight, cfg.bsm.seg_scales) == ("focal", 500.0, 2)
    assert cfg.augment.pose.p == 0 and cfg.augment.pose.brightness_p == 0


def test_selftrain_refuses_a_paper_preset_without_weights_and_passes_them_on(tmp_path):
    from sgv3d_cli.selftrain import selftrain_config
    from tests.det.train.test_pretrained import torchvision_file
    shards = synthetic_shards(tmp_path / "s", n_images=1, size=(160, 90))
    res = CliRunner().invoke(sgv3d, ["selftrain", "--labeled", str(shards), "--unlabeled", str(shards), "--val",
                                     str(shards), "--out", str(tmp_path / "st"), "--preset", "r50"])
    assert res.exit_code == 2 and "--backbone-weights" in res.output and not (tmp_path / "st").exists()
    torchvision_file(tmp_path / "resnet50.pth", 50)
    config = selftrain_config(preset="r50", backbone_weights=tmp_path / "resnet50.pth")
    assert config.teacher.backbone.weights_sha256 == config.student.backbone.weights_sha256 is not None
    assert not selftrain_config(preset="r50", from_scratch=True).teacher.backbone.expects_pretrained
