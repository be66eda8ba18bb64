"""``make demo``: the whole SGV3D loop on the built-in synthetic world, end to end.

1. ``ssdg synth`` + ``ssdg import`` (:mod:`sgv3d_cli.benchmark_world`, the benchmark's world):
   three roadside scenes, the third is the new camera; labelled frames of scenes 0-1,
   unlabelled frames and at least ``--val-frames`` val frames of scene 2.
2. ``sgv3d selftrain``: teacher on the known cameras, SSDG, one student round.
3. A table of teacher vs student AP on the new camera, their Vehicle AP with 95 % bootstrap
   intervals over the val frames and the student - teacher difference, preview images of
   the composed samples and the val frames, and teacher vs student predictions side by side.
4. What the students trained on, scored against the world's truth: the new camera's
   background ghosts, each round's pseudo-label precision and recall, and the composed
   objects per image against the real frames' (the new camera's unlabelled frames are
   imported a second time with their true labels for this; no training step reads them).

Sized to finish within 20 minutes on a 2-core CPU (the models see each image only 5-8
times, so expect low absolute AP). With its defaults the demo is seed 0 of
``bench/heterologous.py``'s SGV3D method after one round: the same world, teacher and
student (60 labelled + 40 composed images, 5 epochs: about the teacher's number of steps).

Usage: python -m sgv3d_cli.demo [--out demo_out] [--frames 30] [--val-frames 110] [--frame-interval 10]
                                [--epochs 8] [--student-epochs 5] [--rounds 1]
"""
from __future__ import annotations

import json
from pathlib import Path

import click

from sgv3d_cli.benchmark_world import WorldConfig, benchmark_world
from sgv3d_cli.compare import prediction_sheet
from sgv3d_cli.entry import run
from sgv3d_cli.options import seed_option
from sgv3d_cli.selftrain import checkpoint_of, format_ap_table, self_train, selftrain_config
from sgv3d_cli.selftrain_diagnostics import diagnostics_lines, round_diagnostics
from sgv3d_cli.steps import Steps
from sgv3d_data.evaluation import load_frames
from sgv3d_data.pipeline.compose import ComposeConfig
from sgv3d_data.evaluation.bootstrap import Resampling
from sgv3d_data.evaluation.comparison import difference_entry, method_entry, run_counts
from sgv3d_data.evaluation.rules import RULES
from sgv3d_data.evaluation.ssdg_diagnostics import objects_per_image
from sgv3d_data.viz.preview import write_previews
from sgv3d_det.train.curves import trained_steps


#: The convergence curves' results file (``bench/convergence.py`` writes it).
CONVERGENCE_RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results" / "convergence.json"


def convergence_line(steps: dict[str, int], preset: str, results: Path = CONVERGENCE_RESULTS) -> str:
    """One line: how far models of ``preset`` trained ``steps`` (``{model: steps}``) are from the
    converged budget that the convergence curves measured (their results file ``results``)."""
    trained = ", ".join(f"{name} {n} steps" for name, n in steps.items()) + f" (preset {preset})"
    if not results.is_file():
        return f"convergence: {trained}; no convergence measurement ({results.name} is written by bench/convergence.py)"
    curves = json.loads(results.read_text())
    grid, budget, measured = curves["settings"]["steps_grid"], curves["converged_budget_steps"], \
        curves["settings"]["preset"]
    where = f"bench/convergence.py, preset {measured}, {len(curves['settings']['seeds'])} seed(s)"
    other = "" if measured == preset else f"; measured with preset {measured}, not {preset}"
    if budget is not None:
        share = f"{min(steps.values()) / budget:.0%} to {max(steps.values()) / budget:.0%}"
        return (f"convergence: {trained}; the measured converged budget is {budget} steps ({where}): "
                f"these models had {share} of it{other}")
    at = max(curves["verdict_by_steps"], key=int)
    verdict = curves["verdict_by_steps"][at]
    share = "-" if verdict["share_of_homologous"] is None else f"{verdict['share_of_homologous']:.0%}"
    reading = ("so these models are short of convergence" if not other and max(steps.values()) <= int(at) else
               "no measurement says whether these models, at their budget and preset, are converged")
    return (f"convergence: {trained}; the curves ({where}, grid {grid}) found no converged budget: at {at} steps "
            f"the labelled set + the new camera's true labels reach {share} of a homologous reference at "
            f"{verdict['homologous']:.1f} AP3D ({verdict['required_share']:.0%} of a reference at >= "
            f"{verdict['min_reference_ap']:g} asked), {reading}")


def preview_exit_code(shards: Path, out: Path) -> int:
    """Previews of the first 8 samples of ``shards`` into ``out``; 1 when some could not be drawn."""
    return 1 if write_previews(shards, out, limit=8, overwrite=True, progress=False)["rejected"] else 0


def teacher_and_student_intervals(val: Path, rounds_dir: Path, rounds: int, resamples: int = 1000) -> str:
    """Vehicle AP3D of the teacher and the last student with 95 % bootstrap intervals over the
    val frames, and their paired difference (the figures of the benchmark's results file)."""
    gt = load_frames(val, predictions=False)
    resampling = Resampling.draw(len(gt), resamples, 0)
    runs = {name: [run_counts(gt, load_frames(rounds_dir / f"round-{k}" / "val-predictions", predictions=True),
                              RULES["toolkit"])] for name, k in (("teacher", 0), ("student", rounds))}
    lines = [f"Vehicle AP3D|R40 moderate on {len(gt)} val frames, 95 % bootstrap interval over frames:"]
    for name, run in runs.items():
        e = method_entry(run, resampling)
        lines.append(f"  {name:<8} {e['vehicle_ap3d_moderate']:6.2f}  [{e['ci95'][0]:.2f}, {e['ci95'][1]:.2f}]")
    d = difference_entry(runs["student"], runs["teacher"], resampling)
    lines.append(f"  student - teacher {d['mean']:+.2f}  [{d['ci95'][0]:+.2f}, {d['ci95'][1]:+.2f}]")
    return "\n".join(lines)


@click.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("demo_out"), show_default=True,
              help="Folder of everything the demo writes (rerunning resumes).")
@click.option("--frames", type=click.IntRange(min=6), default=30, show_default=True, help="Frames per scene.")
@click.option("--val-frames", type=click.IntRange(min=2), default=WorldConfig.val_frames, show_default=True,
              help="Validation frames of the new camera (at least).")
@click.option("--frame-interval", type=click.FloatRange(min=0.05), default=WorldConfig.frame_interval,
              show_default=True, help="Simulated seconds between frames.")
@click.option("--size", default="640x360", show_default=True, help="Rendered image size WIDTHxHEIGHT.")
@click.option("--epochs", type=click.IntRange(min=1), default=8, show_default=True, help="Teacher epochs.")
@click.option("--student-epochs", type=click.IntRange(min=1), default=5, show_default=True,
              help="Student epochs (its set is 60 labelled + the composed images).")
@click.option("--images-per-background", type=click.IntRange(min=1), default=ComposeConfig().images_per_background,
              show_default=True, help="Composed images for the new camera.")
@click.option("--rounds", type=click.IntRange(min=1), default=1, show_default=True, help="Student rounds.")
@seed_option
def main(out: Path, frames: int, val_frames: int, frame_interval: float, size: str, epochs: int,
         student_epochs: int, images_per_background: int, rounds: int, seed: int):
    """Run the demo into OUT (rerunning resumes; delete OUT to start over)."""
    out.mkdir(parents=True, exist_ok=True)
    steps = Steps(out / "steps.log")
    world = WorldConfig(frames=frames, val_frames=val_frames, size=size, frame_interval=frame_interval, seed=seed)
    shards = benchmark_world(out, world, steps)
    config = selftrain_config(rounds=rounds, epochs=epochs, student_epochs=student_epochs,
                              images_per_background=images_per_background, seed=seed)
    table = self_train(shards["labeled"], shards["unlabeled"], shards["val"], out / "selftrain", config)
    for name, source in (("composed", out / "selftrain" / "round-1" / "composed"), ("val", shards["val"])):
        preview = out / "previews" / name
        steps.run("preview", preview, lambda _: preview_exit_code(source, preview))
    rounds_dir = out / "selftrain"
    sheet = prediction_sheet(shards["val"], {"teacher": checkpoint_of(rounds_dir / "round-0" / "teacher"),
                                             "student": checkpoint_of(rounds_dir / f"round-{rounds}" / "student")},
                             out / "previews" / "teacher_vs_student.png")
    click.echo("\nAP3D|R40 (moderate, loose IoU) on the new camera (scene2):")
    click.echo(format_ap_table(table))
    click.echo("\n" + teacher_and_student_intervals(shards["val"], rounds_dir, rounds))
    click.echo("\n" + convergence_line({"teacher": trained_steps(rounds_dir / "round-0" / "teacher"),
                                         "student": trained_steps(rounds_dir / f"round-{rounds}" / "student")},
                                        config.teacher.preset))
    diagnostics = round_diagnostics(rounds_dir, shards["homologous"], out / "world", world.new_camera)
    click.echo("\nSSDG data on the new camera, against the world's truth:\n  "
               + "\n  ".join(diagnostics_lines(diagnostics, objects_per_image(shards["homologous"]))))
    click.echo(f"\npredictions: {sheet}\npreviews: {out / 'previews'}   AP per round: {rounds_dir / 'ap_per_round.png'}")


if __name__ == "__main__":
    run(main, "python -m sgv3d_cli.demo")  # the commands' exit codes: Ctrl-C exits 130, a rerun resumes
