"""95 % bootstrap confidence intervals of AP, resampling validation frames (and runs).

A bootstrap resample draws F frames with replacement from the F validation frames (a
frame drawn twice counts twice) and, when a method has k runs (training seeds), k runs
with replacement; its AP is the mean over the drawn runs of each run's AP on the drawn
frames. The interval is the 2.5 / 97.5 percentile of the resampled APs (percentile
bootstrap); the point estimate is the mean over runs of the AP on all frames.

Differences of two methods are **paired**: both use the same frame draws (and, when they
have the same number of runs, the same run draws, run i of one with run i of the other),
so frame-to-frame difficulty cancels. Identical methods give a difference of exactly 0
in every resample.

Exactness: AP of a resample is the AP :func:`~sgv3d_data.evaluation.evaluate.evaluate`
returns on the resampled frames (tested against it). The reference's matching couples
only objects of one frame, so per frame this module records, once, the step-1
true-positive scores and the step-3 TP / FP counts at every score that can become a
threshold (:class:`FrameCounts`); a resample then only re-weights frames, recomputes the
score thresholds (:func:`resampled_thresholds`, the reference's rule on the weighted
scores, vectorised over resamples) and the precision curve.

>>> w = frame_weights(3, resamples=2, seed=0)
>>> w.shape, w.sum(axis=1).tolist()
((2, 3), [3, 3])
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sgv3d_data.evaluation.evaluate import LEVELS, Prepared, candidates, class_level, evaluate_prepared, prepare
from sgv3d_data.evaluation.kitti_ap import NUM_SAMPLE_PTS, first_pass, running_max, second_pass
from sgv3d_data.evaluation.protocols import METRICS, THRESHOLD_SETS
from sgv3d_data.evaluation.roi import RoiMasks
from sgv3d_data.evaluation.rules import RULES, EvalRules

#: Interval bounds (percent) of a 95 % percentile bootstrap.
PERCENTILES = (2.5, 97.5)
#: Entries of one (resamples, 41, frames) gather in :func:`resampled_ap` (bounds memory).
RESAMPLE_CHUNK_ENTRIES = 4_000_000


@dataclass(frozen=True)
class FrameCounts:
    """Per-frame matching results of one run, one class, level and IoU threshold.

    Attributes:
        tp_scores: (P,) step-1 true-positive scores, descending; ``tp_frames`` (P,) their frames.
        score_index: (P,) index of each into ``scores``.
        scores: (S,) distinct step-1 true-positive scores, descending (the possible thresholds).
        tp, fp: (S + 1, F) step-3 true / false positives of each frame at threshold
            ``scores[s]``; row S is zeros (padding).
        num_gt: (F,) boxes that must be found, per frame.
    """

    tp_scores: np.ndarray
    tp_frames: np.ndarray
    score_index: np.ndarray
    scores: np.ndarray
    tp: np.ndarray
    fp: np.ndarray
    num_gt: np.ndarray

    @property
    def num_frames(self) -> int:
        return len(self.num_gt)


def _per_frame(mask: np.ndarray, frames: np.ndarray, n_frames: int) -> np.ndarray:
    """(T, N) bool x (N,) frame index -> (T, F) counts per frame."""
    out = np.zeros((mask.shape[0], n_frames), dtype=np.int64)
    rows, cols = np.nonzero(mask)
    np.add.at(out, (rows, frames[cols]), 1)
    return out


def _score_levels(frames: np.ndarray, scores: np.ndarray, n_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Each frame's distinct detection scores, descending: ``levels`` (F, J) padded with +inf,
    and each detection's position ``level`` (D,) among its frame's levels."""
    order = np.lexsort((-scores, frames))  # by frame, then by score descending
    f, sc = frames[order], scores[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = (f[1:] != f[:-1]) | (sc[1:] != sc[:-1])
    first_of_frame = np.searchsorted(f, f, side="left")
    rank = np.cumsum(new) - 1  # distinct-score index over all frames
    level_sorted = rank - rank[first_of_frame]
    level = np.empty(len(order), dtype=np.int64)
    level[order] = level_sorted
    width = int(level.max()) + 1 if len(level) else 1
    levels = np.full((n_frames, width), np.inf)
    levels[f[new], level_sorted[new]] = sc[new]
    return levels, level


def frame_counts(prep: Prepared, class_index: int, level: int, metric: str, threshold: float) -> FrameCounts:
    """:class:`FrameCounts` of a prepared run (``evaluate.prepare``) for one class, level and threshold.

    Step 3 is matched once per *frame score level*: a frame's matching changes only where
    the threshold passes one of its own detections' scores, so the frames are matched at
    their j-th highest own score for j = 0, 1, ... together (``greedy_assign`` with
    per-box thresholds), and every global threshold t reads, in each frame, the level of
    the lowest own score >= t.
    """
    n_frames = len(prep.frame_ids)
    data, related = class_level(prep, class_index, level)
    cand = candidates(prep, related, metric, threshold)
    num_gt = np.bincount(prep.gts.frame[data.ignored_gt == 0], minlength=n_frames)
    boxes, dets = first_pass(cand, data)
    order = np.argsort(-data.det_score[dets], kind="stable")
    tp_scores, tp_frames = data.det_score[dets][order], prep.gts.frame[boxes][order]
    scores = np.unique(tp_scores)[::-1]
    score_index = len(scores) - 1 - np.searchsorted(scores[::-1], tp_scores)
    tp = np.zeros((len(scores) + 1, n_frames), dtype=np.int64)
    fp = np.zeros_like(tp)
    if len(scores) == 0:
        return FrameCounts(tp_scores, tp_frames, score_index, scores, tp, fp, num_gt)
    levels, det_level = _score_levels(prep.dets.frame, data.det_score, n_frames)  # (F, J), (D,)
    sp = second_pass(cand, data, levels.T[:, prep.gts.frame])  # thresholds (J, G): each box its frame's levels
    tp_level = _per_frame(sp.tp, prep.gts.frame[sp.boxes], n_frames)  # (J, F)
    valid = np.flatnonzero(data.ignored_det == 0)
    taken = _per_frame(sp.assigned[:, valid], prep.dets.frame[valid], n_frames)  # (J, F) valid ones taken
    above = np.zeros_like(tp_level)  # (J, F) valid detections scoring >= the frame's level j
    np.add.at(above, (det_level[valid], prep.dets.frame[valid]), 1)
    fp_level = np.cumsum(above, axis=0) - taken
    # global threshold s -> in frame f, level (own scores >= scores[s]) - 1; -1: none eligible
    n_levels = np.isfinite(levels).sum(axis=1)
    for f in np.flatnonzero(n_levels):
        j = np.searchsorted(-levels[f, :n_levels[f]], -scores, side="right") - 1  # (S,)
        ok = j >= 0
        tp[:-1][ok, f] = tp_level[j[ok], f]
        fp[:-1][ok, f] = fp_level[j[ok], f]
    return FrameCounts(tp_scores, tp_frames, score_index, scores, tp, fp, num_gt)


def frame_weights(n_frames: int, resamples: int, seed: int) -> np.ndarray:
    """(R, F) int: how often each frame is drawn in each resample (F draws with replacement)."""
    rng = np.random.default_rng([seed, 0])
    draws = rng.integers(n_frames, size=(resamples, n_frames))
    flat = draws + n_frames * np.arange(resamples)[:, None]
    return np.bincount(flat.ravel(), minlength=resamples * n_frames).reshape(resamples, n_frames)


def run_draws(runs: int, resamples: int, seed: int) -> np.ndarray:
    """(R, k) int: which of ``runs`` runs each resample uses (k draws with replacement)."""
    if runs == 1:
        return np.zeros((resamples, 1), dtype=np.int64)
    return np.random.default_rng([seed, 1, runs]).integers(runs, size=(resamples, runs))


def resampled_thresholds(counts: FrameCounts, weights: np.ndarray) -> np.ndarray:
    """(R, 41) index into ``counts.scores`` of each resample's score thresholds (S = none).

    The reference's ``get_thresholds`` (``kitti_ap.score_thresholds``) on the multiset
    where frame f's true-positive scores appear ``weights[r, f]`` times: walking the
    scores from the highest, position i is kept unless ``r - c < c - l``
    (``l = (i + 1) / num_gt``, ``r = (i + 2) / num_gt``, c the recall reached); the last is
    always kept. The comparison is monotone in i, so the first kept position after
    ``start`` is found from its closed form ``i >= c num_gt - 1.5`` and confirmed with the
    reference's own float64 expressions on the neighbouring positions.
    """
    weights = np.asarray(weights, dtype=np.int64)
    n_res = len(weights)
    out = np.full((n_res, NUM_SAMPLE_PTS), len(counts.scores), dtype=np.int64)
    if len(counts.tp_scores) == 0:
        return out
    mult = weights[:, counts.tp_frames]  # (R, P) copies of each score
    cum = np.cumsum(mult, axis=1)  # (R, P): expanded position of each score's last copy, + 1
    n = cum[:, -1]  # (R,) expanded list lengths
    num_gt = weights @ counts.num_gt  # (R,)
    g = np.maximum(num_gt, 1).astype(np.float64)
    step = 1 / (NUM_SAMPLE_PTS - 1.0)
    current = np.zeros(n_res)
    start = np.zeros(n_res, dtype=np.int64)
    active = (n > 0) & (num_gt > 0)
    rows = np.arange(n_res)
    width = int(n.max()) + 1  # row offsets that make the (R, P) cumulative counts one sorted array
    flat_cum = (cum + width * rows[:, None]).ravel()
    for k in range(NUM_SAMPLE_PTS):
        if not active.any():
            break
        guess = np.floor(current * g - 1.5).astype(np.int64) - 1
        found = np.full(n_res, -1, dtype=np.int64)
        for offset in range(4):  # the first position that passes, among guess .. guess + 3
            i = np.maximum(start, guess + offset)
            left = (i + 2) / g - current
            right = current - (i + 1) / g
            ok = (i < n - 1) & ~(left < right)
            found = np.where((found < 0) & ok, i, found)
        j = np.where(found >= 0, found, n - 1)  # the last score is always kept
        position = np.minimum(j, np.maximum(n - 1, 0)) + width * rows
        source = np.searchsorted(flat_cum, position, side="right") - len(counts.tp_scores) * rows  # (R,) entry
        source = np.clip(source, 0, len(counts.tp_scores) - 1)
        out[active, k] = counts.score_index[source[active]]
        current = np.where(active, current + step, current)
        start = np.where(active, j + 1, start)
        active &= start < n
    return out


def resampled_ap(counts: FrameCounts, weights: np.ndarray) -> np.ndarray:
    """(R,) AP|R40 x 100 of one run on each resample (``weights`` (R, F) frame counts)."""
    weights = np.asarray(weights, dtype=np.int64)
    idx = resampled_thresholds(counts, weights)  # (R, 41)
    tp, fp = np.zeros(idx.shape, dtype=np.int64), np.zeros(idx.shape, dtype=np.int64)
    step = max(1, RESAMPLE_CHUNK_ENTRIES // (NUM_SAMPLE_PTS * counts.num_frames))
    for lo in range(0, len(weights), step):  # chunks bound the (r, 41, F) gathers
        rows = slice(lo, lo + step)
        tp[rows] = np.einsum("rkf,rf->rk", counts.tp[idx[rows]], weights[rows])
        fp[rows] = np.einsum("rkf,rf->rk", counts.fp[idx[rows]], weights[rows])
    real = idx < len(counts.scores)
    with np.errstate(invalid="ignore", divide="ignore"):
        precision = np.where(real, tp / (tp + fp), 0.0)  # 0 / 0 is NaN, as in the reference
    precision = running_max(precision)
    return precision[:, 1:NUM_SAMPLE_PTS].sum(axis=1) / 40 * 100


def full_ap(counts: FrameCounts) -> float:
    """AP|R40 x 100 of the run on all its frames (each once): ``evaluate``'s number."""
    return float(resampled_ap(counts, np.ones((1, counts.num_frames), dtype=np.int64))[0])


@dataclass(frozen=True)
class Resampling:
    """The shared draws of a comparison: frames (R, F) and, per run count k, runs (R, k).

    Attributes:
        weights: (R, F) frame counts of every resample. seed: seed of the run draws.
    """

    weights: np.ndarray
    seed: int

    @classmethod
    def draw(cls, n_frames: int, resamples: int, seed: int) -> "Resampling":
        if n_frames < 1 or resamples < 1:
            raise ValueError(f"need at least one frame and one resample, got {n_frames} and {resamples}")
        return cls(frame_weights(n_frames, resamples, seed), seed)

    @property
    def resamples(self) -> int:
        return len(self.weights)

    def samples(self, runs: list[FrameCounts]) -> tuple[float, np.ndarray]:
        """``(point, samples (R,))`` of a method with ``len(runs)`` runs on the same frames."""
        if not runs:
            raise ValueError("a method needs at least one run")
        if any(c.num_frames != self.weights.shape[1] for c in runs):
            raise ValueError(f"every run must be scored on the {self.weights.shape[1]} resampled frames")
        per_run = np.stack([resampled_ap(c, self.weights) for c in runs])  # (k, R)
        draws = run_draws(len(runs), self.resamples, self.seed)  # (R, k)
        samples = per_run[draws, np.arange(self.resamples)[:, None]].mean(axis=1)
        return float(np.mean([full_ap(c) for c in runs])), samples


def interval(samples: np.ndarray) -> list[float]:
    """``[lo, hi]``: the 2.5 and 97.5 percentiles of bootstrap samples."""
    lo, hi = np.percentile(np.asarray(samples, dtype=np.float64), PERCENTILES)
    return [float(lo), float(hi)]


def method_ci(runs: list[FrameCounts], resampling: Resampling) -> dict:
    """``{"ap": point, "ci95": [lo, hi]}`` of one method."""
    point, samples = resampling.samples(runs)
    return {"ap": point, "ci95": interval(samples)}


def difference_ci(runs_a: list[FrameCounts], runs_b: list[FrameCounts], resampling: Resampling) -> dict:
    """``{"mean": a - b, "ci95": [lo, hi]}``, paired on frames (and runs when both have as many)."""
    point_a, samples_a = resampling.samples(runs_a)
    point_b, samples_b = resampling.samples(runs_b)
    return {"mean": point_a - point_b, "ci95": interval(samples_a - samples_b)}


def confidence_intervals(prep: Prepared, resampling: Resampling, metrics=METRICS) -> dict:
    """``{metric: {class: {set: {level: [lo, hi]}}}}`` of one prepared run (``evaluate.prepare``)."""
    proto = prep.protocol
    out = {m: {c: {s: {} for s in THRESHOLD_SETS} for c in proto.classes} for m in metrics}
    for ci, cls in enumerate(proto.classes):
        for level, lv in enumerate(LEVELS):
            cache = {}
            for s in THRESHOLD_SETS:
                for metric in metrics:
                    key = (metric, proto.thresholds[s][metric][cls])
                    if key not in cache:
                        _, samples = resampling.samples([frame_counts(prep, ci, level, *key)])
                        cache[key] = interval(samples)
                    out[metric][cls][s][lv] = cache[key]
    return out


def describe(resampling: Resampling) -> dict:
    """JSON description of the bootstrap (``result["bootstrap"]``)."""
    return {"resamples": resampling.resamples, "frames": int(resampling.weights.shape[1]), "seed": resampling.seed,
            "interval": "95 % percentile bootstrap (2.5 / 97.5 percentiles)",
            "resampled": "validation frames with replacement, and runs (seeds) with replacement when several"}


def evaluate_with_intervals(gt_frames: dict, pred_frames: dict, *, protocol: str = "dair-v2x-i",
                            frame: str = "camera", rules: EvalRules = RULES["toolkit"],
                            roi_masks: RoiMasks | None = None, resamples: int = 0, seed: int = 0) -> dict:
    """:func:`~sgv3d_data.evaluation.evaluate.evaluate`, plus with ``resamples > 0`` the 95 % intervals.

    Adds ``bootstrap`` (None without resamples, else :func:`describe`) and, with
    resamples, ``ci95`` as ``{metric: {class: {set: {level: [lo, hi]}}}}`` for AP2D,
    APBEV and AP3D (AP|R40, frames resampled).
    """
    prep = prepare(gt_frames, pred_frames, protocol=protocol, frame=frame, rules=rules, roi_masks=roi_masks)
    result = evaluate_prepared(prep)
    result["bootstrap"] = None
    if resamples > 0 and prep.frame_ids:
        resampling = Resampling.draw(len(prep.frame_ids), resamples, seed)
        result["bootstrap"] = describe(resampling)
        result["ci95"] = confidence_intervals(prep, resampling)
    return result
