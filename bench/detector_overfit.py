"""Does a preset (default ``tiny``; ``--preset``) really learn? Train on 16 synthetic frames, predict them, score Car BEV AP.

Data (``--data synth``, the over-fit bar): ``ssdg synth W --scenes 1 --heldout-scenes 0
--frames 16 --size 640x360``, ``ssdg import W L --split train``, ``ssdg segment L M
--segmenter hull``; the run is then scored by ``sgv3d predict`` + ``sgv3d eval`` (Car BEV
AP|R40 moderate, IoU 0.5, DAIR-V2X-I protocol) next to the own matcher below. ``--data
fixtures`` uses the detector tests' own renderer (``tests/det/fixtures.py``). Variants:
``--seg-loss``, ``--no-pose-aug``, ``--no-bsm``, ``--bsm-rule``, ``--regression-radius``,
``--height-bins``. Besides AP, the summary says where AP is lost: for each scored ground
truth, the nearest Car detection's centre distance and BEV IoU. Own matcher: KITTI-style AP|R40 for Car
(car, van, truck, bus) with BEV rotated IoU >= 0.5 (OpenCV's rotated-rectangle
intersection), greedy matching by score; ground truth counts when it is inside the BEV
grid and "moderate" (2D height >= 25 px, occlusion <= 1, truncation <= 0.3), other
ground truth is "don't care" (detections matched to it are ignored). ``--checkpoint``
scores an existing run without training.

    OMP_NUM_THREADS=1 .venv/bin/python bench/detector_overfit.py --data synth --epochs 60 --out bench_out/overfit
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sgv3d_det.data.shards import ShardReader  # noqa: E402
from sgv3d_det.model.detector import Detector  # noqa: E402
from sgv3d_det.predict import predict_shards  # noqa: E402
from sgv3d_det.config import without_pose_augment  # noqa: E402
from sgv3d_det.presets import PRESETS  # noqa: E402
from sgv3d_det.train.checkpoint import last_checkpoint, read_checkpoint, stored_config  # noqa: E402
from sgv3d_det.train.loop import train  # noqa: E402

CAR = {"car", "van", "truck", "bus"}


def bev_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Rotated BEV IoU of two boxes (7,) in G."""
    ra = ((a[0], a[1]), (a[3], a[4]), float(np.degrees(a[6])))
    rb = ((b[0], b[1]), (b[3], b[4]), float(np.degrees(b[6])))
    kind, pts = cv2.rotatedRectangleIntersection(ra, rb)
    if kind == cv2.INTERSECT_NONE or pts is None:
        return 0.0
    inter = cv2.contourArea(cv2.convexHull(pts))
    return float(inter / (a[3] * a[4] + b[3] * b[4] - inter))


def average_precision_r40(scored: list[tuple[float, bool]], num_gt: int) -> float:
    """AP with 40 recall points from (score, is_true_positive) pairs."""
    if num_gt == 0:
        return float("nan")
    scored = sorted(scored, key=lambda s: -s[0])
    tp = np.cumsum([t for _, t in scored])
    fp = np.cumsum([not t for _, t in scored])
    recall = tp / num_gt
    precision = tp / np.maximum(tp + fp, 1)
    ap = 0.0
    for r in np.linspace(1 / 40, 1, 40):
        ok = precision[recall >= r - 1e-9]
        ap += ok.max() if len(ok) else 0.0
    return 100 * ap / 40


def scored_truth(gt_boxes: np.ndarray, gt_cats: list[str], moderate: np.ndarray, grid) -> np.ndarray:
    """(N,) bool: the ground truth AP counts: Car, "moderate", centre inside the BEV grid."""
    in_grid = (gt_boxes[:, 0] >= grid.x_min_m) & (gt_boxes[:, 0] < grid.x_max_m) & \
              (gt_boxes[:, 1] >= grid.y_min_m) & (gt_boxes[:, 1] < grid.y_max_m)
    return np.array([c in CAR for c in gt_cats], bool) & in_grid & moderate


def score_car_bev(samples, gt_by_id, grid, iou_thr=0.5):
    scored, num_gt = [], 0
    for s in samples:
        gt_boxes, gt_cats, moderate = gt_by_id[s.sample_id]
        care = scored_truth(gt_boxes, gt_cats, moderate, grid)
        num_gt += int(care.sum())
        used = np.zeros(len(gt_boxes), bool)
        pred = s.prediction
        for n in np.argsort(-pred.scores):
            if pred.categories[n] not in CAR:
                continue
            ious = [bev_iou(pred.boxes[n], g) if (c in CAR and not used[k]) else 0.0
                    for k, (g, c) in enumerate(zip(gt_boxes, gt_cats))]
            k = int(np.argmax(ious)) if ious else -1
            if k >= 0 and ious[k] >= iou_thr:
                used[k] = True
                if care[k]:
                    scored.append((float(pred.scores[n]), True))
            else:
                scored.append((float(pred.scores[n]), False))
    return average_precision_r40(scored, num_gt), num_gt


def localisation(samples, gt_by_id, grid) -> dict:
    """Where AP is lost: for every ground truth AP counts (:func:`scored_truth`), the nearest
    Car detection's BEV centre distance (m; infinite without one) and rotated BEV IoU."""
    dist, ious = [], []
    for s in samples:
        gt_boxes, gt_cats, moderate = gt_by_id[s.sample_id]
        cars = s.prediction.boxes[np.array([c in CAR for c in s.prediction.categories], bool)]
        for g in gt_boxes[scored_truth(gt_boxes, gt_cats, moderate, grid)]:
            d = np.hypot(cars[:, 0] - g[0], cars[:, 1] - g[1])
            nearest = int(d.argmin()) if len(d) else None
            dist.append(np.inf if nearest is None else float(d[nearest]))
            ious.append(0.0 if nearest is None else bev_iou(cars[nearest], g))
    dist, ious = np.array(dist), np.array(ious)
    return {"nearest_detection_iou_at_least_0.5": round(float((ious >= 0.5).mean()), 3),
            "nearest_detection_centre_error_m_median": round(float(np.median(dist)), 3),
            "nearest_detection_centre_error_m_p90": round(float(np.quantile(dist, 0.9)), 3)}


BIN = Path(sys.executable).parent


def make_data(kind: str, out: Path, frames: int) -> Path:
    if kind == "synth":
        world, labeled, masked = out / "synth", out / "labeled", out / "masked"
        if not (masked / "_manifest.json").is_file():
            for cmd in (["ssdg", "synth", world, "--scenes", "1", "--heldout-scenes", "0", "--frames", frames,
                         "--size", "640x360", "--overwrite"],
                        ["ssdg", "import", world, labeled, "--split", "train", "--overwrite", "--quiet"],
                        ["ssdg", "segment", labeled, masked, "--segmenter", "hull", "--overwrite", "--quiet"]):
                subprocess.run([str(BIN / cmd[0]), *map(str, cmd[1:])], check=True)
        return masked
    from tests.det.fixtures import synthetic_shards
    return synthetic_shards(out / "fixture_shards", n_images=frames, size=(640, 360), n_objects=4, seed=1,
                            categories=("car", "car", "van", "truck"))


def sgv3d_eval(checkpoint: Path, shards: list[Path], out: Path) -> dict:
    """Car BEV / 3D AP|R40 moderate (loose thresholds) from ``sgv3d predict`` + ``sgv3d eval``."""
    if len(shards) != 1:
        return {}
    pred, result = out / "pred", out / "eval.json"
    subprocess.run([str(BIN / "sgv3d"), "predict", str(checkpoint), str(shards[0]), str(pred), "--overwrite",
                    "--quiet"], check=True)
    subprocess.run([str(BIN / "sgv3d"), "eval", "--gt", str(shards[0]), "--pred", str(pred), "--out", str(result),
                    "--overwrite"],
                   check=True, stdout=subprocess.DEVNULL)
    scores = json.loads(result.read_text())
    return {f"sgv3d_eval_car_{m.lower()}_moderate": round(float(scores[m]["Car"]["loose"]["moderate"]), 2)
            for m in ("APBEV", "AP3D") if m in scores}


def with_input_and_cells(cfg, image: str | None, cell_m: float | None):
    """``cfg`` with the network input ``image`` (``"HxW"`` pixels) and the BEV cell size ``cell_m``
    (metres, same range) where given."""
    if image:
        height, width = (int(v) for v in image.lower().split("x"))
        cfg = replace(cfg, image=replace(cfg.image, height=height, width=width))
    if cell_m is not None:
        cfg = replace(cfg, bev=replace(cfg.bev, cell_m=cell_m))
    return cfg


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="bench_out/overfit")
    ap.add_argument("--shards", nargs="*", help="train/score on these shard sets instead of generating data")
    ap.add_argument("--data", choices=["fixtures", "synth"], default="fixtures")
    ap.add_argument("--preset", default="tiny", choices=sorted(PRESETS), help="detector preset (default: tiny)")
    ap.add_argument("--image", help="network input HEIGHTxWIDTH instead of the preset's (multiples of 32)")
    ap.add_argument("--cell", type=float, help="BEV cell size in metres instead of the preset's (same range)")
    ap.add_argument("--frames", type=int, default=16)
    ap.add_argument("--epochs", type=int, default=60)
    ap.add_argument("--seed", type=int, default=0, help="training seed (initialisation, data order, augmentation)")
    ap.add_argument("--no-bsm", action="store_true")
    ap.add_argument("--seg-loss", choices=["cross_entropy", "focal"], help="default: the preset's")
    ap.add_argument("--seg-weight", type=float, help="segmentation loss weight (default: the preset's)")
    ap.add_argument("--seg-scales", type=int, choices=[1, 2], help="default: the preset's")
    ap.add_argument("--no-pose-aug", action="store_true", help="switch the camera-pose/brightness augmentation off")
    ap.add_argument("--bsm-rule", choices=["predicted", "teacher_forced"], help="default: the preset's (predicted)")
    ap.add_argument("--regression-radius", type=int, help="cells around the centre with regression targets "
                    "(default: the preset's)")
    ap.add_argument("--min-radius", type=int, help="smallest heatmap Gaussian radius in cells (default: the preset's)")
    ap.add_argument("--height-bins", type=int, help="number of height bins over the preset's range (default: the preset's)")
    ap.add_argument("--score-threshold", type=float, default=0.1)
    ap.add_argument("--checkpoint", help="score this checkpoint on --shards instead of training")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    shards = [Path(s) for s in args.shards] if args.shards else [make_data(args.data, out, args.frames)]
    cfg = PRESETS[args.preset]()
    bsm = {k: v for k, v in dict(seg_loss=args.seg_loss, seg_loss_weight=args.seg_weight,
                                 seg_scales=args.seg_scales, rule=args.bsm_rule).items() if v is not None}
    cfg = replace(cfg, train=replace(cfg.train, epochs=args.epochs, seed=args.seed), bsm=replace(cfg.bsm, enabled=not args.no_bsm, **bsm))
    if args.no_pose_aug:
        cfg = without_pose_augment(cfg)
    cfg = with_input_and_cells(cfg, args.image, args.cell)
    if args.height_bins is not None:
        cfg = replace(cfg, height_bins=replace(cfg.height_bins, num=args.height_bins))
    if args.regression_radius is not None:
        cfg = replace(cfg, head=replace(cfg.head, regression_radius=args.regression_radius))
    if args.min_radius is not None:
        cfg = replace(cfg, head=replace(cfg.head, min_radius=args.min_radius))
    t0 = time.perf_counter()
    result = None if args.checkpoint else train(shards, out / "run", cfg, overwrite=True, progress=True)
    train_s = time.perf_counter() - t0
    checkpoint = args.checkpoint or last_checkpoint(out / "run")
    model = Detector.from_checkpoint(checkpoint)
    cfg = stored_config(read_checkpoint(checkpoint), checkpoint)  # what was scored (the run's or --checkpoint's)
    reader = ShardReader(shards)
    gt = {}
    for n in range(len(reader)):
        rec = reader.record(n)
        objs = rec["objects"] or []
        boxes = np.array([[o[k] for k in "x y z l w h yaw".split()] for o in objs], np.float64).reshape(-1, 7)
        moderate = np.array([o["box2d"][3] - o["box2d"][1] >= 25 and o["occluded"] <= 1 and o["truncated"] <= 0.3
                             for o in objs], bool)
        gt[rec["sample_id"]] = (boxes, [o["category"] for o in objs], moderate)
    t1 = time.perf_counter()
    samples = list(predict_shards(model, shards, score_threshold=args.score_threshold))
    predict_s = time.perf_counter() - t1
    ap_bev, num_gt = score_car_bev(samples, gt, cfg.bev)
    summary = {"car_bev_ap_r40_iou0.5": round(ap_bev, 2), "num_gt": num_gt, "images": len(samples),
               **localisation(samples, gt, cfg.bev),
               **sgv3d_eval(checkpoint, shards, out),
               "preset": cfg.preset, "bsm": cfg.bsm.enabled,
               "bsm_config": {k: getattr(cfg.bsm, k) for k in ("seg_loss", "seg_loss_weight", "seg_scales", "rule")},
               "pose_aug": cfg.augment.pose.p > 0, "regression_radius": cfg.head.regression_radius,
               "min_radius": cfg.head.min_radius,
               "height_bins": cfg.height_bins.num,
               "input": [cfg.image.height, cfg.image.width], "bev_cells": list(cfg.bev.shape), "seed": cfg.train.seed,
               "epochs": cfg.train.epochs, "steps": result and result.step, "train_seconds": round(train_s, 1),
               "train_images_per_second": result and round(result.images_per_second, 2),
               "predict_seconds_per_image": round(predict_s / max(1, len(samples)), 3),
               "shards": [str(s) for s in shards]}
    print(json.dumps(summary, indent=2))
    (out / "summary.json").write_text(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
