"""``ssdg pseudo-label SHARDS PREDICTIONS OUT``: keep predictions above T_conf (Eq. 9)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import fail_on_existing_output, job_options, job_options_from, report
from sgv3d_data.errors import DataError
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig
from sgv3d_data.pipeline.pseudo_label_step import pseudo_label_shards


@click.command("pseudo-label")
@click.argument("shards", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("predictions", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@click.option("--t-conf", type=click.FloatRange(0.0, 1.0), default=0.7, show_default=True,
              help="Keep predictions with a score above this.")
@job_options
@fail_on_existing_output
def command(shards, predictions, out, t_conf, **kwargs):
    """Make pseudo-labelled rows from the frames SHARDS and a teacher's PREDICTIONS.

    PREDICTIONS is a folder of KITTI label files with a 16th score column, named
    <sample_id>.txt and read with each frame's own calibration, or a shard set of
    predicted rows. Frames without a prediction are listed in OUT/_rejected.jsonl.
    """
    options, json_mode = job_options_from(kwargs)
    try:
        result, unmatched = pseudo_label_shards(shards, predictions, out, PseudoLabelConfig(t_conf=t_conf), options)
    except DataError as err:
        raise click.UsageError(str(err)) from None
    summary = dict(result.summary, unmatched_predictions=unmatched)
    if unmatched:
        summary["extra"] = f"{unmatched} predictions match no frame"
    report(summary, result.exit_code, json_mode)
