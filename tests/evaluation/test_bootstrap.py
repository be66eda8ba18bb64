"""Bootstrap confidence intervals of AP: exactness against ``evaluate`` on resampled frames, known cases, speed."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sgv3d_data.evaluation import evaluate
from sgv3d_data.evaluation.bootstrap import (
    Resampling,
    difference_ci,
    frame_counts,
    frame_weights,
    full_ap,
    method_ci,
    resampled_ap,
    resampled_thresholds,
    run_draws,
)
from sgv3d_data.evaluation.evaluate import prepare
from sgv3d_data.evaluation.kitti_ap import score_thresholds
from tests.evaluation.synthetic import random_frames

CAR, MODERATE = 0, 1


def _counts(gt, pred, metric="AP3D", threshold=0.5, class_index=CAR, level=MODERATE):
    return frame_counts(prepare(gt, pred), class_index, level, metric, threshold)


def _resampled_frames(frames: dict, ids: list, weights_row) -> dict:
    """The frames drawn ``weights_row[f]`` times each, as distinct frames ``<id>#<copy>``."""
    out = {}
    for fid, w in zip(ids, weights_row):
        if fid not in frames:
            continue
        for copy in range(int(w)):
            out[f"{fid}#{copy}"] = dataclasses.replace(frames[fid], frame_id=f"{fid}#{copy}")
    return out


@pytest.fixture(scope="module")
def world():
    return random_frames(30, 8, 10, seed=3)


def test_full_ap_is_evaluates_number(world):
    gt, pred = world
    result = evaluate(gt, pred)
    cases = (("AP3D", 0.5, "Car", 0), ("APBEV", 0.25, "Pedestrian", 1), ("AP2D", 0.5, "Cyclist", 2))
    for metric, thr, cls, ci in cases:
        for level, lv in enumerate(("easy", "moderate", "hard")):
            expected = result[metric][cls]["loose"][lv]  # the loose set's thresholds are the ones above
            assert full_ap(_counts(gt, pred, metric, thr, ci, level)) == pytest.approx(expected, abs=1e-9)


def test_every_resample_is_evaluate_on_the_resampled_frames(world):
    """The plain twin: duplicate the drawn frames explicitly and run the evaluator on them."""
    gt, pred = world
    ids = sorted(gt)
    counts = _counts(gt, pred)
    weights = frame_weights(len(ids), resamples=12, seed=5)
    fast = resampled_ap(counts, weights)
    for r in range(len(weights)):
        plain = evaluate(_resampled_frames(gt, ids, weights[r]), _resampled_frames(pred, ids, weights[r]))
        assert fast[r] == pytest.approx(plain["AP3D"]["Car"]["loose"]["moderate"], abs=1e-9), r


def test_vectorised_thresholds_are_the_reference_rule(world):
    gt, pred = world
    counts = _counts(gt, pred, "APBEV", 0.5)
    weights = frame_weights(counts.num_frames, resamples=40, seed=1)
    weights[0] = 0  # an empty resample
    weights[1] = 5  # every frame five times (ties in the score list)
    idx = resampled_thresholds(counts, weights)
    padded = np.append(counts.scores, np.nan)
    for r in range(len(weights)):
        scores = np.repeat(counts.tp_scores, weights[r][counts.tp_frames])
        num_gt = int(weights[r] @ counts.num_gt)
        expected = score_thresholds(scores, num_gt) if num_gt else np.zeros(0)
        got = padded[idx[r]]
        got = got[~np.isnan(got)]
        assert got.tolist() == expected.tolist(), r


def test_identical_methods_differ_by_exactly_zero(world):
    gt, pred = world
    counts = _counts(gt, pred)
    resampling = Resampling.draw(counts.num_frames, 200, seed=0)
    d = difference_ci([counts, counts], [counts, counts], resampling)
    assert d == {"mean": 0.0, "ci95": [0.0, 0.0]}


def test_interval_contains_the_point_and_narrows_with_more_frames():
    widths = []
    for n_frames in (20, 160):
        gt, pred = random_frames(n_frames, 8, 10, seed=7)
        ci = method_ci([_counts(gt, pred)], Resampling.draw(n_frames, 300, seed=0))
        assert ci["ci95"][0] < ci["ap"] < ci["ci95"][1]
        widths.append(ci["ci95"][1] - ci["ci95"][0])
    assert widths[1] < 0.7 * widths[0]  # ~ 1 / sqrt(8) of it in theory


def test_a_clearly_better_method_has_a_difference_ci_above_zero(world):
    gt, pred = world
    perfect = {fid: dataclasses.replace(f, score=np.linspace(0.99, 0.9, len(f))) for fid, f in gt.items()}
    good, noisy = _counts(gt, perfect), _counts(gt, pred)
    d = difference_ci([good], [noisy], Resampling.draw(good.num_frames, 300, seed=0))
    assert d["mean"] > 10 and d["ci95"][0] > 0


def test_deterministic_with_a_seed_and_different_with_another(world):
    gt, pred = world
    counts = _counts(gt, pred)
    a = method_ci([counts], Resampling.draw(counts.num_frames, 100, seed=4))
    b = method_ci([counts], Resampling.draw(counts.num_frames, 100, seed=4))
    c = method_ci([counts], Resampling.draw(counts.num_frames, 100, seed=5))
    assert a == b and a["ci95"] != c["ci95"]


def test_runs_are_resampled_too():
    """Two seeds' runs that disagree widen the interval beyond either run's own."""
    gt, pred_a = random_frames(40, 8, 10, seed=11)
    worse = {fid: dataclasses.replace(f, score=f.score[::-1].copy()) for fid, f in pred_a.items()}
    a, b = _counts(gt, pred_a), _counts(gt, worse)
    resampling = Resampling.draw(a.num_frames, 400, seed=0)
    both = method_ci([a, b], resampling)
    assert both["ap"] == pytest.approx((full_ap(a) + full_ap(b)) / 2)
    width = both["ci95"][1] - both["ci95"][0]
    assert width > max(np.diff(method_ci([a], resampling)["ci95"])[0], np.diff(method_ci([b], resampling)["ci95"])[0])
    draws = run_draws(2, 400, 0)
    assert set(np.unique(draws)) == {0, 1} and run_draws(1, 5, 0).tolist() == [[0]] * 5


def test_frame_weights_draw_with_replacement():
    w = frame_weights(100, resamples=1000, seed=0)
    assert w.shape == (1000, 100) and (w.sum(axis=1) == 100).all()
    assert w.mean() == pytest.approx(1.0) and 0.3 < (w == 0).mean() < 0.44  # (1 - 1/100)^100 = 0.366


def test_runs_must_share_the_frames(world):
    gt, pred = world
    counts = _counts(gt, pred)
    with pytest.raises(ValueError, match="resampled frames"):
        Resampling.draw(counts.num_frames + 1, 10, seed=0).samples([counts])
