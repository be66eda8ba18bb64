"""``ssdg export-kitti SHARDS OUT``: the KITTI-with-denorm layout read by BEVHeight / SGV3D tools."""
from __future__ import annotations

import click

from sgv3d_cli.options import guarded, json_option, overwrite_option, quiet_option, report
from sgv3d_data.export_kitti import export_kitti


@click.command("export-kitti")
@click.argument("shards", type=click.Path(exists=True, file_okay=False))
@click.argument("out", type=click.Path(file_okay=False))
@overwrite_option
@quiet_option
@json_option
@guarded(out="out", inputs=("shards",))
def command(shards, out, overwrite, quiet, json_mode):
    """Write SHARDS to OUT as training/{image_2,calib,denorm,label_2,label_eval},
    ImageSets/{all,<split>}.txt and camera_ids.json (Rope3D / SGV3D conventions).

    Images are copied byte for byte. Exit 1 when some samples could not be exported
    (listed in OUT/_rejected.jsonl), 2 when SHARDS is incomplete or damaged; OUT appears
    only when done.
    """
    summary = export_kitti(shards, out, overwrite=overwrite, progress=not quiet)
    report(summary, 1 if summary["rejected"] else 0, json_mode)
