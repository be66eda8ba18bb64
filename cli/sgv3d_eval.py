"""``sgv3d eval --gt GT --pred PRED``: KITTI-style AP of predictions against ground truth."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from sgv3d_cli.options import guarded, overwrite_option, plural
from sgv3d_data.atomic import write_text_atomic
from sgv3d_data.output_guard import check_file_output
from sgv3d_data.evaluation import (
    FRAMES,
    PROTOCOLS,
    RULES,
    EvalInputError,
    EvalInputSetError,
    RoiMasks,
    evaluate_with_intervals,
    load_frames,
    read_frame_list,
    restrict_frames,
)
from sgv3d_data.evaluation.report import format_table


COMMAND = "sgv3d eval"


def result_document(result: dict, gt, pred, split=None) -> str:
    """The JSON text ``--out`` writes: ``result`` with its inputs and ``"command": "sgv3d eval"``,
    the stamp by which a later ``--overwrite`` recognises the file (:func:`is_eval_result`)."""
    document = dict(result, gt=str(gt), pred=str(pred), split=None if split is None else str(split), command=COMMAND)
    return json.dumps(document, indent=2, sort_keys=True) + "\n"


def is_eval_result(path: Path) -> bool:
    """True when ``path`` holds a JSON object written by :func:`result_document`."""
    try:
        document = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(document, dict) and document.get("command") == COMMAND


def _check_out(out_path: Path | None, inputs: list, overwrite: bool) -> None:
    if out_path is None:
        return
    if not out_path.resolve().parent.is_dir():
        raise click.BadParameter(f"folder {out_path.parent} does not exist", param_hint="--out")
    check_file_output(out_path, inputs, overwrite=overwrite, written_by_us=is_eval_result,
                      what="a result of sgv3d eval")


@click.command("eval")
@click.option("--gt", "gt_path", required=True, type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Ground truth: a shard set, a KITTI dir with label_2/ (or training/label_2/), or a dir of "
                   "label .txt files.")
@click.option("--pred", "pred_path", required=True, type=click.Path(exists=True, file_okay=False, path_type=Path),
              help="Predictions: a shard set or a dir of 16-column KITTI .txt files (one per frame).")
@click.option("--protocol", type=click.Choice(sorted(PROTOCOLS)), default="dair-v2x-i", show_default=True,
              help="Evaluation protocol (classes, IoU thresholds, difficulties).")
@click.option("--frame", "frame_kind", type=click.Choice(FRAMES), default="camera", show_default=True,
              help="camera: the reference's camera-frame IoU; ground: IoU in each frame's ground frame.")
@click.option("--rules", "rules_name", type=click.Choice(sorted(RULES)), default="toolkit", show_default=True,
              help="official: GT truncation set to 0 and predictions scoring <= 0.45 dropped, as the official "
                   "DAIR-V2X-I / Rope3D tools; toolkit: stored truncation, every prediction.")
@click.option("--roi-masks", "roi_dir", type=click.Path(exists=True, file_okay=False, path_type=Path), default=None,
              help="Rope3D per-camera ROI mask images (<fx>_*.jpg): keep only objects whose 2D-box centre is on "
                   "the mask, as the official Rope3D evaluation [default: none].")
@click.option("--split", "split_path", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Evaluate only the frames listed in this file (one id per line, e.g. ImageSets/val.txt) "
                   "[default: every frame].")
@click.option("--bootstrap", "resamples", type=click.IntRange(min=0), default=0, show_default=True,
              help="Add 95 % bootstrap intervals (ci95) from this many frame resamples (0: none; 1000 is usual).")
@click.option("--bootstrap-seed", type=int, default=0, show_default=True, help="Seed of the bootstrap draws.")
@click.option("--json", "json_mode", is_flag=True, help="Print the result as JSON.")
@click.option("--out", "out_path", type=click.Path(path_type=Path), default=None,
              help="Also write the JSON result to this file (atomically; not inside an input; an existing one "
                   "needs --overwrite and must be a result of sgv3d eval) [default: none].")
@click.option("--allow-partial", is_flag=True,
              help="Score a prediction folder (KITTI files or a shard set) whose writer did not finish: what it "
                   "holds; its missing frames count as frames without detections [default: refuse it, exit 2].")
@overwrite_option
@guarded(input_errors=(EvalInputSetError,))
def command(gt_path, pred_path, protocol, frame_kind, rules_name, roi_dir, split_path, resamples, bootstrap_seed,
            json_mode, out_path, allow_partial, overwrite):
    """Score predictions PRED against ground truth GT (AP|R40, both IoU threshold sets).

    Frames without a prediction file count as frames without detections and are
    listed (exit 0). Malformed lines, NaN values, predictions for frames that are not
    in GT, or a frame without the plane, calib or ROI mask it needs exit 1 with the
    file named; usage errors, an existing --out without --overwrite, and an input set
    that cannot be read (incomplete or damaged shard set, no label files, no ROI masks)
    exit 2, as does a prediction folder that sgv3d predict did not finish (unless
    --allow-partial).
    """
    _check_out(out_path, [gt_path, pred_path, roi_dir, split_path], overwrite)
    try:
        roi_masks = RoiMasks.from_folder(roi_dir) if roi_dir is not None else None
        gt = load_frames(gt_path, predictions=False, intrinsics=roi_masks is not None)
        pred = load_frames(pred_path, predictions=True, allow_partial=allow_partial)
        if split_path is not None:
            gt, pred = restrict_frames(gt, pred, read_frame_list(split_path), split_source=str(split_path))
        result = evaluate_with_intervals(gt, pred, protocol=protocol, frame=frame_kind, rules=RULES[rules_name],
                                         roi_masks=roi_masks, resamples=resamples, seed=bootstrap_seed)
    except EvalInputSetError:
        raise  # an input set that cannot be read: exit 2 (``guarded``)
    except EvalInputError as err:
        click.echo(f"sgv3d eval: error: {err}", err=True)
        sys.exit(1)
    text = result_document(result, gt_path, pred_path, split_path)
    if out_path is not None:
        write_text_atomic(out_path, text)
    missing = result["missing_predictions"]
    if missing:
        shown = ", ".join(missing[:5]) + (", ..." if len(missing) > 5 else "")
        click.echo(f"sgv3d eval: warning: {plural(len(missing), 'frame')} without predictions, counted as no "
                   f"detections: {shown}", err=True)
    click.echo(text.rstrip("\n") if json_mode else format_table(result))
