"""bench/convergence.py: the curves are scored from the models' val predictions, a model is
flat from the first step count whose gain's interval holds 0, and the converged budget
exists only when every model is flat and the run's verdict there is "converged"."""
from __future__ import annotations

import argparse
import json
from pathlib import Path


from sgv3d_cli.steps import marker_of
from tests.evaluation.test_cli import write_kitti, write_shards

GRID = [100, 200]


def _fabricate(convergence, out: Path, shifts: dict) -> None:
    """Val predictions (``shifts[model][k]``: how far off at ``GRID[k]``; None: unfinished) and
    the metrics that record each run's steps, in the layout the benchmark writes."""
    for model, per_step in shifts.items():
        for steps, shift in zip(GRID, per_step):
            if shift is None:
                continue
            predictions = convergence.val_predictions(out, steps, 0, model)
            write_kitti(predictions, predictions=True, shift=shift)
            marker_of(predictions).write_text("")
            run = convergence.model_run(out, steps, 0, model)
            run.mkdir(parents=True, exist_ok=True)
            (run / "metrics.jsonl").write_text(json.dumps({"type": "step", "step": steps - 1}) + "\n")


def _result(convergence, tmp_path: Path, shifts: dict) -> dict:
    args = argparse.Namespace(out=tmp_path / "out", steps=GRID, seeds=[0], bootstrap=50)
    _fabricate(convergence, args.out, shifts)
    result = convergence.curves(args, {"val": write_shards(tmp_path / "val")})
    result.update(convergence.convergence_summary(result, GRID))
    return result


def test_a_rising_model_has_no_converged_budget(tmp_path, convergence):
    flat = [0.0, 0.0]
    shifts = {m: flat for m in convergence.MODELS}
    shifts["oracle_composition"] = [2.0, 0.0]  # still improving from 100 to 200 steps
    result = _result(convergence, tmp_path, shifts)
    oracle = result["models"]["oracle_composition"]
    assert [p["steps_by_seed"] for p in oracle["points"]] == [[99], [199]]
    assert oracle["gains"][0]["mean"] > 0 and oracle["gains"][0]["ci95"][0] > 0
    assert oracle["flat_from_steps"] is None
    assert result["models"]["teacher"]["flat_from_steps"] == 100
    assert result["verdict_by_steps"]["100"]["converged"]
    assert result["converged_budget_steps"] is None


def test_every_model_flat_and_converged_gives_the_budget(tmp_path, convergence):
    result = _result(convergence, tmp_path, {m: [0.0, 0.0] for m in convergence.MODELS})
    assert result["converged_budget_steps"] == 100
    assert "converged budget (every model flat): 100" in convergence.markdown(result)


def test_flat_but_short_of_the_reference_is_not_converged(tmp_path, convergence):
    shifts = {m: [0.0, 0.0] for m in convergence.MODELS}
    shifts["labeled_plus_new_truth"] = [3.0, 3.0]  # flat, far below the homologous reference
    result = _result(convergence, tmp_path, shifts)
    assert result["models"]["labeled_plus_new_truth"]["flat_from_steps"] == 100
    assert not result["verdict_by_steps"]["100"]["converged"]
    assert result["converged_budget_steps"] is None


def test_an_unfinished_point_is_marked_and_blocks_the_budget(tmp_path, convergence):
    shifts = {m: [0.0, 0.0] for m in convergence.MODELS}
    shifts["loop_composition"] = [0.0, None]
    result = _result(convergence, tmp_path, shifts)
    assert result["models"]["loop_composition"]["points"][1] == {"steps_requested": 200, "trained": False}
    assert result["converged_budget_steps"] is None
    assert "| loop_composition | " in convergence.markdown(result)


def test_data_profiles_cover_the_real_frames_and_only_finished_compositions(tmp_path, convergence):
    """The val and homologous frames always; a composed set only once its step's marker exists."""
    from tests.shard_fixtures import roadside_sample, write_shard_set

    args = argparse.Namespace(out=tmp_path / "out", steps=GRID, seeds=[0])
    frames = write_shard_set(tmp_path / "val", [roadside_sample("v0", categories=("car", "truck"))])
    loop = convergence.job_dir(args.out, GRID[1], 0, "loop") / "round-1" / "composed"
    write_shard_set(loop, [roadside_sample("c0", kind="composed", categories=("car",))])
    shards = {"val": frames, "homologous": frames}
    assert sorted(convergence.data_profiles(args, shards)) == ["new_camera_frames", "val"]
    marker_of(loop).write_text("")
    profiles = convergence.data_profiles(args, shards)
    assert sorted(profiles) == [f"loop_composition/steps{GRID[1]}/seed0", "new_camera_frames", "val"]
    assert profiles["val"]["vehicles_per_image"] == 2.0
    assert profiles[f"loop_composition/steps{GRID[1]}/seed0"]["vehicles_per_image"] == 1.0


def test_merge_keeps_the_earlier_points_this_run_did_not_score(tmp_path, convergence):
    """A rerun of one model at one step count replaces that point only; every other trained
    point comes from the earlier file, marked with its command, and a gain across the two
    files is left out."""
    earlier = _result(convergence, tmp_path / "a", {m: [0.0, 0.0] for m in convergence.MODELS})
    earlier.update(settings={"steps_grid": GRID, "seeds": [0]}, commands=["earlier"])
    rerun = _result(convergence, tmp_path / "b", {m: [None, 4.0 if m == "loop_composition" else None]
                                                  for m in convergence.MODELS})
    rerun.update(settings={"steps_grid": GRID, "seeds": [0]}, commands=["rerun"])
    merged = convergence.merged_with(earlier, rerun)
    loop = merged["models"]["loop_composition"]
    assert loop["points"][1] == rerun["models"]["loop_composition"]["points"][1]
    assert loop["points"][0]["carried_from"] == "earlier" and loop["points"][0]["trained"]
    assert loop["gains"] == [] and loop["flat_from_steps"] is None  # 100 is earlier's, 200 the rerun's
    assert merged["models"]["teacher"] == {**earlier["models"]["teacher"], "points": [
        {**p, "carried_from": "earlier"} for p in earlier["models"]["teacher"]["points"]]}
    assert merged["commands"] == ["earlier", "rerun"] and merged["converged_budget_steps"] is None
    assert loop["points"][1]["vehicle_ap3d_moderate"] < earlier["models"]["loop_composition"]["points"][1][
        "vehicle_ap3d_moderate"]


def test_merge_refuses_another_run(tmp_path, convergence):
    import pytest
    earlier = _result(convergence, tmp_path, {m: [0.0, 0.0] for m in convergence.MODELS})
    earlier.update(settings={"steps_grid": GRID, "seeds": [0]}, commands=["earlier"])
    other = {**earlier, "settings": {"steps_grid": GRID, "seeds": [1]}}
    with pytest.raises(ValueError, match="seeds"):
        convergence.merged_with(earlier, other)


def test_merge_carries_composed_models_only_when_they_compose_alike(tmp_path, convergence):
    """A rerun with sun shadows keeps the earlier teacher and references (they see no composed
    image) but not the earlier oracle, composed without them (a file from before ``shadow``
    existed composed without)."""
    earlier = _result(convergence, tmp_path / "a", {m: [0.0, 0.0] for m in convergence.MODELS})
    earlier.update(settings={"steps_grid": GRID, "seeds": [0], "placement": "traffic"}, commands=["earlier"])
    rerun = _result(convergence, tmp_path / "b", {m: [None, 4.0 if m == "loop_composition" else None]
                                                  for m in convergence.MODELS})
    rerun.update(settings={"steps_grid": GRID, "seeds": [0], "placement": "traffic", "shadow": "cast"},
                 commands=["rerun"])
    merged = convergence.merged_with(earlier, rerun)
    assert all(p["trained"] for p in merged["models"]["homologous"]["points"])
    assert [p["trained"] for p in merged["models"]["oracle_composition"]["points"]] == [False, False]
    assert [p["trained"] for p in merged["models"]["loop_composition"]["points"]] == [False, True]
    same = {**rerun, "settings": {**rerun["settings"], "shadow": "none"}}
    assert convergence.merged_with(earlier, same)["models"]["oracle_composition"]["points"][0]["trained"]


def test_paired_differences_against_another_run_of_the_same_world(tmp_path, convergence):
    """Models finished in both runs get this run minus the other (the same frame draws); a model
    the other run has not finished gets none."""
    args = argparse.Namespace(out=tmp_path / "a", steps=GRID, seeds=[0], bootstrap=50)
    other = tmp_path / "b"
    _fabricate(convergence, args.out, {"loop_composition": [None, 0.0], "teacher": [0.0, 0.0]})
    _fabricate(convergence, other, {"loop_composition": [None, 3.0], "teacher": [0.0, None]})
    paired = convergence.paired_differences(args, {"val": write_shards(tmp_path / "val")}, other)
    loop = paired["differences"]["loop_composition"]
    assert list(loop) == ["200"] and loop["200"]["mean"] > 0 and loop["200"]["ci95"][0] > 0
    assert list(paired["differences"]["teacher"]) == ["100"]
    assert paired["differences"]["teacher"]["100"]["mean"] == 0.0
    assert paired["other_out"] == str(other)
