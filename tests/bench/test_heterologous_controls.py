"""bench/heterologous.py's controls: scored beside the methods, and a run whose truth control
stays short of the homologous reference says it is not converged and claims nothing."""
from __future__ import annotations

from pathlib import Path

import pytest

from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.comparison import heterologous_results
from tests.evaluation.test_cli import N_FRAMES, write_kitti, write_shards


def _predictions(root: Path, shift: float) -> dict:
    write_kitti(root, predictions=True, shift=shift)
    return load_frames(root, predictions=True)


@pytest.mark.parametrize("truth_shift, converged", [(0.0, True), (3.0, False)])
def test_controls_are_scored_and_decide_whether_the_run_may_claim_anything(tmp_path, heterologous, truth_shift,
                                                                            converged):
    gt = load_frames(write_shards(tmp_path / "val"), predictions=False)
    runs = {name: [_predictions(tmp_path / name, shift)] for name, shift in (
        ("baseline", 1.0), ("round0", 0.6), ("round1", 0.3), ("homologous", 0.0), ("truth", truth_shift),
        ("oracle", 0.3))}
    result = heterologous_results(gt, baseline=runs["baseline"], rounds=[runs["round0"], runs["round1"]],
                                  homologous=runs["homologous"], seeds=[0], settings={}, resamples=50,
                                  controls={"labeled_plus_new_truth": runs["truth"],
                                            "oracle_composition": runs["oracle"]})
    assert result["val_frames"] == N_FRAMES
    for name in ("labeled_plus_new_truth", "oracle_composition"):
        entry = result["controls"][name]
        assert entry["ci95"][0] <= entry["vehicle_ap3d_moderate"] <= entry["ci95"][1]
    verdict = result["convergence"]
    assert verdict["converged"] is converged
    assert verdict["labeled_plus_new_truth"] == result["controls"]["labeled_plus_new_truth"]["vehicle_ap3d_moderate"]
    result["diagnostics"] = {"mean_over_seeds": {"background_ghost_share": None, "background_boxes_vehicle_precision": None,
                                                 "background_boxes_vehicle_recall": None, "rounds": []}}
    text = heterologous.results_markdown(result)
    assert "control: labelled + oracle composition" in text
    assert text.startswith("**Converged**" if converged else "**Not converged**")
    assert ("| difference (Vehicle AP3D) |" in text) is converged  # no claim about the methods otherwise
