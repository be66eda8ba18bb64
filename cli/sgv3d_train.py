"""``sgv3d train SHARDS... --out RUN``: train the detector (BEVHeight + BSM) on shard sets."""
from __future__ import annotations

import os
import sys
from dataclasses import replace

import click

from sgv3d_cli.options import (
    DEFAULT_PRESET,
    detector_options,
    device_option,
    guarded,
    json_option,
    overwrite_option,
    quiet_option,
    report,
)
from sgv3d_data.output_guard import check_removable
from sgv3d_det.data.shards import ShardReader, ShardSetError
from sgv3d_det.model.lift import CalibrationError
from sgv3d_det.presets import PRESETS
from sgv3d_det.train.checkpoint import CheckpointError, read_checkpoint
from sgv3d_det.train.loop import RunExistsError, train

#: Files that say a folder is a run of `sgv3d train` (what --overwrite may replace).
RUN_MARKERS = ("metrics.jsonl", "checkpoints")


def build_config(preset: str, epochs, seed, batch_size, lr, no_bsm: bool, fg_threshold=None):
    """The preset's config with the command-line overrides applied."""
    cfg = PRESETS[preset]()
    overrides = {k: v for k, v in dict(epochs=epochs, seed=seed, batch_size=batch_size, lr=lr).items() if v is not None}
    cfg = replace(cfg, train=replace(cfg.train, **overrides))
    if fg_threshold is not None:
        cfg = replace(cfg, bsm=replace(cfg.bsm, fg_threshold=fg_threshold))
    return replace(cfg, bsm=replace(cfg.bsm, enabled=False)) if no_bsm else cfg


@click.command("train")
@click.argument("shards", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False))
@click.option("--out", "run", required=True, type=click.Path(), help="Run directory (checkpoints, metrics, loss.png).")
@detector_options
@click.option("--epochs", type=click.IntRange(min=1),
              help="Epochs (total, also when resuming) [default: the preset's].")
@click.option("--seed", type=int, help="Seed of initialisation, data order and augmentation [default: the preset's].")
@click.option("--resume", is_flag=True, help="Continue RUN from checkpoints/last.pt.")
@click.option("--batch-size", type=click.IntRange(min=1), help="Images per step and process [default: the preset's].")
@click.option("--lr", type=click.FloatRange(min=0, min_open=True),
              help="Peak AdamW learning rate [default: the preset's].")
@device_option
@overwrite_option
@quiet_option
@json_option
@guarded(out="run", inputs=("shards",), input_errors=(ShardSetError, CheckpointError, CalibrationError))
def command(shards, run, preset, epochs, seed, resume, batch_size, lr, no_bsm, fg_threshold, device, overwrite, quiet,
            json_mode):
    """Train on the shard sets SHARDS (multi-process: launch with torchrun)."""
    if resume and any(v not in (None, False) for v in (seed, batch_size, lr, no_bsm, fg_threshold)):
        raise click.UsageError("--resume continues the run's stored config; only --epochs may be given with it")
    ShardReader(list(shards))  # a missing or damaged input stops here, before RUN is made
    if overwrite and not resume and os.path.isdir(run) and os.listdir(run):
        check_removable(run, RUN_MARKERS)
    if resume and preset is not None:
        read_checkpoint(f"{run}/checkpoints/last.pt", preset=preset)
    cfg = build_config(preset or DEFAULT_PRESET, epochs, seed, batch_size, lr, no_bsm, fg_threshold)
    if resume and epochs is None:
        cfg = replace(cfg, train=replace(cfg.train, epochs=_stored_epochs(run)))
    try:
        result = train(list(shards), run, cfg, resume=resume, overwrite=overwrite, progress=not quiet, device=device)
    except RunExistsError as err:
        raise click.UsageError(str(err)) from None
    finite = result.loss == result.loss and abs(result.loss) != float("inf")
    summary = {"command": "sgv3d train", "out": run, "steps": result.step, "epochs": result.epoch,
               "loss": result.loss, "seconds": round(result.seconds, 2),
               "images_per_second": round(result.images_per_second, 3),
               "checkpoint": f"{run}/checkpoints/last.pt"}
    if int(os.environ.get("RANK", "0")) != 0:  # torchrun: only rank 0 reports
        sys.exit(0 if finite else 1)
    if json_mode:
        report(summary, 0 if finite else 1, True)
    click.echo(f"sgv3d train: {result.epoch} epochs, {result.step} steps, loss {result.loss:.4f}, "
               f"{result.images_per_second:.2f} img/s -> {run}/checkpoints/last.pt")
    sys.exit(0 if finite else 1)


def _stored_epochs(run) -> int:
    return int(read_checkpoint(f"{run}/checkpoints/last.pt")["config"]["train"]["epochs"])
