"""Backgrounds without a teacher: the median masked with the frames' own foreground."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.pipeline.background import BackgroundConfig, FrameStack, temporal_median
from sgv3d_data.pipeline.background_foreground import FOREGROUND, refine_with_foreground


def road_and_frames(t=20, standing=14, seed=0):
    """A textured road, a block standing in ``standing`` of ``t`` frames, and a car driving through each frame."""
    rng = np.random.default_rng(seed)
    h, w = 48, 80
    road = np.clip(110 + rng.normal(0, 4, (h, w, 3)) + np.linspace(0, 20, w)[None, :, None], 0, 255).astype(np.uint8)
    frames = []
    for i in range(t):
        f = np.clip(road.astype(np.int16) + rng.normal(0, 2, road.shape), 0, 255).astype(np.uint8)
        if i < standing:
            f[20:32, 30:46] = (30, 40, 160)  # the same vehicle, standing in 70 % of the frames
        x = (7 * i) % (w - 10)
        f[4:12, x:x + 10] = rng.integers(0, 255, 3)  # traffic passing
        frames.append(f)
    return road, frames


def test_the_iterated_masked_median_removes_a_standing_object_that_the_plain_median_keeps():
    road, frames = road_and_frames()
    h, w = road.shape[:2]
    with FrameStack(len(frames), h, w, with_masks=True) as stack:
        for i, f in enumerate(frames):
            stack.put(i, f, np.zeros((h, w), bool))
        plain = temporal_median(stack, use_masks=False)
        refined = refine_with_foreground(stack, temporal_median(stack), iterations=2, busy_share=0.3)
        _, codes = stack.frame(0)
    block = (slice(20, 32), slice(30, 46))
    off = lambda image: np.abs(image.astype(int) - road.astype(int)).max(axis=-1)  # noqa: E731
    assert off(plain.image)[block].min() > 60  # the plain median keeps the vehicle
    assert off(refined.estimate.image)[block].max() <= 12  # the refined one shows the road under it
    assert refined.busy[block].all()
    assert (codes[block] & FOREGROUND).all()  # frame 0 shows the vehicle: foreground against the road (round 2)
    assert off(refined.estimate.image).mean() < 3.0  # and the rest of the road stays as it was


def test_foreground_options_are_validated():
    with pytest.raises(ValueError, match="foreground_iterations"):
        BackgroundConfig(foreground_iterations=-1)
    for share in (0.0, 1.5):
        with pytest.raises(ValueError, match="busy_share"):
            BackgroundConfig(busy_share=share)
    for args in (["--foreground-iterations", "-1"], ["--busy-share", "0"], ["--busy-share", "1.2"]):
        res = CliRunner().invoke(ssdg, ["extract-bg", ".", "out", *args])
        assert res.exit_code == 2 and args[0] in res.output, res.output
