"""extract-bg's temporal median vs ``np.median(np.stack(frames), axis=0)``: time and peak memory.

Each method runs in its own subprocess (so peak RSS is its own) on the same 200 full-HD
frames, generated deterministically frame by frame (a textured road, noise and moving
blocks). Prints seconds, peak RSS and the ratios side by side::

    nice .venv/bin/python bench/extract_bg_speed.py [--frames 200] [--size 1920x1080]

``--command`` instead writes the frames as a shard set of JPEG rows (with a few boxes
each, so the masked median runs) and times ``ssdg extract-bg`` on it, with the command's
peak RSS, without the foreground rounds (``--foreground-iterations 0``) and with them
(the default).
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np


_BASE: dict = {}
#: Runs argv[1:] and prints its peak RSS (KiB).
_CHILD_RSS = ("import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=True); "
              "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")


def make_frame(t: int, width: int, height: int) -> np.ndarray:
    """Frame ``t``: a fixed smooth texture + noise + three blocks moving across (uint8 RGB)."""
    if (width, height) not in _BASE:
        v, u = np.mgrid[0:height, 0:width].astype(np.float32)
        texture = np.stack([100 + 40 * np.sin(u / 37), 110 + 30 * np.cos(v / 23), 90 + 20 * np.sin((u + v) / 51)], -1)
        _BASE[width, height] = texture.astype(np.uint8)
    rng = np.random.default_rng(t)
    frame = _BASE[width, height] + rng.integers(0, 6, (height, width, 3), dtype=np.uint8)
    for k in range(3):
        x0 = int((t * (17 + 9 * k) + 300 * k) % width)
        y0 = int(height * (0.4 + 0.15 * k))
        frame[y0:y0 + height // 8, x0:x0 + width // 10] = (200 - 60 * k, 40 + 70 * k, 60)
    return frame


def run_ours(frames: int, width: int, height: int) -> dict:
    from sgv3d_data.pipeline.background import FrameStack, temporal_median

    t0 = time.perf_counter()
    with FrameStack(frames, height, width, with_masks=False) as stack:
        for t in range(frames):
            stack.put(t, make_frame(t, width, height))
        t1 = time.perf_counter()
        out = temporal_median(stack, use_masks=False).image
        t2 = time.perf_counter()
    return {"load_s": t1 - t0, "median_s": t2 - t1, "checksum": int(out.astype(np.int64).sum())}


def run_numpy(frames: int, width: int, height: int) -> dict:
    t0 = time.perf_counter()
    stack = np.stack([make_frame(t, width, height) for t in range(frames)])
    t1 = time.perf_counter()
    out = np.median(stack, axis=0)
    t2 = time.perf_counter()
    # np.median averages the two middle values of an even count; ours takes the lower one.
    return {"load_s": t1 - t0, "median_s": t2 - t1, "checksum": int(np.floor(out).astype(np.int64).sum())}


def run_command(frames: int, width: int, height: int) -> None:
    import tempfile
    from pathlib import Path

    from sgv3d_data.geometry.camera import Camera
    from sgv3d_data.geometry.ground import cam_from_ground_from_plane
    from sgv3d_data.geometry.projection import project_boxes
    from sgv3d_data.imageio import encode_rgb
    from sgv3d_data.sample import Objects, Sample
    from sgv3d_data.shards.manifest import build_manifest, write_manifest
    from sgv3d_data.shards.schema import part_file_name
    from sgv3d_data.shards.writer import write_part

    p = np.deg2rad(12.0)
    K = np.array([[1.1 * width, 0, width / 2], [0, 1.1 * width, height / 2], [0, 0, 1]])
    cam = Camera(K, cam_from_ground_from_plane([0, -np.cos(p), -np.sin(p), 6.0]), width, height)
    with tempfile.TemporaryDirectory() as tmp:
        shards, records, rows = Path(tmp) / "frames", [], []
        shards.mkdir()
        for t in range(frames):
            boxes = np.array([[15 + (t % 30), -3 + 3 * k, 0.75, 4.2, 1.8, 1.5, 0.0] for k in range(3)])
            proj = project_boxes(cam, boxes)
            objects = Objects(category=["car"] * 3, source_category=["Car"] * 3, boxes=boxes, score=np.ones(3),
                              box2d=proj.box2d, truncated=proj.truncation, occluded=np.zeros(3))
            rows.append(Sample(f"f{t:05d}", "cam", "labeled", encode_rgb(make_frame(t, width, height), "jpeg"), "jpeg",
                               width, height, K, cam.cam_from_ground, objects))
            if len(rows) == 64 or t == frames - 1:
                records.append(write_part(shards / part_file_name(0, len(records)), rows, "bench"))
                rows = []
        write_manifest(shards, build_manifest(records, command="bench", arguments={}, rejected=0))
        ssdg = Path(sys.executable).with_name("ssdg")
        for name, flags in (("--foreground-iterations 0", ["--foreground-iterations", "0"]), ("default", [])):
            t0 = time.perf_counter()
            # a child of its own per run, so each peak RSS is that run's
            res = subprocess.run([sys.executable, "-c", _CHILD_RSS, str(ssdg), "extract-bg", str(shards),
                                  str(Path(tmp) / f"bg-{len(flags)}"), "--max-frames", str(frames), "--quiet", *flags],
                                 check=True, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            rss = int(res.stdout.split()[-1]) / 1024
            print(f"ssdg extract-bg --mask-objects ({name}) on {frames} JPEG frames {width}x{height}: {wall:.1f} s wall, "
                  f"peak RSS {rss:.0f} MB")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--size", default="1920x1080")
    parser.add_argument("--worker", choices=["ours", "numpy"], help=argparse.SUPPRESS)
    parser.add_argument("--command", action="store_true", help="time `ssdg extract-bg` on a shard set instead")
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    if args.command:
        run_command(args.frames, width, height)
        return
    if args.worker:
        result = (run_ours if args.worker == "ours" else run_numpy)(args.frames, width, height)
        result["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps(result))
        return
    results = {}
    for worker in ("ours", "numpy"):
        cmd = [sys.executable, __file__, "--worker", worker, "--frames", str(args.frames), "--size", args.size]
        results[worker] = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    ours, ref = results["ours"], results["numpy"]
    print(f"{args.frames} frames {width}x{height}")
    print(f"{'':28s}{'ours':>12s}{'np.median':>12s}{'ratio':>10s}")
    print(f"{'median (s)':28s}{ours['median_s']:12.2f}{ref['median_s']:12.2f}{ref['median_s'] / ours['median_s']:9.2f}x")
    total = lambda r: r["load_s"] + r["median_s"]  # noqa: E731
    print(f"{'load + median (s)':28s}{total(ours):12.2f}{total(ref):12.2f}{total(ref) / total(ours):9.2f}x")
    print(f"{'peak RSS (MB)':28s}{ours['peak_rss_mb']:12.0f}{ref['peak_rss_mb']:12.0f}"
          f"{ours['peak_rss_mb'] / ref['peak_rss_mb']:9.3f}")
    print(f"checksums (lower median vs floor of mean-of-middle): {ours['checksum']} / {ref['checksum']}")


if __name__ == "__main__":
    main()
