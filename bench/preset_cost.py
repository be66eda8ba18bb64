"""What a training step of each preset costs: FLOPs by module group, and seconds per step.

For each preset (default: ``tiny`` and ``bench``, side by side, with the ratio; a preset
may be a variant ``PRESET@HxW/CELL``, e.g. ``bench@352x640/0.8``: the preset with another
network input and BEV cell size in metres, as ``bench/detector_overfit.py --image --cell``
trains it):

* FLOPs (``torch.utils.flop_counter.FlopCounterMode``: convolutions, matrix products and
  the other ops it counts; the scatter-add of the voxel pooling and element-wise ops are
  not counted) of the forward pass on one training image, by module group (backbone, FPN,
  HeightNet, BSM, BEV encoder, head), and of one whole training step (forward, loss,
  backward; the optimiser's update is element-wise and not counted). The counter's own
  formula for a convolution's backward ignores groups (a depthwise 3x3 convolution's
  backward comes out ``channels`` times too large: EfficientNet's are), so the backward is
  counted with :func:`conv_backward_flop` instead;
* seconds per training step: ``--steps`` steps of the training loop's own step function
  (:func:`sgv3d_det.train.loop._train_step`: pose augmentation, forward, loss, backward,
  clipping, AdamW) on the over-fit bar's synthetic frames, data loading included, after
  two warm-up steps; both presets in the same run, one after the other, so that they share
  the machine's load.

    OMP_NUM_THREADS=1 .venv/bin/python bench/preset_cost.py [--presets tiny bench bench@352x640/1.6] [--steps 20]
                                                              [--out bench_out/preset_cost]

Prints one table and writes ``OUT/preset_cost.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode, conv_flop_count

from detector_overfit import make_data, with_input_and_cells
from sgv3d_det.data.dataset import collate
from sgv3d_det.presets import PRESETS
from sgv3d_det.train.ddp import DistInfo
from sgv3d_det.train.loop import _build, _train_step

def conv_backward_flop(grad_out_shape, x_shape, w_shape, _bias, _stride, _padding, _dilation, transposed,
                       _output_padding, _groups, output_mask, out_shape=None, **kwargs) -> int:
    """FLOPs of ``aten.convolution_backward``: the gradient of the input and the one of the
    weights each cost the forward's FLOPs (the same products, regrouped), groups included
    (the weight's shape holds ``in_channels / groups``)."""
    forward = conv_flop_count(list(x_shape), list(w_shape), list(grad_out_shape), transposed)
    return forward * (int(bool(output_mask[0])) + int(bool(output_mask[1])))


#: The counter's formulas, with the backward of a convolution counted by :func:`conv_backward_flop`.
FORMULAS = {torch.ops.aten.convolution_backward: conv_backward_flop}

#: Module groups of the detector (attribute names of :class:`~sgv3d_det.model.detector.Detector`).
GROUPS = ("backbone", "fpn", "height_net", "bsm", "bev_encoder", "head")


def flops_by_group(counter: FlopCounterMode) -> dict[str, int]:
    """``{group: FLOPs}`` and ``"total"`` from a finished counter (module names ``Detector.<group>``)."""
    counts = counter.get_flop_counts()
    out = {g: int(sum(counts.get(f"Detector.{g}", {}).values())) for g in GROUPS}
    out["total"] = int(counter.get_total_flops())
    return out


def variant_config(spec: str):
    """The config of ``PRESET[@HxW][/CELL]``: a named preset, optionally with another input size
    (pixels, height x width) and BEV cell size (m).

    >>> c = variant_config("bench@352x640/0.8"); (c.image.height, c.image.width, c.bev.cell_m, c.preset)
    (352, 640, 0.8, 'bench')
    """
    spec, _, cell = spec.partition("/")
    name, _, size = spec.partition("@")
    if name not in PRESETS:
        raise SystemExit(f"unknown preset {name!r} in {spec!r} (known: {', '.join(sorted(PRESETS))})")
    return with_input_and_cells(PRESETS[name](), size or None, float(cell) if cell else None)


def measure(preset: str, shards: Path, steps: int) -> dict:
    """FLOPs of one forward and one training step, and seconds per training step, of ``preset``
    (a :func:`variant_config` spec)."""
    config = variant_config(preset)
    session = _build([shards], config, None, DistInfo(), "cpu")
    dataset = session.dataset
    batch = collate([dataset[0]])
    session.model.train()
    with FlopCounterMode(display=False, custom_mapping=FORMULAS) as forward:
        session.model(**session.model.training_inputs(batch))
    with FlopCounterMode(display=False, custom_mapping=FORMULAS) as step:
        _train_step(session, collate([dataset[0]]))
    for n in range(2):  # warm-up
        _train_step(session, collate([dataset[n % len(dataset)]]))
    start = time.perf_counter()
    for n in range(steps):
        _train_step(session, collate([dataset[n % len(dataset)]]))
    seconds = (time.perf_counter() - start) / steps
    return {"preset": preset, "input": [config.image.height, config.image.width], "bev_cells": list(config.bev.shape),
            "parameters": sum(p.numel() for p in session.model.parameters()),
            "forward_flops": flops_by_group(forward), "train_step_flops": int(step.get_total_flops()),
            "seconds_per_step": round(seconds, 3), "timed_steps": steps}


def table(results: list[dict]) -> str:
    """Side-by-side GFLOP table with the ratio of the first preset to each other one."""
    first = results[0]
    width = max(10, *(len(r["preset"]) + 1 for r in results))
    head = f"{'':<22}" + "".join(f"{r['preset']:>{width}}" for r in results) + \
        "".join(f"{'/ ' + r['preset']:>{width + 2}}" for r in results[1:])
    lines = [f"(ratios: {first['preset']} / each)", head]

    def row(name, values, spec=".3f"):
        ratios = "".join(f"{values[0] / v:{width + 2}.2f}" if v else f"{'-':>{width + 2}}" for v in values[1:])
        lines.append(f"{name:<22}" + "".join(format(v, f"{width}{spec}") for v in values) + ratios)

    for g in (*GROUPS, "total"):
        row(f"forward {g} GFLOP", [r["forward_flops"][g] / 1e9 for r in results])
    row("train step GFLOP", [r["train_step_flops"] / 1e9 for r in results])
    row("s per train step", [r["seconds_per_step"] for r in results])
    row("parameters (M)", [r["parameters"] / 1e6 for r in results])
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presets", nargs="+", default=["tiny", "bench"],
                        help="presets or variants PRESET@HxW/CELL (see the module docstring)")
    parser.add_argument("--steps", type=int, default=20, help="timed training steps per preset")
    parser.add_argument("--out", type=Path, default=Path("bench_out/preset_cost"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    shards = make_data("synth", args.out, 16)
    results = [measure(p, shards, args.steps) for p in args.presets]
    print(table(results))
    threads = os.environ.get("OMP_NUM_THREADS", "unset")
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread(s) (OMP_NUM_THREADS={threads}), "
          f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}, load average "
          f"{os.getloadavg()[0]:.1f} at the end")
    (args.out / "preset_cost.json").write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
