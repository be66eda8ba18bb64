"""Seconds per training step of one preset in PyTorch's default (contiguous) memory layout
against ``channels_last``, the two interleaved step by step in one process so that they
share the machine's load.

Two sessions of the training loop (:func:`sgv3d_det.train.loop._build`, the same seed and
frames: the over-fit bar's 16 synthetic frames), one of them with its model moved to
``torch.channels_last``; each step is the loop's own step function
(:func:`sgv3d_det.train.loop._train_step`: pose augmentation, forward, loss, backward,
clipping, AdamW), data loading outside the timed part. Prints the median seconds per step
of each after ``--warmup`` steps, and their ratio.

    OMP_NUM_THREADS=1 .venv/bin/python bench/train_step_layout.py [--preset tiny] [--steps 12] [--warmup 2]
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import torch

from detector_overfit import make_data
from sgv3d_det.data.dataset import collate
from sgv3d_det.presets import PRESETS
from sgv3d_det.train.ddp import DistInfo
from sgv3d_det.train.loop import _build, _train_step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="tiny", choices=sorted(PRESETS))
    parser.add_argument("--steps", type=int, default=12, help="timed steps per layout")
    parser.add_argument("--warmup", type=int, default=2, help="untimed steps per layout first")
    parser.add_argument("--out", type=Path, default=Path("bench_out/train_step_layout"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    shards = make_data("synth", args.out, 16)
    sessions = {}
    for layout in ("contiguous", "channels_last"):
        torch.manual_seed(0)
        sessions[layout] = _build([shards], PRESETS[args.preset](), None, DistInfo(), "cpu")
    sessions["channels_last"].model.to(memory_format=torch.channels_last)
    dataset = sessions["contiguous"].dataset
    seconds = {layout: [] for layout in sessions}
    for n in range(args.warmup + args.steps):
        for layout, session in sessions.items():
            batch = collate([dataset[n % len(dataset)]])
            start = time.perf_counter()
            _train_step(session, batch)
            if n >= args.warmup:
                seconds[layout].append(time.perf_counter() - start)
    median = {layout: statistics.median(v) for layout, v in seconds.items()}
    for layout, value in median.items():
        print(f"{layout:<14} {value:.3f} s per {args.preset} training step (median of {args.steps})")
    print(f"contiguous / channels_last: {median['contiguous'] / median['channels_last']:.2f}x; "
          f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
