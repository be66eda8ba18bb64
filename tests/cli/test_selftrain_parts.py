"""The self-training loop's plumbing: resumable steps, the AP table and plot."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import click
import numpy as np
import pytest

from sgv3d_cli.selftrain import (
    SelfTrainConfig, draw_ap_per_round, format_ap_table, read_ap, student_sources, train_arguments,
)
from sgv3d_cli.steps import StepFailed, run_step


def make_group(calls):
    @click.group()
    def grp():
        pass

    @grp.command("make")
    @click.argument("out")
    @click.option("--code", type=int, default=0)
    @click.option("--resume", is_flag=True)
    def make(out, code, resume):
        calls.append((out, resume))
        sys.exit(code)

    return grp


def test_step_runs_once_and_is_skipped_when_done(tmp_path):
    calls = []
    grp = make_group(calls)
    out = tmp_path / "a"
    assert run_step(grp, ["make", out], out, tmp_path / "log", quiet=True)
    assert not run_step(grp, ["make", out], out, tmp_path / "log", quiet=True)
    assert calls == [(str(out), False)]
    assert (tmp_path / "a.done").exists() and "make" in (tmp_path / "log").read_text()


def test_rerun_over_an_unfinished_output_adds_the_resume_flag(tmp_path):
    calls = []
    out = tmp_path / "run"
    out.mkdir()  # left behind by an interrupted run, no .done marker
    run_step(make_group(calls), ["make", out], out, tmp_path / "log", quiet=True, if_unfinished=("--resume",))
    assert calls == [(str(out), True)]


def test_exit_1_counts_as_done_and_exit_2_fails(tmp_path):
    grp = make_group([])
    assert run_step(grp, ["make", tmp_path / "x", "--code", 1], tmp_path / "x", tmp_path / "log", quiet=True)
    with pytest.raises(StepFailed, match="exit code 2"):
        run_step(grp, ["make", tmp_path / "y", "--code", 2], tmp_path / "y", tmp_path / "log", quiet=True)
    assert not (tmp_path / "y.done").exists()


def test_ap_table_and_plot(tmp_path):
    result = {"AP3D": {c: {"loose": {"moderate": v}} for c, v in (("Car", 41.5), ("Pedestrian", 12.25),
                                                                   ("Cyclist", 3.0))}}
    (tmp_path / "eval.json").write_text(json.dumps(result))
    ap = read_ap(tmp_path / "eval.json")
    assert ap == {"Car": 41.5, "Pedestrian": 12.25, "Cyclist": 3.0}
    table = [{"round": 0, "model": "teacher", **ap}, {"round": 1, "model": "student", **{k: v + 10 for k, v in ap.items()}}]
    text = format_ap_table(table)
    assert "teacher" in text and "student" in text and "51.50" in text
    img = draw_ap_per_round(table)
    assert img.shape == (420, 720, 3)
    # The Car line (red in BGR) rises: its points are drawn where AP 41.5 and 51.5 fall.
    red = (img[..., 2] > 150) & (img[..., 0] < 80) & (img[..., 1] < 80)
    ys = np.nonzero(red[:, 60:570])[0]
    assert ys.size and ys.min() < ys.max()


def test_students_train_on_labelled_and_composed_sets_unless_pseudo_frames_are_asked_for():
    sets = Path("labeled-masked"), Path("composed"), Path("pseudo-masked")
    assert student_sources(*sets, SelfTrainConfig()) == list(sets[:2])
    assert student_sources(*sets, SelfTrainConfig(pseudo_frames=True)) == list(sets)


def test_train_arguments_pass_t_fg_only_to_models_with_the_bsm():
    args = train_arguments(["L"], Path("run"), SelfTrainConfig(t_fg=0.4, seed=3), 7)
    assert args[args.index("--fg-threshold") + 1] == 0.4 and args[args.index("--epochs") + 1] == 7
    baseline = train_arguments(["L"], Path("run"), SelfTrainConfig(t_fg=0.4, bsm=False), None)
    assert "--no-bsm" in baseline and "--fg-threshold" not in baseline and "--epochs" not in baseline
