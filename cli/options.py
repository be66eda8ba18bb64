"""Options and reporting shared by every command: each shared option is declared here once.

``@job_options`` adds ``--overwrite --workers --num-shards --shard-index --engine
--ray-address --quiet --json`` to a shard-producing command; :func:`job_options_from` turns them into a
:class:`JobOptions`. ``--seed`` is a separate option, given only to commands whose
result depends on it. :func:`report` prints a one-line summary (or JSON) and exits.
:func:`guarded` maps the library's errors onto the exit codes of ``entry.py`` (2 for a
usage error, an unreadable input set or an output that overlaps an input).
"""
from __future__ import annotations

import functools
import json
import sys

import click

from sgv3d_data.engines import ENGINES, RAY_MISSING, ray_installed
from sgv3d_data.errors import DataError
from sgv3d_data.jobs import JobOptions, OutputExistsError
from sgv3d_data.output_guard import UnsafeOutputError, refuse_overlap
from sgv3d_data.pipeline.compose import PLACEMENTS, SHADOW_MODES, ComposeConfig
from sgv3d_data.pipeline.pseudo_label import PseudoLabelConfig
from sgv3d_data.pipeline.rectify import HEIGHT_MODES, RectifyConfig
from sgv3d_data.shards.reader import ShardSetError

JOB_OPTION_NAMES = ("overwrite", "workers", "num_shards", "shard_index", "engine", "ray_address", "quiet", "json_mode")
DEFAULT_PRESET = "tiny"
DEFAULT_SEGMENTER = "bgdiff with background shards, else hull"


def segmenter_name(name: str | None, has_backgrounds: bool) -> str:
    """``--segmenter`` resolved: the given name, else bgdiff when backgrounds are given, else hull.

    >>> segmenter_name(None, False), segmenter_name(None, True), segmenter_name("sam", False)
    ('hull', 'bgdiff', 'sam')
    """
    return name or ("bgdiff" if has_backgrounds else "hull")


class InputSetError(click.ClickException):
    """An input set that cannot be read (missing manifest, damaged part): exit 2."""

    exit_code = 2


quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
json_option = click.option("--json", "json_mode", is_flag=True, help="Print the summary as JSON.")
overwrite_option = click.option("--overwrite", is_flag=True,
                                help="Replace an existing output (only one that sgv3d wrote).")
seed_option = click.option("--seed", type=int, default=0, show_default=True,
                           help="Random seed (same seed, same output).")
device_option = click.option("--device", default=None,
                             help="Torch device of the model [default: CUDA when available, else CPU].")
image_format_option = click.option("--image-format", type=click.Choice(["png", "jpeg"]), default="png",
                                   show_default=True, help="Encoding of the images this step writes.")

# The SSDG thresholds, shared by the step commands and `sgv3d selftrain` (defaults from the configs).
t_conf_option = click.option("--t-conf", type=click.FloatRange(0.0, 1.0), default=PseudoLabelConfig().t_conf,
                             show_default=True, help="Pseudo-labels: keep predictions with a score above this.")
t_iou_option = click.option(
    "--t-iou", type=click.FloatRange(0.0, 1.0, min_open=True), default=ComposeConfig().t_iou, show_default=True,
    help="Compose: accept an instance only when its 2D IoU with every placed box is below this.")
max_height_diff_option = click.option(
    "--max-height-diff", type=click.FloatRange(min=0.0), default=RectifyConfig().max_height_diff, show_default=True,
    help="Rectify, --height-mode shift: skip sources whose camera height differs from the target's by more (m).")


# One default for `ssdg rectify` and `sgv3d selftrain`: ray, measured better on the synthetic world (docs/ssdg.md).
height_mode_option = click.option(
    "--height-mode", type=click.Choice(HEIGHT_MODES), default=RectifyConfig().height_mode, show_default=True,
    help="Rectify: ray = slide each object along its viewing ray onto the new camera's ground (every source "
         "usable); shift = z += H_bg - H_src (the paper's Eq. 11, gated by --max-height-diff).")
sources_per_image_option = click.option(
    "--sources-per-image", type=click.IntRange(min=1), default=ComposeConfig().sources_per_image, show_default=True,
    help="Compose, --placement source: rectified sources drawn per image (N_s).")
placement_option = click.option(
    "--placement", type=click.Choice(PLACEMENTS), default=ComposeConfig().placement, show_default=True,
    help="Compose: traffic = turn instances onto the background's traffic map (from `ssdg extract-bg`); "
         "source = keep them where they stood relative to their own camera (the paper's Eq. 10/11).")
shadow_option = click.option(
    "--shadow", type=click.Choice(SHADOW_MODES), default=ComposeConfig().shadow, show_default=True,
    help="Compose: none = no shadow (the paper); cast = each pasted instance casts the background camera's "
         "sun shadow (the model `ssdg extract-bg` finds with its traffic map; none where it found none).")
images_per_background_option = click.option(
    "--images-per-background", type=click.IntRange(min=1), default=ComposeConfig().images_per_background,
    show_default=True, help="Compose: images per background camera.")
segmenter_option = click.option(
    "--segmenter", "segmenter", default=None, show_default=DEFAULT_SEGMENTER,
    help="Mask maker: hull, bgdiff, grabcut, sam or an installed plug-in (entry points 'sgv3d_data.segmenters').")



def with_options(func, decorators: list):
    """``func`` decorated by ``decorators`` in order, so the options show in that order in ``--help``."""
    for decorator in reversed(decorators):
        func = decorator(func)
    return func


def detector_options(func):
    """Decorate a command with the model and training options of `sgv3d train` and `sgv3d selftrain`:
    ``--preset`` (None: :data:`DEFAULT_PRESET`), ``--no-bsm``, ``--fg-threshold``,
    ``--no-pose-aug``, ``--batch-size``, ``--lr`` (None: the preset's). Imports the detector
    (torch) only when such a command is built."""
    from sgv3d_det.presets import PRESETS

    decorators = [
        click.option("--preset", type=click.Choice(sorted(PRESETS)), default=None,
                     help=f"Model/training preset [default: {DEFAULT_PRESET}]."),
        click.option("--no-bsm", is_flag=True, help="BEVHeight baseline: no Background-Suppressed Module."),
        click.option("--fg-threshold", type=click.FloatRange(0, 1, min_open=True, max_open=True),
                     help="BSM foreground threshold T_fg [default: the preset's, 0.55]."),
        click.option("--no-pose-aug", is_flag=True,
                     help="No camera-pose / brightness augmentation [default: the preset's, on]."),
        click.option("--batch-size", type=click.IntRange(min=1), help="Images per step and process [default: the "
                                                                       "preset's]."),
        click.option("--lr", type=click.FloatRange(min=0, min_open=True),
                     help="Peak AdamW learning rate [default: the preset's]."),
    ]
    return with_options(func, decorators)


def backbone_weights_options(func):
    """Decorate a command with ``--backbone-weights PATH`` (a torchvision ImageNet ResNet
    ``.pth``, loaded strictly, its sha256 recorded) and ``--from-scratch`` (train a preset
    that expects pretrained weights without them); used by `sgv3d train` and `sgv3d selftrain`."""
    decorators = [
        click.option("--backbone-weights", type=click.Path(exists=True, dir_okay=False),
                     help="torchvision ImageNet ResNet .pth (e.g. resnet50-0676ba61.pth); required by r50 / r101 "
                          "[default: none]."),
        click.option("--from-scratch", is_flag=True,
                     help="Train a preset that expects pretrained weights without them."),
    ]
    return with_options(func, decorators)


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
        quiet_option,
        json_option,
    ]
    return with_options(func, decorators)


def job_options_from(kwargs: dict, seed: int = 0, **overrides) -> tuple[JobOptions, bool]:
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
        seed=seed,
        progress=not values["quiet"],
        engine=values["engine"],
        ray_address=values["ray_address"],
        **overrides,
    )
    return options, values["json_mode"]


def plural(n: int, word: str) -> str:
    """``n`` and ``word``, in the plural unless ``n`` is 1.

    >>> plural(1, "row"), plural(3, "row"), plural(0, "frame")
    ('1 row', '3 rows', '0 frames')
    """
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def summary_line(summary: dict) -> str:
    """``ssdg import: 120 rows from 123 items, 3 rejected -> out/labeled`` (one terminal line)."""
    parts = [f"{plural(summary.get('rows', 0), 'row')} from {plural(summary.get('items', 0), 'item')}"]
    if summary.get("rejected"):
        parts.append(f"{summary['rejected']} rejected (see _rejected.jsonl)")
    if summary.get("chunks_resumed"):
        parts.append(f"{plural(summary['chunks_resumed'], 'part')} resumed")
    if "complete" in summary and not summary["complete"]:
        parts.append("incomplete until the other --shard-index pieces finish")
    extra = summary.get("extra")
    if extra:
        parts.append(extra)
    return f"{summary.get('command', 'done')}: " + ", ".join(parts) + f" -> {summary.get('out', '')}"


def report(summary: dict, exit_code: int, json_mode: bool) -> None:
    """Print ``summary`` (a line, or JSON with ``--json``) and exit with ``exit_code``.

    A run whose finished output has no rows exits 1: nothing produced is not success;
    ``summary["nothing_because"]`` (when set) says why, on stderr. ``set_rows`` (rows of a
    whole shard set, when this run was one piece of it) takes precedence over ``rows``.
    """
    if summary.get("set_rows", summary.get("rows", 1)) == 0:
        exit_code = max(exit_code, 1)
        reason = summary.get("nothing_because") or "no input produced an output row"
        click.echo(f"{summary.get('command', 'done')}: nothing produced: {reason}", err=True)
    if json_mode:
        click.echo(json.dumps(summary, indent=2, sort_keys=True, default=str))
    else:
        click.echo(summary_line(summary))
    sys.exit(exit_code)


def guarded(out: str | None = None, inputs: tuple[str, ...] = (), input_errors: tuple = ()):
    """Decorate a command: refuse an output that overlaps an input, map errors to exit codes.

    ``out`` and ``inputs`` name the command's parameters (an input may be a tuple of
    paths, or None when not given). Before the command runs, the output must not equal,
    contain or lie inside any input. While it runs, an existing or unsafe output becomes a
    usage error (exit 2); a ShardSetError, or one of ``input_errors`` (exception classes of
    unreadable inputs), an :class:`InputSetError` (exit 2); any other DataError or
    FileNotFoundError (a dataset that cannot be listed, an inconsistent configuration) a
    usage error. Anything else is a bug and keeps its traceback.
    """

    def decorate(func):
        @functools.wraps(func)
        def wrapper(*args, **kwargs):
            if out is not None:
                paths = []
                for name in inputs:
                    value = kwargs.get(name)
                    paths += list(value) if isinstance(value, (tuple, list)) else [value]
                try:
                    refuse_overlap(kwargs[out], paths)
                except UnsafeOutputError as err:
                    raise click.UsageError(str(err)) from None
            try:
                return func(*args, **kwargs)
            except (OutputExistsError, UnsafeOutputError) as err:
                raise click.UsageError(str(err)) from None
            except (ShardSetError, *input_errors) as err:
                raise InputSetError(str(err)) from None
            except (DataError, FileNotFoundError) as err:
                raise click.UsageError(str(err)) from None

        return wrapper

    return decorate
