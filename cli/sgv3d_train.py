"""``sgv3d train SHARDS... --out RUN``: train the detector (BEVHeight + BSM) on shard sets."""
from __future__ import annotations

import os
import sys
from dataclasses import replace

import click

from sgv3d_cli.options import (
    DEFAULT_PRESET,
    InputSetError,
    backbone_weights_options,
    detector_options,
    device_option,
    guarded,
    json_option,
    overwrite_option,
    quiet_option,
    report,
)
from sgv3d_cli.selftrain import detector_config
from sgv3d_data.output_guard import check_removable
from sgv3d_data.shards.folder_kinds import folder_kind
from sgv3d_data.shards.schema import MANIFEST_NAME
from sgv3d_det.data.shards import ShardReader, ShardSetError
from sgv3d_det.model.backbones.resnet import WeightsError
from sgv3d_det.model.lift import CalibrationError
from sgv3d_det.model.pretrained import MissingWeightsError, check_backbone_weights
from sgv3d_det.train.checkpoint import CheckpointError, last_checkpoint
from sgv3d_det.train.loop import RunExistsError, train
from sgv3d_det.train.run_record import RunMismatchError, run_config

#: Files that say a folder is a run of `sgv3d train` (what --overwrite may replace).
RUN_MARKERS = ("run.json", "metrics.jsonl", "checkpoints")


#: ``--seg-loss`` choices: our cross-entropy, or the official focal loss with its weight and two scales.
SEG_LOSSES = {"cross_entropy": dict(seg_loss="cross_entropy", seg_loss_weight=1.0, seg_scales=1),
              "focal": dict(seg_loss="focal", seg_loss_weight=500.0, seg_scales=2)}


def build_config(preset: str, epochs, seed, batch_size, lr, no_bsm: bool, fg_threshold=None, *,
                 backbone_weights=None, scratch: bool = False, seg_loss=None, pose_aug: bool = True):
    """The preset's config with the command-line overrides applied: the model knobs it shares
    with ``sgv3d selftrain`` (:func:`~sgv3d_cli.selftrain.detector_config`; ``backbone_weights``
    is checked by a strict load and its sha256 recorded), then batch size, learning rate and
    segmentation loss."""
    cfg = detector_config(preset, epochs=epochs, seed=seed, bsm=not no_bsm, t_fg=fg_threshold,
                          backbone_weights=backbone_weights, from_scratch=scratch, pose_aug=pose_aug,
                          batch_size=batch_size, lr=lr)
    return cfg if seg_loss is None else replace(cfg, bsm=replace(cfg.bsm, **SEG_LOSSES[seg_loss]))


@click.command("train")
@click.argument("shards", nargs=-1, required=True, type=click.Path(exists=True, file_okay=False))
@click.option("--out", "run", required=True, type=click.Path(), help="Run directory (checkpoints, metrics, loss.png).")
@detector_options
@click.option("--epochs", type=click.IntRange(min=1),
              help="Epochs (total, also when resuming) [default: the preset's].")
@click.option("--seed", type=int, help="Seed of initialisation, data order and augmentation [default: the preset's].")
@click.option("--resume", is_flag=True,
              help="Continue RUN from checkpoints/last.pt with the run's own preset and settings.")
@backbone_weights_options
@click.option("--seg-loss", type=click.Choice(sorted(SEG_LOSSES)),
              help="BSM segmentation loss: cross_entropy (x 1, one scale) or focal (the official: "
                   "alpha 0.25, gamma 2, x 500, two scales) [default: the preset's, cross_entropy].")
@device_option
@overwrite_option
@quiet_option
@json_option
@guarded(out="run", inputs=("shards",),
         input_errors=(ShardSetError, CheckpointError, CalibrationError, WeightsError, RunMismatchError))
def command(shards, run, preset, epochs, seed, resume, batch_size, lr, no_bsm, fg_threshold, no_pose_aug,
            backbone_weights, from_scratch, seg_loss, device, overwrite, quiet, json_mode):
    """Train on the shard sets SHARDS (multi-process: launch with torchrun).

    --resume continues RUN from its last checkpoint on the same shard sets (other data:
    exit 2), restarts a run stopped before its first checkpoint, and says so and exits 0
    when RUN has trained all its epochs.
    """
    given = (seed, batch_size, lr, no_bsm, fg_threshold, backbone_weights, from_scratch, seg_loss, no_pose_aug)
    if resume and any(v not in (None, False) for v in given):
        raise click.UsageError("--resume continues the run's stored config; only --epochs may be given with it")
    for path in shards:  # a folder of another kind (a synthetic world, a run, ...) is named as what it is
        if not os.path.exists(os.path.join(path, MANIFEST_NAME)) and folder_kind(path):
            raise InputSetError(f"{path}: {folder_kind(path)}")
    ShardReader(list(shards))  # a missing or damaged input stops here, before RUN is made
    if overwrite and not resume and os.path.isdir(run) and os.listdir(run):
        check_removable(run, RUN_MARKERS)
    if resume and preset is not None and run_config(run).preset != preset:
        raise click.UsageError(f"{run} was trained with preset {run_config(run).preset!r}, not {preset!r}")
    cfg = build_config(preset or DEFAULT_PRESET, epochs, seed, batch_size, lr, no_bsm, fg_threshold,
                       backbone_weights=backbone_weights, scratch=from_scratch, seg_loss=seg_loss,
                       pose_aug=not no_pose_aug)
    if not resume:
        try:
            check_backbone_weights(cfg.backbone)
        except MissingWeightsError as err:
            raise click.UsageError(str(err)) from None
    if resume and epochs is None:
        cfg = replace(cfg, train=replace(cfg.train, epochs=run_config(run).train.epochs))
    try:
        result = train(list(shards), run, cfg, resume=resume, overwrite=overwrite, progress=not quiet, device=device)
    except RunExistsError as err:
        raise click.UsageError(str(err)) from None
    finite = result.loss == result.loss and abs(result.loss) != float("inf")
    summary = {"command": "sgv3d train", "out": run, "steps": result.step, "epochs": result.epoch,
               "loss": result.loss, "seconds": round(result.seconds, 2),
               "images_per_second": round(result.images_per_second, 3),
               "checkpoint": str(last_checkpoint(run))}
    if int(os.environ.get("RANK", "0")) != 0:  # torchrun: only rank 0 reports
        sys.exit(0 if finite else 1)
    if result.finished_before:
        summary["finished_before"] = True
        if json_mode:
            report(summary, 0, True)
        click.echo(f"sgv3d train: {run} is finished ({result.epoch} epochs, {result.step} steps, last epoch's loss "
                   f"{result.loss:.4f}); nothing to do: pass a larger --epochs to train on -> {last_checkpoint(run)}")
        sys.exit(0)
    if json_mode:
        report(summary, 0 if finite else 1, True)
    click.echo(f"sgv3d train: {result.epoch} epochs, {result.step} steps, loss {result.loss:.4f}, "
               f"{result.images_per_second:.2f} img/s -> {last_checkpoint(run)}")
    sys.exit(0 if finite else 1)
