"""Per-round data quality of a self-training run, scored against the synthetic world's truth.

Reads the folders :func:`sgv3d_cli.selftrain.self_train` writes under ``DIR`` (its module
docstring has the whole layout)::

    backgrounds/unlabeled          the new camera's background (one row per camera)
    round-1/background-boxes       the teacher's boxes that masked it (round 1 only)
    round-k/predictions            round k's teacher detections on the unlabelled frames
    round-k/pseudo                 round k's pseudo-labels, k >= 1
    round-k/composed               round k's composed images

and scores them with :mod:`sgv3d_data.evaluation.ssdg_diagnostics`.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.ssdg_diagnostics import (
    GHOST_LEVELS,
    ShardsLike,
    as_shard_set,
    background_ghost_share,
    load_background,
    objects_per_image,
    pseudo_label_quality,
    truth_background_path,
)

_ROUND_DIR = re.compile(r"round-(\d+)")
#: Score thresholds at which :func:`teacher_scores` counts the teacher's detections.
SCORE_LEVELS = (0.3, 0.5, 0.7, 0.9)


def teacher_scores(predictions: str | os.PathLike) -> dict:
    """How confident the teacher is on the unlabelled frames: its detections' count, maximum and
    median score and the count above each of :data:`SCORE_LEVELS` (the T_conf values one would
    try), from a KITTI prediction folder (``round-k/predictions``)."""
    scores = sorted(float(s) for frame in load_frames(predictions, predictions=True).values() for s in frame.score)
    return {"detections": len(scores), "max": scores[-1] if scores else None,
            "median": scores[len(scores) // 2] if scores else None,
            "above": {str(t): sum(s > t for s in scores) for t in SCORE_LEVELS}}


def student_rounds(run_dir: str | os.PathLike) -> list[int]:
    """The rounds k >= 1 that ``run_dir`` has a folder for, ascending."""
    found = (_ROUND_DIR.fullmatch(p.name) for p in Path(run_dir).iterdir() if p.is_dir())
    return sorted(k for k in (int(m.group(1)) for m in found if m) if k >= 1)


def round_diagnostics(run_dir: str | os.PathLike, truth_shards: ShardsLike, world_dir: str | os.PathLike,
                      camera_id: str) -> dict:
    """Pseudo-label quality and objects per composed image per round, and the new camera's background ghosts.

    Args:
        run_dir: a ``self_train`` output folder (rounds run so far; every listed round's
            ``pseudo`` and ``composed`` must be complete shard sets).
        truth_shards: the unlabelled frames imported with their true labels (``kind=labeled``).
        world_dir: the ``ssdg synth`` world the frames come from (its rendered empty roads).
        camera_id: the new camera (a scene name of the world).

    Returns:
        JSON-serialisable ``{"camera_id", "ghost_levels", "background_ghost_share",
        "background_boxes", "rounds": [{"round": k, "teacher_scores": ..., "pseudo_labels": ...,
        "objects_per_image": ...}]}`` (layouts of :func:`teacher_scores`,
        :func:`pseudo_label_quality` and :func:`objects_per_image`);
        ``background_ghost_share`` and ``background_boxes`` (the quality of the boxes that
        masked the background) are None before round 1 ran.
    """
    run_dir = Path(run_dir)
    truth = as_shard_set(truth_shards)
    background, boxes = run_dir / "backgrounds" / "unlabeled", run_dir / "round-1" / "background-boxes"
    ghost = None
    if background.is_dir():
        ghost = background_ghost_share(load_background(background, camera_id),
                                       truth_background_path(world_dir, camera_id))
    rounds = [{"round": k, "teacher_scores": teacher_scores(run_dir / f"round-{k}" / "predictions"),
               "pseudo_labels": pseudo_label_quality(truth, run_dir / f"round-{k}" / "pseudo"),
               "objects_per_image": objects_per_image(run_dir / f"round-{k}" / "composed")}
              for k in student_rounds(run_dir)]
    return {"camera_id": camera_id, "ghost_levels": GHOST_LEVELS, "background_ghost_share": ghost,
            "background_boxes": pseudo_label_quality(truth, boxes) if boxes.is_dir() else None,
            "rounds": rounds}


def _mean(values: list) -> float | None:
    """Mean of the values that are not None (None when none is)."""
    known = [v for v in values if v is not None]
    return sum(known) / len(known) if known else None


def summary_over_seeds(runs: list[dict]) -> dict:
    """The figures that explain a round, averaged over seeds' :func:`round_diagnostics`.

    Returns ``{"background_ghost_share": x, "background_boxes_vehicle_precision": x,
    "background_boxes_vehicle_recall": x, "rounds": [{"round": k, "seeds": n, "teacher_max_score": x,
    "teacher_detections_above": {"0.3": n, ...}, "pseudo_labels": n,
    "vehicle_precision", "vehicle_recall", "vehicle_recall_moderate", "objects_per_image",
    "vehicles_per_image"}]}`` (means; a round missing in some seeds averages over the others;
    None where no seed defines a figure, e.g. precision without pseudo-labels).
    """
    boxes = [r["background_boxes"]["vehicle"] for r in runs if r["background_boxes"]]
    by_round: dict[int, list] = {}
    for run in runs:
        for entry in run["rounds"]:
            by_round.setdefault(entry["round"], []).append(entry)
    rounds = []
    for k, entries in sorted(by_round.items()):
        vehicle = [e["pseudo_labels"]["vehicle"] for e in entries]
        scores = [e["teacher_scores"] for e in entries if "teacher_scores" in e]
        rounds.append({"round": k, "seeds": len(entries),
                       "teacher_max_score": _mean([s["max"] for s in scores]),
                       "teacher_detections_above": {t: _mean([s["above"][t] for s in scores]) for t in
                                                    (scores[0]["above"] if scores else {})},
                       "pseudo_labels": _mean([e["pseudo_labels"]["overall"]["pseudo_labels"] for e in entries]),
                       "vehicle_precision": _mean([v["precision"] for v in vehicle]),
                       "vehicle_recall": _mean([v["recall"] for v in vehicle]),
                       "vehicle_recall_moderate": _mean([v["recall_moderate"] for v in vehicle]),
                       "objects_per_image": _mean([e["objects_per_image"]["all"]["mean"] for e in entries]),
                       "vehicles_per_image": _mean([e["objects_per_image"]["vehicle"]["mean"] for e in entries])})
    return {"background_ghost_share": _mean([r["background_ghost_share"] for r in runs]),
            "background_boxes_vehicle_precision": _mean([b["precision"] for b in boxes]),
            "background_boxes_vehicle_recall": _mean([b["recall"] for b in boxes]),
            "rounds": rounds}


def _percent(share: float | None) -> str:
    """``share`` (0-1) as ``"80 %"``; ``"-"`` for None."""
    return "-" if share is None else f"{100 * share:.0f} %"


def diagnostics_lines(diagnostics: dict, real_frames: dict) -> list[str]:
    """A terminal summary of :func:`round_diagnostics`: what each round trained its student on.

    ``real_frames`` is :func:`objects_per_image` of the new camera's frames with their true
    labels, so composed density reads against the real one.

    >>> diag = {"background_ghost_share": 0.004, "rounds": [{"round": 1,
    ...     "pseudo_labels": {"overall": {"pseudo_labels": 45}, "vehicle": {"precision": 0.8, "recall": 0.14}},
    ...     "objects_per_image": {"images": 40, "all": {"mean": 6.25}, "vehicle": {"mean": 4.5}}}]}
    >>> print("\\n".join(diagnostics_lines(diag, {"images": 20, "all": {"mean": 15.5}})))
    new camera's background: 0.40 % of pixels not empty road (ghosts)
    round 1: 45 pseudo-labels (vehicle precision 80 %, recall 14 %); 40 composed images, 6.2 objects each (4.5 vehicles); real frames 15.5
    """
    ghost = diagnostics["background_ghost_share"]
    lines = ["new camera's background: " + ("not extracted" if ghost is None else
                                         f"{100 * ghost:.2f} % of pixels not empty road (ghosts)")]
    real = real_frames["all"]["mean"]
    for entry in diagnostics["rounds"]:
        vehicle, per_image = entry["pseudo_labels"]["vehicle"], entry["objects_per_image"]
        composed = per_image["all"]["mean"]
        lines.append(f"round {entry['round']}: {entry['pseudo_labels']['overall']['pseudo_labels']} pseudo-labels "
                     f"(vehicle precision {_percent(vehicle['precision'])}, recall {_percent(vehicle['recall'])}); "
                     f"{per_image['images']} composed images, "
                     + ("none" if composed is None else
                        f"{composed:.1f} objects each ({per_image['vehicle']['mean']:.1f} vehicles)")
                     + ("" if real is None else f"; real frames {real:.1f}"))
    return lines

