"""How fast is the bootstrap interval of AP, against evaluating every resample from scratch?

100 validation frames with ~10 ground-truth boxes and ~15 predictions each (random
roadside-like frames from ``tests/evaluation/synthetic.py``), DAIR-V2X-I protocol, one
interval (Car AP3D|R40, loose IoU, moderate), 1,000 frame resamples:

* ``bootstrap``: ``bootstrap.frame_counts`` once, then ``Resampling.samples`` (frames
  re-weighted, thresholds and precision recomputed for all resamples at once);
* baseline: the plain route, ``evaluate`` on each resample's frames (drawn frames
  duplicated), timed on ``--baseline-resamples`` resamples and extrapolated linearly.

Both give the same APs (checked here on the baseline's resamples). ``--all`` also times
every interval ``sgv3d eval --bootstrap`` computes (``confidence_intervals``).

    .venv/bin/python bench/bootstrap_speed.py [--frames 100] [--gt 10] [--pred 15] [--resamples 1000]
                                              [--baseline-resamples 20] [--all]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sgv3d_data.evaluation import evaluate  # noqa: E402
from sgv3d_data.evaluation.bootstrap import Resampling, confidence_intervals, frame_counts, interval  # noqa: E402
from sgv3d_data.evaluation.evaluate import prepare  # noqa: E402
from tests.evaluation.synthetic import random_frames  # noqa: E402


def resampled(frames: dict, ids: list, weights_row) -> dict:
    """The frames drawn ``weights_row[f]`` times each, as distinct frames ``<id>#<copy>``."""
    return {f"{fid}#{c}": dataclasses.replace(frames[fid], frame_id=f"{fid}#{c}")
            for fid, w in zip(ids, weights_row) for c in range(int(w)) if fid in frames}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--resamples", type=int, default=1000)
    parser.add_argument("--gt", type=int, default=10, help="ground-truth boxes per frame")
    parser.add_argument("--pred", type=int, default=15, help="predictions per frame")
    parser.add_argument("--baseline-resamples", type=int, default=20)
    parser.add_argument("--all", action="store_true", help="also time all intervals of sgv3d eval --bootstrap")
    args = parser.parse_args(argv)
    gt, pred = random_frames(args.frames, args.gt, args.pred, seed=2)
    ids = sorted(gt)

    prep = prepare(gt, pred)
    start = time.perf_counter()
    counts = frame_counts(prep, 0, 1, "AP3D", 0.5)
    resampling = Resampling.draw(len(ids), args.resamples, seed=0)
    _, samples = resampling.samples([counts])
    fast_s = time.perf_counter() - start

    start = time.perf_counter()
    plain = [evaluate(resampled(gt, ids, w), resampled(pred, ids, w))["AP3D"]["Car"]["loose"]["moderate"]
             for w in resampling.weights[:args.baseline_resamples]]
    plain_s = (time.perf_counter() - start) * args.resamples / args.baseline_resamples
    assert np.allclose(plain, samples[:args.baseline_resamples], atol=1e-9), "bootstrap differs from evaluate"

    lo, hi = interval(samples)
    print(f"{args.frames} frames, {args.resamples} resamples, Car AP3D loose moderate 95 % CI [{lo:.2f}, {hi:.2f}]")
    print(f"{'bootstrap (vectorised)':<34}{fast_s:9.2f} s")
    print(f"{'evaluate per resample (baseline)':<34}{plain_s:9.2f} s  (from {args.baseline_resamples} resamples)")
    print(f"{'ratio':<34}{plain_s / fast_s:9.0f} x faster")
    if args.all:
        start = time.perf_counter()
        confidence_intervals(prep, resampling)
        print(f"{'all intervals of --bootstrap':<34}{time.perf_counter() - start:9.2f} s")


if __name__ == "__main__":
    main()
