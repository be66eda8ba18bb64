"""``make demo``: the whole SGV3D loop on the built-in synthetic world, end to end.

1. ``ssdg synth``: three roadside scenes; the third is the new camera (unlabelled + val).
2. ``ssdg import``: labelled frames of scenes 0-1, unlabelled and val frames of scene 2.
3. ``sgv3d selftrain``: teacher on the known cameras, SSDG, one student round.
4. A table of teacher vs student AP on the new camera, preview images of the composed
   samples and the val frames, and teacher vs student predictions side by side.

Sized to finish within about 20 minutes on a 2-core CPU (the models see each image only
8 times, so expect low absolute AP; `bench/heterologous.py` trains longer).
The student sees about twice as many images per epoch, so half the epochs give it the teacher's
number of steps.

Usage: python -m sgv3d_cli.demo [--out demo_out] [--frames 30] [--epochs 8] [--student-epochs 4] [--rounds 1]
"""
from __future__ import annotations

from pathlib import Path

import click

from sgv3d_cli.compare import prediction_sheet
from sgv3d_cli.options import seed_option
from sgv3d_cli.selftrain import checkpoint_of, format_ap_table, self_train, selftrain_config
from sgv3d_cli.steps import Steps
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.synth import SynthConfig, generate
from sgv3d_data.viz.preview import write_previews


def preview_exit_code(shards: Path, out: Path) -> int:
    """Previews of the first 8 samples of ``shards`` into ``out``; 1 when some could not be drawn."""
    return 1 if write_previews(shards, out, limit=8, overwrite=True, progress=False)["rejected"] else 0


@click.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=Path("demo_out"), show_default=True,
              help="Folder of everything the demo writes (rerunning resumes).")
@click.option("--frames", type=click.IntRange(min=6), default=30, show_default=True, help="Frames per scene.")
@click.option("--size", default="640x360", show_default=True, help="Rendered image size WIDTHxHEIGHT.")
@click.option("--epochs", type=click.IntRange(min=1), default=8, show_default=True, help="Teacher epochs.")
@click.option("--student-epochs", type=click.IntRange(min=1), default=4, show_default=True,
              help="Student epochs (its set is about twice the teacher's).")
@click.option("--images-per-background", type=click.IntRange(min=1), default=30, show_default=True,
              help="Composed images for the new camera.")
@click.option("--rounds", type=click.IntRange(min=1), default=1, show_default=True, help="Student rounds.")
@seed_option
def main(out: Path, frames: int, size: str, epochs: int, student_epochs: int, images_per_background: int, rounds: int,
         seed: int):
    """Run the demo into OUT (rerunning resumes; delete OUT to start over)."""
    out.mkdir(parents=True, exist_ok=True)
    steps = Steps(out / "steps.log")
    world = out / "world"
    width, height = (int(v) for v in size.lower().split("x"))
    synth = SynthConfig(scenes=3, heldout_scenes=1, frames=frames, width=width, height=height, seed=seed)

    def render(resuming: bool) -> int:
        generate(world, synth, overwrite=resuming)
        return 0

    steps.run("synth", world, render)
    shards = {}
    for split, kind in (("train", "labeled"), ("unlabeled", "unlabeled"), ("val", "labeled")):
        shards[split] = out / "shards" / split
        shards[split].parent.mkdir(exist_ok=True)
        config = ImportConfig(split=split, kind=kind, allow_empty_labels=True)
        steps.run("import", shards[split], lambda _: import_dataset(world, shards[split], config,
                                                                    JobOptions(progress=False))[0].exit_code)
    config = selftrain_config(rounds=rounds, epochs=epochs, student_epochs=student_epochs,
                              images_per_background=images_per_background, seed=seed)
    table = self_train(shards["train"], shards["unlabeled"], shards["val"], out / "selftrain", config)
    for name, source in (("composed", out / "selftrain" / "round-1" / "composed"), ("val", shards["val"])):
        preview = out / "previews" / name
        steps.run("preview", preview, lambda _: preview_exit_code(source, preview))
    rounds_dir = out / "selftrain"
    sheet = prediction_sheet(shards["val"], {"teacher": checkpoint_of(rounds_dir / "round-0" / "teacher"),
                                             "student": checkpoint_of(rounds_dir / f"round-{rounds}" / "student")},
                             out / "previews" / "teacher_vs_student.png")
    click.echo("\nAP3D|R40 (moderate, loose IoU) on the new camera (scene2):")
    click.echo(format_ap_table(table))
    click.echo(f"\npredictions: {sheet}\npreviews: {out / 'previews'}   AP per round: {rounds_dir / 'ap_per_round.png'}")


if __name__ == "__main__":
    main()
