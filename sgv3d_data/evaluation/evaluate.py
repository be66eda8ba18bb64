"""``evaluate``: KITTI-style AP (and Rope3D similarity) of predictions against ground truth.

Scoring one box against itself: the reference's precision array is indexed by score
threshold, not by recall, so a single box gives AP|R11 = 1/11 and AP|R40 = 0 (it takes
41 boxes for 100):

>>> import numpy as np
>>> from sgv3d_data.evaluation.inputs import EvalFrame
>>> car = EvalFrame("f0", "doc", ["Car"], np.zeros(1), np.zeros(1, int), np.zeros(1),
...                 np.array([[0, 0, 50, 50.0]]), np.array([[1.5, 1.8, 4.2, 0, 6, 20, 0.0]]), np.ones(1))
>>> r = evaluate({"f0": car}, {"f0": car})
>>> r["num_gt"]["Car"], round(r["R11"]["AP3D"]["Car"]["strict"]["easy"], 4), r["AP3D"]["Car"]["strict"]["easy"]
({'easy': 1, 'moderate': 1, 'hard': 1}, 9.0909, 0.0)
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from sgv3d_data.evaluation import difficulty as diff
from sgv3d_data.evaluation.inputs import EvalInputError
from sgv3d_data.evaluation.kitti_ap import Candidates, ClassLevel, ap_r11, ap_r40, precision_curve
from sgv3d_data.evaluation.protocols import METRICS, THRESHOLD_SETS, Protocol, get_protocol
from sgv3d_data.evaluation.rules import RULES, EvalRules
from sgv3d_data.evaluation.roi import RoiMasks, apply_roi_masks
from sgv3d_data.evaluation.rope3d_similarity import PAIR_IOU, ROPE_WEIGHTS, rope_score, similarity_terms
from sgv3d_data.evaluation.tables import ObjectTable, PairOverlaps, build_table, ground_calibrations, pair_overlaps
from sgv3d_data.geometry.ground import plane_in_cam_from_cam_from_ground

FRAMES = ("camera", "ground")
LEVELS = tuple(d.name for d in diff.DIFFICULTIES)


def _nested(classes, fill):
    return {c: {s: {lv: fill for lv in LEVELS} for s in THRESHOLD_SETS} for c in classes}


@dataclass(frozen=True)
class Prepared:
    """Evaluation inputs after the rules and the ROI filter, as flat tables (``tables.py``).

    Attributes:
        protocol: the :class:`~sgv3d_data.evaluation.protocols.Protocol`. frame: overlap frame.
        frame_ids: ground-truth frame ids, sorted (table ``frame`` indexes this list).
        missing: frame ids without predictions.
        calib: per frame ``cam_from_ground`` (or None when not needed).
        gts, dets: object tables. pairs: their same-frame overlaps.
        stamp: ``rules`` and ``roi_filter`` entries of the result.
    """

    protocol: Protocol
    frame: str
    frame_ids: list
    missing: list
    calib: list
    gts: ObjectTable
    dets: ObjectTable
    pairs: PairOverlaps
    stamp: dict


def prepare(gt_frames: dict, pred_frames: dict, *, protocol: str = "dair-v2x-i", frame: str = "camera",
            rules: EvalRules = RULES["toolkit"], roi_masks: RoiMasks | None = None) -> Prepared:
    """Apply ``rules`` and the ROI filter, check the frames and build the object tables."""
    proto = get_protocol(protocol)
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    unknown = sorted(set(pred_frames) - set(gt_frames))
    if unknown:
        first = pred_frames[unknown[0]]
        raise EvalInputError(
            f"{first.source}: prediction for frame {unknown[0]!r} that is not in the ground truth "
            f"({len(unknown)} such frame(s))"
        )
    gt_frames, pred_frames = rules.apply(gt_frames, pred_frames)
    roi = None
    if roi_masks is not None:
        gt_frames, pred_frames, roi = apply_roi_masks(gt_frames, pred_frames, roi_masks)
    frame_ids = sorted(gt_frames)
    missing = [fid for fid in frame_ids if fid not in pred_frames]
    needs_ground = frame == "ground" or proto.similarity
    calib = ground_calibrations(frame_ids, gt_frames, pred_frames) if needs_ground else [None] * len(frame_ids)
    gts = build_table([gt_frames[f] for f in frame_ids], proto, frame, calib)
    dets = build_table([pred_frames.get(f) for f in frame_ids], proto, frame, calib)
    return Prepared(proto, frame, frame_ids, missing, calib, gts, dets, pair_overlaps(dets, gts),
                    {"rules": rules.stamp(), "roi_filter": roi})


def class_level(prep: Prepared, class_index: int, level: int) -> tuple[ClassLevel, np.ndarray]:
    """Ignore flags of one class and level, and which pairs are related (neither side flagged -1)."""
    gts, dets, pairs = prep.gts, prep.dets, prep.pairs
    data = ClassLevel(
        ignored_gt=diff.ignored_gt(gts.cls == class_index, gts.height_px, gts.occluded, gts.truncated, level),
        gt_order=gts.order,
        gt_alpha=gts.alpha,
        ignored_det=diff.ignored_det(dets.cls == class_index, np.abs(dets.height_px), level),  # |h|, as the reference
        det_score=dets.score,
        det_alpha=dets.alpha,
    )
    related = (data.ignored_gt[pairs.gt] != -1) & (data.ignored_det[pairs.det] != -1)
    return data, related


def candidates(prep: Prepared, related: np.ndarray, metric: str, threshold: float) -> Candidates:
    """Related pairs whose ``metric`` IoU is above ``threshold``."""
    iou = prep.pairs.iou[metric]
    sel = related & (iou > threshold)
    return Candidates(gt=prep.pairs.gt[sel], det=prep.pairs.det[sel], overlap=iou[sel])


def evaluate(gt_frames: dict, pred_frames: dict, *, protocol: str = "dair-v2x-i", frame: str = "camera",
             rules: EvalRules = RULES["toolkit"], roi_masks: RoiMasks | None = None) -> dict:
    """Evaluate ``pred_frames`` against ``gt_frames`` (both ``{frame_id: EvalFrame}``).

    Frames are those of the ground truth; a ground-truth frame without predictions
    counts as no detections (listed under ``missing_predictions``); a prediction for a
    frame that is not in the ground truth raises :class:`EvalInputError`. ``rules``
    (``rules.py``) and ``roi_masks`` (``roi.py``) are applied first.

    Returns a JSON-able dict: ``protocol``, ``frame``, ``rules``, ``roi_filter``,
    ``thresholds``, ``AP3D`` / ``APBEV`` / ``AP2D`` / ``AOS`` as ``{class: {set: {level:
    AP|R40}}}``, the same under ``R11``, ``num_gt`` as ``{class: {level: n}}``,
    ``num_frames``, ``missing_predictions``, and for Rope3D ``similarity`` and ``rope_score``.
    """
    return evaluate_prepared(prepare(gt_frames, pred_frames, protocol=protocol, frame=frame, rules=rules,
                                     roi_masks=roi_masks))


def evaluate_prepared(prep: Prepared) -> dict:
    """:func:`evaluate` of inputs already prepared (:func:`prepare`)."""
    proto = prep.protocol
    result = {
        "protocol": proto.name,
        "frame": prep.frame,
        **prep.stamp,
        "metric": "AP|R40 x 100 (R11 under 'R11')",
        "thresholds": copy.deepcopy(proto.thresholds),
        "difficulties": {d.name: {"min_height_px": d.min_height_px, "max_occlusion": d.max_occlusion,
                                  "max_truncation": d.max_truncation} for d in diff.DIFFICULTIES},
        **{m: _nested(proto.classes, None) for m in (*METRICS, "AOS")},
        "R11": {m: _nested(proto.classes, None) for m in (*METRICS, "AOS")},
        "num_gt": {c: {} for c in proto.classes},
        "num_frames": len(prep.frame_ids),
        "num_gt_objects": len(prep.gts),
        "num_pred_objects": len(prep.dets),
        "missing_predictions": prep.missing,
    }
    for ci, cls in enumerate(proto.classes):
        for level, lv in enumerate(LEVELS):
            data, related = class_level(prep, ci, level)
            cache = {}
            for s in THRESHOLD_SETS:
                for metric in METRICS:
                    threshold = proto.thresholds[s][metric][cls]
                    key = (metric, threshold)
                    if key not in cache:
                        cache[key] = precision_curve(candidates(prep, related, metric, threshold), data)
                    precision, aos, num_gt = cache[key]
                    result[metric][cls][s][lv] = ap_r40(precision)
                    result["R11"][metric][cls][s][lv] = ap_r11(precision)
                    if metric == "AP2D":
                        result["AOS"][cls][s][lv] = ap_r40(aos)
                        result["R11"]["AOS"][cls][s][lv] = ap_r11(aos)
                    result["num_gt"][cls][lv] = num_gt
    if proto.similarity:
        _add_similarity(result, proto, prep.gts, prep.dets, prep.calib)
    return result


def _add_similarity(result: dict, proto, gts, dets, calib: list) -> None:
    """Rope3D similarity terms per class and the Rope score per class / set / level."""
    denorms = [plane_in_cam_from_cam_from_ground(T) for T in calib]
    result["similarity"] = {}
    result["rope_score"] = _nested(proto.classes, None)
    result["rope_score_definition"] = {
        "formula": "(w_ap * AP3D + w_s * 100 * S) / (w_ap + w_s), S = mean(ACS, AOS, AAS, AGS)",
        "w_ap": ROPE_WEIGHTS[0], "w_s": ROPE_WEIGHTS[1], "pair_iou_2d": PAIR_IOU,
        "status": "UNCONFIRMED (Rope3D paper, CVPR 2022; the official tools print only S)",
    }
    for ci, cls in enumerate(proto.classes):
        g_sel, d_sel = np.flatnonzero(gts.cls == ci), np.flatnonzero(dets.cls == ci)
        g_split = np.split(g_sel, np.searchsorted(gts.frame[g_sel], np.arange(1, len(calib))))
        d_split = np.split(d_sel, np.searchsorted(dets.frame[d_sel], np.arange(1, len(calib))))
        per_frame = [
            (gts.box2d[g], gts.hwl_xyz_ry[g], dets.box2d[d], dets.hwl_xyz_ry[d], denorms[f])
            for f, (g, d) in enumerate(zip(g_split, d_split)) if len(g) and len(d)
        ]
        terms = similarity_terms(per_frame)
        result["similarity"][cls] = terms
        for s in THRESHOLD_SETS:
            for lv in LEVELS:
                result["rope_score"][cls][s][lv] = rope_score(result["AP3D"][cls][s][lv], terms["S"])
