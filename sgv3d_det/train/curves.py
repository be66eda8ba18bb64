"""The loss-curve image ``RUN/loss.png``, drawn with OpenCV (no matplotlib)."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

_COLOURS = [(200, 60, 30), (30, 140, 30), (30, 60, 200), (150, 40, 160), (20, 150, 170)]  # BGR


def read_metrics(path) -> list[dict]:
    """The step records of a ``metrics.jsonl``."""
    lines = Path(path).read_text().splitlines() if Path(path).is_file() else []
    return [r for r in map(json.loads, lines) if r.get("type") == "step"]


def trained_steps(run) -> int:
    """The optimisation steps a training run ``run`` has taken (its ``metrics.jsonl``; 0 before any)."""
    return max((r["step"] for r in read_metrics(Path(run) / "metrics.jsonl")), default=0)


def draw_loss_curves(records: list[dict], keys: list[str], size=(800, 480)) -> np.ndarray:
    """(H, W, 3) BGR plot of ``keys`` against ``step`` with log-scaled y, axes, ticks and a legend."""
    w, h = size
    left, right, top, bottom = 70, 20, 30, 50
    img = np.full((h, w, 3), 255, np.uint8)
    cv2.rectangle(img, (left, top), (w - right, h - bottom), (0, 0, 0), 1)
    cv2.putText(img, "step", (w // 2 - 20, h - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "loss (log)", (5, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    series = {k: [(r["step"], r[k]) for r in records if r.get(k, 0) > 0] for k in keys}
    values = [v for s in series.values() for _, v in s]
    if not values:
        return img
    steps = [s for pts in series.values() for s, _ in pts]
    x0, x1 = min(steps), max(max(steps), min(steps) + 1)
    y0, y1 = np.log10(min(values)), np.log10(max(values))
    y1 = max(y1, y0 + 1e-3)

    def to_px(step, value):
        px = left + (step - x0) / (x1 - x0) * (w - left - right)
        py = h - bottom - (np.log10(value) - y0) / (y1 - y0) * (h - top - bottom)
        return int(round(px)), int(round(py))

    for frac in np.linspace(0, 1, 5):
        step = x0 + frac * (x1 - x0)
        value = 10 ** (y0 + frac * (y1 - y0))
        px, _ = to_px(step, 10 ** y0)
        _, py = to_px(x0, value)
        cv2.line(img, (px, h - bottom), (px, h - bottom + 5), (0, 0, 0), 1)
        cv2.putText(img, f"{int(step)}", (px - 10, h - bottom + 20), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
        cv2.line(img, (left - 5, py), (left, py), (0, 0, 0), 1)
        cv2.putText(img, f"{value:.3g}", (5, py + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1)
    for n, (key, pts) in enumerate(series.items()):
        colour = _COLOURS[n % len(_COLOURS)]
        if len(pts) > 1:
            cv2.polylines(img, [np.array([to_px(s, v) for s, v in pts], np.int32)], False, colour, 1, cv2.LINE_AA)
        cv2.putText(img, key, (w - right - 150, top + 18 + 18 * n), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 1,
                    cv2.LINE_AA)
    return img


def write_loss_png(metrics_path, out_path) -> None:
    """Plot every loss in ``metrics_path`` into ``out_path``."""
    records = read_metrics(metrics_path)
    keys = [k for k in (records[0] if records else {}) if k.startswith("loss")]
    cv2.imwrite(str(out_path), draw_loss_curves(records, keys))
