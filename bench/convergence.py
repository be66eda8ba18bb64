"""Convergence curves: Vehicle AP3D on the new camera against training steps, five models.

For every step count of ``--steps`` and every seed, on the world of ``bench/heterologous.py``
(:mod:`sgv3d_cli.benchmark_world`, the same options), it trains from the preset's
initialisation and scores on the new camera's val frames, as that benchmark scores:

* ``teacher``: the labelled cameras only (the BSM teacher of the self-training loop);
* ``homologous``: the new camera's 20 frames with their labels only (the reference);
* ``labeled_plus_new_truth``: the labelled set plus those 20 frames with their true labels
  (the ceiling of pseudo-labelling; :mod:`sgv3d_cli.benchmark_controls`);
* ``oracle_composition``: the labelled set plus images composed from the new camera's own
  labelled instances on its background;
* ``loop_composition``: the labelled set plus the images the loop composes, one SSDG round
  after the teacher of the same step count (``sgv3d selftrain``'s library calls).

Every model gets about the same number of steps (one image per step): its epochs are the
step count divided by its set's size (:func:`sgv3d_det.train.loop.epochs_for_steps`), and
the results record each model's actual steps. Each model's Vehicle / Pedestrian / Cyclist
AP3D|R40 moderate (loose IoU) comes with the 95 % bootstrap interval of
``bench/heterologous.py`` (the same frame draws for every model and step count, seeds
resampled when several), and for each model the paired difference between consecutive
step counts: a model has stopped improving at the first step count after which the gain's
interval holds 0 (``flat_from_steps``). At each step count the run's convergence verdict
(:func:`sgv3d_data.evaluation.comparison.convergence_verdict`: the labelled set plus the new
camera's true labels at >= 80 % of the homologous reference, itself at >= 10 AP3D); the
converged budget is the
largest ``flat_from_steps`` over the models when the verdict there is "converged" (None
otherwise: a model still improves, or all are flat short of what they are shown).

For the loop, per step count, the figures that say why its student scores what it does
(``loop_diagnostics``: the teacher's pseudo-labels against the synthetic truth, objects per
composed image, the background's ghosts; as ``bench/heterologous.py`` reports them).

Writes ``--json`` (default ``docs/results/convergence.json``) and the chart ``--figure``
(default ``docs/images/convergence.png``).

    OMP_NUM_THREADS=1 python bench/convergence.py [--steps 500 1500 3000] [--seeds 0] [--preset tiny]
                                                  [--placement traffic|source] [--shadow cast|none]
                                                  [--parallel 2] [--bootstrap 1000]
                                                  [--out bench_out/convergence]

``--placement source`` composes the oracle's and the loop's images with the paper's
placement (each instance where it stood relative to its own camera) instead of the
traffic map's, into its own ``--out``: the two placements side by side. ``--shadow cast``
composes them with the new camera's sun shadows (``ssdg compose --shadow``; the default
``none`` as the paper), also into its own ``--out``.

``--parallel N`` trains N models at once, one process each (:mod:`_processes`); every
training is resumable, so rerunning the same command continues. ``--models`` trains a
subset; ``--score-only`` trains nothing and scores what has finished, marking the rest
``"trained": false`` (a curve with a missing point has no converged budget). ``--merge``
keeps, from the existing ``--json`` of the same run, the points that this invocation does
not score (a rerun of one model after its code changed, say), each marked with the command
that measured it. ``--paired-with OUT`` adds the paired differences against another run of
the same world (``paired_with``: this run minus that one, per model finished in both).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from _processes import run_in_processes
from heterologous import add_world_options, diagnostics_table, world_config_of, world_of
from sgv3d_cli.benchmark_controls import CONTROLS, control_data, oracle_composed, train_control
from sgv3d_cli.selftrain import detector_config, self_train, selftrain_config
from sgv3d_data.pipeline.compose import ComposeConfig
from sgv3d_cli.selftrain_diagnostics import round_diagnostics, summary_over_seeds
from sgv3d_cli.steps import Steps, marker_of
from sgv3d_cli.viz import draw_lines
from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.bootstrap import Resampling
from sgv3d_data.evaluation.comparison import (convergence_verdict, difference_entry, evaluation_stamp, method_entry,
                                              run_counts)
from sgv3d_data.evaluation.rules import RULES
from sgv3d_data.evaluation.ssdg_diagnostics import vehicle_profile
from sgv3d_det.data.shards import ShardReader
from sgv3d_det.train.curves import trained_steps
from sgv3d_det.train.loop import epochs_for_steps

#: The models of the curves, in plotting order.
MODELS = ("teacher", "homologous", *CONTROLS, "loop_composition")
#: A training job: the models it trains (the loop trains the teacher and its student).
JOBS = {"loop": ("teacher", "loop_composition"), "homologous": ("homologous",),
        **{name: (name,) for name in CONTROLS}}


def job_dir(out: Path, steps: int, seed: int, job: str) -> Path:
    return out / f"steps{steps}" / f"seed{seed}" / job


def model_run(out: Path, steps: int, seed: int, model: str) -> Path:
    """The training run (``RUN/checkpoints``, ``RUN/metrics.jsonl``) of a model."""
    if model in ("teacher", "loop_composition"):
        return job_dir(out, steps, seed, "loop") / ("round-0/teacher" if model == "teacher" else "round-1/student")
    if model == "homologous":
        return job_dir(out, steps, seed, "homologous") / "round-0" / "teacher"
    return job_dir(out, steps, seed, model) / "model"


def val_predictions(out: Path, steps: int, seed: int, model: str) -> Path:
    """Where a model wrote its val-frame predictions (``self_train``'s and ``train_control``'s layouts)."""
    if model == "teacher":
        return job_dir(out, steps, seed, "loop") / "round-0" / "val-predictions"
    if model == "loop_composition":
        return job_dir(out, steps, seed, "loop") / "round-1" / "val-predictions"
    if model == "homologous":
        return job_dir(out, steps, seed, "homologous") / "round-0" / "val-predictions"
    return job_dir(out, steps, seed, model) / "val-predictions"


def run_job(args, shards: dict, steps: int, seed: int, job: str) -> dict:
    """Train and score one job; ``{model: {"steps": actual steps, class: AP3D}}``."""
    out = job_dir(args.out, steps, seed, job)
    model_options = dict(preset=args.preset, backbone_weights=args.backbone_weights, seed=seed)
    if job == "loop":
        epochs = epochs_for_steps(steps, len(ShardReader([shards["labeled"]])))
        table = self_train(shards["labeled"], shards["unlabeled"], shards["val"], out,
                           selftrain_config(rounds=1, epochs=epochs, student_steps=steps, placement=args.placement,
                                            shadow=args.shadow,
                                            **model_options), quiet=True)
        return {"teacher": {"steps": trained_steps(out / "round-0" / "teacher"), **table[0]},
                "loop_composition": {"steps": trained_steps(out / "round-1" / "student"), **table[1]}}
    if job == "homologous":
        epochs = epochs_for_steps(steps, len(ShardReader([shards["homologous"]])))
        table = self_train(shards["homologous"], shards["unlabeled"], shards["val"], out,
                           selftrain_config(rounds=0, epochs=epochs, **model_options), quiet=True)
        return {"homologous": {"steps": trained_steps(out / "round-0" / "teacher"), **table[0]}}
    sources = controls_of(args, shards, seed)[job]
    config = detector_config(args.preset, epochs=epochs_for_steps(steps, len(ShardReader(sources))), seed=seed,
                             backbone_weights=args.backbone_weights)
    row = train_control(sources, shards["val"], out, config, Steps(out.parent / f"{job}.steps.log", quiet=True))
    return {job: {"steps": trained_steps(out / "model"), **row}}


def controls_of(args, shards: dict, seed: int) -> dict[str, list]:
    """The controls' training sets of ``seed`` (made once, under ``OUT/controls/seedS``)."""
    out = args.out / "controls" / f"seed{seed}"
    config = selftrain_config(rounds=1, preset=args.preset, seed=seed, placement=args.placement, shadow=args.shadow)
    return control_data(shards["labeled"], shards["homologous"], out, config, Steps(out.parent / f"seed{seed}.log",
                                                                                    quiet=True))


def pieces_of(args) -> list[tuple]:
    """Every (steps, seed, job) that trains one of ``args.models``, the smallest step counts
    first (so early results come early)."""
    jobs = [job for job, models in JOBS.items() if set(models) & set(args.models)]
    return [(s, seed, job) for s in sorted(args.steps) for seed in args.seeds for job in jobs]


def finished(out: Path, steps: int, seed: int, model: str) -> bool:
    """Whether a model's val predictions are complete (their step's ``.done`` marker)."""
    return marker_of(val_predictions(out, steps, seed, model)).exists()


def run_pieces(argv: list, args) -> dict:
    """Every job in its own child process, ``args.parallel`` at a time; ``{(steps, seed, job): result}``."""
    def command_of(piece):
        steps, seed, job = piece
        out = job_dir(args.out, steps, seed, job)
        path, log = Path(f"{out}.result.json"), Path(f"{out}.log")
        return [__file__, *argv, "--piece", str(steps), str(seed), job, "--piece-result", str(path)], path, log

    return run_in_processes(pieces_of(args), command_of, args.parallel)


def curves(args, shards: dict) -> dict:
    """Per model, one entry per step count (AP, intervals, per seed, the steps each seed's run
    took; ``"trained": False`` where a seed's model has not finished) and the gains between
    consecutive trained step counts; scored from the models' val predictions."""
    gt = load_frames(shards["val"], predictions=False)
    resampling = Resampling.draw(len(gt), args.bootstrap, 0)
    grid = sorted(args.steps)
    done = {(m, s) for m in MODELS for s in grid if all(finished(args.out, s, seed, m) for seed in args.seeds)}
    counts = {(m, s): [run_counts(gt, load_frames(val_predictions(args.out, s, seed, m), predictions=True),
                                  RULES["toolkit"]) for seed in args.seeds] for m, s in done}
    models = {}
    for m in MODELS:
        points = [{"steps_requested": s, "trained": True, **method_entry(counts[m, s], resampling),
                   "steps_by_seed": [trained_steps(model_run(args.out, s, seed, m)) for seed in args.seeds]}
                  if (m, s) in done else {"steps_requested": s, "trained": False} for s in grid]
        trained = [s for s in grid if (m, s) in done]
        gains = [{"from_steps": a, "to_steps": b, **difference_entry(counts[m, b], counts[m, a], resampling)}
                 for a, b in zip(trained, trained[1:])]
        flat = next((g["from_steps"] for g in gains if g["ci95"][0] <= 0.0), None)
        models[m] = {"points": points, "gains": gains, "flat_from_steps": flat}
    return {"evaluation": evaluation_stamp(RULES["toolkit"], resampling), "models": models}


def paired_differences(args, shards: dict, other: Path) -> dict:
    """Per model and step count finished in every seed of both ``args.out`` and ``other`` (a run of
    the same world with other settings, e.g. another composition): the paired difference of
    AP3D, this run minus the other, with the interval of :func:`curves` (the same frame draws);
    ``{"other_out": path, "differences": {model: {str(steps): entry}}}``."""
    gt = load_frames(shards["val"], predictions=False)
    resampling = Resampling.draw(len(gt), args.bootstrap, 0)

    def counts(out: Path, steps: int, model: str) -> list:
        return [run_counts(gt, load_frames(val_predictions(out, steps, seed, model), predictions=True),
                           RULES["toolkit"]) for seed in args.seeds]

    differences: dict[str, dict] = {}
    for m in MODELS:
        for s in sorted(args.steps):
            if all(finished(args.out, s, seed, m) and finished(other, s, seed, m) for seed in args.seeds):
                differences.setdefault(m, {})[str(s)] = difference_entry(counts(args.out, s, m), counts(other, s, m),
                                                                         resampling)
    return {"other_out": str(other), "differences": differences}


def loop_diagnostics(args, shards: dict) -> dict:
    """Why the loop's student scores what it scores, per step count whose loop has composed its
    images in every seed: the teacher's pseudo-labels against the synthetic truth, objects per
    composed image and the background's ghosts (:mod:`sgv3d_cli.selftrain_diagnostics`,
    averaged over seeds); ``{str(steps): summary}``."""
    camera = world_config_of(args).new_camera
    out = {}
    for s in sorted(args.steps):
        runs = [job_dir(args.out, s, seed, "loop") for seed in args.seeds]
        if all(marker_of(run / "round-1" / "composed").exists() for run in runs):
            out[str(s)] = summary_over_seeds([round_diagnostics(run, shards["homologous"], args.out / "world", camera)
                                              for run in runs])
    return out


def data_profiles(args, shards: dict) -> dict:
    """:func:`~sgv3d_data.evaluation.ssdg_diagnostics.vehicle_profile` of the new camera's real
    frames (``val``; ``new_camera_frames``, the 20 the homologous reference trains on) and of
    every finished composition: the oracle's per seed, the loop's per step count and seed."""
    sets = {"val": shards["val"], "new_camera_frames": shards["homologous"]}
    for seed in args.seeds:
        sets[f"oracle_composition/seed{seed}"] = oracle_composed(args.out / "controls" / f"seed{seed}")
        for s in sorted(args.steps):
            sets[f"loop_composition/steps{s}/seed{seed}"] = job_dir(args.out, s, seed, "loop") / "round-1" / "composed"
    return {name: vehicle_profile(path) for name, path in sets.items()
            if name in ("val", "new_camera_frames") or marker_of(path).exists()}


def convergence_summary(result: dict, grid: list[int]) -> dict:
    """The verdict at each step count and the converged budget: the step count from which every
    model is flat, provided the run is converged there (None otherwise)."""
    models = result["models"]
    flats = [models[m]["flat_from_steps"] for m in MODELS]
    truth, reference = models["labeled_plus_new_truth"]["points"], models["homologous"]["points"]
    verdicts = {str(s): convergence_verdict(truth[k], reference[k]) for k, s in enumerate(grid)
                if truth[k]["trained"] and reference[k]["trained"]}
    complete = all(p["trained"] for m in MODELS for p in models[m]["points"])
    budget = None if None in flats or not complete else max(flats)
    if budget is not None and not verdicts[str(budget)]["converged"]:
        budget = None  # flat, but short of what the same frames teach alone: stuck, not converged
    return {"converged_budget_steps": budget, "verdict_by_steps": verdicts}


#: Settings that change only the composed models' images (the other models never see them).
COMPOSITION_SETTINGS = ("placement", "shadow")
#: The models trained on composed images.
COMPOSED_MODELS = ("oracle_composition", "loop_composition")


def composition_of(settings: dict) -> dict:
    """The composition settings of a results file (one written before ``shadow`` existed cast none)."""
    return {"placement": settings.get("placement", "traffic"), "shadow": settings.get("shadow", "none")}


def merged_with(earlier: dict, result: dict) -> dict:
    """``result`` with what an earlier results file of the same run has and this invocation did
    not score (``--merge``): on the union of the two step grids, each (model, step count) point
    this invocation trained is its own, every other point is the earlier one, marked
    ``carried_from`` (the earlier file's commands), except that the composed models' points
    are carried only when the two compose alike (:data:`COMPOSITION_SETTINGS`); gains are kept
    where both ends come from the same file (a gain across the two files needs both runs'
    predictions, which one of them no longer has, so it is left out and ``flat_from_steps``
    sees only the rest). Loop diagnostics and data profiles are merged key by key, this
    invocation's first (those of the composed sets only when they compose alike). Raises
    ``ValueError`` when the two differ in any other setting but the grid, or in their
    evaluation."""
    def others(settings):
        return {k: v for k, v in settings.items() if k != "steps_grid" and k not in COMPOSITION_SETTINGS}

    mine, theirs = others(result["settings"]), others(earlier["settings"])
    if mine != theirs or earlier["evaluation"] != result["evaluation"]:
        diff = sorted(k for k in {**mine, **theirs} if mine.get(k) != theirs.get(k))
        raise ValueError(f"the earlier results differ in {diff or ['evaluation']}: not the same run, not merged")
    alike = composition_of(earlier["settings"]) == composition_of(result["settings"])
    grid = sorted(set(result["settings"]["steps_grid"]) | set(earlier["settings"]["steps_grid"]))
    carried = "; ".join(earlier["commands"])
    models = {}
    for m in MODELS:
        new = {p["steps_requested"]: p for p in result["models"][m]["points"] if p["trained"]}
        old = ({p["steps_requested"]: p for p in earlier["models"][m]["points"]}
               if alike or m not in COMPOSED_MODELS else {})
        points = [new[s] if s in new else {**old[s], "carried_from": carried} if old.get(s, {}).get("trained")
                  else {"steps_requested": s, "trained": False} for s in grid]
        old_gains = earlier["models"][m]["gains"] if old else []
        gains = sorted([g for g in old_gains if g["from_steps"] not in new and g["to_steps"] not in new]
                       + result["models"][m]["gains"], key=lambda g: g["from_steps"])
        flat = next((g["from_steps"] for g in gains if g["ci95"][0] <= 0.0), None)
        models[m] = {"points": points, "gains": gains, "flat_from_steps": flat}
    merged = {**result, "settings": {**result["settings"], "steps_grid": grid}, "models": models,
              "commands": earlier["commands"] + result["commands"]}
    merged["loop_diagnostics"] = {**(earlier.get("loop_diagnostics", {}) if alike else {}),
                                  **result.get("loop_diagnostics", {})}
    merged["data_profiles"] = {**{k: v for k, v in earlier.get("data_profiles", {}).items()
                                  if alike or not k.startswith(COMPOSED_MODELS)}, **result.get("data_profiles", {})}
    merged.update(convergence_summary(merged, grid))
    return merged


def figure(result: dict) -> np.ndarray:
    """The chart: Vehicle AP3D [95 % interval] of every model against the step count (BGR)."""
    series = {m: [(p["steps_requested"], p["vehicle_ap3d_moderate"], p["ci95"]) for p in result["models"][m]["points"]
                  if p["trained"]] for m in MODELS}
    return draw_lines(series, "training steps (one image each)", size=(860, 440), legend_px=230,
                      title="Vehicle AP3D|R40 moderate, loose IoU, 95 % interval")


def markdown(result: dict) -> str:
    """The curves as a Markdown table (Vehicle AP3D [95 % interval]; "-": not trained) and the verdicts."""
    grid = [p["steps_requested"] for p in result["models"]["teacher"]["points"]]
    lines = ["| model | " + " | ".join(f"{s} steps" for s in grid) + " | flat from |",
             "| --- |" + " --- |" * (len(grid) + 1)]
    for m in MODELS:
        e = result["models"][m]
        cells = [f"{p['vehicle_ap3d_moderate']:.1f} [{p['ci95'][0]:.1f}, {p['ci95'][1]:.1f}]" if p["trained"] else "-"
                 for p in e["points"]]
        flat = e["flat_from_steps"] or ("still rising" if e["gains"] else "-")
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {flat} |")
    lines.append("")
    for s, v in result["verdict_by_steps"].items():
        share = "-" if v["share_of_homologous"] is None else f"{v['share_of_homologous']:.0%}"
        lines.append(f"- {s} steps: labeled_plus_new_truth {share} of homologous (>= {v['required_share']:.0%} "
                     f"asked, homologous {v['homologous']:.1f} against >= {v['min_reference_ap']:g}): "
                     f"{'converged' if v['converged'] else 'not converged'}")
    lines.append(f"- converged budget (every model flat): {result['converged_budget_steps'] or 'not reached'}")
    paired = result.get("paired_with")
    for m, by_steps in (paired or {}).get("differences", {}).items():
        for s, d in by_steps.items():
            lines.append(f"- {m} at {s} steps, this run minus {paired['other_out']}: {d['mean']:+.1f} "
                         f"[{d['ci95'][0]:+.1f}, {d['ci95'][1]:+.1f}]")
    for s, summary in result.get("loop_diagnostics", {}).items():
        lines += ["", f"The loop at {s} steps:", "", diagnostics_table(summary)]
    lines += ["", "Their vehicles:", "", "| set | vehicles / image | occluded 0 / 1 / 2 | truncated (> 0.3) | "
              "median range |", "| --- | --- | --- | --- | --- |"]
    for name, v in result.get("data_profiles", {}).items():
        if v["occluded"] is not None:
            lines.append(f"| {name} | {v['vehicles_per_image']:.1f} | " + " / ".join(f"{x:.0%}" for x in v["occluded"])
                         + f" | {v['truncated']:.0%} ({v['truncated_over_0_3']:.0%}) | {v['median_range_m']:.1f} m |")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, nargs="+", default=[500, 1500, 3000], help="the step counts of the grid")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    add_world_options(parser)
    parser.add_argument("--preset", default="tiny",
                        help="detector preset of every model (bench: 4.6x cheaper per step, short of the over-fit bar)")
    parser.add_argument("--backbone-weights", type=Path, default=None,
                        help="torchvision ImageNet ResNet .pth, required by r50 / r101")
    parser.add_argument("--models", nargs="+", choices=MODELS, default=list(MODELS),
                        help="train only these (the loop trains the teacher and its student together)")
    parser.add_argument("--placement", choices=("traffic", "source"), default="traffic",
                        help="where composed instances go, in the oracle and the loop (source: the paper's; give "
                             "it its own --out)")
    parser.add_argument("--shadow", choices=("cast", "none"), default=ComposeConfig().shadow,
                        help="whether composed instances cast the new camera's sun shadow (none: the paper's; give it "
                             "its own --out)")
    parser.add_argument("--score-only", action="store_true",
                        help="train nothing: score the models that have finished (the others are marked untrained)")
    parser.add_argument("--parallel", type=int, default=2, help="trainings at once, one process each")
    parser.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples of the 95 %% intervals")
    parser.add_argument("--out", type=Path, default=Path("bench_out/convergence"))
    parser.add_argument("--json", type=Path, default=Path("docs/results/convergence.json"))
    parser.add_argument("--figure", type=Path, default=Path("docs/images/convergence.png"))
    parser.add_argument("--paired-with", type=Path, default=None,
                        help="another --out of the same world (other settings): the paired AP differences, this run "
                             "minus that one, of every model finished in both")
    parser.add_argument("--merge", action="store_true",
                        help="keep the points of an existing --json of the same run that this invocation does not "
                             "score (marked carried_from)")
    parser.add_argument("--piece", nargs=3, help=argparse.SUPPRESS)  # child process: STEPS SEED JOB
    parser.add_argument("--piece-result", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    start = time.monotonic()
    shards = world_of(args)
    if args.piece:
        steps, seed, job = int(args.piece[0]), int(args.piece[1]), args.piece[2]
        args.piece_result.write_text(json.dumps(run_job(args, shards, steps, seed, job), indent=2) + "\n")
        return
    argv = sys.argv[1:] if argv is None else list(argv)
    if not args.score_only:
        if set(args.models) & set(CONTROLS):  # made once here, so that two control jobs do not both make them
            for seed in args.seeds:
                controls_of(args, shards, seed)
        run_pieces(argv, args)
    result = {"settings": {"preset": args.preset, "placement": args.placement, "shadow": args.shadow,
                           "steps_grid": sorted(args.steps),
                           "seeds": args.seeds,
                           "frames_per_scene": args.frames, "val_frames_requested": args.val_frames,
                           "frame_interval_s": args.frame_interval, "size": args.size,
                           "unlabeled_share": args.unlabeled_share},
              **curves(args, shards), "loop_diagnostics": loop_diagnostics(args, shards),
              "data_profiles": data_profiles(args, shards)}
    result.update(convergence_summary(result, sorted(args.steps)),
                  commands=["python bench/convergence.py " + " ".join(argv)])
    if args.paired_with is not None:
        result["paired_with"] = paired_differences(args, shards, args.paired_with)
    if args.merge and args.json.exists():
        try:
            result = merged_with(json.loads(args.json.read_text()), result)
        except ValueError as error:
            sys.exit(f"convergence.py --merge: {args.json}: {error}")
    result["seconds_this_invocation"] = round(time.monotonic() - start, 1)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    args.figure.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.figure), figure(result))
    print(markdown(result))
    print(f"wrote {args.json} and {args.figure} in {result['seconds_this_invocation']:.0f} s")


if __name__ == "__main__":
    main()
