"""Detector latency per stage on this machine, peak memory, BSM overhead, voxel pooling, training speed.

Each (preset, size, bsm) runs in its own subprocess so that its peak RSS is its own.
Random weights (no pretrained files needed); a few iterations only.

    .venv/bin/python bench/detector_latency.py --json bench_out/latency.json
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sgv3d_det.config import EfficientNetLite0Backbone  # noqa: E402
from sgv3d_det.data.augment import resize_matrix  # noqa: E402
from sgv3d_det.model.build import build_detector  # noqa: E402
from sgv3d_det.model.height_net import camera_params  # noqa: E402
from sgv3d_det.model.voxel_pool import bev_indices, voxel_pool, voxel_pool_reference  # noqa: E402
from sgv3d_det.presets import PRESETS  # noqa: E402


def _camera(w, h):
    from tests.det.fixtures import camera
    K, T = camera(size=(w, h), focal=520.0 * w / 640)
    return torch.tensor(K).float()[None], torch.tensor(T).float()[None]


def _timed(fn, iters):
    fn()  # warm-up
    t = time.perf_counter()
    for _ in range(iters):
        out = fn()
    return (time.perf_counter() - t) / iters, out


def stage_latency(preset: str, h: int, w: int, bsm: bool, iters: int) -> dict:
    cfg = PRESETS[preset]()
    if isinstance(cfg.backbone, EfficientNetLite0Backbone):
        cfg = replace(cfg, backbone=EfficientNetLite0Backbone(pretrained=False))
    cfg = replace(cfg, image=replace(cfg.image, height=h, width=w), bsm=replace(cfg.bsm, enabled=bsm))
    model = build_detector(config=cfg).eval()
    if model.bsm is not None:
        model.bsm.count_supervised_step()  # as after training with masks
    K, T = _camera(w, h)
    A = torch.tensor(resize_matrix((h, w), (h, w))).float()[None]
    image = torch.rand(1, 3, h, w)
    res = {"preset": preset, "input": f"{h}x{w}", "bsm": bsm}
    with torch.no_grad():
        res["backbone_fpn_s"], feats = _timed(
            lambda: model.fpn(*model.backbone((image - model.pixel_mean) / model.pixel_std)), iters)
        cam = camera_params(A @ K, T, (h, w))

        def heights_bsm():
            hl, ctx = model.height_net(feats, cam)
            return hl, (model.bsm(ctx).features if model.bsm is not None else ctx)

        res["heightnet_bsm_s"], (hl, ctx) = _timed(heights_bsm, iters)
        prob = hl.softmax(1)
        model.voxel_pool._cache.clear()
        res["geometry_recompute_s"], index = _timed(lambda: model.voxel_pool.indices(
            model.lift, ctx.shape[-2:], K, T, A, use_cache=False), iters)
        res["geometry_cached_s"], _ = _timed(lambda: model.voxel_pool.indices(
            model.lift, ctx.shape[-2:], K, T, A, use_cache=True), iters)
        res["voxel_pool_s"], bev = _timed(lambda: model.voxel_pool(prob, ctx, index), iters)
        res["bev_encoder_head_s"], out = _timed(lambda: model.head(model.bev_encoder(bev)), iters)
        res["decode_s"], _ = _timed(lambda: model.head.decode(out), iters)
        res["end_to_end_s"], _ = _timed(lambda: model.decode(model(image, K, T, A)), iters)
    res["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return res


def voxel_pool_ratios() -> dict:
    """Cached vs recomputed geometry vs the Python-loop reference on a small map."""
    cfg = PRESETS["tiny"]()
    model = build_detector(config=replace(cfg, backbone=EfficientNetLite0Backbone(pretrained=False))).eval()
    h, w = 160, 288
    K, T = _camera(w, h)
    A = torch.eye(3)[None]
    fhw = (h // 16, w // 16)
    prob = torch.rand(1, cfg.height_bins.num, *fhw).softmax(1)
    ctx = torch.randn(1, cfg.context_channels, *fhw)
    recompute, _ = _timed(lambda: voxel_pool(prob, ctx, model.voxel_pool.indices(model.lift, fhw, K, T, A, False),
                                             cfg.bev), 20)
    cached, _ = _timed(lambda: voxel_pool(prob, ctx, model.voxel_pool.indices(model.lift, fhw, K, T, A, True),
                                          cfg.bev), 20)
    pts, valid = model.lift(fhw, K, T, A)
    t = time.perf_counter()
    voxel_pool_reference(prob, ctx, pts, valid, cfg.bev)
    naive = time.perf_counter() - t
    assert torch.allclose(voxel_pool(prob, ctx, bev_indices(pts, valid, cfg.bev), cfg.bev),
                          voxel_pool_reference(prob, ctx, pts, valid, cfg.bev), atol=1e-4)
    return {"map": f"{fhw[0]}x{fhw[1]}x{cfg.height_bins.num} points", "cached_s": cached, "recompute_s": recompute,
            "naive_loop_s": naive, "recompute_over_cached": recompute / cached, "naive_over_cached": naive / cached}


def train_speed(steps: int) -> dict:
    """Seconds per step (batch 2) of the tiny preset at its own input size, random data."""
    cfg = PRESETS["tiny"]()
    model = build_detector(config=cfg).train()
    h, w = cfg.image.height, cfg.image.width
    K, T = _camera(640, 360)
    A = torch.tensor(resize_matrix((360, 640), (h, w))).float()[None]
    b = cfg.train.batch_size
    batch = {"image": torch.rand(b, 3, h, w), "K": K.repeat(b, 1, 1), "cam_from_ground": T.repeat(b, 1, 1),
             "input_from_image": A.repeat(b, 1, 1), "semantic": torch.zeros(b, h, w, dtype=torch.long),
             "has_mask": torch.ones(b, dtype=torch.bool)}
    nx, ny = cfg.bev.shape
    batch.update(heatmap=torch.zeros(b, len(cfg.head.classes), nx, ny), index=torch.zeros(b, 128, dtype=torch.long),
                 mask=torch.zeros(b, 128), regression=torch.zeros(b, 128, 8))
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)

    def step():
        loss = model.loss(model(**model.training_inputs(batch)), batch)["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()

    sec, _ = _timed(step, steps)
    return {"preset": "tiny", "batch_size": b, "seconds_per_step": sec, "images_per_second": b / sec}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", nargs=4, metavar=("PRESET", "H", "W", "BSM"), help=argparse.SUPPRESS)
    ap.add_argument("--iters", type=int, default=2)
    ap.add_argument("--json", help="write all results here")
    args = ap.parse_args()
    torch.manual_seed(0)
    if args.one:
        p, h, w, bsm = args.one
        print(json.dumps(stage_latency(p, int(h), int(w), bsm == "1", args.iters)))
        return
    runs = []
    for preset in ("tiny", "r50"):
        for h, w in ((432, 768), (864, 1536)):
            for bsm in ("1", "0"):
                iters = 1 if (preset == "r50" and h == 864) else args.iters
                out = subprocess.run([sys.executable, __file__, "--one", preset, str(h), str(w), bsm,
                                      "--iters", str(iters)], capture_output=True, text=True, check=True)
                runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
                print(json.dumps(runs[-1]), flush=True)
    result = {"stages": runs, "voxel_pool": voxel_pool_ratios(), "train": train_speed(3),
              "machine": {"cpus": torch.get_num_threads(), "torch": torch.__version__}}
    print(json.dumps({k: result[k] for k in ("voxel_pool", "train")}, indent=2))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
