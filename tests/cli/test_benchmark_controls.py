"""The benchmark's controls: their training sets from the loop's own steps, their training
budget, and the convergence verdict that decides whether a run may claim anything."""
from __future__ import annotations

import json

import pytest

from sgv3d_cli.benchmark_controls import control_data
from sgv3d_cli.demo import convergence_line
from sgv3d_cli.selftrain import selftrain_config
from sgv3d_cli.steps import Steps
from sgv3d_data.evaluation.comparison import convergence_verdict
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.shards import ShardSet
from sgv3d_data.synth import SynthConfig, generate
from sgv3d_det.train.loop import epochs_for_steps, with_step_budget
from tests.det.train.helpers import micro_config


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("controls")
    generate(root / "world", SynthConfig(scenes=3, heldout_scenes=1, frames=6, width=192, height=128, seed=0))
    shards = {}
    for name, split, kind in (("labeled", "train", "labeled"), ("truth", "unlabeled", "labeled")):
        shards[name] = root / name
        import_dataset(root / "world", shards[name], ImportConfig(split=split, kind=kind, allow_empty_labels=True),
                       JobOptions(progress=False))
    return shards


def test_control_sets_are_the_labelled_set_plus_the_new_cameras_truth_or_its_oracle_composition(tmp_path, world):
    config = selftrain_config(rounds=1, segmenter="hull", images_per_background=3)
    log = tmp_path / "steps.log"
    sets = control_data(world["labeled"], world["truth"], tmp_path / "c", config, Steps(log, quiet=True))
    labeled, truth = ShardSet(sets["labeled_plus_new_truth"][0]), ShardSet(sets["labeled_plus_new_truth"][1])
    assert sets["oracle_composition"][0] == sets["labeled_plus_new_truth"][0]
    assert sorted(s.sample_id for s in labeled) == sorted(s.sample_id for s in ShardSet(world["labeled"]))
    # the new camera's frames keep their true labels (segmented: every object has its mask)
    source = {s.sample_id: s for s in ShardSet(world["truth"])}
    assert sorted(source) == sorted(s.sample_id for s in truth)
    for s in truth:
        assert len(s.objects) == len(source[s.sample_id].objects)
        assert list(s.objects.category) == list(source[s.sample_id].objects.category)
    new_camera = {s.camera_id for s in source.values()}
    composed = list(ShardSet(sets["oracle_composition"][1]))
    assert len(composed) == 3 and {s.camera_id for s in composed} == new_camera
    assert sum(len(s.objects) for s in composed) > 0
    # every composed object is one of the new camera's own labelled instances (its category)
    assert {c for s in composed for c in s.objects.category} <= {c for s in source.values() for c in s.objects.category}
    before = log.read_text()
    control_data(world["labeled"], world["truth"], tmp_path / "c", config, Steps(log, quiet=True))
    assert log.read_text() == before  # every step resumed from its marker


def test_a_step_budget_sets_the_epochs_from_the_training_sets_size(world):
    n = len(ShardSet(world["labeled"]))  # 2 known scenes x 4 train frames
    assert with_step_budget(micro_config(epochs=1, batch_size=1), 5 * n, [world["labeled"]]).train.epochs == 5
    one = with_step_budget(micro_config(epochs=7, batch_size=1), 1, [world["labeled"]])
    assert one.train.epochs == 1  # at least one epoch
    assert epochs_for_steps(480, 60) == 8 and epochs_for_steps(480, 20) == 24 and epochs_for_steps(500, 100, 2) == 10


@pytest.mark.parametrize("truth, reference, converged, share", [
    (80.0, 100.0, True, 0.8),  # exactly the required share
    (79.9, 100.0, False, 0.799),
    (4.25, 23.65, False, 0.180),  # 480 steps of the tiny preset
    (53.36, 61.88, True, 0.862),  # 3,840 steps
    (5.0, 0.0, False, None),  # a reference that learnt nothing cannot vouch for anything
    (0.60, 0.45, False, 1.333),  # nor one that learnt almost nothing (below 10 AP3D)
])
def test_a_run_is_converged_when_the_truth_control_reaches_80_percent_of_the_reference(truth, reference, converged,
                                                                                       share):
    verdict = convergence_verdict({"vehicle_ap3d_moderate": truth}, {"vehicle_ap3d_moderate": reference})
    assert verdict["converged"] is converged and verdict["required_share"] == 0.8
    assert verdict["share_of_homologous"] == (None if share is None else pytest.approx(share, abs=1e-3))


def _curves(path, budget, share):
    path.write_text(json.dumps({"settings": {"steps_grid": [200, 600], "preset": "bench", "seeds": [0]},
                                "converged_budget_steps": budget,
                                "verdict_by_steps": {"200": {"share_of_homologous": 0.1, "required_share": 0.8,
                                                             "homologous": 0.1, "min_reference_ap": 10.0},
                                                     "600": {"share_of_homologous": share, "required_share": 0.8,
                                                             "homologous": 5.0, "min_reference_ap": 10.0}}}))
    return path


def test_the_demo_says_how_far_its_models_are_from_the_measured_convergence(tmp_path):
    steps = {"teacher": 480, "student": 500}
    line = convergence_line(steps, "bench", _curves(tmp_path / "c.json", 2000, 0.9))
    assert line.startswith("convergence: teacher 480 steps, student 500 steps (preset bench);")
    assert line.endswith("these models had 24% to 25% of it")
    line = convergence_line(steps, "bench", _curves(tmp_path / "c.json", None, 0.42))
    assert "found no converged budget: at 600 steps" in line and "reach 42% of a homologous reference at 5.0" in line
    assert line.endswith("so these models are short of convergence")
    line = convergence_line(steps, "tiny", _curves(tmp_path / "c.json", None, 0.42))  # another preset: no claim
    assert line.endswith("no measurement says whether these models, at their budget and preset, are converged")
    assert "no convergence measurement" in convergence_line(steps, "bench", tmp_path / "missing.json")
