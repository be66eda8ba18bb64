"""The self-training loop's plumbing: resumable steps, typed configs, the AP table and plot."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sgv3d_cli.selftrain import (
    SelfTrainConfig, detector_config, format_ap_table, read_ap, selftrain_config, student_sources,
)
from sgv3d_cli.steps import StepFailed, Steps
from sgv3d_cli.viz import draw_ap_per_round
from sgv3d_data.errors import DataError
from sgv3d_det.presets import tiny


def recording(calls, code=0):
    """A step call that records whether it was told it resumes, then returns ``code``."""
    def call(resuming):
        calls.append(resuming)
        return code
    return call


def test_step_runs_once_and_is_skipped_when_done(tmp_path):
    calls = []
    steps = Steps(tmp_path / "log", quiet=True)
    out = tmp_path / "a"
    assert steps.run("make", out, recording(calls))
    assert not steps.run("make", out, recording(calls))
    assert calls == [False]
    assert (tmp_path / "a.done").exists() and "make" in (tmp_path / "log").read_text()


def test_rerun_over_an_unfinished_output_is_told_it_resumes(tmp_path):
    calls = []
    out = tmp_path / "run"
    out.mkdir()  # left behind by an interrupted run, no .done marker
    Steps(tmp_path / "log", quiet=True).run("make", out, recording(calls))
    assert calls == [True]


def test_exit_1_counts_as_done_an_input_error_fails_and_a_bug_propagates(tmp_path):
    steps = Steps(tmp_path / "log", quiet=True)
    assert steps.run("make", tmp_path / "x", recording([], code=1))
    assert json.loads((tmp_path / "x.done").read_text())["code"] == 1

    def bad_input(resuming):
        raise DataError("labels.txt: NaN in line 3")

    with pytest.raises(StepFailed, match="make failed: labels.txt: NaN"):
        steps.run("make", tmp_path / "y", bad_input)
    assert not (tmp_path / "y.done").exists()
    with pytest.raises(ZeroDivisionError):
        steps.run("make", tmp_path / "z", lambda resuming: 1 / 0)


def _make(out: Path, calls: list, text: str = "x"):
    """A step call writing ``text`` to ``out`` (a file) and recording the output's name."""
    def call(resuming):
        calls.append(out.name)
        out.write_text(text)
        return 0
    return call


def test_a_step_whose_arguments_changed_runs_again_with_every_later_step(tmp_path, capsys):
    source = tmp_path / "in"
    source.mkdir()
    (source / "_manifest.json").write_text('{"files": []}')

    def chain(t_conf, calls, quiet=True):
        steps = Steps(tmp_path / "steps.log", quiet=quiet)
        a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
        steps.run("first", a, _make(a, calls), {"seed": 0}, inputs=[source])
        steps.run("second", b, _make(b, calls, str(t_conf)), {"t_conf": t_conf}, inputs=[a])
        steps.run("third", c, _make(c, calls), None, inputs=[b])
        return calls

    assert chain(0.7, []) == ["a", "b", "c"]
    assert chain(0.7, []) == []  # nothing changed: nothing runs
    assert chain(0.5, [], quiet=False) == ["b", "c"]  # the first step does not depend on t_conf
    assert "second -> " in capsys.readouterr().err and "t_conf: 0.7 -> 0.5" in (tmp_path / "steps.log").read_text()
    assert (tmp_path / "b").read_text() == "0.5"
    (source / "_manifest.json").write_text('{"files": [], "other": 1}')  # the input set was rewritten
    assert chain(0.5, []) == ["a", "b", "c"]


def test_a_changed_step_removes_the_later_outputs_before_it_runs(tmp_path):
    seen = {}

    def second(resuming):
        seen["later"] = (tmp_path / "c").exists(), (tmp_path / "c.done").exists()
        return 0

    steps = Steps(tmp_path / "steps.log", quiet=True)
    steps.run("first", tmp_path / "b", second, {"v": 1})
    steps.run("later", tmp_path / "c", _make(tmp_path / "c", []), None, inputs=[tmp_path / "b"])
    steps = Steps(tmp_path / "steps.log", quiet=True)
    steps.run("first", tmp_path / "b", second, {"v": 2})
    assert seen["later"] == (False, False)  # gone while the changed step ran: no stale output beside it


def test_steps_an_earlier_run_had_after_this_runs_last_are_removed(tmp_path):
    # a loop rerun with fewer rounds: round-2's outputs are not this run's, and config.json says so
    def job(rounds):
        steps = Steps(tmp_path / "steps.log", quiet=True)
        (tmp_path / "round-0").mkdir(exist_ok=True)
        steps.run("teacher", tmp_path / "round-0" / "teacher", _make(tmp_path / "round-0" / "teacher", []))
        for k in range(1, rounds + 1):
            out = tmp_path / f"round-{k}" / "student"
            out.parent.mkdir(exist_ok=True)
            steps.run("student", out, _make(out, []), {"round": k})
        return steps.drop_later_steps()

    assert job(2) == []
    assert job(1) == [tmp_path / "round-2" / "student"]
    assert not (tmp_path / "round-2").exists() and (tmp_path / "round-1" / "student.done").exists()
    assert "removed " in (tmp_path / "steps.log").read_text()
    assert job(1) == []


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


def test_t_fg_reaches_only_models_with_the_bsm():
    cfg = detector_config("tiny", epochs=7, seed=3, t_fg=0.4)
    assert cfg.bsm.fg_threshold == 0.4 and cfg.train.epochs == 7 and cfg.train.seed == 3
    baseline = detector_config("tiny", bsm=False, t_fg=0.4)
    assert not baseline.bsm.enabled and baseline.bsm.fg_threshold == tiny().bsm.fg_threshold
    assert baseline.train.epochs == tiny().train.epochs


def test_selftrain_config_gives_each_step_its_typed_config():
    config = selftrain_config(rounds=2, epochs=6, student_epochs=3, t_conf=0.6, t_iou=0.3, segmenter="hull",
                              max_height_diff=0.4, images_per_background=5, seed=2)
    assert (config.teacher.train.epochs, config.student.train.epochs) == (6, 3)
    assert config.pseudo_label.t_conf == 0.6 and config.segment.segmenter == "hull"
    assert config.rectify.max_height_diff == 0.4 and config.rectify.include_own_camera
    assert (config.compose.t_iou, config.compose.images_per_background) == (0.3, 5)
    assert selftrain_config(epochs=6).student.train.epochs == 6  # students default to the teacher's epochs


def test_ablation_knobs_reach_teacher_and_students():
    config = selftrain_config(pose_aug=False, bsm_rule="teacher_forced", student_init="teacher")
    for model in (config.teacher, config.student):
        assert model.augment.pose.p == 0.0 and model.augment.pose.brightness_p == 0.0
        assert model.bsm.rule == "teacher_forced"
    assert config.student_init == "teacher"
    default = selftrain_config()
    assert default.teacher.augment.pose == tiny().augment.pose and default.teacher.bsm.rule == "predicted"
    assert default.student_init == "imagenet"
    with pytest.raises(ValueError, match="student_init"):
        SelfTrainConfig(student_init="random")


def test_ap_plot_draws_interval_bars_where_given():
    table = [{"round": 0, "Car": 40.0, "Pedestrian": 0.0, "Cyclist": 0.0},
             {"round": 1, "Car": 50.0, "Pedestrian": 0.0, "Cyclist": 0.0, "Car_ci95": [20.0, 80.0]}]
    plain, with_bar = draw_ap_per_round(table[:1] + [{k: v for k, v in table[1].items() if k != "Car_ci95"}]), \
        draw_ap_per_round(table)
    red = (with_bar[..., 2] > 150) & (with_bar[..., 0] < 80) & (with_bar[..., 1] < 80)
    added = red & ~((plain[..., 2] > 150) & (plain[..., 0] < 80) & (plain[..., 1] < 80))
    ys = np.nonzero(added)[0]
    # The bar spans AP 20..80 on the 0-100 axis between y = 370 (0) and y = 30 (100).
    assert ys.min() == pytest.approx(370 - 0.8 * 340, abs=3) and ys.max() == pytest.approx(370 - 0.2 * 340, abs=3)


def test_diagnostics_summary_averages_seeds_and_skips_undefined_figures():
    from sgv3d_cli.selftrain_diagnostics import summary_over_seeds

    def run(ghost, precision, recall, n, objects):
        quality = {"precision": precision, "recall": recall, "recall_moderate": recall}
        scores = {"detections": 9, "max": 0.2 + n / 10, "median": 0.1, "above": {"0.3": n, "0.5": 0}}
        return {"background_ghost_share": ghost, "background_boxes": {"vehicle": quality},
                "rounds": [{"round": 1, "teacher_scores": scores,
                            "pseudo_labels": {"overall": {"pseudo_labels": n}, "vehicle": quality},
                            "objects_per_image": {"all": {"mean": objects}, "vehicle": {"mean": objects / 2}}}]}

    summary = summary_over_seeds([run(0.02, None, 0.0, 0, 30.0), run(0.04, 0.5, 0.2, 4, 20.0)])
    assert summary["background_ghost_share"] == pytest.approx(0.03)
    assert summary["background_boxes_vehicle_precision"] == 0.5  # the seed without pseudo-labels has none
    (r1,) = summary["rounds"]
    assert r1 == {"round": 1, "seeds": 2, "teacher_max_score": pytest.approx(0.4),
                  "teacher_detections_above": {"0.3": 2.0, "0.5": 0.0}, "pseudo_labels": 2.0, "vehicle_precision": 0.5,
                  "vehicle_recall": pytest.approx(0.1), "vehicle_recall_moderate": pytest.approx(0.1),
                  "objects_per_image": 25.0, "vehicles_per_image": 12.5}


def test_teacher_scores_count_detections_above_each_level(tmp_path):
    from sgv3d_cli.selftrain_diagnostics import teacher_scores

    line = "Car 0 0 0 10 10 50 40 1.5 1.8 4.2 1 1.5 20 0 {:.2f}\n"
    (tmp_path / "000001.txt").write_text(line.format(0.95) + line.format(0.35))
    (tmp_path / "000002.txt").write_text(line.format(0.6))
    (tmp_path / "000003.txt").write_text("")
    assert teacher_scores(tmp_path) == {"detections": 3, "max": 0.95, "median": 0.6,
                                        "above": {"0.3": 3, "0.5": 2, "0.7": 1, "0.9": 1}}


def test_ap_axis_fits_small_values():
    img = draw_ap_per_round([{"round": 0, "Car": 2.5, "Pedestrian": 0.0, "Cyclist": 0.0},
                             {"round": 1, "Car": 2.5, "Pedestrian": 0.0, "Cyclist": 0.0}])
    red = (img[..., 2] > 150) & (img[..., 0] < 80) & (img[..., 1] < 80)
    ys = np.nonzero(red[:, 60:570])[0]
    assert abs(np.median(ys) - (370 - 0.5 * 340)) <= 3  # 2.5 on a 0-5 axis: half way up
