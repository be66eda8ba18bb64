"""Hand-computed AP cases, the reference's ignore rules, invariances and frame bookkeeping."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.evaluation import EvalInputError, evaluate
from sgv3d_data.evaluation.kitti_ap import ap_r11, ap_r40, score_thresholds
from tests.evaluation.builders import CAR, far_box, far_car, frame, obj
from tests.evaluation.synthetic import random_frames

LEVELS = ("easy", "moderate", "hard")


def n_frames(n, gt_objects, pred_objects):
    """``n`` frames, each with the same ground truth and predictions."""
    gt = {f"{i:06d}": frame(f"{i:06d}", gt_objects) for i in range(n)}
    pred = {f"{i:06d}": frame(f"{i:06d}", pred_objects) for i in range(n)}
    return gt, pred


def test_score_thresholds_by_hand():
    # 2 true positives of 4 boxes: both kept (recall 0.25 and 0.5 are >= the next 1/40 steps)
    assert score_thresholds(np.array([0.7, 0.9]), 4).tolist() == [0.9, 0.7]
    # 40 true positives of 40 boxes: every one is a 1/40 step
    assert len(score_thresholds(np.linspace(1, 0.1, 40), 40)) == 40
    # 80 true positives of 80 boxes: every other score (2 boxes per 1/40 of recall), 41 in all
    kept = score_thresholds(np.arange(80, 0, -1) / 80.0, 80)
    assert len(kept) == 41 and kept[0] == 1.0 and kept[-1] == 1 / 80


def test_small_precision_recall_curve():
    # 4 cars; detections: 0.9 on car 0 (TP), 0.8 on nothing (FP), 0.7 on car 1 (TP).
    # thresholds [0.9, 0.7] -> precision [1, 2/3, 0, ...]: R40 = (2/3) / 40, R11 = 1 / 11
    gt = {"a": frame("a", [obj(box2d=far_box(k), hwl_xyz_ry=far_car(k)) for k in range(4)])}
    pred = {"a": frame("a", [
        obj(box2d=far_box(0), hwl_xyz_ry=far_car(0), score=0.9),
        obj(box2d=far_box(10), hwl_xyz_ry=far_car(10), score=0.8),
        obj(box2d=far_box(1), hwl_xyz_ry=far_car(1), score=0.7),
    ])}
    r = evaluate(gt, pred)
    for metric in ("AP2D", "APBEV", "AP3D"):
        assert r[metric]["Car"]["loose"]["easy"] == pytest.approx(100 * (2 / 3) / 40)
        assert r["R11"][metric]["Car"]["strict"]["hard"] == pytest.approx(100 / 11)
    assert r["num_gt"]["Car"] == {"easy": 4, "moderate": 4, "hard": 4}


def test_precision_recall_curve_with_interleaved_false_positives():
    # 40 cars (one per frame) found with scores 1.00, 0.99, ..., 0.61; 10 false positives scored
    # between the 20th (0.81) and 21st (0.80) true positive. Thresholds = the 40 TP scores;
    # precision 1 for the first 20, k / (k + 10) after, made monotone: 0.8 for entries 20..39.
    gt, pred = {}, {}
    for k in range(40):
        fid = f"{k:06d}"
        gt[fid] = frame(fid, [obj()])
        dets = [obj(score=1.0 - 0.01 * k)]
        if k < 10:
            dets.append(obj(box2d=far_box(k), hwl_xyz_ry=far_car(k), score=0.805 - 0.0001 * k))
        pred[fid] = frame(fid, dets)
    r = evaluate(gt, pred)
    assert r["AP3D"]["Car"]["strict"]["moderate"] == pytest.approx((19 + 20 * 0.8) / 40 * 100)
    assert r["R11"]["AP3D"]["Car"]["strict"]["moderate"] == pytest.approx((5 + 5 * 0.8) / 11 * 100)


def test_ground_truth_against_itself_needs_41_boxes():
    # the reference's thresholds index precision, not recall: 40 boxes give 39/40, 41 give all 40
    gt40, _ = n_frames(40, [obj()], [])
    gt41, _ = n_frames(41, [obj()], [])
    assert evaluate(gt40, gt40)["AP3D"]["Car"]["strict"]["easy"] == pytest.approx(97.5)
    assert evaluate(gt41, gt41)["AP3D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)


def test_ground_truth_against_itself_is_100_on_realistic_frames():
    gt, _ = random_frames(60, 15, 15, seed=7)
    r = evaluate(gt, gt)
    for metric in ("AP2D", "APBEV", "AP3D", "AOS"):
        for cls in ("Car", "Pedestrian", "Cyclist"):
            for s in ("strict", "loose"):
                for lv in LEVELS:
                    if r["num_gt"][cls][lv] >= 41:
                        assert r[metric][cls][s][lv] == pytest.approx(100.0), (metric, cls, s, lv)


@pytest.mark.parametrize("box_bottom, expected", [(50.01, 100.0), (50.0, 0.0), (49.99, 0.0)])
def test_2d_iou_just_above_at_and_below_the_threshold(box_bottom, expected):
    # pedestrian box [0, 100] x [0, 100] against [0, 100] x [0, bottom]: IoU = bottom / 100 vs 0.5
    ped_gt = obj("Pedestrian", box2d=(0, 0, 100, 100.0))
    ped_det = obj("Pedestrian", box2d=(0, 0, 100, box_bottom), score=0.8)
    gt, pred = n_frames(41, [ped_gt], [ped_det])
    assert evaluate(gt, pred)["AP2D"]["Pedestrian"]["strict"]["easy"] == pytest.approx(expected)


@pytest.mark.parametrize("det_height, expected", [(1.01, 100.0), (1.0, 0.0), (0.99, 0.0)])
def test_3d_iou_just_above_at_and_below_the_threshold(det_height, expected):
    # same 4 x 2 footprint and bottom; heights 2 and h: 3D IoU = h / 2 against the loose 0.5
    car = (2.0, 2.0, 4.0, 2.0, 6.0, 20.0, 0.0)
    det = (det_height, 2.0, 4.0, 2.0, 6.0, 20.0, 0.0)
    gt, pred = n_frames(41, [obj(hwl_xyz_ry=car)], [obj(hwl_xyz_ry=det, score=0.6)])
    r = evaluate(gt, pred)
    assert r["AP3D"]["Car"]["loose"]["easy"] == pytest.approx(expected)
    assert r["AP3D"]["Car"]["strict"]["easy"] == 0.0
    assert r["APBEV"]["Car"]["strict"]["easy"] == pytest.approx(100.0)  # footprints identical


def test_boxes_failing_a_level_are_ignored_not_missed():
    # per frame: a plain car; cars with occlusion 1, truncation 0.2, 2D height 30, 2D height 40
    # (all outside Easy, inside Moderate); each is detected with a higher score than the plain one
    hard_ones = [
        obj(box2d=far_box(1), hwl_xyz_ry=far_car(1), occluded=1),
        obj(box2d=far_box(2), hwl_xyz_ry=far_car(2), truncated=0.2),
        obj(box2d=(100, 600, 120, 630.0), hwl_xyz_ry=far_car(3)),
        obj(box2d=(200, 600, 220, 640.0), hwl_xyz_ry=far_car(4)),
    ]
    gt_objects = [obj()] + hard_ones
    pred_objects = [obj(score=0.5)] + [dict(o, score=0.9) for o in hard_ones]
    gt, pred = n_frames(41, gt_objects, pred_objects)
    r = evaluate(gt, pred)
    assert r["num_gt"]["Car"] == {"easy": 41, "moderate": 205, "hard": 205}
    for lv in LEVELS:
        assert r["AP2D"]["Car"]["strict"][lv] == pytest.approx(100.0)
        assert r["AP3D"]["Car"]["strict"][lv] == pytest.approx(100.0)
    # without the hard boxes, the three detections >= 40 px tall are false positives in Easy
    # (the 30 px one is ignored): precision 41 / (41 + 123) at every threshold
    gt_plain, _ = n_frames(41, [obj()], [])
    assert evaluate(gt_plain, pred)["AP2D"]["Car"]["strict"]["easy"] == pytest.approx(25.0)


def test_short_detections_are_ignored():
    # a car found at 0.5 plus an unmatched detection at 0.9 that is 20 px (ignored everywhere)
    # or 30 px tall (ignored in Easy only: min height 40; a false positive in Moderate and Hard)
    for height, expected in ((20.0, (100.0, 100.0, 100.0)), (30.0, (100.0, 50.0, 50.0))):
        spurious = obj(box2d=(100, 600, 120, 600 + height), hwl_xyz_ry=far_car(5), score=0.9)
        gt, pred = n_frames(41, [obj()], [obj(score=0.5), spurious])
        r = evaluate(gt, pred)
        assert tuple(round(r["AP2D"]["Car"]["strict"][lv], 6) for lv in LEVELS) == expected


def test_short_detection_of_another_class_can_take_a_box_as_in_the_reference():
    # The reference flags every detection shorter than the minimum height as ignored (1) before
    # looking at its class, so a 20 px pedestrian detection lying on a car, scored higher than
    # the car's own detection, takes that car in the first pass: no true positive is left.
    ped_on_car = obj("Pedestrian", box2d=(0, 0, 10, 20.0), hwl_xyz_ry=CAR, score=0.9)
    gt, pred = n_frames(41, [obj()], [obj(score=0.5), ped_on_car])
    r = evaluate(gt, pred)
    assert r["AP3D"]["Car"]["strict"]["easy"] == 0.0
    assert r["AP2D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)  # its 2D box does not overlap


def test_aos_uses_alpha():
    # every car found, alpha off by 90 deg: similarity (1 + cos(pi/2)) / 2 = 0.5 per true positive
    gt, pred = n_frames(41, [obj(alpha=0.2)], [obj(alpha=0.2 + np.pi / 2, score=0.7)])
    r = evaluate(gt, pred)
    assert r["AOS"]["Car"]["strict"]["easy"] == pytest.approx(50.0)
    assert r["AP2D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)


def _permuted(frames, rng, objects: bool):
    out = {}
    for fid in rng.permutation(list(frames)):
        f = frames[fid]
        p = rng.permutation(len(f)) if objects else np.arange(len(f))
        out[fid] = type(f)(
            frame_id=f.frame_id, source=f.source, names=[f.names[i] for i in p], truncated=f.truncated[p],
            occluded=f.occluded[p], alpha=f.alpha[p], box2d=f.box2d[p], hwl_xyz_ry=f.hwl_xyz_ry[p],
            score=f.score[p], cam_from_ground=f.cam_from_ground,
        )
    return out


def _assert_same(a, b):
    for metric in ("AP2D", "APBEV", "AP3D", "AOS"):
        for cls in a[metric]:
            for s in a[metric][cls]:
                for lv in LEVELS:
                    assert a[metric][cls][s][lv] == pytest.approx(b[metric][cls][s][lv], abs=1e-9), (metric, cls)


def test_invariant_to_frame_order():
    gt, pred = random_frames(60, 10, 14, seed=4)
    rng = np.random.default_rng(1)
    base = evaluate(gt, pred)
    _assert_same(base, evaluate(_permuted(gt, rng, False), _permuted(pred, rng, False)))
    assert 0 < base["AP3D"]["Car"]["loose"]["moderate"] < 100


def test_invariant_to_object_order_when_no_detection_is_contested():
    # Well separated cars, distinct scores: no detection overlaps two boxes, so the reference's
    # file-order greedy has nothing to decide (where boxes compete it follows file order, as we do).
    rng = np.random.default_rng(8)
    gt, pred = {}, {}
    for f in range(45):
        fid = f"{f:06d}"
        gt_objs, det_objs = [], []
        for k in range(6):
            car = np.array(far_car(k))
            box = np.array(far_box(k))
            gt_objs.append(obj(box2d=tuple(box), hwl_xyz_ry=tuple(car), occluded=int(rng.integers(0, 3))))
            if rng.random() < 0.8:
                noisy = car + np.r_[0, 0, 0, rng.normal(0, 0.5, 3), rng.normal(0, 0.2)]
                det_objs.append(obj(box2d=tuple(box + rng.normal(0, 5, 4)), hwl_xyz_ry=tuple(noisy),
                                    score=float(rng.uniform(0.1, 1.0))))
        gt[fid], pred[fid] = frame(fid, gt_objs), frame(fid, det_objs)
    base = evaluate(gt, pred)
    _assert_same(base, evaluate(_permuted(gt, rng, True), _permuted(pred, rng, True)))
    assert 0 < base["AP3D"]["Car"]["loose"]["hard"] < 100


def test_missing_prediction_frames_count_as_empty():
    gt, pred = random_frames(30, 8, 10, seed=2)
    partial = {k: v for k, v in pred.items() if k not in ("000003", "000017")}
    empty = dict(partial)
    empty.update({k: frame(k, []) for k in ("000003", "000017")})
    r_missing, r_empty = evaluate(gt, partial), evaluate(gt, empty)
    assert r_missing["missing_predictions"] == ["000003", "000017"]
    assert r_empty["missing_predictions"] == []
    assert r_missing["AP3D"] == r_empty["AP3D"]
    assert r_missing["AP3D"] != evaluate(gt, pred)["AP3D"]


def test_prediction_for_unknown_frame_is_an_error():
    gt, pred = n_frames(2, [obj()], [obj()])
    pred["zzz"] = frame("zzz", [obj()])
    with pytest.raises(EvalInputError, match=r"test/zzz.txt.*'zzz'.*not in the ground truth"):
        evaluate(gt, pred)


def test_other_classes_are_ignored():
    gt, pred = n_frames(41, [obj(), obj("Trafficcone", box2d=far_box(3), hwl_xyz_ry=far_car(3))],
                        [obj(score=0.8), obj("unknown_unmovable", box2d=far_box(4), hwl_xyz_ry=far_car(4))])
    r = evaluate(gt, pred)
    assert r["AP3D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)
    assert r["num_gt_objects"] == 41 and r["num_pred_objects"] == 41


def test_class_groupings():
    # DAIR-V2X-I: trucks and buses are Car; Rope3D: they are Big_Vehicle, vans stay Car
    gt, pred = n_frames(41, [obj("truck"), obj("van", box2d=far_box(1), hwl_xyz_ry=far_car(1))],
                        [obj("Bus", score=0.8), obj("Car", box2d=far_box(1), hwl_xyz_ry=far_car(1), score=0.7)])
    assert evaluate(gt, pred)["num_gt"]["Car"]["easy"] == 82
    calib = np.eye(4)
    calib[:3, :3] = [[0, -1, 0], [0, 0, -1], [1, 0, 0]]  # level camera, ground x = optical axis
    calib[:3, 3] = [0, 6.0, 0]
    for frames in (gt, pred):
        for f in frames.values():
            f.cam_from_ground = calib
    r = evaluate(gt, pred, protocol="rope3d")
    assert r["num_gt"]["Car"]["easy"] == 41 and r["num_gt"]["Big_Vehicle"]["easy"] == 41
    assert r["AP3D"]["Big_Vehicle"]["strict"]["easy"] == pytest.approx(100.0)
    assert r["protocol"] == "rope3d" and r["thresholds"]["loose"]["AP3D"]["Big_Vehicle"] == 0.5


def test_ap_helpers():
    prec = np.zeros(41)
    prec[:21] = 1.0
    assert ap_r40(prec) == pytest.approx(50.0)
    assert ap_r11(prec) == pytest.approx(600 / 11)


@pytest.mark.parametrize("boxes, ap", [(4, 7.5), (22, 52.5), (40, 97.5), (41, 100.0)])
def test_ground_truth_against_itself_reaches_100_from_41_boxes(boxes, ap):
    """R40 samples recall at 1/40 ... 40/40 from thresholds picked per ground-truth box: with
    fewer than 41 boxes some recall points are never reached (the README says so)."""
    from sgv3d_data.evaluation import evaluate
    from tests.evaluation.builders import far_box, far_car, frame, obj

    frames = {f"{k:06d}": frame(f"{k:06d}", [obj(box2d=far_box(0), hwl_xyz_ry=far_car(0))]) for k in range(boxes)}
    assert evaluate(frames, frames)["AP3D"]["Car"]["strict"]["moderate"] == pytest.approx(ap)
