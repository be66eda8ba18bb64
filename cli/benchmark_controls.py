"""The benchmark's controls: two models that show whether a benchmark run can tell data apart.

Beside its methods, the generalisation benchmark trains, on the labelled set plus:

* ``labeled_plus_new_truth``: the new camera's unlabelled frames *with their true labels*,
  the ceiling of pseudo-labelling (pseudo-labels that are all right);
* ``oracle_composition``: images composed from the new camera's own labelled instances on
  its background (extracted with the true boxes masked), what composition gives when its
  pseudo-labels are all right.

A run whose ``labeled_plus_new_truth`` stays well below the homologous reference (trained
on the same new-camera frames alone) has not trained its models long enough to learn what
they are shown, and cannot measure what a change of their data is worth
(:func:`sgv3d_data.evaluation.comparison.convergence_verdict`).

The control data are made with the self-training loop's own library calls and settings
(:class:`~sgv3d_cli.selftrain.SelfTrainConfig`: background, segmenter, rectification,
composition), as the loop makes its student's data, so a change of the loop's steps
changes the controls with it. Layout under ``DIR`` (each step resumable, :mod:`sgv3d_cli.steps`)::

    labeled-masked, backgrounds/labeled      the labelled set segmented (as the loop does)
    new-truth-masked, backgrounds/new-truth  the new camera's frames with true labels, segmented
    oracle-rectified, oracle-composed        those instances rectified into and composed on it
"""
from __future__ import annotations

from pathlib import Path

from sgv3d_cli.selftrain import SelfTrainConfig, evaluate_model, train_step
from sgv3d_cli.steps import Steps
from sgv3d_data.jobs import JobOptions
from sgv3d_data.pipeline.background_step import extract_backgrounds
from sgv3d_data.pipeline.compose_step import compose_shards
from sgv3d_data.pipeline.rectify_step import rectify_shards
from sgv3d_data.pipeline.segment_step import segment_shards
from sgv3d_det.config import DetectorConfig

#: The controls, in the order results list them.
CONTROLS = ("labeled_plus_new_truth", "oracle_composition")


def oracle_composed(out: Path) -> Path:
    """The oracle composition that :func:`control_data` makes under ``out``."""
    return Path(out) / "oracle-composed"


def control_data(labeled: Path, new_truth: Path, out: Path, config: SelfTrainConfig, steps: Steps) -> dict[str, list]:
    """Make the controls' training sets under ``out``; ``{control: [shard sets it trains on]}``.

    ``labeled``: the labelled cameras' shard set; ``new_truth``: the new camera's unlabelled
    frames with their labels (the homologous reference's set).
    """
    out = Path(out)
    (out / "backgrounds").mkdir(parents=True, exist_ok=True)
    jobs = JobOptions(seed=config.seed, workers=config.workers, progress=False)
    segmenter = config.segment.create()
    masked = {}

    def ssdg(part) -> dict:  # what an SSDG step's output depends on besides its inputs (as the loop's)
        return {"seed": config.seed, "config": part}

    for name, shards in (("labeled", labeled), ("new-truth", new_truth)):
        bg, masked[name] = out / "backgrounds" / name, out / f"{name}-masked"
        steps.run("extract-bg", bg, lambda _: extract_backgrounds(shards, bg, config.background, jobs).exit_code,
                  ssdg(config.background), inputs=[shards])
        steps.run("segment", masked[name],
                  lambda _: segment_shards(shards, masked[name], segmenter, jobs, bg).exit_code,
                  ssdg(config.segment), inputs=[shards, bg])
    bg_new, rectified, composed = out / "backgrounds" / "new-truth", out / "oracle-rectified", oracle_composed(out)
    steps.run("rectify", rectified, lambda _: rectify_shards([masked["new-truth"]], bg_new, rectified, config.rectify,
                                                             jobs)[0].exit_code,
              ssdg(config.rectify), inputs=[masked["new-truth"], bg_new])
    steps.run("compose", composed, lambda _: compose_shards(rectified, bg_new, composed, config.compose,
                                                            jobs)[0].exit_code,
              ssdg(config.compose), inputs=[rectified, bg_new])
    return {"labeled_plus_new_truth": [masked["labeled"], masked["new-truth"]],
            "oracle_composition": [masked["labeled"], composed]}


def train_control(sources: list, val: Path, out: Path, config: DetectorConfig, steps: Steps,
                  device: str | None = None) -> dict:
    """Train ``config`` on ``sources`` into ``out/model``, predict and score ``val`` (``out/val-predictions``,
    ``out/eval.json``); returns ``{class: AP3D}`` as the loop's rows."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model = out / "model"
    steps.run("train control", model, train_step(sources, model, config, device), config, inputs=sources)
    return evaluate_model(steps, model, val, out, device)
