"""``sgv3d predict MODEL SHARDS OUT``: detect objects, write KITTI labels or a shard set."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import device_option, guarded, job_options, job_options_from, report
from sgv3d_cli.predictions import FORMATS, PredictConfig, predict_rows
from sgv3d_det.export.extra import OnnxUnavailable
from sgv3d_det.export.onnx_detector import OnnxModelError
from sgv3d_det.train.checkpoint import CheckpointError


@click.command("predict")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.argument("shards", type=click.Path(exists=True, file_okay=False))
@click.argument("out", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(FORMATS), default="kitti", show_default=True,
              help="kitti: OUT/<sample_id>.txt with a score column; shards: a shard set of predicted rows.")
@click.option("--viz", is_flag=True, help="Also write OUT/viz/<id>.png (boxes on the image) and <id>_bev.png.")
@click.option("--score-threshold", type=click.FloatRange(0, 1), default=None,
              help="Keep boxes with a score above this [default: the model's, 0.1 for the presets].")
@click.option("--fine-classes", is_flag=True, help="KITTI types as canonical fine names (car, van, ...).")
@device_option
@job_options
@guarded(out="out", inputs=("model", "shards"), input_errors=(CheckpointError, OnnxModelError))
def command(model, shards, out, fmt, viz, score_threshold, fine_classes, device, **kwargs):
    """Predict 3D boxes for every row of SHARDS with MODEL into OUT.

    MODEL is a training checkpoint (RUN/checkpoints/last.pt) or an ONNX file written by
    `sgv3d export-onnx` (run with onnxruntime; needs `pip install 'sgv3d[onnx]'`). Rows
    that cannot be predicted are listed in OUT/_rejected.jsonl (exit 1); an interrupted
    run resumes when rerun with the same arguments.
    """
    options, json_mode = job_options_from(kwargs)
    config = PredictConfig(model=str(model), format=fmt, score_threshold=score_threshold, fine_classes=fine_classes,
                           viz=viz, device=device)
    try:
        result, boxes = predict_rows(Path(shards), Path(out), config, options)
    except OnnxUnavailable as err:
        raise click.UsageError(str(err)) from None
    summary = dict(result.summary, format=fmt, boxes=boxes)
    if boxes is not None:
        summary["extra"] = f"{boxes} boxes"
    report(summary, result.exit_code, json_mode)
