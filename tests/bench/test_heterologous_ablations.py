"""bench/heterologous_ablations.py: shared teacher steps are hard-linked, variants are scored
against the reference run with paired differences, from fabricated prediction folders."""
from __future__ import annotations

import argparse
import os
from pathlib import Path

import pytest

from tests.evaluation.test_cli import N_FRAMES, write_kitti, write_shards


def test_only_finished_steps_are_linked_and_an_existing_one_is_left(tmp_path, ablations):
    ref, var = tmp_path / "ref", tmp_path / "var"
    (ref / "round-0" / "teacher" / "checkpoints").mkdir(parents=True)
    (ref / "round-0" / "teacher" / "checkpoints" / "last.pt").write_text("weights")
    (ref / "round-0" / "teacher.done").write_text("")
    (ref / "labeled-masked").mkdir()  # unfinished: no marker
    (ref / "round-0" / "eval.json").write_text("{}")
    (ref / "round-0" / "eval.json.done").write_text("")
    (var / "round-0").mkdir(parents=True)
    (var / "round-0" / "eval.json").write_text("mine")
    ablations.link_steps(ref, var, ("round-0/teacher", "labeled-masked", "round-0/eval.json"))
    linked = var / "round-0" / "teacher" / "checkpoints" / "last.pt"
    assert os.path.samefile(linked, ref / "round-0" / "teacher" / "checkpoints" / "last.pt")
    assert (var / "round-0" / "teacher.done").exists()
    assert not (var / "labeled-masked").exists() and not (var / "labeled-masked.done").exists()
    assert (var / "round-0" / "eval.json").read_text() == "mine"


def test_teacher_changing_variants_are_known(ablations):
    args = _args(ablations, Path("unused"))
    assert ablations.own_teacher("pose_aug", "off", args) and ablations.own_teacher("bsm_rule", "teacher_forced", args)
    assert not any(ablations.own_teacher("t_conf", v, args) for v in ("0.5", "0.9"))
    assert not ablations.own_teacher("height_mode", "shift", args)
    assert not ablations.own_teacher("student_init", "teacher", args)
    assert not ablations.own_teacher("placement", "source", args) and not ablations.own_teacher("shadow", "cast", args)


def _args(ablations, out: Path) -> argparse.Namespace:
    """The benchmark's run options with their defaults, one round."""
    parser = argparse.ArgumentParser()
    ablations.add_run_options(parser)
    args = parser.parse_args(["--out", str(out), "--seeds", "0", "1", "--bootstrap", "50"])
    args.rounds = 1
    return args


def test_variants_are_scored_against_the_reference_round_by_round(tmp_path, ablations):
    args = _args(ablations, tmp_path / "out")
    shift = {"reference": 0.3, "pose_aug=off": 0.0, "t_conf=0.5": 1.0}  # 0: perfect; larger: worse
    for seed in args.seeds:
        folders = {"reference": ablations.reference_dir(args, seed),
                   **{name: args.out / f"seed{seed}" / "ablations" / name for name in shift if name != "reference"}}
        for name, folder in folders.items():
            for k in (0, 1):
                if name == "t_conf=0.5" and k == 0:
                    continue  # shares the reference's teacher
                write_kitti(folder / f"round-{k}" / "val-predictions", predictions=True, shift=shift[name])
    shards = {"val": write_shards(tmp_path / "val")}
    result = ablations.scored(args, shards, [("pose_aug", "off"), ("t_conf", "0.5")])
    assert result["val_frames"] == N_FRAMES and result["seeds"] == [0, 1] and set(result["reference"]) == {
        "round_0", "round_1"}
    pose = result["ablations"]["pose_aug"]
    assert pose["reference"] == "on" and pose["variants"]["off"]["own_teacher"]
    assert set(pose["variants"]["off"]) >= {"round_0", "round_1"}
    assert pose["variants"]["off"]["round_1"]["minus_reference"]["mean"] > 0  # closer to the truth
    t_conf = result["ablations"]["t_conf"]["variants"]["0.5"]
    assert not t_conf["own_teacher"] and "round_0" not in t_conf
    diff = t_conf["round_1"]["minus_reference"]
    assert diff["mean"] < 0 and diff["ci95"][0] <= diff["mean"] <= diff["ci95"][1]
    ref = result["reference"]["round_1"]["vehicle_ap3d_moderate"]
    assert t_conf["round_1"]["vehicle_ap3d_moderate"] - ref == pytest.approx(diff["mean"], abs=1e-6)
    table = ablations.markdown_tables(result)
    assert "| off | 1 |" in table and "| 0.5 | 1 |" in table and "| 0.5 | 0 |" not in table
