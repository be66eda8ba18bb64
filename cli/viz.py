"""Charts of the self-training loop: AP per round and class (written by ``sgv3d selftrain``).

Images here are (H, W, 3) uint8 **BGR**, ready for ``cv2.imwrite``.
"""
from __future__ import annotations

import cv2
import numpy as np

#: Evaluation classes of the chart, in legend order.
EVAL_CLASSES = ("Car", "Pedestrian", "Cyclist")


def draw_ap_per_round(table: list[dict], size=(720, 420)) -> np.ndarray:
    """(H, W, 3) BGR line chart of AP3D per round and class (linear axes).

    ``table``: one row per round, ``{"round": k, class: AP, ...}``; a row may also hold
    ``f"{class}_ci95": [lo, hi]``, drawn as an interval bar at that point. The AP axis ends at
    the first of 5, 10, 20, 50, 100 above every value (intervals included) by 10 %."""
    w, h = size
    left, right, top, bottom = 60, 150, 30, 50
    img = np.full((h, w, 3), 255, np.uint8)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), (0, 0, 0), 1)
    rounds = [r["round"] for r in table]
    span = max(max(rounds), 1)
    values = [v for r in table for c in EVAL_CLASSES for v in [r.get(c, np.nan), *r.get(f"{c}_ci95", [])]]
    highest = max([v for v in values if np.isfinite(v)], default=0.0)
    ap_max = next(m for m in (5, 10, 20, 50, 100) if highest * 1.1 <= m or m == 100)

    def px(k, ap):
        return (int(left + k / span * (w - left - right)), int(h - bottom - ap / ap_max * (h - top - bottom)))

    for ap in np.linspace(0, ap_max, 6):
        _, y = px(0, ap)
        cv2.line(img, (left - 4, y), (w - right, y), (225, 225, 225), 1)
        cv2.putText(img, f"{ap:g}", (20, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for k in rounds:
        x, _ = px(k, 0)
        cv2.putText(img, str(k), (x - 4, h - bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "round (0 = teacher)", (w // 2 - 90, h - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                cv2.LINE_AA)
    cv2.putText(img, "AP3D|R40 moderate, loose IoU", (left, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1,
                cv2.LINE_AA)
    colours = {"Car": (40, 40, 200), "Pedestrian": (40, 160, 40), "Cyclist": (200, 90, 30)}
    for n, cls in enumerate(EVAL_CLASSES):
        pts = [px(r["round"], r[cls]) for r in table if np.isfinite(r.get(cls, np.nan))]
        for r in table:
            if f"{cls}_ci95" in r:
                x = px(r["round"], 0)[0] + 4 * (n - 1)  # side by side, so the classes' bars do not hide each other
                (_, y_lo), (_, y_hi) = (px(r["round"], v) for v in r[f"{cls}_ci95"])
                cv2.line(img, (x, y_lo), (x, y_hi), colours[cls], 1, cv2.LINE_AA)
                for y in (y_lo, y_hi):
                    cv2.line(img, (x - 4, y), (x + 4, y), colours[cls], 1, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, p, 4, colours[cls], -1, cv2.LINE_AA)
        if len(pts) > 1:
            cv2.polylines(img, [np.array(pts, np.int32)], False, colours[cls], 2, cv2.LINE_AA)
        cv2.putText(img, cls, (w - right + 12, top + 20 + 22 * n), cv2.FONT_HERSHEY_SIMPLEX, 0.55, colours[cls], 1,
                    cv2.LINE_AA)
    return img
