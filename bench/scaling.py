"""Scaling of one SSDG step over engines: 1 local worker vs 2 local workers vs Ray with 2 CPUs.

The step is ``ssdg rectify`` of a synthetic world's segmented frames into every camera
(own cameras included), the heaviest per-item step of the loop. Every engine runs the
same plan into its own output; the part files' SHA-256 (from the manifests) must agree,
else the benchmark fails. The engines take turns ``--repeat`` times (so a change of the
machine's load hits them alike); each one's best time is reported, with items per
second and the speed-up over one worker::

    OMP_NUM_THREADS=1 .venv/bin/python bench/scaling.py [--frames 24] [--size 960x540] [--items-per-part 8] [--repeat 3]
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from sgv3d_data.engines import ray_installed
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.pipeline.background import BackgroundConfig
from sgv3d_data.pipeline.background_step import extract_backgrounds
from sgv3d_data.pipeline.rectify import RectifyConfig
from sgv3d_data.pipeline.rectify_step import rectify_shards
from sgv3d_data.pipeline.segment_step import SegmentConfig, segment_shards
from sgv3d_data.readers import ImportConfig
from sgv3d_data.shards import MANIFEST_NAME
from sgv3d_data.synth import SynthConfig, generate


def prepare(root: Path, frames: int, width: int, height: int) -> tuple[Path, Path]:
    """A 2-scene world, imported, with backgrounds and hull masks: (masked frames, backgrounds)."""
    quiet = JobOptions(progress=False)
    generate(root / "world", SynthConfig(scenes=2, heldout_scenes=0, frames=frames, width=width, height=height))
    import_dataset(root / "world", root / "frames", ImportConfig(split="train"), quiet)
    extract_backgrounds(root / "frames", root / "bg", BackgroundConfig(), quiet)
    segment_shards(root / "frames", root / "masked", SegmentConfig(segmenter="hull").create(), quiet, root / "bg")
    return root / "masked", root / "bg"


def part_hashes(out: Path) -> list[tuple[str, str]]:
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    return [(f["path"], f["sha256"]) for f in manifest["files"]]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=24, help="frames per scene")
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--items-per-part", type=int, default=8)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    config = RectifyConfig(max_height_diff=10.0, include_own_camera=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        masked, bg = prepare(root, args.frames, width, height)
        runs = [("local, 1 worker", dict(workers=1)), ("local, 2 workers", dict(workers=2))]
        if ray_installed():
            import ray

            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
            runs.append(("ray, 2 CPUs", dict(engine="ray")))
        best, items, reference = {name: float("inf") for name, _ in runs}, 0, None
        for turn in range(args.repeat):
            for name, options in runs:
                out = root / f"{name.replace(' ', '').replace(',', '_')}-{turn}"
                start = time.perf_counter()
                result, _ = rectify_shards(masked, bg, out, config,
                                           JobOptions(progress=False, items_per_part=args.items_per_part, **options))
                best[name] = min(best[name], time.perf_counter() - start)
                items, hashes = result.items, part_hashes(out)
                reference = reference or hashes
                if hashes != reference:
                    raise SystemExit(f"{name}: part files differ from the first run's")
        results = [(name, items, best[name]) for name, _ in runs]
    load = os.getloadavg()
    print(f"ssdg rectify of {2 * args.frames} frames at {args.size} into 2 cameras "
          f"({items} items, {args.items_per_part} per part), best of {args.repeat}; load average {load[0]:.1f}")
    print(f"{'engine':<18}{'seconds':>9}{'items/s':>9}{'speed-up':>10}")
    for name, items, seconds in results:
        print(f"{name:<18}{seconds:9.2f}{items / seconds:9.2f}{results[0][2] / seconds:9.2f}x")
    print("every engine wrote the same part files (SHA-256 equal)")


if __name__ == "__main__":
    main()
