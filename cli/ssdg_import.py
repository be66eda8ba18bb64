"""``ssdg import SRC OUT``: read a dataset into a shard set."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import guarded, job_options, job_options_from, report
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.readers import FORMATS, WARN_GROUND_GAP_M, ImportConfig


@click.command("import")
@click.argument("src", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("out", type=click.Path(path_type=Path))
@click.option("--format", "fmt", type=click.Choice(("auto",) + FORMATS), default="auto", show_default=True,
              help="Dataset layout (auto: from its folders).")
@click.option("--split", default=None,
              help="Split JSON (FILE.json or FILE.json:NAME), ImageSets name, or id file [default: every frame].")
@click.option("--kind", type=click.Choice(["labeled", "unlabeled"]), default="labeled", show_default=True,
              help="labeled: read labels; unlabeled: images and calibration only.")
@click.option("--unknown-as-other", is_flag=True, help="Keep unknown class names as 'other' instead of rejecting.")
@click.option("--allow-empty-labels", is_flag=True, help="Accept label files that list no object.")
@click.option("--verify-images", is_flag=True, help="Decode every image fully (slower) instead of checking structure.")
@click.option("--max-ground-gap", type=click.FloatRange(min=0, min_open=True), default=None, metavar="M",
              help="Reject frames whose box bottoms lie more than M metres (median) from their ground plane "
                   f"[default: keep them, warn above {WARN_GROUND_GAP_M} m].")
@job_options
@guarded(out="out", inputs=("src",))
def command(src, out, fmt, split, kind, unknown_as_other, allow_empty_labels, verify_images, max_ground_gap,
            **kwargs):
    """Import a DAIR-V2X-I, V2X-Seq SPD, TUMTraf, Rope3D or KITTI-with-denorm dataset SRC into the shard set OUT.

    Images are stored as their original bytes. Frames that cannot be read (corrupt
    image, missing or singular calibration, NaN in a label, ...) are listed with the
    file and the reason in OUT/_rejected.jsonl, and the command exits 1.
    """
    options, json_mode = job_options_from(kwargs)
    config = ImportConfig(format=fmt, split=split, kind=kind, unknown_as_other=unknown_as_other,
                          allow_empty_labels=allow_empty_labels, verify_images=verify_images,
                          max_ground_gap_m=max_ground_gap)
    result, notes = import_dataset(src, out, config, options)
    for note in notes:
        click.echo(note, err=True)
    report(result.summary, result.exit_code, json_mode)
