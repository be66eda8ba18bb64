"""Charts of the self-training loop: AP per round and class (written by ``sgv3d selftrain``).

Images here are (H, W, 3) uint8 **BGR**, ready for ``cv2.imwrite``.
"""
from __future__ import annotations

import cv2
import numpy as np

#: Evaluation classes of the chart, in legend order.
EVAL_CLASSES = ("Car", "Pedestrian", "Cyclist")


#: Line colours (BGR) of the charts, in series order.
COLOURS = ((40, 40, 200), (40, 160, 40), (200, 90, 30), (150, 60, 150), (30, 150, 200), (90, 90, 90))


def draw_ap_per_round(table: list[dict], size=(720, 420)) -> np.ndarray:
    """(H, W, 3) BGR line chart of AP3D per round and class (linear axes).

    ``table``: one row per round, ``{"round": k, class: AP, ...}``; a row may also hold
    ``f"{class}_ci95": [lo, hi]``, drawn as an interval bar at that point. The AP axis ends at
    the first of 5, 10, 20, 50, 100 above every value (intervals included) by 10 %."""
    series = {cls: [(r["round"], r.get(cls, np.nan), r.get(f"{cls}_ci95")) for r in table] for cls in EVAL_CLASSES}
    return draw_lines(series, "round (0 = teacher)", size)


def draw_lines(series: dict[str, list[tuple]], x_label: str, size=(720, 420), legend_px: int = 150,
               title: str = "AP3D|R40 moderate, loose IoU") -> np.ndarray:
    """(H, W, 3) BGR chart of AP3D lines against x (linear axes), one colour per series.

    ``series``: ``{name: [(x, AP, [lo, hi] or None), ...]}``; an interval is drawn as a bar at
    its point (the series side by side, so their bars do not hide each other); NaN points are
    left out. The AP axis ends at the first of 5, 10, 20, 50, 100 above every value
    (intervals included) by 10 %; x ticks at every x of the series."""
    w, h = size
    left, right, top, bottom = 60, legend_px, 30, 50
    img = np.full((h, w, 3), 255, np.uint8)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), (0, 0, 0), 1)
    xs = sorted({p[0] for points in series.values() for p in points})
    x_min, span = min(xs, default=0), max(max(xs, default=1) - min(xs, default=0), 1)
    values = [v for points in series.values() for _, ap, ci in points for v in [ap, *(ci or [])]]
    highest = max([v for v in values if np.isfinite(v)], default=0.0)
    ap_max = next(m for m in (5, 10, 20, 50, 100) if highest * 1.1 <= m or m == 100)

    def px(x, ap):
        return (int(left + (x - x_min) / span * (w - left - right)), int(h - bottom - ap / ap_max * (h - top - bottom)))

    for ap in np.linspace(0, ap_max, 6):
        _, y = px(x_min, ap)
        cv2.line(img, (left - 4, y), (w - right, y), (225, 225, 225), 1)
        cv2.putText(img, f"{ap:g}", (20, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for x in xs:
        u, _ = px(x, 0)
        text = f"{x:g}"
        cv2.putText(img, text, (u - 4 * len(text), h - bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1,
                    cv2.LINE_AA)
    cv2.putText(img, x_label, (left + (w - left - right) // 2 - 4 * len(x_label), h - 12), cv2.FONT_HERSHEY_SIMPLEX,
                0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    middle = (len(series) - 1) / 2
    for n, (name, points) in enumerate(series.items()):
        colour = COLOURS[n % len(COLOURS)]
        for x, _, ci in points:
            if ci is not None:
                u = px(x, 0)[0] + int(4 * (n - middle))
                (_, y_lo), (_, y_hi) = (px(x, v) for v in ci)
                cv2.line(img, (u, y_lo), (u, y_hi), colour, 1, cv2.LINE_AA)
                for y in (y_lo, y_hi):
                    cv2.line(img, (u - 4, y), (u + 4, y), colour, 1, cv2.LINE_AA)
        pts = [px(x, ap) for x, ap, _ in points if np.isfinite(ap)]
        for p in pts:
            cv2.circle(img, p, 4, colour, -1, cv2.LINE_AA)
        if len(pts) > 1:
            cv2.polylines(img, [np.array(pts, np.int32)], False, colour, 2, cv2.LINE_AA)
        cv2.putText(img, name, (w - right + 12, top + 20 + 22 * n), cv2.FONT_HERSHEY_SIMPLEX, 0.55, colour, 1,
                    cv2.LINE_AA)
    return img
