"""``sgv3d predict CHECKPOINT SHARDS OUT``: detect objects, write KITTI labels or a shard set."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import click
import cv2
import numpy as np

from sgv3d_cli.options import device_option, guarded, json_option, overwrite_option, quiet_option, report
from sgv3d_data.atomic import temp_dir_for, write_text_atomic
from sgv3d_data.categories import EVAL_CLASS
from sgv3d_data.geometry.camera import Camera
from sgv3d_data.geometry.kitti_label import format_kitti_line, kitti_from_ground_boxes
from sgv3d_data.geometry.projection import project_boxes
from sgv3d_data.output_guard import OWNER_MARKERS, check_removable
from sgv3d_data.sample import Objects
from sgv3d_data.shards import ShardSet, part_file_name
from sgv3d_data.shards.manifest import build_manifest, write_manifest
from sgv3d_data.shards.writer import write_part
from sgv3d_det.data.shards import ShardSetError
from sgv3d_det.draw import draw, draw_bev
from sgv3d_det.model.detector import Detector
from sgv3d_det.model.lift import CalibrationError
from sgv3d_det.predict import predict_shards
from sgv3d_det.train.checkpoint import CheckpointError

_ROWS_PER_PART = 256


def kitti_lines(pred, K, cam_from_ground, width, height, fine_classes: bool) -> list[str]:
    """Rope3D/KITTI label lines (16 columns, with score) of one image's prediction."""
    if len(pred.boxes) == 0:
        return []
    proj = project_boxes(Camera(K, cam_from_ground, width, height), pred.boxes)
    hwl_xyz_ry = kitti_from_ground_boxes(pred.boxes, cam_from_ground)
    lines = []
    for n, cat in enumerate(pred.categories):
        box2d = proj.box2d[n] if proj.visible[n] else np.zeros(4)
        name = cat if fine_classes else EVAL_CLASS.get(cat, cat)
        lines.append(format_kitti_line(name, float(proj.truncation[n]), 0, box2d, hwl_xyz_ry[n], float(pred.scores[n])))
    return lines


def predicted_objects(pred, camera: Camera) -> Objects:
    proj = project_boxes(camera, pred.boxes)
    return Objects(category=pred.categories, source_category=pred.categories, boxes=pred.boxes, score=pred.scores,
                   box2d=np.nan_to_num(proj.box2d), truncated=proj.truncation, occluded=np.zeros(len(pred.boxes)))


def _write_viz(out: Path, sample, model) -> None:
    p = sample.prediction
    img = draw(sample.image, p.boxes, sample.K, sample.cam_from_ground, labels=p.categories, scores=p.scores)
    cv2.imwrite(str(out / f"{sample.sample_id}.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    bev = draw_bev(model.config.bev, [(p.boxes, (0, 255, 0))])
    cv2.imwrite(str(out / f"{sample.sample_id}_bev.png"), cv2.cvtColor(bev, cv2.COLOR_RGB2BGR))


@click.command("predict")
@click.argument("checkpoint", type=click.Path(exists=True, dir_okay=False))
@click.argument("shards", type=click.Path(exists=True, file_okay=False))
@click.argument("out", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["kitti", "shards"]), default="kitti", show_default=True,
              help="kitti: OUT/<sample_id>.txt with a score column; shards: a shard set of predicted rows.")
@click.option("--viz", is_flag=True, help="Also write OUT/viz/<id>.png (boxes on the image) and <id>_bev.png.")
@click.option("--score-threshold", type=click.FloatRange(0, 1), default=0.1, show_default=True,
              help="Keep boxes with a score above this.")
@click.option("--fine-classes", is_flag=True, help="KITTI types as canonical fine names (car, van, ...).")
@click.option("--batch-size", type=click.IntRange(min=1), default=4, show_default=True,
              help="Images per forward pass.")
@device_option
@overwrite_option
@quiet_option
@json_option
@guarded(out="out", inputs=("checkpoint", "shards"), input_errors=(ShardSetError, CheckpointError, CalibrationError))
def command(checkpoint, shards, out, fmt, viz, score_threshold, fine_classes, batch_size, device, overwrite, quiet,
            json_mode):
    """Predict 3D boxes for every row of SHARDS with CHECKPOINT into OUT."""
    out = Path(out)
    if out.exists() and not overwrite:
        raise click.UsageError(f"{out} exists; pass --overwrite to replace it")
    if out.exists():
        check_removable(out, OWNER_MARKERS)
    model = Detector.from_checkpoint(checkpoint, device=device)
    source = {s.sample_id: s for s in ShardSet(shards)} if fmt == "shards" else None
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_dir_for(out)
    try:
        write_text_atomic(tmp / "_job.json", json.dumps({"command": "sgv3d predict", "format": fmt}) + "\n")
        if viz:
            (tmp / "viz").mkdir()
        count, boxes, samples = 0, 0, []
        for sample in predict_shards(model, [shards], score_threshold, batch_size):
            pred = sample.prediction
            h, w = sample.image.shape[:2]
            if fmt == "kitti":
                lines = kitti_lines(pred, sample.K, sample.cam_from_ground, w, h, fine_classes)
                (tmp / f"{sample.sample_id}.txt").write_text("".join(line + "\n" for line in lines))
            else:
                src = source[sample.sample_id]
                samples.append(src.with_changes(objects=predicted_objects(pred, src.camera), provenance={
                    "command": "sgv3d predict", "checkpoint": str(checkpoint), "parents": [src.sample_id],
                    "score_threshold": score_threshold}))
            if viz:
                _write_viz(tmp / "viz", sample, model)
            count, boxes = count + 1, boxes + len(pred.boxes)
        if fmt == "shards":
            records = [write_part(tmp / part_file_name(0, n // _ROWS_PER_PART), samples[n:n + _ROWS_PER_PART],
                                  "sgv3d predict") for n in range(0, len(samples), _ROWS_PER_PART)]
            write_manifest(tmp, build_manifest(records, command="sgv3d predict", rejected=0, arguments={
                "checkpoint": str(checkpoint), "shards": str(shards), "score_threshold": score_threshold}))
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    summary = {"command": "sgv3d predict", "rows": count, "items": count, "boxes": boxes, "out": str(out),
               "format": fmt, "extra": f"{boxes} boxes"}
    report(summary, 0, json_mode)


