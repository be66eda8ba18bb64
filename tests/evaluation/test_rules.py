"""``--rules official`` (GT truncation 0, predictions scoring <= 0.45 dropped) on hand-built cases."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.evaluation import RULES, evaluate, get_rules
from sgv3d_data.evaluation.rules import select_objects
from tests.evaluation.builders import far_box, far_car, frame, obj

N = 41  # AP|R40 can reach 100 from 41 boxes on


def _gt(truncated=0.0):
    return {f"{i:03d}": frame(f"{i:03d}", [obj(truncated=truncated)]) for i in range(N)}


def _ap(result, level="moderate"):
    return result["AP3D"]["Car"]["loose"][level]


def test_official_sets_gt_truncation_to_zero():
    gt = _gt(truncated=0.4)  # above moderate's 0.30, within hard's 0.50
    pred = {fid: frame(fid, [obj(score=0.9)]) for fid in gt}
    toolkit, official = evaluate(gt, pred), evaluate(gt, pred, rules=RULES["official"])
    assert toolkit["num_gt"]["Car"] == {"easy": 0, "moderate": 0, "hard": N}
    assert official["num_gt"]["Car"] == {"easy": N, "moderate": N, "hard": N}
    assert _ap(toolkit) == 0.0 and _ap(official) == pytest.approx(100.0)
    assert gt["000"].truncated[0] == 0.4  # the inputs are left as they were


def test_official_drops_predictions_scoring_at_most_0_45():
    gt = _gt()
    # 20 frames found with 0.9, 21 frames found with exactly 0.45 (dropped: the rule is score > 0.45)
    pred = {fid: frame(fid, [obj(score=0.9 if i < 20 else 0.45)]) for i, fid in enumerate(sorted(gt))}
    toolkit, official = evaluate(gt, pred), evaluate(gt, pred, rules=RULES["official"])
    assert _ap(toolkit) == pytest.approx(100.0)
    by_hand = evaluate(gt, {fid: f for i, (fid, f) in enumerate(sorted(pred.items())) if i < 20})
    assert _ap(official) == pytest.approx(_ap(by_hand)) and _ap(official) < 60
    assert official["num_pred_objects"] == 20 and toolkit["num_pred_objects"] == N


def test_score_boundary_and_false_positives():
    gt = {"a": frame("a", [obj()])}
    scores = [0.9, 0.45, 0.3, 0.4500001]
    pred = {"a": frame("a", [obj(score=scores[0])] + [obj(box2d=far_box(k), hwl_xyz_ry=far_car(k), score=s)
                                                       for k, s in enumerate(scores[1:])])}
    official = evaluate(gt, pred, rules=RULES["official"])
    assert official["num_pred_objects"] == 2  # 0.9 and 0.4500001


def test_every_result_says_which_rules_made_it():
    gt = _gt()
    for name in ("toolkit", "official"):
        stamp = evaluate(gt, gt, rules=get_rules(name))["rules"]
        assert stamp["name"] == name
    assert "0.45" in RULES["official"].stamp()["prediction_score"]
    assert "set to 0" in RULES["official"].stamp()["gt_truncation"]
    assert evaluate(gt, gt)["roi_filter"] is None
    with pytest.raises(ValueError, match="unknown evaluation rules"):
        get_rules("strict")


def test_select_objects_keeps_order_and_columns():
    f = frame("x", [obj(score=0.1), obj(name="Pedestrian", score=0.2), obj(score=0.3)])
    kept = select_objects(f, np.array([True, False, True]))
    assert kept.names == ["Car", "Car"] and kept.score.tolist() == [0.1, 0.3]
    assert kept.box2d.shape == (2, 4) and kept.hwl_xyz_ry.shape == (2, 7) and len(f) == 3
