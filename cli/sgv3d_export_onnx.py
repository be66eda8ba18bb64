"""``sgv3d export-onnx CHECKPOINT OUT.onnx``: the whole detector as one ONNX graph for onnxruntime."""
from __future__ import annotations

import logging
import re
from dataclasses import asdict
from pathlib import Path

import click

from sgv3d_cli.options import guarded, json_option, overwrite_option, quiet_option, report
from sgv3d_det.config import ImageSize
from sgv3d_det.export.extra import OnnxUnavailable
from sgv3d_data.output_guard import check_file_output
from sgv3d_det.export.onnx_export import (DEFAULT_OPSET, MIN_OPSET, ExportCheckError, ExportSettingsError, export_onnx,
                                         is_sgv3d_onnx)
from sgv3d_det.model.detector import Detector
from sgv3d_det.train.checkpoint import CheckpointError


def parse_image_size(ctx, param, value: str | None) -> ImageSize | None:
    """``--image-size 352x640`` (height x width) -> ImageSize."""
    if value is None:
        return None
    match = re.fullmatch(r"(\d+)x(\d+)", value.strip())
    if not match:
        raise click.BadParameter(f"{value!r} is not HEIGHTxWIDTH, e.g. 352x640")
    return ImageSize(height=int(match[1]), width=int(match[2]))


@click.command("export-onnx")
@click.argument("checkpoint", type=click.Path(exists=True, dir_okay=False))
@click.argument("out", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--image-size", callback=parse_image_size,
              help="Input size HxW of the graph, multiples of 32 [default: the model's training size].")
@click.option("--opset", type=click.IntRange(min=MIN_OPSET), default=DEFAULT_OPSET, show_default=True,
              help="ONNX opset version.")
@overwrite_option
@quiet_option
@json_option
@guarded(out="out", inputs=("checkpoint",), input_errors=(CheckpointError,))
def command(checkpoint, out, image_size, opset, overwrite, quiet, json_mode):
    """Export CHECKPOINT as one ONNX graph OUT: image, K and cam_from_ground in, head outputs out.

    Every step runs in the graph (backbone, FPN, HeightNet, BSM, lift from the given
    calibration, voxel pooling, BEV encoder, head), so one file serves every camera;
    `sgv3d predict OUT.onnx ...` and `Detector.from_onnx` decode its outputs. The export
    checks itself: onnxruntime must match PyTorch on random cameras and images, or the
    command fails (exit 1) and writes nothing. Needs `pip install 'sgv3d[onnx]'`.
    """
    try:
        check_file_output(out, [checkpoint], overwrite=overwrite, written_by_us=is_sgv3d_onnx,
                          what="an ONNX file of sgv3d export-onnx")
        model = Detector.from_checkpoint(checkpoint, device="cpu")
        logging.getLogger("torch.onnx").setLevel(logging.ERROR)  # the exporter's notes on absent torchvision ops
        stages = None if quiet else (lambda stage: click.echo(f"sgv3d export-onnx: {stage} ...", err=True))
        result = export_onnx(model, out, image_size=image_size, opset=opset, on_stage=stages)
    except (OnnxUnavailable, ExportSettingsError) as err:
        raise click.UsageError(str(err)) from None
    except ExportCheckError as err:
        raise click.ClickException(str(err)) from None
    diff = max(result.max_abs_diff.values())
    summary = {"command": "sgv3d export-onnx", "out": str(out), "checkpoint": str(checkpoint), **asdict(result),
               "rows": 1, "items": 1, "extra": f"{result.image_size} input, opset {result.opset}, "
                                               f"{result.bytes / 2**20:.1f} MiB, max |onnxruntime - torch| {diff:.1e}"}
    report(summary, 0, json_mode)
