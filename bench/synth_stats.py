"""What the synthetic world holds: the label statistics quoted in docs/synthetic_world.md.

Reads a world written by ``ssdg synth`` (its KITTI label files and ``camera_ids.json``)
and prints: labels in all; labelled road users per frame (mean per scene, and the
smallest and largest frame); class shares; distance from the camera (horizontal, of each
box's bottom centre: ``sqrt(x^2 + z^2)`` in the camera frame) at the 5th / 50th / 95th
percentile and the share within 10-80 m; occlusion levels; the share truncated by the
image border.

    .venv/bin/python bench/synth_stats.py [WORLD]   # without WORLD: renders the default world first
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from sgv3d_data.synth import SynthConfig, generate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("world", type=Path, nargs="?", help="A folder written by ssdg synth [default: render "
                                                            "the default world, as `ssdg synth OUT`].")
    world = parser.parse_args().world
    if world is None:
        work = Path(tempfile.mkdtemp(prefix="sgv3d-bench-stats-"))
        try:
            generate(work / "world", SynthConfig())
            report(work / "world")
        finally:
            shutil.rmtree(work)
    else:
        report(world)


def report(world: Path) -> None:
    """Print the statistics of the world in ``world``."""
    scene_of = json.loads((world / "camera_ids.json").read_text())
    per_frame, per_scene = {}, defaultdict(list)
    classes, occlusion = Counter(), Counter()
    distances, truncated = [], []
    for path in sorted((world / "training" / "label_2").glob("*.txt")):
        lines = [line.split() for line in path.read_text().splitlines() if line.strip()]
        per_frame[path.stem] = len(lines)
        per_scene[scene_of[path.stem]].append(len(lines))
        for f in lines:
            classes[f[0]] += 1
            occlusion[int(f[2])] += 1
            truncated.append(float(f[1]) > 0)
            distances.append(float(np.hypot(float(f[11]), float(f[13]))))
    total = sum(per_frame.values())
    means = {scene: float(np.mean(counts)) for scene, counts in sorted(per_scene.items())}
    d = np.array(distances)
    print(f"{world}: {len(per_frame)} frames, {total:,} labels")
    print("road users per frame, mean per scene: " + ", ".join(f"{s} {m:.1f}" for s, m in means.items())
          + f"; per frame {min(per_frame.values())}-{max(per_frame.values())}")
    print("classes: " + ", ".join(f"{c} {100 * n / total:.0f} %" for c, n in classes.most_common()))
    p5, p50, p95 = np.percentile(d, [5, 50, 95])
    print(f"distance: {p5:.0f} / {p50:.0f} / {p95:.0f} m (5th / 50th / 95th percentile), "
          f"{100 * np.mean((d >= 10) & (d <= 80)):.0f} % within 10-80 m")
    print("occlusion 0 / 1 / 2: " + " / ".join(f"{100 * occlusion[k] / total:.0f}" for k in (0, 1, 2))
          + f" %; truncated by the image border: {100 * np.mean(truncated):.0f} %")


if __name__ == "__main__":
    main()
