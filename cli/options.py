"""Options and reporting shared by every command (DESIGN section 5).

``@job_options`` adds ``--overwrite --workers --num-shards --shard-index --engine
--ray-address --seed --quiet --json``; :func:`job_options_from` turns them into a :class:`JobOptions`;
:func:`report` prints a one-line summary (or JSON) and exits 0 or 1. Usage errors
exit 2 (click's own convention).
"""
from __future__ import annotations

import functools
import json
import sys

import click

from sgv3d_data.engines import ENGINES, RAY_MISSING, ray_installed
from sgv3d_data.jobs import JobOptions, OutputExistsError

JOB_OPTION_NAMES = ("overwrite", "workers", "num_shards", "shard_index", "engine", "ray_address", "seed", "quiet",
                    "json_mode")

quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
json_option = click.option("--json", "json_mode", is_flag=True, help="Print the summary as JSON.")
overwrite_option = click.option("--overwrite", is_flag=True, help="Replace an existing output.")
device_option = click.option("--device", default=None,
                             help="Torch device of the model (default: CUDA when available, else CPU).")


def job_options(func):
    """Decorate a command with the options of a shard-producing job."""
    decorators = [
        overwrite_option,
        click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
                     help="Local worker processes."),
        click.option("--num-shards", type=click.IntRange(min=1), default=1, show_default=True,
                     help="Split the work into this many pieces (one per machine)."),
        click.option("--shard-index", type=click.IntRange(min=0), default=0, show_default=True,
                     help="Which piece this run computes."),
        click.option("--engine", type=click.Choice(ENGINES), default="local", show_default=True,
                     help="Where the work runs: local processes, or a Ray cluster (pip install 'sgv3d[ray]')."),
        click.option("--ray-address", default=None, metavar="ADDR",
                     help="Ray cluster to join with --engine ray (e.g. auto) [default: start a local one]."),
        click.option("--seed", type=int, default=0, show_default=True, help="Random seed."),
        quiet_option,
        json_option,
    ]
    for decorator in reversed(decorators):
        func = decorator(func)
    return func


def job_options_from(kwargs: dict, **overrides) -> tuple[JobOptions, bool]:
    """Pop the job options out of a command's ``kwargs``: returns ``(JobOptions, json_mode)``."""
    values = {name: kwargs.pop(name) for name in JOB_OPTION_NAMES}
    if values["shard_index"] >= values["num_shards"]:
        raise click.BadParameter(
            f"must be smaller than --num-shards ({values['num_shards']})", param_hint="--shard-index"
        )
    if values["ray_address"] is not None and values["engine"] != "ray":
        raise click.BadParameter("needs --engine ray", param_hint="--ray-address")
    if values["engine"] == "ray" and not ray_installed():
        raise click.UsageError(RAY_MISSING)
    options = JobOptions(
        overwrite=values["overwrite"],
        workers=values["workers"],
        num_shards=values["num_shards"],
        shard_index=values["shard_index"],
        engine=values["engine"],
        ray_address=values["ray_address"],
        seed=values["seed"],
        progress=not values["quiet"],
        **overrides,
    )
    return options, values["json_mode"]


def summary_line(summary: dict) -> str:
    """``ssdg import: 120 rows from 123 items, 3 rejected -> out/labeled`` (one terminal line)."""
    parts = [f"{summary.get('rows', 0)} rows from {summary.get('items', 0)} items"]
    if summary.get("rejected"):
        parts.append(f"{summary['rejected']} rejected (see _rejected.jsonl)")
    if summary.get("chunks_resumed"):
        parts.append(f"{summary['chunks_resumed']} parts resumed")
    if "complete" in summary and not summary["complete"]:
        parts.append("incomplete until the other --shard-index pieces finish")
    extra = summary.get("extra")
    if extra:
        parts.append(extra)
    return f"{summary.get('command', 'done')}: " + ", ".join(parts) + f" -> {summary.get('out', '')}"


def report(summary: dict, exit_code: int, json_mode: bool) -> None:
    """Print ``summary`` (a line, or JSON with ``--json``) and exit with ``exit_code``."""
    if json_mode:
        click.echo(json.dumps(summary, indent=2, sort_keys=True, default=str))
    else:
        click.echo(summary_line(summary))
    sys.exit(exit_code)


def fail_on_existing_output(func):
    """Turn OutputExistsError into a usage error (exit 2) with its message."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except OutputExistsError as err:
            raise click.UsageError(str(err)) from None

    return wrapper
