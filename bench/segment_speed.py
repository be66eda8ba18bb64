"""Per-image time of each built-in segmenter on a synthetic-world frame (``sgv3d_data.synth``).

``sam`` is not timed here (segment-anything cannot be installed on this machine)::

    nice .venv/bin/python bench/segment_speed.py [--size 960x540] [--frames 3]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from sgv3d_data.pipeline.segment import segment_arrays
from sgv3d_data.pipeline.segmenters import create_segmenter
from sgv3d_data.sample import Objects
from sgv3d_data.synth import SceneRenderer, make_scene


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--frames", type=int, default=3)
    args = parser.parse_args()
    width, height = (int(v) for v in args.size.split("x"))
    scene = make_scene(0, domain="source", seed=0, width=width, height=height, frames=12)
    renderer = SceneRenderer(scene)
    frames = [renderer.render(t) for t in range(0, 12, 12 // args.frames)][: args.frames]
    background = renderer.background.image(scene.look)
    n_objects = [len(f.objects) for f in frames]
    print(f"{width}x{height}, {args.frames} frames, {np.mean(n_objects):.1f} objects per frame")
    for name in ("hull", "bgdiff", "grabcut"):
        segmenter = create_segmenter(name)
        t0 = time.perf_counter()
        for f in frames:
            objs = f.objects
            objects = Objects(category=[o.category for o in objs], source_category=[o.category for o in objs],
                              boxes=np.array([o.box for o in objs]).reshape(-1, 7), score=np.ones(len(objs)),
                              box2d=np.array([o.box2d for o in objs]).reshape(-1, 4),
                              truncated=np.zeros(len(objs)), occluded=np.zeros(len(objs)))
            segment_arrays(segmenter, f.image, objects, f.camera, background)
        per = (time.perf_counter() - t0) / len(frames)
        print(f"{name:8s} {per * 1000:8.1f} ms per image ({per * 1000 / max(np.mean(n_objects), 1):.1f} ms per object)")


if __name__ == "__main__":
    main()
