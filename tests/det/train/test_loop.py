import json
import os
import socket
from dataclasses import replace

import cv2
import pytest
import torch
import torch.multiprocessing as mp

from sgv3d_det.model.pretrained import file_sha256
from sgv3d_det.train.checkpoint import CheckpointError
from sgv3d_det.train.loop import RunExistsError, epoch_batches, initialised_from, train
from tests.det.fixtures import synthetic_shards
from tests.det.train.helpers import micro_config


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    return synthetic_shards(tmp_path_factory.mktemp("shards") / "s", n_images=4, size=(96, 64))


def _state(run):
    return torch.load(run / "checkpoints" / "last.pt", weights_only=False)


def test_writes_checkpoint_metrics_and_curve(shards, tmp_path):
    result = train([shards], tmp_path / "run", micro_config(epochs=1), progress=False)
    assert result.step == 2 and result.epoch == 1
    state = _state(tmp_path / "run")
    assert {"model", "optimizer", "scheduler", "step", "config", "version"} <= set(state)
    lines = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert [x["type"] for x in lines] == ["step", "step", "epoch"]
    assert cv2.imread(str(tmp_path / "run" / "loss.png")).shape == (480, 800, 3)


def test_refuses_existing_run(shards, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "x").write_text("")
    with pytest.raises(RunExistsError, match="--resume"):
        train([shards], tmp_path / "run", micro_config(epochs=1), progress=False)
    train([shards], tmp_path / "run", micro_config(epochs=1), progress=False, overwrite=True)
    assert not (tmp_path / "run" / "x").exists()


def test_resumed_run_equals_uninterrupted_run(shards, tmp_path):
    train([shards], tmp_path / "full", micro_config(epochs=2), progress=False)
    train([shards], tmp_path / "part", micro_config(epochs=2), progress=False, stop_after_epochs=1)
    assert _state(tmp_path / "part")["step"] == 2
    train([shards], tmp_path / "part", micro_config(epochs=2), progress=False, resume=True)
    a, b = _state(tmp_path / "full"), _state(tmp_path / "part")
    assert a["step"] == b["step"] == 4
    for key in a["model"]:
        assert torch.equal(a["model"][key], b["model"][key]), key


def test_data_order_splits_the_global_batch():
    one = epoch_batches(8, 3, 0, 4, 1, 0)
    two = [epoch_batches(8, 3, 0, 2, 2, r) for r in range(2)]
    assert [two[0][s] + two[1][s] for s in range(2)] == one


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ddp_worker(rank, world, port, shards, run):
    os.environ.update(RANK=str(rank), WORLD_SIZE=str(world), LOCAL_RANK=str(rank),
                      MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    train([shards], run, micro_config(epochs=1, batch_size=1), progress=False)


def test_two_process_ddp_matches_one_process_with_the_same_global_batch(shards, tmp_path):
    mp.spawn(_ddp_worker, args=(2, _free_port(), shards, tmp_path / "ddp"), nprocs=2, join=True)
    train([shards], tmp_path / "single", micro_config(epochs=1, batch_size=2), progress=False)
    a, b = _state(tmp_path / "ddp"), _state(tmp_path / "single")
    assert a["step"] == b["step"] == 2
    logs = [[json.loads(x) for x in (tmp_path / r / "metrics.jsonl").read_text().splitlines()] for r in ("ddp", "single")]
    for x, y in zip(*[[r for r in log if r["type"] == "step"] for log in logs]):  # same global-batch values
        for key in ("loss_total", "loss_heatmap", "loss_segmentation", "grad_norm"):
            assert x.get(key) == pytest.approx(y.get(key), rel=1e-4), key
    # Weights: Adam moves a weight by about lr per step whatever its gradient's size, so a
    # near-zero gradient that differs by float rounding can turn a weight the other way
    # (about 200 of the 3.2 M weights here, 0.007 %). Real defects move far more: half the
    # learning rate left 11 % of the weights over lr / 2 apart, unaveraged per-sample steps 40 %.
    lr = micro_config().train.lr
    diffs = torch.cat([(a["model"][k].float() - b["model"][k].float()).abs().flatten() for k in a["model"]])
    assert float((diffs > lr / 2).float().mean()) < 1e-3


def test_init_from_starts_training_from_a_checkpoints_weights(shards, tmp_path):
    train([shards], tmp_path / "teacher", micro_config(epochs=1, seed=1), progress=False)
    teacher = tmp_path / "teacher" / "checkpoints" / "last.pt"
    frozen = micro_config(epochs=1, lr=1e-30)  # steps that cannot move the weights
    cfg = initialised_from(frozen, teacher)
    assert cfg.train.init_from == str(teacher.resolve()) and cfg.train.init_from_sha256 == file_sha256(teacher)
    train([shards], tmp_path / "student", cfg, progress=False)
    train([shards], tmp_path / "fresh", frozen, progress=False)
    t, s, f = (_state(tmp_path / r)["model"] for r in ("teacher", "student", "fresh"))
    weights = [k for k in t if t[k].is_floating_point() and "running" not in k]
    assert all(torch.allclose(t[k], s[k]) for k in weights)
    assert not all(torch.allclose(t[k], f[k]) for k in weights)
    assert _state(tmp_path / "student")["config"]["train"]["init_from_sha256"] == file_sha256(teacher)
    with pytest.raises(CheckpointError, match="not a detector checkpoint"):
        (tmp_path / "junk.pt").write_text("x")
        initialised_from(frozen, tmp_path / "junk.pt")
    with pytest.raises(CheckpointError, match="preset"):
        initialised_from(replace(frozen, preset="r50"), teacher)


def _interrupt_at_step(monkeypatch, n):
    """Make the n-th optimisation step of the next train() raise KeyboardInterrupt (Ctrl-C)."""
    import sgv3d_det.train.loop as loop

    real, calls = loop._train_step, []

    def step(s, batch):
        calls.append(1)
        if len(calls) == n:
            raise KeyboardInterrupt
        return real(s, batch)

    monkeypatch.setattr(loop, "_train_step", step)


def _records(run):
    return [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]


def test_resume_before_the_first_checkpoint_restarts_the_run(shards, tmp_path, monkeypatch):
    train([shards], tmp_path / "full", micro_config(epochs=1), progress=False)
    _interrupt_at_step(monkeypatch, 2)
    with pytest.raises(KeyboardInterrupt):
        train([shards], tmp_path / "part", micro_config(epochs=1, lr=1e-3), progress=False)
    monkeypatch.undo()
    assert not (tmp_path / "part" / "checkpoints" / "last.pt").exists()
    with pytest.raises(RunExistsError, match="--resume"):
        train([shards], tmp_path / "part", micro_config(epochs=1, lr=1e-3), progress=False)
    # --resume with the command line's defaults: the run's own config (lr 1e-3) is the one restarted.
    result = train([shards], tmp_path / "part", micro_config(epochs=1), progress=False, resume=True)
    assert result.step == 2 and _state(tmp_path / "part")["config"]["train"]["lr"] == 1e-3
    assert [r["step"] for r in _records(tmp_path / "part") if r["type"] == "step"] == [1, 2]


def test_resume_on_other_data_is_refused(shards, tmp_path):
    from sgv3d_det.train.run_record import RunMismatchError

    other = synthetic_shards(tmp_path / "other", n_images=6, size=(96, 64), seed=7)  # its manifest differs
    train([shards], tmp_path / "run", micro_config(epochs=2), progress=False, stop_after_epochs=1)
    with pytest.raises(RunMismatchError, match="was trained on"):
        train([other], tmp_path / "run", micro_config(epochs=2), progress=False, resume=True)
    from click.testing import CliRunner

    from sgv3d_cli.sgv3d import sgv3d

    cli = CliRunner().invoke(sgv3d, ["train", str(other), "--out", str(tmp_path / "run"), "--resume", "--quiet"])
    assert cli.exit_code == 2 and "was trained on" in cli.output, cli.output
    assert _state(tmp_path / "run")["step"] == 2  # untouched


def test_resume_drops_the_records_after_the_checkpoint(shards, tmp_path, monkeypatch):
    train([shards], tmp_path / "full", micro_config(epochs=2), progress=False)
    train([shards], tmp_path / "part", micro_config(epochs=2), progress=False, stop_after_epochs=1)
    _interrupt_at_step(monkeypatch, 2)  # the second step of epoch 2: one step past the checkpoint logged
    with pytest.raises(KeyboardInterrupt):
        train([shards], tmp_path / "part", micro_config(epochs=2), progress=False, resume=True)
    monkeypatch.undo()
    assert [r["step"] for r in _records(tmp_path / "part") if r["type"] == "step"] == [1, 2, 3]
    train([shards], tmp_path / "part", micro_config(epochs=2), progress=False, resume=True)
    assert _records(tmp_path / "part") == _records(tmp_path / "full")


def test_epoch_loss_is_the_mean_over_its_steps(shards, tmp_path):
    result = train([shards], tmp_path / "run", micro_config(epochs=1), progress=False)
    records = _records(tmp_path / "run")
    steps = [r["loss_total"] for r in records if r["type"] == "step"]
    assert len(steps) == 2 and steps[0] != steps[1]
    assert records[-1]["loss"] == pytest.approx(sum(steps) / 2) == result.loss


def test_resume_of_a_finished_run_says_so_and_succeeds(shards, tmp_path):
    from click.testing import CliRunner

    from sgv3d_cli.sgv3d import sgv3d

    train([shards], tmp_path / "run", micro_config(epochs=1), progress=False)
    result = train([shards], tmp_path / "run", micro_config(epochs=1), progress=False, resume=True)
    assert result.finished_before and result.step == 2 and result.loss == result.loss
    cli = CliRunner().invoke(sgv3d, ["train", str(shards), "--out", str(tmp_path / "run"), "--resume", "--quiet"])
    assert cli.exit_code == 0, cli.output
    assert "is finished (1 epochs, 2 steps" in cli.output and "nan" not in cli.output
