"""``ssdg inspect SHARDS [--json] [--verify]``: what a shard set holds, in 80 columns or as JSON.

Exit 0 on success; 2 when SHARDS is not a complete, undamaged shard set (no manifest, a
part missing or of the wrong size or row count, or with ``--verify`` a part whose
SHA-256 differs from the manifest), with one line naming the part and the problem.
"""
from __future__ import annotations

import json

import click

from sgv3d_cli.options import InputSetError, guarded, json_option, plural
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.summary import format_summary, summarize_shard_set


@click.command("inspect")
@click.argument("shards", type=click.Path(exists=True, file_okay=False))
@click.option("--verify", is_flag=True, help="Also check every part's SHA-256 against the manifest (reads every byte).")
@json_option
@guarded()
def command(shards, verify, json_mode):
    """Summarise the shard set SHARDS: rows per kind, camera and split, objects per class,
    masks, image sizes, camera heights, schema version and the command that made it."""
    if verify:
        damaged = ShardSet(shards).verify()
        if damaged:
            raise InputSetError("\n".join(damaged))
    summary = summarize_shard_set(shards)
    if verify:
        summary["verified"] = True
    if json_mode:
        click.echo(json.dumps(summary, indent=2, sort_keys=True))
        return
    click.echo(format_summary(summary))
    if verify:
        parts = len(ShardSet(shards).files)
        click.echo(f"verified   every part's SHA-256 matches the manifest ({plural(parts, 'part')})")
