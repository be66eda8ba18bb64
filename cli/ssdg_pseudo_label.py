"""``ssdg pseudo-label SHARDS PREDICTIONS OUT``: keep predictions above T_conf (Eq. 9)."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import guarded, job_options, job_options_from, plural, report, t_conf_option
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig
from sgv3d_data.pipeline.pseudo_label_step import count_predictions, pseudo_label_shards
from sgv3d_data.shards.reader import ShardSet


@click.command("pseudo-label")
@click.argument("shards", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("predictions", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@t_conf_option
@job_options
@guarded(out="out", inputs=("shards", "predictions"))
def command(shards, predictions, out, t_conf, **kwargs):
    """Make pseudo-labelled rows from the frames SHARDS and a teacher's PREDICTIONS.

    PREDICTIONS is a folder of KITTI label files with a 16th score column, named
    <sample_id>.txt and read with each frame's own calibration, or a shard set of
    predicted rows. Frames without a prediction are listed in OUT/_rejected.jsonl.
    """
    options, json_mode = job_options_from(kwargs)
    result, unmatched = pseudo_label_shards(shards, predictions, out, PseudoLabelConfig(t_conf=t_conf), options)
    summary = dict(result.summary, unmatched_predictions=unmatched)
    extra = []
    if result.complete:
        passed, total = ShardSet(out).num_objects(), count_predictions(predictions)
        summary.update(pseudo_labels=passed, predictions=total)
        extra.append(f"{passed} of {plural(total, 'prediction')} above T_conf {t_conf}")
        if passed == 0:
            click.echo(f"ssdg pseudo-label: warning: no prediction scored above --t-conf {t_conf}: the pseudo-labelled "
                       "rows have no objects (a lower --t-conf, or a better teacher)", err=True)
    if unmatched:
        extra.append(f"{plural(unmatched, 'prediction')} match no frame")
    summary["extra"] = ", ".join(extra)
    report(summary, result.exit_code, json_mode)
