"""Is the paper setting ready for a GPU? Train r50 at 864x1536 for 30 steps, predict, report.

Builds synthetic shards (the detector tests' renderer, ``tests/det/fixtures.py``), trains
with the library's own loop (bfloat16 autocast on CUDA, camera-pose augmentation on the
device), predicts the shards, and prints one JSON object: training and prediction
images/s, peak memory (CUDA: ``torch.cuda.max_memory_allocated``; CPU: the process's peak
RSS), the total loss of every step, and whether the losses are finite and falling (mean
of the last five steps below the mean of the first five). Exit 1 when they are not.

Without ``--backbone-weights`` the ResNet trains from scratch (a speed and memory check,
not an accuracy one). The command for a GPU machine:

    OMP_NUM_THREADS=4 .venv/bin/python bench/gpu_check.py --out bench_out/gpu_check

and at a size a CPU runs in seconds (what the test does):

    .venv/bin/python bench/gpu_check.py --preset tiny --size 96x160 --steps 4 --batch-size 1
"""
from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sgv3d_det.model.detector import Detector  # noqa: E402
from sgv3d_det.model.pretrained import from_scratch, with_backbone_weights  # noqa: E402
from sgv3d_det.predict import predict_shards  # noqa: E402
from sgv3d_det.presets import PRESETS  # noqa: E402
from sgv3d_det.train.checkpoint import last_checkpoint  # noqa: E402
from sgv3d_det.train.loop import train  # noqa: E402
from tests.det.fixtures import synthetic_shards  # noqa: E402

STEPS_PER_EPOCH = 10


def peak_memory_mb(device: torch.device) -> float:
    if device.type == "cuda":
        return torch.cuda.max_memory_allocated(device) / 2 ** 20
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def run(out: Path, preset: str, size: tuple[int, int], steps: int, batch_size: int | None, device: str | None,
        backbone_weights: str | None) -> dict:
    """Train ``steps`` steps and predict; returns the report (see the module docstring)."""
    dev = torch.device(device or ("cuda" if torch.cuda.is_available() else "cpu"))
    cfg = PRESETS[preset]()
    cfg = with_backbone_weights(cfg, backbone_weights) if backbone_weights else from_scratch(cfg)
    batch = batch_size or (cfg.train.batch_size if dev.type == "cuda" else 1)
    per_epoch = min(STEPS_PER_EPOCH, steps)
    epochs = math.ceil(steps / per_epoch)
    cfg = replace(cfg, image=replace(cfg.image, height=size[0], width=size[1]),
                  train=replace(cfg.train, batch_size=batch, epochs=epochs, mixed_precision=True))
    shards = synthetic_shards(out / "shards", n_images=batch * per_epoch, size=(size[1], size[0]), n_objects=4,
                              seed=0, categories=("car", "van", "truck", "pedestrian"))
    if dev.type == "cuda":
        torch.cuda.reset_peak_memory_stats(dev)
    result = train([shards], out / "run", cfg, overwrite=True, progress=False, device=str(dev))
    records = [json.loads(x) for x in (out / "run" / "metrics.jsonl").read_text().splitlines()]
    losses = [r["loss_total"] for r in records if r["type"] == "step"][:steps]
    model = Detector.from_checkpoint(last_checkpoint(out / "run"), device=dev)
    t0 = time.perf_counter()
    predicted = sum(1 for _ in predict_shards(model, [shards], batch_size=batch))
    if dev.type == "cuda":
        torch.cuda.synchronize(dev)
    predict_s = time.perf_counter() - t0
    k = min(5, len(losses) // 2)
    finite = all(math.isfinite(v) for v in losses)
    falling = k > 0 and sum(losses[-k:]) / k < sum(losses[:k]) / k
    return {"device": torch.cuda.get_device_name(dev) if dev.type == "cuda" else "cpu", "preset": preset,
            "input": f"{size[0]}x{size[1]}", "batch_size": batch, "steps": len(losses),
            "autocast_bf16": dev.type == "cuda", "pretrained_backbone": bool(backbone_weights),
            "train_images_per_second": round(result.images_per_second, 3),
            "predict_images_per_second": round(predicted / predict_s, 3),
            "peak_memory_mb": round(peak_memory_mb(dev), 1), "losses": [round(v, 4) for v in losses],
            "losses_finite": finite, "losses_falling": falling}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_out/gpu_check")
    ap.add_argument("--preset", default="r50", choices=sorted(PRESETS))
    ap.add_argument("--size", default="864x1536", help="network input HxW")
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--batch-size", type=int, help="default: the preset's on CUDA (r50: 8), 1 on CPU")
    ap.add_argument("--device", help="default: CUDA when available, else CPU")
    ap.add_argument("--backbone-weights", help="torchvision ResNet .pth (default: from scratch)")
    args = ap.parse_args(argv)
    h, w = (int(v) for v in args.size.lower().split("x"))
    report = run(Path(args.out), args.preset, (h, w), args.steps, args.batch_size, args.device, args.backbone_weights)
    print(json.dumps(report, indent=2))
    return 0 if report["losses_finite"] and report["losses_falling"] else 1


if __name__ == "__main__":
    sys.exit(main())
