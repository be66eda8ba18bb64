"""The self-training loop end to end on a tiny synthetic world: library calls, done markers, resume."""
from __future__ import annotations

import json
import shutil
from dataclasses import replace

import pytest

from sgv3d_cli.selftrain import checkpoint_of, self_train, selftrain_config
from sgv3d_cli.selftrain_diagnostics import round_diagnostics
from sgv3d_data.categories import EVAL_CLASS
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.shards import ShardSet
from sgv3d_data.synth import SynthConfig, generate
from sgv3d_det.train.checkpoint import read_checkpoint
from tests.det.train.helpers import micro_config


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    root = tmp_path_factory.mktemp("selftrain")
    generate(root / "world", SynthConfig(scenes=3, heldout_scenes=1, frames=6, width=192, height=128, seed=0))
    shards = {}
    for name, split, kind in (("train", "train", "labeled"), ("unlabeled", "unlabeled", "unlabeled"),
                              ("val", "val", "labeled"), ("truth", "unlabeled", "labeled")):
        shards[name] = root / name
        import_dataset(root / "world", shards[name], ImportConfig(split=split, kind=kind, allow_empty_labels=True),
                       JobOptions(progress=False))
    shards["world"] = root / "world"
    return shards


def test_one_round_runs_as_library_calls_and_resumes_from_its_markers(tmp_path, world):
    config = selftrain_config(rounds=1, segmenter="hull", images_per_background=2, max_height_diff=5.0)
    config = replace(config, teacher=micro_config(epochs=1), student=micro_config(epochs=1))
    out = tmp_path / "loop"
    table = self_train(world["train"], world["unlabeled"], world["val"], out, config, quiet=True)
    assert [(row["round"], row["model"]) for row in table] == [(0, "teacher"), (1, "student")]
    assert set(table[0]) >= {"Car", "Pedestrian", "Cyclist"}
    for step in ("labeled-masked", "round-0/teacher", "round-1/pseudo", "round-1/background-boxes",
                 "round-1/rectified", "round-1/composed", "round-1/student", "round-1/eval.json"):
        assert (out / f"{step}.done").exists(), step
    # The new camera's background leaves out every teacher detection above background_t_conf
    # (looser than T_conf), counted here from the teacher's own prediction files.
    scores = [float(line.split()[-1]) for f in sorted((out / "round-1" / "predictions").glob("*.txt"))
              for line in f.read_text().splitlines() if line.strip()]
    boxes = [o for s in ShardSet(out / "round-1" / "background-boxes") for o in s.objects.score]
    pseudo = [o for s in ShardSet(out / "round-1" / "pseudo") for o in s.objects.score]
    assert len(boxes) == sum(v > config.background_t_conf for v in scores)
    assert len(pseudo) == sum(v > config.pseudo_label.t_conf for v in scores) <= len(boxes)
    composed = ShardSet(out / "round-1" / "composed")
    assert len(composed) == 2 and {s.kind for s in composed} == {"composed"}
    assert checkpoint_of(out / "round-1" / "student").exists() and (out / "ap_per_round.png").exists()
    # The diagnostics read this very layout (the new camera is the held-out scene2).
    diag = round_diagnostics(out, world["truth"], world["world"], "scene2")
    assert [r["round"] for r in diag["rounds"]] == [1] and 0.0 <= diag["background_ghost_share"] <= 1.0
    assert diag["rounds"][0]["pseudo_labels"]["frames"] == len(ShardSet(world["unlabeled"]))
    for scored, folder in ((diag["rounds"][0]["pseudo_labels"], "pseudo"),
                           (diag["background_boxes"], "background-boxes")):
        counted = sum(c in EVAL_CLASS for s in ShardSet(out / "round-1" / folder) for c in s.objects.category)
        assert scored["overall"]["pseudo_labels"] == counted
    assert diag["rounds"][0]["objects_per_image"]["images"] == 2
    log = (out / "steps.log").read_text().splitlines()
    assert all(line.split("\t")[0] in ("0", "1") for line in log)

    # Interrupted before compose finished: only compose and what depends on it run again.
    (out / "round-1" / "composed.done").unlink()
    (out / "round-1" / "student.done").unlink()
    again = self_train(world["train"], world["unlabeled"], world["val"], out, config, quiet=True)
    rerun = [line.split("\t")[2] for line in (out / "steps.log").read_text().splitlines()[len(log):]]
    assert [line.split(" -> ")[0] for line in rerun] == ["compose", "train student"]
    assert again == table

    # student_init="teacher": the student starts from the teacher's checkpoint (named in its config).
    shutil.rmtree(out / "round-1" / "student")
    (out / "round-1" / "student.done").unlink()
    self_train(world["train"], world["unlabeled"], world["val"], out, replace(config, student_init="teacher"),
               quiet=True)
    stored = read_checkpoint(checkpoint_of(out / "round-1" / "student"))["config"]["train"]
    assert stored["init_from"] == str(checkpoint_of(out / "round-0" / "teacher").resolve())

    # Another T_conf and height mode: the teacher and its predictions stay; pseudo-label and every
    # later step run again, and config.json describes what is then on disk.
    teacher_weights = checkpoint_of(out / "round-0" / "teacher").read_bytes()
    done = len((out / "steps.log").read_text().splitlines())
    changed = replace(config, student_init="teacher", pseudo_label=replace(config.pseudo_label, t_conf=0.05),
                      rectify=replace(config.rectify, height_mode="shift"))
    self_train(world["train"], world["unlabeled"], world["val"], out, changed, quiet=True)
    rerun = [line.split("\t")[2].split(" -> ")[0] for line in (out / "steps.log").read_text().splitlines()[done:]]
    assert rerun[0] == "pseudo-label" and "train teacher" not in rerun and "predict" not in rerun
    assert {"rectify", "compose", "train student", "eval"} <= set(rerun)
    assert checkpoint_of(out / "round-0" / "teacher").read_bytes() == teacher_weights
    stored = json.loads((out / "config.json").read_text())
    assert stored["pseudo_label"]["t_conf"] == 0.05 and stored["rectify"]["height_mode"] == "shift"
    again = [o for s in ShardSet(out / "round-1" / "pseudo") for o in s.objects.score]
    assert len(again) > len(pseudo) and min(again) > 0.05  # the pseudo-labels on disk are T_conf 0.05's
