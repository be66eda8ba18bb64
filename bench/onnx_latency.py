"""onnxruntime vs PyTorch CPU latency per image, side by side: tiny at its input size, r50 at 864x1536.

For each preset a child process builds a randomly initialised model (BSM on, as after
training with masks) and exports it with ``export_onnx`` (which checks itself against
PyTorch); then one child process per engine (so that each peak RSS is its own) times
``predict`` on a 1920x1080 frame (resize, network, decode; the network alone in
brackets) with one thread and with every core: the median of ``--iters`` runs after a
warm-up. The PyTorch model
caches the lift geometry per camera; the ONNX graph recomputes it every frame (its cost
is the ``geometry`` column: PyTorch's recompute time of the same lift).

    python bench/onnx_latency.py --json docs/results/onnx_latency.json [--presets r50]

With ``--presets``, the other presets' rows of an existing ``--json`` file are kept.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sgv3d_det.config import EfficientNetLite0Backbone, ImageSize  # noqa: E402
from sgv3d_det.export.onnx_export import export_onnx, random_camera  # noqa: E402
from sgv3d_det.model.build import build_detector  # noqa: E402
from sgv3d_det.model.detector import Detector  # noqa: E402
from sgv3d_det.predict import head_outputs, network_inputs  # noqa: E402
from sgv3d_det.presets import PRESETS  # noqa: E402

FRAME = ImageSize(height=1080, width=1920)
SIZES = {"tiny": None, "r50": ImageSize(height=864, width=1536)}  # None: the preset's own input size


def _model(preset: str):
    cfg = PRESETS[preset]()
    if isinstance(cfg.backbone, EfficientNetLite0Backbone):
        cfg = replace(cfg, backbone=EfficientNetLite0Backbone(pretrained=False))
    if SIZES[preset] is not None:
        cfg = replace(cfg, image=SIZES[preset])
    torch.manual_seed(0)
    model = build_detector(config=cfg).eval()
    model.bsm.count_supervised_step()  # as after training on masks: the mask gates the lift
    return model


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _timed(fn, iters: int) -> float:
    """Median seconds of ``iters`` calls after a warm-up (the median resists a shared machine's load)."""
    fn()
    times = []
    for _ in range(iters):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def run_export(preset: str, path: str) -> dict:
    model = _model(preset)
    report = export_onnx(model, path)
    return {"export_s": report.seconds, "onnx_mib": report.bytes / 2**20, "max_abs_diff": report.max_abs_diff,
            "input": report.image_size, "export_peak_rss_mb": _peak_rss_mb()}


def run_engine(preset: str, engine: str, path: str, iters: int) -> dict:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (FRAME.height, FRAME.width, 3), dtype=np.uint8)
    K, T = random_camera(rng, FRAME)
    res = {}
    model = _model(preset) if engine == "torch" else None
    for threads in sorted({1, os.cpu_count() or 1}):
        if engine == "torch":
            torch.set_num_threads(threads)
        else:
            torch.set_num_threads(1)  # decoding only
            model = None  # one session at a time
            model = Detector.from_onnx(path, threads=threads)
        inputs = network_inputs(model.input_hw, [image], [K], [T])
        res[f"predict_ms_{threads}t"] = 1e3 * _timed(lambda: model.predict(image, K, T), iters)
        res[f"network_ms_{threads}t"] = 1e3 * _timed(lambda: head_outputs(model, inputs), iters)
        if engine == "torch":
            inp = {k: torch.from_numpy(v) for k, v in inputs.items()}
            eye = torch.eye(3)[None]
            hw = (model.input_hw[0] // 16, model.input_hw[1] // 16)
            res[f"geometry_ms_{threads}t"] = 1e3 * _timed(lambda: model.voxel_pool.indices(
                model.lift, hw, inp["K"], inp["cam_from_ground"], eye, use_cache=False), iters)
    res["peak_rss_mb"] = _peak_rss_mb()
    return res


def _child(*args: str) -> dict:
    out = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rows: list[dict], threads: list[int]) -> str:
    head = ("| preset | input | threads | PyTorch ms (network) | onnxruntime ms (network) | PyTorch / onnxruntime "
            "| geometry ms (PyTorch recompute) | peak RSS MB PyTorch / onnxruntime |")
    lines = [head, "| " + " | ".join(["---"] * 8) + " |"]
    for r in rows:
        t, o = r["torch"], r["onnxruntime"]
        for n in threads:
            lines.append(f"| {r['preset']} | {r['input']} | {n} | {t[f'predict_ms_{n}t']:.0f} "
                         f"({t[f'network_ms_{n}t']:.0f}) | {o[f'predict_ms_{n}t']:.0f} ({o[f'network_ms_{n}t']:.0f}) "
                         f"| {t[f'predict_ms_{n}t'] / o[f'predict_ms_{n}t']:.2f} "
                         f"({t[f'network_ms_{n}t'] / o[f'network_ms_{n}t']:.2f}) | {t[f'geometry_ms_{n}t']:.1f} "
                         f"| {t['peak_rss_mb']:.0f} / {o['peak_rss_mb']:.0f} |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=list(SIZES), choices=list(SIZES))
    ap.add_argument("--iters", type=int, default=7, help="timed runs per setting (r50: 2)")
    ap.add_argument("--json", help="write the results here")
    ap.add_argument("--export", nargs=2, metavar=("PRESET", "PATH"), help=argparse.SUPPRESS)
    ap.add_argument("--engine", nargs=4, metavar=("PRESET", "ENGINE", "PATH", "ITERS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.export:
        print(json.dumps(run_export(*args.export)))
        return
    if args.engine:
        preset, engine, path, iters = args.engine
        print(json.dumps(run_engine(preset, engine, path, int(iters))))
        return
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for preset in args.presets:
            path = str(Path(tmp) / f"{preset}.onnx")
            row = {"preset": preset, **_child("--export", preset, path)}
            iters = 2 if preset == "r50" else args.iters
            for engine in ("torch", "onnxruntime"):
                row[engine] = _child("--engine", preset, engine, path, str(iters))
            rows.append(row)
            print(json.dumps(row), flush=True)
    machine = {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
               "load_average": os.getloadavg(), "torch": torch.__version__,
               "onnxruntime": __import__("onnxruntime").__version__}
    for row in rows:
        row["machine"] = machine
    if args.json and Path(args.json).exists():  # keep the rows of presets not run this time
        rows = [r for r in json.loads(Path(args.json).read_text())["rows"] if r["preset"] not in args.presets] + rows
    rows.sort(key=lambda r: list(SIZES).index(r["preset"]))
    print(table(rows, sorted({1, os.cpu_count() or 1})))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"frame": f"{FRAME.height}x{FRAME.width}", "rows": rows}, indent=2)
                                   + "\n")


if __name__ == "__main__":
    main()
