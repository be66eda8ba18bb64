"""``ssdg preview SHARDS OUT_DIR``: PNGs of samples with their 3D boxes, masks and a BEV plot."""
from __future__ import annotations

import click

from sgv3d_cli.options import guarded, json_option, overwrite_option, quiet_option, report
from sgv3d_data.viz.preview import write_previews


@click.command("preview")
@click.argument("shards", type=click.Path(exists=True, file_okay=False))
@click.argument("out_dir", type=click.Path(file_okay=False))
@click.option("--limit", type=click.IntRange(min=1), default=16, show_default=True,
              help="Preview the first N samples (ignored with --sample-id).")
@click.option("--sample-id", "sample_ids", multiple=True, metavar="ID",
              help="Preview this sample (repeatable).")
@overwrite_option
@quiet_option
@json_option
@guarded(out="out_dir", inputs=("shards",))
def command(shards, out_dir, limit, sample_ids, overwrite, quiet, json_mode):
    """Write OUT_DIR/<sample_id>.png for samples of SHARDS and OUT_DIR/contact_sheet.png.

    Each PNG shows the image with the stored 3D boxes projected with the stored
    calibration (coloured by class, front face crossed), thin 2D boxes, the instance
    mask and the valid-mask shading when present, next to a bird's-eye view with the
    camera's field of view. Exit 1 when some samples could not be drawn (listed in
    OUT_DIR/_rejected.jsonl), 2 when SHARDS is incomplete or damaged.
    """
    try:
        summary = write_previews(
            shards, out_dir, limit=limit, sample_ids=list(sample_ids), overwrite=overwrite, progress=not quiet
        )
    except KeyError as err:
        raise click.BadParameter(err.args[0], param_hint="--sample-id") from None
    report(summary, 1 if summary["rejected"] else 0, json_mode)
