"""bench/heterologous.py's jobs: every seed's methods and controls come from separate jobs
(so that ``--parallel`` keeps every core busy on one seed), and ``--student-steps`` sets
the student's budget in steps."""
from __future__ import annotations

import argparse


def _args(heterologous, argv: list) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    heterologous.add_run_options(parser)
    args = parser.parse_args(argv)
    args.rounds = 1
    return args


def _row(ap: float) -> dict:
    return {"round": 0, "model": "teacher", "Car": ap, "Pedestrian": 0.0, "Cyclist": 0.0}


def test_one_seed_is_assembled_from_its_jobs(tmp_path, heterologous, monkeypatch):
    calls, configs = [], {}

    def self_train(labeled, unlabeled, val, out, config, quiet):
        configs[out.name] = config
        return [_row(10.0), _row(20.0)] if config.rounds else [_row(5.0 if not config.teacher.bsm.enabled else 30.0)]

    monkeypatch.setattr(heterologous, "self_train", self_train)
    monkeypatch.setattr(heterologous, "control_sets", lambda seed_dir, shards, seed, options: calls.append(seed) or {
        name: [tmp_path / name] for name in heterologous.CONTROLS})
    monkeypatch.setattr(heterologous, "ShardReader", lambda sources: range(60))
    monkeypatch.setattr(heterologous, "train_control",
                        lambda sources, val, out, detector, steps: _row(40.0 if out.name == "oracle_composition" else 50.0))
    args = _args(heterologous, ["--out", str(tmp_path / "out"), "--seeds", "3", "--parallel", "1",
                                "--epochs", "64", "--student-steps", "3840"])
    shards = {k: tmp_path / k for k in ("labeled", "unlabeled", "val", "homologous")}
    (result,) = heterologous.run_jobs([], args, shards)
    assert result["baseline"]["vehicle_ap3d_moderate"] == 5.0
    assert result["bsm"]["vehicle_ap3d_moderate"] == 10.0 and result["bsm_ssdg"]["vehicle_ap3d_moderate"] == 20.0
    assert result["homologous"]["vehicle_ap3d_moderate"] == 30.0
    assert result["controls"] == {"labeled_plus_new_truth": {"vehicle_ap3d_moderate": 50.0, "pedestrian_ap3d_moderate": 0.0,
                                                             "cyclist_ap3d_moderate": 0.0},
                                  "oracle_composition": {"vehicle_ap3d_moderate": 40.0, "pedestrian_ap3d_moderate": 0.0,
                                                         "cyclist_ap3d_moderate": 0.0}}
    assert configs["bsm_ssdg"].student_steps == 3840 and configs["bsm_ssdg"].teacher.train.epochs == 64
    assert not configs["baseline"].teacher.bsm.enabled
    assert 3 in calls  # the controls' data are made before any control trains


def test_student_steps_reach_the_ablations_variants(heterologous, monkeypatch):
    import heterologous_ablations
    args = _args(heterologous, ["--student-steps", "1234"])
    assert heterologous_ablations.variant_config(args, 0, {}).student_steps == 1234
