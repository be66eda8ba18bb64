"""The synthetic heterologous benchmark: the counterpart of SGV3D's Tables 3 and 7.

A synthetic world with labelled scenes (known cameras) and one new scene. For each
training seed it trains and scores on the new scene's val frames:

* ``baseline``   — BEVHeight (BSM off), trained on the known cameras only;
* ``bsm``        — + background suppression;
* ``bsm_ssdg``   — + SSDG self-training, after 1 round and after ``--rounds`` rounds;
* ``homologous`` — reference trained on labelled frames of the new scene itself;
* the controls (:mod:`sgv3d_cli.benchmark_controls`), each for as many steps as the
  teacher: ``labeled_plus_new_truth`` (the labelled set plus the new scene's unlabelled
  frames with their true labels) and ``oracle_composition`` (the labelled set plus images
  composed from the new scene's own labelled instances on its background).

The run counts as converged when ``labeled_plus_new_truth`` reaches 80 % of the
homologous reference, and that reference has learnt the new camera (10 AP3D or more;
``convergence`` in the results file,
:func:`~sgv3d_data.evaluation.comparison.convergence_verdict`); when it does not, the
file's ``verdict`` and the printed tables say so, and the paired differences are not
printed: such a run measures the training budget, not the methods.

Reports Vehicle / Pedestrian / Cyclist AP3D|R40 moderate (loose IoU), means over seeds
and per seed, with 95 % bootstrap intervals (val frames and seeds resampled) for every
method and for the paired differences (BSM - baseline, SSDG - BSM, round k - round k-1),
to ``docs/results/heterologous.json`` (layout: ``sgv3d_data.evaluation.comparison``; the
steps every model trained under ``settings.steps_per_model``) and a table on stdout.

Usage: python bench/heterologous.py [--seeds 0 1 2] [--rounds 1] [--frames 30] [--val-frames 110]
                                    [--frame-interval 10] [--epochs 64] [--student-steps 3840 | 0 --student-epochs N]
                                    [--homologous-epochs 192] [--t-conf 0.7] [--t-iou 0.25] [--t-fg 0.55]
                                    [--unlabeled-share 1.0] [--pseudo-frames]
                                    [--parallel 3] [--bootstrap 1000] [--out bench_out/heterologous]
                                    [--records DIR]

The defaults are the run recorded in docs/results.md. ``bench/heterologous_ablations.py``
varies one setting at a time against this run's own teachers and students.

``--parallel N`` trains N jobs at once (:data:`JOBS`: per seed the self-training loop,
the baseline, the homologous reference and each control), each in its own process with
``cores / N`` threads (on a 2-core CPU two single-threaded trainings get more done than
one two-threaded one), so even one seed keeps every core busy. Every step is resumable:
rerunning the same command continues.

``--records DIR`` keeps each seed it trains as ``DIR/seedN.npz`` (every method's
val-frame predictions, :mod:`sgv3d_data.evaluation.prediction_record`) and ``seedN.json``
(the settings, diagnostics, steps and the command that measured it). A later run with the
same settings scores a recorded seed from its record instead of training it again, so the
seeds of a benchmark too long for one sitting can be measured one invocation (or one
machine) at a time and scored together, with the same bootstrap draws; a record measured
with other settings is refused (exit 2). ``seeds_from_records`` in the results file lists
the seeds that came from records.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2

from _processes import run_in_processes
from sgv3d_cli.benchmark_world import WorldConfig, benchmark_world
from sgv3d_cli.compare import prediction_sheet
from sgv3d_cli.benchmark_controls import CONTROLS, control_data, train_control
from sgv3d_cli.selftrain import checkpoint_of, detector_config, self_train, selftrain_config
from sgv3d_cli.selftrain_diagnostics import round_diagnostics, summary_over_seeds
from sgv3d_cli.steps import Steps
from sgv3d_cli.viz import draw_ap_per_round
from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.comparison import heterologous_results
from sgv3d_data.evaluation.inputs import EvalInputError
from sgv3d_data.evaluation.prediction_record import load_prediction_record, save_prediction_record
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.train.curves import trained_steps
from sgv3d_det.train.loop import epochs_for_steps

CLASSES = {"vehicle": "Car", "pedestrian": "Pedestrian", "cyclist": "Cyclist"}


def scores(row: dict) -> dict:
    return {f"{name}_ap3d_moderate": float(row[cls]) for name, cls in CLASSES.items()}


#: A seed's training jobs, each in its own process under ``--parallel``: the methods it gives.
JOBS = ("bsm_ssdg", "baseline", "homologous", *CONTROLS)


def run_job(out: Path, shards: dict, seed: int, job: str, rounds: int, epochs: dict, ssdg_options: dict,
            model_options: dict) -> dict:
    """Train and score one job of one seed (:data:`JOBS`); its part of the seed's result.

    ``epochs``: ``{"teacher", "student", "homologous"}`` epochs (None: the preset's) and
    ``"student_steps"`` (None: the student trains ``epochs["student"]`` epochs);
    ``ssdg_options``: :func:`~sgv3d_cli.selftrain.selftrain_config` knobs of the SSDG rounds (t_conf, ...);
    ``model_options``: its ``preset`` and ``backbone_weights``, for every model.
    A control's data must exist (:func:`control_sets`).
    """
    seed_dir = out / f"seed{seed}"
    base = dict(seed=seed, epochs=epochs["teacher"], student_epochs=epochs["student"], **model_options)
    if job == "baseline":
        table = self_train(shards["labeled"], shards["unlabeled"], shards["val"], seed_dir / "baseline",
                           selftrain_config(rounds=0, bsm=False, **base), quiet=True)
        return {"baseline": scores(table[0])}
    if job == "bsm_ssdg":
        table = self_train(shards["labeled"], shards["unlabeled"], shards["val"], seed_dir / "bsm_ssdg",
                           selftrain_config(rounds=rounds, student_steps=epochs["student_steps"], **base,
                                            **ssdg_options), quiet=True)
        return {"bsm": scores(table[0]), "bsm_ssdg_1round": scores(table[1]) if rounds >= 1 else None,
                "bsm_ssdg": scores(table[-1]), "rounds": [scores(row) for row in table]}
    if job == "homologous":
        table = self_train(shards["homologous"], shards["unlabeled"], shards["val"], seed_dir / "homologous",
                           selftrain_config(rounds=0, seed=seed, epochs=epochs["homologous"], **model_options),
                           quiet=True)
        return {"homologous": scores(table[0])}
    steps = Steps(seed_dir / f"{job}.steps.log", quiet=True)
    sources = control_sets(seed_dir, shards, seed, model_options)[job]
    teacher_steps = epochs["teacher"] * len(ShardReader([shards["labeled"]]))
    detector = detector_config(model_options["preset"], seed=seed, backbone_weights=model_options["backbone_weights"],
                               epochs=epochs_for_steps(teacher_steps, len(ShardReader(sources))))
    return {"controls": {job: scores(train_control(sources, shards["val"], seed_dir / job, detector, steps))}}


def control_sets(seed_dir: Path, shards: dict, seed: int, model_options: dict) -> dict[str, list]:
    """The controls' training sets of one seed (:mod:`sgv3d_cli.benchmark_controls`, made once
    under ``SEED_DIR/controls``). Each control trains for as many steps as the teacher."""
    return control_data(shards["labeled"], shards["homologous"], seed_dir / "controls",
                        selftrain_config(rounds=1, seed=seed, **model_options),
                        Steps(seed_dir / "controls.log", quiet=True))


def seed_result(parts: list[dict]) -> dict:
    """One seed's result from its jobs' parts (:func:`run_job`): the methods and ``controls``."""
    result = {"controls": {}}
    for part in parts:
        result["controls"].update(part.get("controls", {}))
        result.update({k: v for k, v in part.items() if k != "controls"})
    return result


def steps_per_model(seed_dir: Path, rounds: int) -> dict:
    """The steps every model of one seed trained (from the runs' own metrics)."""
    runs = {"baseline": seed_dir / "baseline" / "round-0" / "teacher",
            "bsm": seed_dir / "bsm_ssdg" / "round-0" / "teacher",
            **{f"student_round_{k}": seed_dir / "bsm_ssdg" / f"round-{k}" / "student" for k in range(1, rounds + 1)},
            "homologous": seed_dir / "homologous" / "round-0" / "teacher",
            **{name: seed_dir / name / "model" for name in CONTROLS}}
    return {name: trained_steps(run) for name, run in runs.items()}


def run_jobs(argv: list, args, shards: dict, seeds: list[int] | None = None) -> list[dict]:
    """Every (seed, job) of ``seeds`` (default ``args.seeds``) on the world's ``shards``
    (:func:`world_of`), one child process each, ``args.parallel`` at a time (``--parallel 1``:
    in this process); the per-seed results, in ``seeds`` order.

    The controls' data of every seed are made first, here, so that the two control jobs
    of a seed do not both make them. A child gets this command's own ``argv`` followed by
    ``--job SEED JOB --job-result PATH``, so every option reaches it without being listed twice.
    """
    seeds = args.seeds if seeds is None else seeds
    epochs, options = epochs_of(args), model_options_of(args)
    for seed in seeds:
        control_sets(args.out / f"seed{seed}", shards, seed, options)
    pieces = [(seed, job) for seed in seeds for job in JOBS]
    if args.parallel <= 1:
        parts = {(seed, job): run_job(args.out, shards, seed, job, args.rounds, epochs, ssdg_options_of(args), options)
                 for seed, job in pieces}
    else:
        def command_of(piece):
            seed, job = piece
            stem = args.out / f"seed{seed}" / job
            path, log = Path(f"{stem}.result.json"), Path(f"{stem}.log")
            return [__file__, *argv, "--job", str(seed), job, "--job-result", str(path)], path, log

        parts = run_in_processes(pieces, command_of, args.parallel)
    return [seed_result([parts[seed, job] for job in JOBS]) for seed in seeds]


def write_figures(args, shards: dict, rounds: list[dict], trained: list[int]) -> None:
    """AP per round (means over seeds) and baseline vs the last student on val frames (the
    first seed trained by this invocation; none when every seed came from a record)."""
    args.figures.mkdir(parents=True, exist_ok=True)
    table = [{"round": k, "model": "teacher" if k == 0 else "student",
              **{cls: row[f"{name}_ap3d_moderate"] for name, cls in CLASSES.items()},
              **{f"{cls}_ci95": row["ci95_by_class"][name] for name, cls in CLASSES.items()}}
             for k, row in enumerate(rounds)]
    cv2.imwrite(str(args.figures / "heterologous_ap_per_round.png"), draw_ap_per_round(table))
    if not trained:
        return
    seed_dir = args.out / f"seed{trained[0]}"
    last = seed_dir / "bsm_ssdg" / f"round-{args.rounds}" / ("student" if args.rounds else "teacher")
    prediction_sheet(shards["val"], {"baseline": checkpoint_of(seed_dir / "baseline" / "round-0" / "teacher"),
                                     "SGV3D": checkpoint_of(last)},
                     args.figures / "heterologous_predictions.png")


def val_predictions(seed_dir: Path, rounds: int) -> dict[str, Path]:
    """Where one seed's methods wrote their val-frame predictions (``self_train``'s layout):
    ``{"baseline", "round-0" .. "round-K", "homologous", control: folder}``."""
    return {"baseline": seed_dir / "baseline" / "round-0" / "val-predictions",
            **{f"round-{k}": seed_dir / "bsm_ssdg" / f"round-{k}" / "val-predictions" for k in range(rounds + 1)},
            "homologous": seed_dir / "homologous" / "round-0" / "val-predictions",
            **{name: seed_dir / name / "val-predictions" for name in CONTROLS}}


def measured_seed(args, shards: dict, seed: int, scores_of_jobs: dict) -> dict:
    """One seed trained by this invocation, as :func:`recorded_seed` gives a recorded one:
    ``{"predictions": {method: {frame_id: EvalFrame}}, "diagnostics", "steps_per_model", "scores"}``."""
    seed_dir = args.out / f"seed{seed}"
    return {"predictions": {method: load_frames(folder, predictions=True)
                            for method, folder in val_predictions(seed_dir, args.rounds).items()},
            "diagnostics": diagnostics_of(args, {seed: seed_dir / "bsm_ssdg"}, shards)["per_seed"][str(seed)],
            "steps_per_model": steps_per_model(seed_dir, args.rounds), "scores": scores_of_jobs}


def record_path(records: Path, seed: int) -> Path:
    """A seed's prediction record in ``--records`` (:mod:`sgv3d_data.evaluation.prediction_record`)."""
    return records / f"seed{seed}.npz"


def record_seed(args, seed: int, run: dict, settings: dict, command: str) -> None:
    """Keep ``run`` (:func:`measured_seed`) under ``--records``, with the settings it was measured with."""
    save_prediction_record(record_path(args.records, seed), run["predictions"], {
        "seed": seed, "settings": settings, "diagnostics": run["diagnostics"],
        "steps_per_model": run["steps_per_model"], "scores": run["scores"],
        "command": command, "measured": time.strftime("%Y-%m-%d")})


def recorded_seed(args, seed: int, settings: dict) -> dict | None:
    """The seed's record under ``--records`` (None when there is none); SystemExit (exit 2,
    naming the file and the settings that differ) when it was measured with other settings."""
    if args.records is None or not record_path(args.records, seed).exists():
        return None
    path = record_path(args.records, seed)
    try:
        predictions, info = load_prediction_record(path)
    except EvalInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from exc
    if info.get("settings") != settings:
        theirs = info.get("settings") or {}
        differ = sorted(k for k in set(theirs) | set(settings) if theirs.get(k) != settings.get(k))
        print(f"error: {path} was measured with other settings ({', '.join(differ)}): pass another --records "
              f"folder, or move that record away to train seed {seed} again", file=sys.stderr)
        raise SystemExit(2)
    return {"predictions": predictions, "diagnostics": info["diagnostics"], "steps_per_model": info["steps_per_model"],
            "scores": info["scores"], "command": info.get("command")}


def results_with_intervals(args, shards: dict, settings: dict, runs: dict[int, dict]) -> dict:
    """The results file: every method's per-frame predictions of ``runs`` (``{seed: run}``,
    :func:`measured_seed` or :func:`recorded_seed`, in ``args.seeds`` order), scored with
    bootstrap intervals."""
    per_seed = [runs[seed]["predictions"] for seed in args.seeds]
    return heterologous_results(
        load_frames(shards["val"], predictions=False), seeds=args.seeds, settings=settings,
        baseline=[p["baseline"] for p in per_seed], homologous=[p["homologous"] for p in per_seed],
        rounds=[[p[f"round-{k}"] for p in per_seed] for k in range(args.rounds + 1)], resamples=args.bootstrap,
        controls={name: [p[name] for p in per_seed] for name in CONTROLS})


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """The options that fix the world, the training and SSDG (shared with the ablations, so
    that an ablation runs with exactly the settings of the run it is compared with)."""
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    add_world_options(parser)
    parser.add_argument("--epochs", type=int, default=64,
                        help="teacher and baseline epochs (64 of 60 frames: 3,840 steps, the converged budget)")
    parser.add_argument("--student-epochs", type=int, default=5,
                        help="student epochs (its set is about 100 images to the teacher's 60)")
    parser.add_argument("--student-steps", type=int, default=3840,
                        help="each student's budget in steps (one image each); 0: train --student-epochs instead")
    parser.add_argument("--homologous-epochs", type=int, default=192,
                        help="epochs of the reference trained on the new scene's 20 frames (as many steps as 64 of 60)")
    parser.add_argument("--preset", default="tiny", help="detector preset of every model (r50 / r101: on a GPU)")
    parser.add_argument("--backbone-weights", type=Path, default=None,
                        help="torchvision ImageNet ResNet .pth, required by r50 / r101")
    parser.add_argument("--t-conf", type=float, default=0.7, help="pseudo-label confidence threshold")
    parser.add_argument("--t-iou", type=float, default=0.25, help="compose 2D-IoU gate")
    parser.add_argument("--t-fg", type=float, default=None, help="BSM foreground threshold (default: the preset's)")
    parser.add_argument("--pseudo-frames", action="store_true",
                        help="students also train on the pseudo-labelled frames themselves")
    parser.add_argument("--parallel", type=int, default=3,
                        help="trainings at once, one process each (3 balances one seed's jobs: the loop's two "
                             "trainings beside two others each)")
    parser.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples of the 95 %% intervals")
    parser.add_argument("--out", type=Path, default=Path("bench_out/heterologous"))
    parser.add_argument("--records", type=Path, default=None,
                        help="keep each trained seed's predictions here (seedN.npz + .json), and score the seeds "
                             "found here with the same settings instead of training them again")


def add_world_options(parser: argparse.ArgumentParser) -> None:
    """The options that fix the benchmark world (shared with the convergence curves)."""
    parser.add_argument("--frames", type=int, default=30,
                        help="labelled frames per known scene (the new scene's first 2/3 of this are unlabelled)")
    parser.add_argument("--val-frames", type=int, default=110,
                        help="the new camera's validation frames (at least; the world renders 3x as many per scene)")
    parser.add_argument("--frame-interval", type=float, default=10.0,
                        help="simulated seconds between frames: 10 s spreads 20 frames over about 5 signal cycles")
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--unlabeled-share", type=float, default=1.0,
                        help="share of the new scene's unlabelled frames that SSDG sees")


def world_config_of(args) -> WorldConfig:
    """The benchmark world that ``args`` describe."""
    return WorldConfig(frames=args.frames, val_frames=args.val_frames, size=args.size,
                       frame_interval=args.frame_interval, unlabeled_share=args.unlabeled_share)


def world_of(args) -> dict[str, Path]:
    """The world and shard sets of ``args`` (made once; later calls reuse them)."""
    args.out.mkdir(parents=True, exist_ok=True)
    return benchmark_world(args.out, world_config_of(args), Steps(args.out / "steps.log", quiet=True))


def epochs_of(args) -> dict:
    """Teacher, student and homologous-reference epochs of ``args``."""
    return {"teacher": args.epochs, "student": args.student_epochs or args.epochs,
            "student_steps": args.student_steps or None, "homologous": args.homologous_epochs or args.epochs}


def ssdg_options_of(args) -> dict:
    """The :func:`~sgv3d_cli.selftrain.selftrain_config` knobs of the SSDG rounds in ``args``."""
    return {"t_conf": args.t_conf, "t_iou": args.t_iou, "t_fg": args.t_fg, "pseudo_frames": args.pseudo_frames}


def model_options_of(args) -> dict:
    """The detector of every model in ``args``: preset and backbone weights."""
    return {"preset": args.preset, "backbone_weights": args.backbone_weights}


def settings_of(args) -> dict:
    """The settings stored in a results file."""
    return {"frames_per_scene": args.frames, "val_frames_requested": args.val_frames,
            "frame_interval_s": args.frame_interval, "size": args.size, "epochs": epochs_of(args),
            "preset": args.preset, "unlabeled_share": args.unlabeled_share, **ssdg_options_of(args)}


def diagnostics_of(args, runs: dict, shards: dict) -> dict:
    """Why, not only how much: per seed and averaged over seeds, the pseudo-labels' precision
    and recall against the synthetic truth, objects per composed image and the new camera's
    background ghost share (:mod:`sgv3d_cli.selftrain_diagnostics`) of the self-training
    folders ``runs`` (``{seed: folder}``) in the world of ``args``."""
    new_camera = world_config_of(args).new_camera
    return diagnostics_over_seeds({str(seed): round_diagnostics(folder, shards["homologous"], args.out / "world",
                                                                new_camera) for seed, folder in runs.items()})


def diagnostics_over_seeds(per_seed: dict) -> dict:
    """The results file's ``diagnostics``: ``per_seed`` (``{seed: round_diagnostics}``) and their means."""
    return {"mean_over_seeds": summary_over_seeds(list(per_seed.values())), "per_seed": per_seed}


def diagnostics_table(summary: dict) -> str:
    """A Markdown table of :func:`~sgv3d_cli.selftrain_diagnostics.summary_over_seeds`."""
    def f(v, spec=".2f"):
        return "-" if v is None else format(v, spec)

    lines = [f"new-camera background: ghost share {f(summary['background_ghost_share'], '.4f')}; the boxes that "
             f"masked it: vehicle precision {f(summary['background_boxes_vehicle_precision'])}, recall "
             f"{f(summary['background_boxes_vehicle_recall'])}", "",
             "| round | teacher's max score | its detections > 0.3 / 0.5 / 0.7 / 0.9 | pseudo-labels | vehicle "
             "precision | vehicle recall (moderate) | objects / composed image (vehicles) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in summary["rounds"]:
        above = " / ".join(f(v, ".1f") for v in r["teacher_detections_above"].values())
        lines.append(f"| {r['round']} | {f(r['teacher_max_score'])} | {above} | {f(r['pseudo_labels'], '.1f')} | "
                     f"{f(r['vehicle_precision'])} | "
                     f"{f(r['vehicle_recall'])} ({f(r['vehicle_recall_moderate'])}) | "
                     f"{f(r['objects_per_image'], '.1f')} ({f(r['vehicles_per_image'], '.1f')}) |")
    return "\n".join(lines)


def verdict_line(convergence: dict) -> str:
    """One line: whether the run is converged (its controls' verdict) and what it may claim."""
    share = "-" if convergence["share_of_homologous"] is None else f"{convergence['share_of_homologous']:.0%}"
    head = (f"labelled + the new camera's true labels: {convergence['labeled_plus_new_truth']:.2f} AP3D, {share} of "
            f"the homologous reference's {convergence['homologous']:.2f} ({convergence['required_share']:.0%} asked, "
            f"with the reference at {convergence['min_reference_ap']:g} or more)")
    if convergence["converged"]:
        return f"**Converged**: {head}."
    return (f"**Not converged**: {head}. The models have not learnt what they are shown, so this run measures "
            f"the training budget, not the methods: it claims nothing about BSM or SSDG.")


def results_markdown(result: dict) -> str:
    """The results file as Markdown: the convergence verdict, methods and controls (mean, 95 % CI,
    per seed), rounds, the paired differences (only when converged) and the diagnostics."""
    def ci(e, key="ci95"):
        return f"[{e[key][0]:.1f}, {e[key][1]:.1f}]"

    methods = [(result[key], name) for key, name in (
        ("baseline", "BEVHeight baseline (BSM off)"), ("bsm", "+ BSM (round 0, the teacher)"),
        ("bsm_ssdg", f"+ BSM + SSDG ({len(result['rounds']) - 1} rounds)"),
        ("homologous", "homologous reference (trained on the new camera)"))]
    controls = result.get("controls", {})
    methods += [(controls[key], name) for key, name in (
        ("labeled_plus_new_truth", "control: labelled + the new camera's frames with true labels"),
        ("oracle_composition", "control: labelled + oracle composition")) if key in controls]
    convergence = result.get("convergence")
    lines = [verdict_line(convergence), ""] if convergence else []
    lines += ["| method | Vehicle AP3D [95 % CI] | per seed | Pedestrian | Cyclist |",
              "| --- | --- | --- | --- | --- |"]
    for e, name in methods:
        seeds = " / ".join(f"{s['vehicle_ap3d_moderate']:.1f}" for s in e["per_seed"])
        lines.append(f"| {name} | **{e['vehicle_ap3d_moderate']:.2f}** {ci(e)} | {seeds} | "
                     f"{e['pedestrian_ap3d_moderate']:.2f} | {e['cyclist_ap3d_moderate']:.2f} |")
    lines += ["", "| round | model | Vehicle AP3D [95 % CI] | per seed |", "| --- | --- | --- | --- |"]
    for r in result["rounds"]:
        seeds = " / ".join(f"{s['vehicle_ap3d_moderate']:.1f}" for s in r["per_seed"])
        lines.append(f"| {r['round']} | {r['model']} | {r['vehicle_ap3d_moderate']:.2f} {ci(r)} | {seeds} |")
    if convergence is None or convergence["converged"]:
        lines += ["", "| difference (Vehicle AP3D) | mean [95 % CI] |", "| --- | --- |"]
        for name, d in result["differences"].items():
            lines.append(f"| {name} | {d['mean']:+.2f} [{d['ci95'][0]:+.1f}, {d['ci95'][1]:+.1f}] |")
    return "\n".join(lines + ["", diagnostics_table(result["diagnostics"]["mean_over_seeds"])])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_options(parser)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--json", type=Path, default=Path("docs/results/heterologous.json"))
    parser.add_argument("--figures", type=Path, default=Path("docs/images"),
                        help="where heterologous_ap_per_round.png and heterologous_predictions.png go")
    parser.add_argument("--job", nargs=2, help=argparse.SUPPRESS)  # child process of --parallel: SEED JOB
    parser.add_argument("--job-result", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    start = time.monotonic()
    shards = world_of(args)
    if args.job:
        seed, job = int(args.job[0]), args.job[1]
        part = run_job(args.out, shards, seed, job, args.rounds, epochs_of(args), ssdg_options_of(args),
                       model_options_of(args))
        args.job_result.write_text(json.dumps(part, indent=2) + "\n")
        return
    command = "python bench/heterologous.py " + " ".join(sys.argv[1:] if argv is None else argv)
    settings = {**settings_of(args), "rounds": args.rounds}
    runs = {seed: run for seed in args.seeds if (run := recorded_seed(args, seed, settings)) is not None}
    trained = [seed for seed in args.seeds if seed not in runs]
    if trained:
        parts = run_jobs(sys.argv[1:] if argv is None else list(argv), args, shards, trained)
        for seed, part in zip(trained, parts):
            runs[seed] = measured_seed(args, shards, seed, part)
            if args.records is not None:
                record_seed(args, seed, runs[seed], settings, command)
    first = runs[args.seeds[0]]
    result = results_with_intervals(args, shards, {**settings, "steps_per_model": first["steps_per_model"]}, runs)
    if "convergence" in result:
        result["verdict"] = verdict_line(result["convergence"]).replace("**", "")
    result["diagnostics"] = diagnostics_over_seeds({str(seed): runs[seed]["diagnostics"] for seed in args.seeds})
    result.update(per_seed_steps={str(seed): runs[seed]["scores"] for seed in args.seeds},
                  steps_per_model_per_seed={str(seed): runs[seed]["steps_per_model"] for seed in args.seeds},
                  commands=list(dict.fromkeys([command, *(runs[s].get("command") or command for s in args.seeds)])),
                  seeds_from_records=[seed for seed in args.seeds if seed not in trained],
                  seconds_this_invocation=round(time.monotonic() - start, 1))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    write_figures(args, shards, result["rounds"], trained)
    print(results_markdown(result))
    print(f"wrote {args.json} in {result['seconds_this_invocation']:.0f} s")


if __name__ == "__main__":
    main()
