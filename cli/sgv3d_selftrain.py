"""``sgv3d selftrain``: teacher -> pseudo-labels -> SSDG -> student, for N rounds."""
from __future__ import annotations

import shutil
from pathlib import Path

import click

from sgv3d_cli.options import (
    DEFAULT_PRESET,
    backbone_weights_options,
    detector_options,
    device_option,
    guarded,
    height_mode_option,
    images_per_background_option,
    json_option,
    max_height_diff_option,
    overwrite_option,
    placement_option,
    shadow_option,
    quiet_option,
    report,
    seed_option,
    segmenter_name,
    segmenter_option,
    sources_per_image_option,
    t_conf_option,
    t_iou_option,
)
from sgv3d_cli.selftrain import (LOOP_MARKERS, STUDENT_INITS, SelfTrainConfig, checkpoint_of, format_ap_table, self_train,
                               selftrain_config)
from sgv3d_cli.steps import StepFailed
from sgv3d_data.output_guard import check_removable
from sgv3d_data.pipeline.segmenters import SegmenterError
from sgv3d_det.model.backbones.resnet import WeightsError
from sgv3d_det.model.pretrained import MissingWeightsError, check_backbone_weights

_shards = click.Path(exists=True, file_okay=False, path_type=Path)


@click.command("selftrain")
@click.option("--labeled", required=True, type=_shards, help="Labelled shard set of the known cameras.")
@click.option("--unlabeled", required=True, type=_shards, help="Unlabelled shard set of the new camera(s).")
@click.option("--val", default=None, type=_shards,
              help="Labelled shard set of the new camera(s) to evaluate on [default: none, no AP is computed].")
@click.option("--out", required=True, type=click.Path(file_okay=False, path_type=Path),
              help="Folder of every step's output (rerunning with the same --out resumes).")
@click.option("--rounds", type=click.IntRange(min=0), default=5, show_default=True,
              help="Student rounds after the teacher.")
@detector_options
@backbone_weights_options
@click.option("--epochs", type=click.IntRange(min=1), default=None, help="Teacher epochs [default: the preset's].")
@click.option("--student-epochs", type=click.IntRange(min=1), default=None, help="Student epochs [default: --epochs].")
@click.option("--student-steps", type=click.IntRange(min=1), default=None,
              help="Train each student about this many steps instead, its epochs set from the size of its composed set "
              "[default: --student-epochs].")
@t_conf_option
@click.option("--background-t-conf", type=click.FloatRange(0.0, 1.0), default=SelfTrainConfig.background_t_conf,
              show_default=True, help="Teacher detections above this score are left out of the new cameras' "
              "background median (looser than --t-conf: a missed road user stays in every composed image).")
@t_iou_option
@placement_option
@shadow_option
@segmenter_option
@height_mode_option
@max_height_diff_option
@sources_per_image_option
@images_per_background_option
@click.option("--score-threshold", type=click.FloatRange(0, 1), default=SelfTrainConfig.score_threshold,
              show_default=True, help="Every model's predictions (pseudo-labels and validation) keep boxes scoring "
                                      "above this (as sgv3d predict --score-threshold).")
@click.option("--student-init", type=click.Choice(STUDENT_INITS), default=SelfTrainConfig.student_init,
              show_default=True, help="Where each student starts: the preset's (ImageNet) weights, as in the paper, "
              "or its teacher's.")
@click.option("--pseudo-frames", is_flag=True,
              help="Also train students on the pseudo-labelled frames (their missed road users count as background).")
@seed_option
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Local worker processes of every SSDG step.")
@device_option
@overwrite_option
@quiet_option
@json_option
@guarded(out="out", inputs=("labeled", "unlabeled", "val"))
def command(labeled, unlabeled, val, out, rounds, preset, no_bsm, fg_threshold, no_pose_aug, batch_size, lr,
            backbone_weights, from_scratch, epochs, student_epochs, student_steps, t_conf, background_t_conf, t_iou,
            placement, shadow, segmenter, height_mode, max_height_diff, sources_per_image, images_per_background, score_threshold,
            student_init, pseudo_frames, seed, workers, device, overwrite, quiet, json_mode):
    """Self-train a detector for new cameras: teacher, SSDG, student (paper section 3.2).

    Round 0 trains the teacher on LABELED; each round predicts UNLABELED, keeps
    predictions above --t-conf, extracts the new cameras' backgrounds (leaving out
    detections above --background-t-conf), pastes the
    labelled and pseudo-labelled instances into them (rectified, IoU-gated) and trains
    a student on labelled + composed data, which becomes the next teacher. Every
    model is scored on VAL (when given). Rerunning with the same --out resumes; --overwrite starts over.
    """
    try:
        config = selftrain_config(rounds=rounds, preset=preset or DEFAULT_PRESET, epochs=epochs,
                                  student_epochs=student_epochs, t_conf=t_conf,
                                  background_t_conf=background_t_conf, t_iou=t_iou, placement=placement, shadow=shadow,
                                  segmenter=segmenter_name(segmenter, has_backgrounds=True),
                                  height_mode=height_mode, max_height_diff=max_height_diff,
                                  images_per_background=images_per_background,
                                  seed=seed, bsm=not no_bsm, pseudo_frames=pseudo_frames, t_fg=fg_threshold,
                                  workers=workers, device=device, backbone_weights=backbone_weights,
                                  from_scratch=from_scratch, pose_aug=not no_pose_aug,
                                  student_init=student_init, batch_size=batch_size, lr=lr,
                                  sources_per_image=sources_per_image, score_threshold=score_threshold,
                                  student_steps=student_steps)
        check_backbone_weights(config.teacher.backbone)
    except (MissingWeightsError, WeightsError) as err:
        raise click.UsageError(str(err)) from None
    try:
        config.segment.create()
    except SegmenterError as err:
        raise click.BadParameter(str(err), param_hint="--segmenter") from None
    if overwrite and out.is_dir() and any(out.iterdir()):
        check_removable(out, LOOP_MARKERS)
        shutil.rmtree(out)
    try:
        table = self_train(labeled, unlabeled, val, out, config, quiet=quiet)
    except StepFailed as err:
        raise click.ClickException(f"{err} (see {out / 'steps.log'})") from None
    last = checkpoint_of(out / f"round-{rounds}" / ("student" if rounds else "teacher"))
    if json_mode:
        report({"command": "sgv3d selftrain", "out": str(out), "rounds": table, "checkpoint": str(last),
                **({"ap_per_round": str(out / "ap_per_round.png")} if val is not None else {})}, 0, True)
    if val is None:
        click.echo(f"sgv3d selftrain: {rounds} rounds, no --val so no AP; last model: {last}")
        return
    click.echo(format_ap_table(table))
    click.echo(f"AP per round: {out / 'ap_per_round.png'}")
