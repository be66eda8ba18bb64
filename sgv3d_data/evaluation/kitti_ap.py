"""KITTI average precision, computed exactly as the reference ``eval.py`` (vectorised).

The reference (kitti-object-eval-python lineage as copied into BEVHeight / SGV3D
``evaluators/kitti_utils/eval.py``) does, per class, difficulty and IoU threshold:

1. ``compute_statistics_jit(compute_fp=False)``: each ground-truth box, in file order,
   takes the *highest-scoring* unassigned detection (ties: the first) whose IoU is
   strictly greater than the threshold, among detections not flagged -1; a pair of
   a ``0`` box and a ``0`` detection is a true positive and its score is kept.
2. ``get_thresholds``: from those scores, up to 41 score thresholds, one per 1/40 of
   recall (:func:`score_thresholds`).
3. ``fused_compute_statistics`` (``compute_fp=True``) for every threshold t: only
   detections with score >= t take part; each box, in file order, takes the unassigned
   ``0`` detection of *largest IoU* (ties: the first), or failing that the first
   ``1`` (ignored) one; true positives are ``0``-``0`` pairs, false positives the
   unassigned ``0`` detections with score >= t; AOS adds ``(1 + cos(dalpha)) / 2``
   per true positive.
4. precision = tp / (tp + fp) at each threshold, made non-increasing by taking the
   maximum over all later thresholds; AP|R40 = mean of entries 1..40, AP|R11 = mean of
   entries 0, 4, ..., 40 (x 100).

The sequential "in file order" loop couples only boxes of one frame, so
:func:`greedy_assign` runs it for the k-th box of *every* frame at once, for all
thresholds at once.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Recall sample points of the reference (``N_SAMPLE_PTS``).
NUM_SAMPLE_PTS = 41


@dataclass(frozen=True)
class Candidates:
    """Detection / ground-truth pairs that may match, for one class, level and threshold.

    All indices are into the flat (all frames) arrays. Attributes:
        gt, det: (P,) indices of the pair's box and detection (same frame).
        overlap: (P,) their IoU, strictly greater than the threshold.
    """

    gt: np.ndarray
    det: np.ndarray
    overlap: np.ndarray


@dataclass(frozen=True)
class ClassLevel:
    """Per-object flags and values for one class and one difficulty level.

    Attributes:
        ignored_gt: (G,) -1/0/1 (``difficulty.ignored_gt``).
        gt_order: (G,) position of each box in its frame's file (matching order).
        gt_alpha: (G,) observation angles (rad).
        ignored_det: (D,) -1/0/1 (``difficulty.ignored_det``).
        det_score: (D,) confidences.
        det_alpha: (D,) observation angles (rad).
    """

    ignored_gt: np.ndarray
    gt_order: np.ndarray
    gt_alpha: np.ndarray
    ignored_det: np.ndarray
    det_score: np.ndarray
    det_alpha: np.ndarray


def score_thresholds(tp_scores, num_gt: int, num_sample_pts: int = NUM_SAMPLE_PTS) -> np.ndarray:
    """The reference's ``get_thresholds``: score thresholds at recall steps of 1/(pts - 1).

    Scores are visited from the highest; score i (0-based) is kept unless it is not
    the last and ``r - c < c - l`` with ``l = (i + 1) / num_gt``, ``r = (i + 2) / num_gt``
    and ``c`` the recall reached so far (``c`` grows by 1/40 per kept score). The same
    float64 expressions are evaluated, vectorised between kept scores.

    >>> score_thresholds(np.array([0.9, 0.8]), 2).tolist()
    [0.9, 0.8]
    """
    scores = np.sort(np.asarray(tp_scores, dtype=np.float64))[::-1]
    n = len(scores)
    if n == 0:
        return scores
    i = np.arange(n)
    l_recall = (i + 1) / num_gt
    r_recall = np.where(i < n - 1, (i + 2) / num_gt, l_recall)
    step = 1 / (num_sample_pts - 1.0)
    kept, current, start = [], 0.0, 0
    while start < n:
        take = ~((r_recall[start:] - current) < (current - l_recall[start:]))
        take[-1] = True  # the last score is always kept
        j = start + int(np.argmax(take))
        kept.append(scores[j])
        current += step
        start = j + 1
    return np.array(kept)


def greedy_assign(cand: Candidates, gt_order, det_score, n_det: int, thresholds) -> tuple:
    """Run the reference's per-box greedy loop for every threshold at once.

    ``cand`` must be sorted by box, then by preference (the first eligible candidate of
    a box is the one the reference picks). A detection is eligible at threshold t when
    its score is >= t and no earlier box of its frame took it. ``thresholds`` is (T,), the
    same for every box, or (T, G): row t's threshold for each box (G = all boxes, indexed
    like ``cand.gt``), so frames can be matched at thresholds of their own.

    Returns:
        ``(boxes, chosen, assigned)``: ``boxes`` (B,) the boxes that have candidates,
        ``chosen`` (T, B) the detection each took (-1: none), ``assigned`` (T, D) bool.
    """
    thresholds = np.asarray(thresholds, dtype=np.float64)
    n_thr = len(thresholds)
    per_box = thresholds.ndim == 2
    assigned = np.zeros((n_thr, n_det + 1), dtype=bool)  # column n_det: padding slot
    if len(cand.gt) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((n_thr, 0), dtype=np.int64), assigned[:, :n_det]
    boxes, start, counts = np.unique(cand.gt, return_index=True, return_counts=True)
    pos = np.arange(len(cand.gt)) - np.repeat(start, counts)
    table = np.full((len(boxes), counts.max()), n_det, dtype=np.int64)  # (B, C) candidates, padded
    table[np.repeat(np.arange(len(boxes)), counts), pos] = cand.det
    score = np.append(np.asarray(det_score, dtype=np.float64), -np.inf)
    real = table < n_det
    chosen = np.full((n_thr, len(boxes)), -1, dtype=np.int64)
    order = np.asarray(gt_order)[boxes]
    by_order = np.argsort(order, kind="stable")
    splits = np.flatnonzero(np.diff(order[by_order])) + 1
    for rows in np.split(by_order, splits):  # the k-th box of every frame, k = 0, 1, ...
        sub = table[rows]  # (n, C)
        thr = thresholds[:, boxes[rows], None] if per_box else thresholds[:, None, None]  # (T, n or 1, 1)
        eligible = real[rows][None] & ~assigned[:, sub] & (score[sub][None] >= thr)  # (T, n, C)
        has = eligible.any(axis=2)
        pick = np.where(has, sub[np.arange(len(rows))[None, :], eligible.argmax(axis=2)], -1)  # (T, n)
        t_idx, r_idx = np.nonzero(has)
        assigned[t_idx, pick[t_idx, r_idx]] = True
        chosen[:, rows] = pick
    return boxes, chosen, assigned[:, :n_det]


def _sorted(cand: Candidates, keys) -> Candidates:
    order = np.lexsort(tuple(keys) + (cand.gt,))
    return Candidates(cand.gt[order], cand.det[order], cand.overlap[order])


def first_pass(cand: Candidates, data: ClassLevel) -> tuple[np.ndarray, np.ndarray]:
    """Step 1 (highest score first, ties: lowest index): ``(boxes, dets)`` (P,) of its true positives."""
    first = _sorted(cand, (cand.det, -data.det_score[cand.det]))
    boxes, chosen, _ = greedy_assign(first, data.gt_order, data.det_score, len(data.det_score), [-np.inf])
    got = chosen[0] >= 0
    tp = got & (data.ignored_gt[boxes] == 0) & (data.ignored_det[np.where(got, chosen[0], 0)] == 0)
    return boxes[tp], chosen[0][tp]


@dataclass(frozen=True)
class SecondPass:
    """Step 3 at T score thresholds.

    Attributes:
        boxes: (B,) boxes with candidates. dets: (T, B) detection each took (0 where none).
        tp: (T, B) bool true positives. assigned: (T, D) bool detections some box took.
    """

    boxes: np.ndarray
    dets: np.ndarray
    tp: np.ndarray
    assigned: np.ndarray


def second_pass(cand: Candidates, data: ClassLevel, thresholds) -> SecondPass:
    """Step 3: valid detections by largest IoU (ties: lowest index), then ignored ones by index.

    ``thresholds``: (T,) or per box (T, G), as :func:`greedy_assign`.
    """
    is_valid = data.ignored_det[cand.det] == 0
    second = _sorted(cand, (cand.det, np.where(is_valid, -cand.overlap, 0.0), data.ignored_det[cand.det]))
    boxes, chosen, assigned = greedy_assign(second, data.gt_order, data.det_score, len(data.det_score), thresholds)
    got = chosen >= 0
    safe = np.where(got, chosen, 0)
    tp = got & (data.ignored_gt[boxes] == 0)[None] & (data.ignored_det[safe] == 0)  # (T, B)
    return SecondPass(boxes, safe, tp, assigned)


def precision_curve(cand: Candidates, data: ClassLevel) -> tuple[np.ndarray, np.ndarray, int]:
    """Monotone precision and AOS (41,) of one class / level / threshold, and the valid GT count."""
    num_gt = int((data.ignored_gt == 0).sum())
    precision, aos = np.zeros(NUM_SAMPLE_PTS), np.zeros(NUM_SAMPLE_PTS)
    if num_gt == 0:
        return precision, aos, num_gt
    _, tp_dets = first_pass(cand, data)
    thresholds = score_thresholds(data.det_score[tp_dets], num_gt)
    if len(thresholds) == 0:
        return precision, aos, num_gt
    sp = second_pass(cand, data, thresholds)
    valid_dets = np.flatnonzero(data.ignored_det == 0)
    above = data.det_score[valid_dets][None] >= thresholds[:, None]  # (T, V)
    tp, fp = sp.tp.sum(axis=1), (above & ~sp.assigned[:, valid_dets]).sum(axis=1)
    similarity = np.where(sp.tp, (1.0 + np.cos(data.gt_alpha[sp.boxes][None] - data.det_alpha[sp.dets])) / 2.0, 0.0)
    n = len(thresholds)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision[:n] = tp / (tp + fp)
        aos[:n] = similarity.sum(axis=1) / (tp + fp)
    return running_max(precision), running_max(aos), num_gt


def running_max(values: np.ndarray) -> np.ndarray:
    """``out[..., i] = max(values[..., i:])`` (NaN propagates, as ``np.max`` in the reference)."""
    return np.maximum.accumulate(values[..., ::-1], axis=-1)[..., ::-1]


def ap_r40(precision) -> float:
    """AP|R40: mean precision at recall 1/40 .. 40/40, x 100 (``get_mAP_R40``)."""
    return float(np.sum(np.asarray(precision)[1:NUM_SAMPLE_PTS]) / 40 * 100)


def ap_r11(precision) -> float:
    """AP|R11: mean precision at recall 0, 0.1, .., 1.0, x 100 (``get_mAP``)."""
    return float(np.sum(np.asarray(precision)[0:NUM_SAMPLE_PTS:4]) / 11 * 100)
