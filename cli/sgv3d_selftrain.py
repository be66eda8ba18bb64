"""``sgv3d selftrain``: teacher -> pseudo-labels -> SSDG -> student, for N rounds."""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.options import device_option, quiet_option
from sgv3d_cli.selftrain import format_ap_table, self_train, selftrain_config
from sgv3d_cli.steps import StepFailed
from sgv3d_data.pipeline.segmenters import SegmenterError
from sgv3d_det.presets import PRESETS

_shards = click.Path(exists=True, file_okay=False, path_type=Path)


@click.command("selftrain")
@click.option("--labeled", required=True, type=_shards, help="Labelled shard set of the known cameras.")
@click.option("--unlabeled", required=True, type=_shards, help="Unlabelled shard set of the new camera(s).")
@click.option("--val", required=True, type=_shards, help="Labelled shard set of the new camera(s) to evaluate on.")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path))
@click.option("--rounds", type=click.IntRange(min=0), default=5, show_default=True)
@click.option("--preset", type=click.Choice(sorted(PRESETS)), default="tiny", show_default=True)
@click.option("--epochs", type=click.IntRange(min=1), default=None, help="Teacher epochs (default: the preset's).")
@click.option("--student-epochs", type=click.IntRange(min=1), default=None, help="Student epochs (default: --epochs).")
@click.option("--t-conf", type=click.FloatRange(0, 1), default=0.7, show_default=True)
@click.option("--t-iou", type=click.FloatRange(0, 1), default=0.25, show_default=True)
@click.option("--segmenter", default="bgdiff", show_default=True)
@click.option("--height-mode", type=click.Choice(["ray", "shift"]), default="ray", show_default=True,
              help="How rectify moves objects into a new camera: ray (every labelled camera feeds it) or "
                   "shift (Eq. 11, only sources within --max-height-diff).")
@click.option("--max-height-diff", type=click.FloatRange(min=0), default=0.5, show_default=True,
              help="With --height-mode shift: largest camera-height difference (m) of a source.")
@click.option("--images-per-background", type=click.IntRange(min=1), default=40, show_default=True)
@click.option("--no-bsm", is_flag=True, help="Train without background suppression (BEVHeight baseline).")
@click.option("--t-fg", type=click.FloatRange(0, 1, min_open=True, max_open=True), default=None,
              help="BSM foreground threshold T_fg [default: the preset's, 0.55].")
@click.option("--pseudo-frames", is_flag=True,
              help="Also train students on the pseudo-labelled frames (their missed road users count as background).")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Local worker processes of every SSDG step.")
@device_option
@quiet_option
def command(labeled, unlabeled, val, out, rounds, preset, epochs, student_epochs, t_conf, t_iou, segmenter, height_mode,
            max_height_diff, images_per_background, no_bsm, t_fg, pseudo_frames, seed, workers, device, quiet):
    """Self-train a detector for new cameras: teacher, SSDG, student (paper section 3.2).

    Round 0 trains the teacher on LABELED; each round predicts UNLABELED, keeps
    predictions above --t-conf, extracts the new cameras' backgrounds, pastes the
    labelled and pseudo-labelled instances into them (rectified, IoU-gated) and trains
    a student on labelled + composed data, which becomes the next teacher. Every
    model is scored on VAL. Rerunning with the same --out resumes.
    """
    config = selftrain_config(rounds=rounds, preset=preset, epochs=epochs, student_epochs=student_epochs,
                              t_conf=t_conf, t_iou=t_iou, segmenter=segmenter, height_mode=height_mode,
                              max_height_diff=max_height_diff,
                              images_per_background=images_per_background, seed=seed, bsm=not no_bsm,
                              pseudo_frames=pseudo_frames, t_fg=t_fg, workers=workers, device=device)
    try:
        config.segment.create()
    except SegmenterError as err:
        raise click.BadParameter(str(err), param_hint="--segmenter") from None
    try:
        table = self_train(labeled, unlabeled, val, out, config, quiet=quiet)
    except StepFailed as err:
        raise click.ClickException(f"{err} (see {out / 'steps.log'})") from None
    click.echo(format_ap_table(table))
    click.echo(f"AP per round: {out / 'ap_per_round.png'}")
