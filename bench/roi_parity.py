"""Does ``--roi-masks`` keep the boxes the official Rope3D ``roi_filter.py`` keeps?

On each mask image of a folder (the official ones: ``eval_tools/mask/`` of the Rope3D dataset
tools), random 2D boxes are judged twice: by ``roi.centres_on_mask`` (masks decoded with
OpenCV) and by the official rule as its code states it (PIL ``getpixel`` of the centre
``(int((xmin + xmax) / 2), int((ymin + ymax) / 2))``, dropped when outside the image or
``v < 200``, kept when exactly ``(255, 255, 255)``). Boxes whose centre lies left of the
image are counted apart (PIL wraps a negative index to the right edge; ``roi.py`` calls
them outside).

    .venv/bin/python bench/roi_parity.py --masks rope3d-dataset-tools/eval_tools/mask [--boxes 20000]

Without ``--masks`` it says so and exits 0 (``make bench`` has no masks to give it).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sgv3d_data.evaluation.roi import MIN_CENTRE_V, RoiMasks, centres_on_mask  # noqa: E402


def official_keep(image: Image.Image, boxes: np.ndarray) -> np.ndarray:
    """The official per-line rule, one box at a time, as ``roi_filter.py`` writes it."""
    keep = []
    for xmin, ymin, xmax, ymax in boxes:
        u, v = int((xmin + xmax) / 2), int((ymin + ymax) / 2)
        if u >= image.width or v >= image.height or v < MIN_CENTRE_V:
            keep.append(False)
        else:
            keep.append(image.getpixel((u, v)) == (255, 255, 255))
    return np.array(keep)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--masks", type=Path, help="folder of <fx>_*.jpg ROI masks")
    parser.add_argument("--boxes", type=int, default=20000, help="random boxes per mask")
    args = parser.parse_args(argv)
    if args.masks is None:
        print("skipped: give --masks DIR (the official Rope3D eval_tools/mask folder)")
        return 0
    masks = RoiMasks.from_folder(args.masks)
    rng = np.random.default_rng(0)
    total = kept = differ = left_differ = left = 0
    for fx, path in sorted(masks.by_fx.items()):
        image = Image.open(path)
        _, white = masks.mask_for(fx, str(path))
        height, width = white.shape
        x0, y0 = rng.uniform(-60, width, args.boxes), rng.uniform(0, height, args.boxes)
        boxes = np.column_stack([x0, y0, x0 + rng.uniform(1, 300, args.boxes), y0 + rng.uniform(1, 200, args.boxes)])
        ours, official = centres_on_mask(boxes, white), official_keep(image, boxes)
        left_of_image = np.trunc((boxes[:, 0] + boxes[:, 2]) / 2) < 0
        total += len(boxes)
        kept += int(official.sum())
        left += int(left_of_image.sum())
        differ += int((ours != official)[~left_of_image].sum())
        left_differ += int((ours != official)[left_of_image].sum())
    print(f"{len(masks.by_fx)} masks, {total} boxes: the official rule keeps {kept}")
    print(f"centre in or right of the image: {differ} disagreements of {total - left}")
    print(f"centre left of the image (PIL wraps): {left_differ} disagreements of {left}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
