"""The heterologous results file, from fabricated per-frame predictions of several methods and seeds."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from sgv3d_data.evaluation import evaluate, load_frames
from sgv3d_data.evaluation.comparison import heterologous_results
from tests.evaluation.synthetic import random_frames

SEEDS = [0, 1]


def _degraded(gt: dict, pred: dict, keep: float, seed: int) -> dict:
    """``pred`` with its better half of detections kept only on a ``keep`` share of frames."""
    rng = np.random.default_rng(seed)
    out = {}
    for fid, frame in pred.items():
        if rng.random() < keep:
            out[fid] = frame
        else:
            out[fid] = dataclasses.replace(frame, score=rng.uniform(0.01, 0.3, len(frame)))  # ranking lost
    return out


@pytest.fixture(scope="module")
def benchmark():
    gt, pred = random_frames(40, 8, 10, seed=21)
    perfect = {fid: dataclasses.replace(f, score=np.linspace(0.99, 0.9, len(f))) for fid, f in gt.items()}
    methods = {
        "baseline": [_degraded(gt, pred, 0.2, s) for s in SEEDS],
        "rounds": [[_degraded(gt, pred, 0.5, 10 + s) for s in SEEDS],   # round 0: the BSM teacher
                   [_degraded(gt, pred, 1.0, 20 + s) for s in SEEDS],   # round 1: the best
                   [_degraded(gt, pred, 0.8, 30 + s) for s in SEEDS]],  # round 2: the final one
        "homologous": [perfect for _ in SEEDS],
    }
    result = heterologous_results(gt, baseline=methods["baseline"], rounds=methods["rounds"],
                                  homologous=methods["homologous"], seeds=SEEDS, settings={"frames": 40},
                                  resamples=200, seed=0)
    return gt, methods, result


def _mean_ap(gt, runs, cls="Car"):
    return float(np.mean([evaluate(gt, p)["AP3D"][cls]["loose"]["moderate"] for p in runs]))


def test_layout_is_the_issues(benchmark):
    _, _, result = benchmark
    assert result["seeds"] == SEEDS and result["val_frames"] == 40 and result["settings"] == {"frames": 40}
    for method in ("baseline", "bsm", "bsm_ssdg", "homologous"):
        entry = result[method]
        for key in ("vehicle_ap3d_moderate", "pedestrian_ap3d_moderate", "cyclist_ap3d_moderate"):
            assert isinstance(entry[key], float)
        lo, hi = entry["ci95"]
        assert lo <= entry["vehicle_ap3d_moderate"] <= hi
        assert len(entry["per_seed"]) == len(SEEDS)
    assert [r["round"] for r in result["rounds"]] == [0, 1, 2]
    assert set(result["differences"]) == {"bsm_minus_baseline", "bsm_ssdg_minus_bsm", "round_1_minus_round_0",
                                          "round_2_minus_round_1"}
    for d in result["differences"].values():
        assert set(d) >= {"mean", "ci95"} and d["ci95"][0] <= d["ci95"][1]
    assert result["evaluation"]["rules"]["name"] == "toolkit"
    assert result["evaluation"]["bootstrap"]["resamples"] == 200
    json.dumps(result)  # JSON-able as it is


def test_values_are_evaluates_means_over_seeds(benchmark):
    gt, methods, result = benchmark
    assert result["baseline"]["vehicle_ap3d_moderate"] == pytest.approx(_mean_ap(gt, methods["baseline"]))
    assert result["bsm"]["pedestrian_ap3d_moderate"] == pytest.approx(
        _mean_ap(gt, methods["rounds"][0], "Pedestrian"))
    assert result["homologous"]["cyclist_ap3d_moderate"] == pytest.approx(
        _mean_ap(gt, methods["homologous"], "Cyclist"))
    first_seed = evaluate(gt, methods["rounds"][1][0])["AP3D"]["Car"]["loose"]["moderate"]
    assert result["rounds"][1]["per_seed"][0]["vehicle_ap3d_moderate"] == pytest.approx(first_seed)


def test_bsm_ssdg_is_the_final_round_not_the_best(benchmark):
    _, _, result = benchmark
    vehicle = [r["vehicle_ap3d_moderate"] for r in result["rounds"]]
    assert vehicle[1] > vehicle[2]  # the fabricated round 1 is the best
    assert result["bsm_ssdg"]["vehicle_ap3d_moderate"] == vehicle[2]
    assert result["bsm"]["vehicle_ap3d_moderate"] == vehicle[0]


def test_differences_are_paired_and_signed(benchmark):
    _, _, result = benchmark
    d = result["differences"]
    assert d["bsm_minus_baseline"]["mean"] == pytest.approx(
        result["bsm"]["vehicle_ap3d_moderate"] - result["baseline"]["vehicle_ap3d_moderate"])
    assert d["round_2_minus_round_1"]["mean"] < 0
    assert d["bsm_ssdg_minus_bsm"]["by_class"]["pedestrian"]["mean"] == pytest.approx(
        result["bsm_ssdg"]["pedestrian_ap3d_moderate"] - result["bsm"]["pedestrian_ap3d_moderate"])


def test_every_seed_needs_its_runs(benchmark):
    gt, methods, _ = benchmark
    with pytest.raises(ValueError, match="baseline: 1 runs for 2 seeds"):
        heterologous_results(gt, baseline=methods["baseline"][:1], rounds=methods["rounds"],
                             homologous=methods["homologous"], seeds=SEEDS, settings={}, resamples=10)


def test_the_benchmark_writes_this_layout_from_its_prediction_folders(tmp_path, monkeypatch):
    """bench/heterologous.py finds every method's val predictions where self_train writes them."""
    import argparse
    import importlib.util
    from pathlib import Path

    from tests.evaluation.test_cli import N_FRAMES, write_kitti, write_shards

    path = Path(__file__).parents[2] / "bench" / "heterologous.py"
    monkeypatch.syspath_prepend(str(path.parent))  # the bench scripts import their helpers
    spec = importlib.util.spec_from_file_location("heterologous", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    args = argparse.Namespace(out=tmp_path / "out", seeds=[0, 1], rounds=2, bootstrap=50)
    runs = {}
    for seed in args.seeds:
        dirs = bench.val_predictions(args.out / f"seed{seed}", args.rounds)
        methods = ["baseline", *(f"round-{k}" for k in range(args.rounds + 1)), "homologous"]
        for k, method in enumerate(methods):
            write_kitti(dirs[method], predictions=True, shift=0.5 / (k + 1))  # later methods closer to the truth
        for name in ("labeled_plus_new_truth", "oracle_composition"):
            write_kitti(dirs[name], predictions=True, shift=0.1)
        assert set(dirs) == {*methods, "labeled_plus_new_truth", "oracle_composition"}
        runs[seed] = {"predictions": {m: load_frames(folder, predictions=True) for m, folder in dirs.items()}}
    shards = {"val": write_shards(tmp_path / "val")}
    result = bench.results_with_intervals(args, shards, {"rounds": 2}, runs)
    assert result["val_frames"] == N_FRAMES and result["seeds"] == [0, 1] and len(result["rounds"]) == 3
    assert result["homologous"]["vehicle_ap3d_moderate"] > result["baseline"]["vehicle_ap3d_moderate"]
    assert result["differences"]["bsm_minus_baseline"]["mean"] > 0
    assert set(result["controls"]) == {"labeled_plus_new_truth", "oracle_composition"}
    assert result["convergence"]["labeled_plus_new_truth"] == result["controls"]["labeled_plus_new_truth"][
        "vehicle_ap3d_moderate"]
    table = bench.results_markdown({**result, "diagnostics": {"mean_over_seeds": {
        "background_ghost_share": 0.01, "background_boxes_vehicle_precision": None,
        "background_boxes_vehicle_recall": 0.1, "rounds": []}}})
    assert "| BEVHeight baseline (BSM off) | **" in table and "| bsm_minus_baseline | +" in table
    assert "ghost share 0.0100" in table
