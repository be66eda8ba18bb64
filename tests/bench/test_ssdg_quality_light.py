"""bench/ssdg_quality.py's light decomposition: the luminance ratio pasted objects would reach
under given per-camera gains, pixel-weighted over the source cameras."""
from __future__ import annotations

import numpy as np
import pytest


def test_the_objects_own_gain_gives_one_and_another_gain_its_luminance_share(quality):
    per_source = {"a": {"source_rgb": [100.0, 100.0, 100.0], "true_rgb": [90.0, 80.0, 70.0], "pixels": 10},
                  "b": {"source_rgb": [50.0, 60.0, 70.0], "true_rgb": [50.0, 60.0, 70.0], "pixels": 30}}
    own = {"a": [0.9, 0.8, 0.7], "b": [1.0, 1.0, 1.0]}
    assert quality.luminance_ratio_with_gains(per_source, own) == pytest.approx(1.0)
    luma = np.array([0.299, 0.587, 0.114])
    none = {"a": [1.0, 1.0, 1.0], "b": [1.0, 1.0, 1.0]}
    expected = (10 * 100.0 + 30 * luma @ [50.0, 60.0, 70.0]) / (10 * luma @ [90.0, 80.0, 70.0] + 30 * luma @ [50.0, 60.0, 70.0])
    assert quality.luminance_ratio_with_gains(per_source, none) == pytest.approx(expected)
