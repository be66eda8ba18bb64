"""Methods compared on the same validation frames, with bootstrap intervals: the results file.

:func:`heterologous_results` builds the layout of ``docs/results/heterologous.json``
(the benchmark ``bench/heterologous.py`` writes it): per method the Vehicle / Pedestrian /
Cyclist AP3D|R40 moderate (loose IoU: 0.5 / 0.25 / 0.25), mean over seeds, with the 95 %
interval of the Vehicle AP as ``ci95`` (all classes under ``ci95_by_class``); one entry per
self-training round; and the paired differences that the claims rest on::

    {"seeds": [...], "val_frames": N, "settings": {...}, "evaluation": {...},
     "baseline": {"vehicle_ap3d_moderate": x, "ci95": [lo, hi], "pedestrian_ap3d_moderate": ...,
                  "cyclist_ap3d_moderate": ..., "ci95_by_class": {...}, "per_seed": [...]},
     "bsm": {...}, "bsm_ssdg": {...}, "homologous": {...},
     "rounds": [{"round": 0, "model": "teacher", ...}, {"round": 1, "model": "student", ...}, ...],
     "differences": {"bsm_minus_baseline": {"mean": d, "ci95": [lo, hi], "by_class": {...}},
                     "bsm_ssdg_minus_bsm": {...}, "round_1_minus_round_0": {...}, ...},
     "controls": {"labeled_plus_new_truth": {...}, "oracle_composition": {...}},
     "convergence": {"converged": bool, "share_of_homologous": s, "required_share": 0.8, ...}}

``controls`` (when given) are models that show whether the run can tell data apart; the
run counts as converged when ``labeled_plus_new_truth`` (the labelled set plus the new
camera's frames with their true labels) reaches :data:`CONVERGED_SHARE` of the homologous
reference and that reference has learnt the new camera (:data:`MIN_REFERENCE_AP`;
:func:`convergence_verdict`); a run that is not has not trained its models long enough to
measure what a change of their data is worth.

``bsm`` is round 0 of the self-training run (the BSM teacher) and ``bsm_ssdg`` its final
round (not the best one). All methods are resampled with the same frame draws.
"""
from __future__ import annotations

from sgv3d_data.evaluation.bootstrap import Resampling, describe, difference_ci, frame_counts, full_ap, method_ci
from sgv3d_data.evaluation.evaluate import LEVELS, prepare
from sgv3d_data.evaluation.rules import RULES, EvalRules

#: Results-file class names -> DAIR-V2X-I evaluation classes.
CLASS_KEYS = {"vehicle": "Car", "pedestrian": "Pedestrian", "cyclist": "Cyclist"}
PROTOCOL, METRIC, THRESHOLD_SET, LEVEL = "dair-v2x-i", "AP3D", "loose", "moderate"


#: Share of the homologous reference that ``labeled_plus_new_truth`` must reach for a run to count as converged.
CONVERGED_SHARE = 0.8
#: Vehicle AP3D below which the homologous reference has not learnt the new camera yet (ours): a
#: share of two models that both learnt nothing says nothing.
MIN_REFERENCE_AP = 10.0


def convergence_verdict(new_truth: dict, homologous: dict, required_share: float = CONVERGED_SHARE,
                        min_reference_ap: float = MIN_REFERENCE_AP) -> dict:
    """Did a run train long enough? ``new_truth`` and ``homologous``: results entries (their
    ``vehicle_ap3d_moderate``) of the labelled set plus the new camera's truly labelled frames,
    and of those frames alone. Converged when the first reaches ``required_share`` of the
    second and the second has learnt the new camera (at least ``min_reference_ap``; a
    reference at 0 AP gives no share: None).

    >>> convergence_verdict({"vehicle_ap3d_moderate": 43.4}, {"vehicle_ap3d_moderate": 57.6})["converged"]
    False
    >>> v = convergence_verdict({"vehicle_ap3d_moderate": 53.4}, {"vehicle_ap3d_moderate": 61.9})
    >>> v["converged"], round(v["share_of_homologous"], 3)
    (True, 0.863)
    >>> convergence_verdict({"vehicle_ap3d_moderate": 0.6}, {"vehicle_ap3d_moderate": 0.45})["converged"]
    False
    """
    got, reference = new_truth["vehicle_ap3d_moderate"], homologous["vehicle_ap3d_moderate"]
    share = got / reference if reference > 0 else None
    return {"converged": share is not None and share >= required_share and reference >= min_reference_ap,
            "share_of_homologous": share, "required_share": required_share, "min_reference_ap": min_reference_ap,
            "labeled_plus_new_truth": got, "homologous": reference}


def run_counts(gt_frames: dict, pred_frames: dict, rules: EvalRules) -> dict:
    """``{class key: FrameCounts}`` of one run: AP3D|R40, loose IoU, moderate."""
    prep = prepare(gt_frames, pred_frames, protocol=PROTOCOL, rules=rules)
    classes = prep.protocol.classes
    thresholds = prep.protocol.thresholds[THRESHOLD_SET][METRIC]
    return {key: frame_counts(prep, classes.index(cls), LEVELS.index(LEVEL), METRIC, thresholds[cls])
            for key, cls in CLASS_KEYS.items()}


def method_entry(runs: list[dict], resampling: Resampling) -> dict:
    """One method's results entry from its per-seed :func:`run_counts` (same frame draws for all)."""
    cis = {key: method_ci([run[key] for run in runs], resampling) for key in CLASS_KEYS}
    entry = {f"{key}_ap3d_moderate": cis[key]["ap"] for key in CLASS_KEYS}
    entry["ci95"] = cis["vehicle"]["ci95"]
    entry["ci95_by_class"] = {key: cis[key]["ci95"] for key in CLASS_KEYS}
    entry["per_seed"] = [{f"{key}_ap3d_moderate": full_ap(run[key]) for key in CLASS_KEYS} for run in runs]
    return entry


def difference_entry(runs_a: list[dict], runs_b: list[dict], resampling: Resampling) -> dict:
    """Paired difference A - B (Vehicle, every class under ``by_class``) with its 95 % interval."""
    by_class = {key: difference_ci([r[key] for r in runs_a], [r[key] for r in runs_b], resampling)
                for key in CLASS_KEYS}
    return {**by_class["vehicle"], "by_class": by_class}


def evaluation_stamp(rules: EvalRules, resampling: Resampling) -> dict:
    """What produced the figures: protocol, rules, metric and bootstrap (stored in every results file)."""
    return {
        "protocol": PROTOCOL, "frame": "camera", "rules": rules.stamp(),
        "metric": f"{METRIC}|R40 x 100, {THRESHOLD_SET} IoU (vehicle 0.5, pedestrian 0.25, cyclist 0.25), {LEVEL}",
        "ci95": "Vehicle; every class under ci95_by_class", "bootstrap": describe(resampling),
    }


def heterologous_results(gt_frames: dict, *, baseline: list, rounds: list, homologous: list, seeds: list,
                         settings: dict, resamples: int = 1000, seed: int = 0,
                         rules: EvalRules = RULES["toolkit"], controls: dict[str, list] | None = None) -> dict:
    """The results file of the heterologous benchmark (layout in the module docstring).

    Args:
        gt_frames: ``{frame_id: EvalFrame}`` of the new camera's validation frames.
        baseline, homologous: per seed, the method's ``{frame_id: EvalFrame}`` predictions.
        rounds: per self-training round k = 0 .. K (0 = the BSM teacher), per seed, predictions.
        seeds: the training seeds, in the order of every per-seed list.
        settings: the benchmark's settings, stored as given.
        resamples, seed: bootstrap resamples and the seed of their draws.
        rules: evaluation rules (``rules.py``).
        controls: ``{control: per seed, predictions}``; with ``labeled_plus_new_truth`` among
            them the results carry the run's ``convergence`` verdict.
    """
    controls = controls or {}
    lists = {"baseline": baseline, "homologous": homologous, **{f"round {k}": r for k, r in enumerate(rounds)},
             **{f"control {name}": r for name, r in controls.items()}}
    for name, per_seed in lists.items():
        if len(per_seed) != len(seeds):
            raise ValueError(f"{name}: {len(per_seed)} runs for {len(seeds)} seeds")
    if not rounds:
        raise ValueError("rounds must hold at least round 0 (the BSM teacher)")
    counts = {name: [run_counts(gt_frames, pred, rules) for pred in per_seed] for name, per_seed in lists.items()}
    resampling = Resampling.draw(len(gt_frames), resamples, seed)
    round_runs = [counts[f"round {k}"] for k in range(len(rounds))]
    differences = {"bsm_minus_baseline": difference_entry(round_runs[0], counts["baseline"], resampling),
                   "bsm_ssdg_minus_bsm": difference_entry(round_runs[-1], round_runs[0], resampling)}
    for k in range(1, len(rounds)):
        differences[f"round_{k}_minus_round_{k - 1}"] = difference_entry(round_runs[k], round_runs[k - 1], resampling)
    result = {
        "seeds": list(seeds),
        "val_frames": len(gt_frames),
        "settings": settings,
        "evaluation": evaluation_stamp(rules, resampling),
        "baseline": method_entry(counts["baseline"], resampling),
        "bsm": method_entry(round_runs[0], resampling),
        "bsm_ssdg": method_entry(round_runs[-1], resampling),
        "homologous": method_entry(counts["homologous"], resampling),
        "rounds": [{"round": k, "model": "teacher" if k == 0 else "student", **method_entry(runs, resampling)}
                   for k, runs in enumerate(round_runs)],
        "differences": differences,
    }
    if controls:
        result["controls"] = {name: method_entry(counts[f"control {name}"], resampling) for name in controls}
    if "labeled_plus_new_truth" in controls:
        result["convergence"] = convergence_verdict(result["controls"]["labeled_plus_new_truth"], result["homologous"])
    return result

