"""``sgv3d eval --gt GT --pred PRED``: KITTI-style AP of predictions against ground truth."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from sgv3d_cli.options import guarded
from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.evaluation import (
    FRAMES,
    PROTOCOLS,
    EvalInputError,
    evaluate,
    load_frames,
    read_frame_list,
    restrict_frames,
)
from sgv3d_data.evaluation.report import format_table


@click.command("eval")
@click.option("--gt", "gt_path", required=True, type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Ground truth: a shard set, a KITTI dir with label_2/, or a dir of label .txt files.")
@click.option("--pred", "pred_path", required=True, type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Predictions: a shard set or a dir of 16-column KITTI .txt files (one per frame).")
@click.option("--protocol", type=click.Choice(sorted(PROTOCOLS)), default="dair-v2x-i", show_default=True,
              help="Evaluation protocol (classes, IoU thresholds, difficulties).")
@click.option("--frame", "frame_kind", type=click.Choice(FRAMES), default="camera", show_default=True,
              help="camera: the reference's camera-frame IoU; ground: IoU in each frame's ground frame.")
@click.option("--split", "split_path", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Evaluate only the frames listed in this file (one id per line, e.g. ImageSets/val.txt) "
                   "[default: every frame].")
@click.option("--json", "json_mode", is_flag=True, help="Print the result as JSON.")
@click.option("--out", "out_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Also write the JSON result to this file (atomically) [default: none].")
@guarded()
def command(gt_path, pred_path, protocol, frame_kind, split_path, json_mode, out_path):
    """Score predictions PRED against ground truth GT (AP|R40, both IoU threshold sets).

    Frames without a prediction file count as frames without detections and are
    listed (exit 0). Malformed lines, NaN values or predictions for frames that are
    not in GT exit 1 with the file named; usage errors and an incomplete or damaged
    shard set exit 2.
    """
    if out_path is not None and not out_path.resolve().parent.is_dir():
        raise click.BadParameter(f"folder {out_path.parent} does not exist", param_hint="--out")
    try:
        gt = load_frames(gt_path, predictions=False)
        pred = load_frames(pred_path, predictions=True)
        if split_path is not None:
            gt, pred = restrict_frames(gt, pred, read_frame_list(split_path), split_source=str(split_path))
        result = evaluate(gt, pred, protocol=protocol, frame=frame_kind)
    except EvalInputError as err:
        click.echo(f"sgv3d eval: error: {err}", err=True)
        sys.exit(1)
    result["gt"], result["pred"] = str(gt_path), str(pred_path)
    result["split"] = None if split_path is None else str(split_path)
    text = json.dumps(result, indent=2, sort_keys=True)
    if out_path is not None:
        write_text_atomic(out_path, text + "\n")
    missing = result["missing_predictions"]
    if missing:
        shown = ", ".join(missing[:5]) + (", ..." if len(missing) > 5 else "")
        click.echo(f"sgv3d eval: warning: {len(missing)} frame(s) without predictions, counted as no "
                   f"detections: {shown}", err=True)
    click.echo(text if json_mode else format_table(result))
