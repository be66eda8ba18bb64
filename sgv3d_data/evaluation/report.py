"""Terminal table of an :func:`~sgv3d_data.evaluation.evaluate.evaluate` result."""
from __future__ import annotations

from sgv3d_data.evaluation.evaluate import LEVELS
from sgv3d_data.evaluation.protocols import THRESHOLD_SETS

_ROWS = ("AP3D", "APBEV", "AP2D", "AOS")


def _cell(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def format_table(result: dict) -> str:
    """Classes x threshold sets x metrics rows, difficulty columns (AP|R40 x 100)."""
    header = (
        f"protocol {result['protocol']}, rules {result['rules']['name']}, frame {result['frame']}, "
        f"{result['num_frames']} frames ({len(result['missing_predictions'])} without predictions), AP|R40"
    )
    lines = [header, f"{'class':<12} {'set':<7} {'IoU 2D/BEV/3D':<15} {'metric':<6} " + " ".join(f"{lv:>9}" for lv in LEVELS)]
    for cls in result["num_gt"]:
        for s in THRESHOLD_SETS:
            thr = result["thresholds"][s]
            ious = "/".join(f"{thr[m][cls]:.2f}" for m in ("AP2D", "APBEV", "AP3D"))
            for metric in _ROWS:
                values = " ".join(f"{_cell(result[metric][cls][s][lv]):>9}" for lv in LEVELS)
                lines.append(f"{cls:<12} {s:<7} {ious:<15} {metric:<6} {values}")
        counts = " ".join(f"{result['num_gt'][cls].get(lv, 0):>9}" for lv in LEVELS)
        lines.append(f"{cls:<12} {'':<7} {'':<15} {'#GT':<6} {counts}")
    if "similarity" in result:
        lines.append(f"{'class':<12} {'pairs':>6} " + " ".join(f"{k:>7}" for k in ("ACS", "AOS", "AAS", "AGS", "S")))
        for cls, terms in result["similarity"].items():
            values = " ".join(f"{_cell(terms[k]):>7}" if terms[k] is None else f"{terms[k]:>7.3f}"
                              for k in ("ACS", "AOS", "AAS", "AGS", "S"))
            lines.append(f"{cls:<12} {terms['pairs']:>6} {values}")
        lines.append("Rope score (UNCONFIRMED weights 8/2) from AP3D moderate: " + ", ".join(
            f"{cls} {s} {_cell(result['rope_score'][cls][s]['moderate'])}"
            for cls in result["rope_score"] for s in THRESHOLD_SETS
        ))
    roi = result.get("roi_filter")
    if roi:
        lines.append(f"ROI masks {roi['masks']}: kept {roi['gt_kept']} of {roi['gt_kept'] + roi['gt_dropped']} "
                     f"GT objects, {roi['pred_kept']} of {roi['pred_kept'] + roi['pred_dropped']} predictions")
    if result.get("ci95"):
        lines.append(f"95 % bootstrap intervals ({result['bootstrap']['resamples']} frame resamples), moderate:")
        for metric in ("AP3D", "APBEV"):
            for s in THRESHOLD_SETS:
                cells = ", ".join(f"{cls} [{lo:.2f}, {hi:.2f}]"
                                  for cls, (lo, hi) in ((c, result["ci95"][metric][c][s]["moderate"])
                                                        for c in result["ci95"][metric]))
                lines.append(f"  {metric} {s}: {cells}")
    return "\n".join(lines)
