"""Fine classes survive the chain: a Truck prediction -> pseudo-label -> segment -> rectify -> compose."""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from sgv3d_cli import selftrain
from sgv3d_cli.predictions import predicted_objects
from sgv3d_cli.ssdg import ssdg
from sgv3d_data.categories import SEMANTIC_CLASS
from sgv3d_data.export_kitti import label_texts
from sgv3d_data.jobs import JobResult
from sgv3d_data.shards.reader import ShardSet
from sgv3d_det.predict import Prediction
from tests.shard_fixtures import write_shard_set

from .toy_world import CAM, ToyCamera, toy_sample

#: The new camera: 0.2 m higher, pitched and zoomed differently.
NEW_CAM = ToyCamera(width=240, height=136, fx=230.0, fy=226.0, cx=121.0, cy=64.0, height_m=6.2, pitch_deg=14.5)
BOXES = np.array([[20.0, -3.0, 1.6, 8.0, 2.5, 3.2, 0.1], [28.0, 3.5, 0.75, 4.2, 1.8, 1.5, -0.2]])


def test_the_loop_predicts_pseudo_labels_with_fine_classes_and_validation_with_eval_classes(tmp_path, monkeypatch):
    seen = {}

    def fake_predict_rows(shards, out, config, options):
        seen[out.name] = config
        return JobResult(out, "sgv3d predict", 0, 0, [], True, 0), 0

    monkeypatch.setattr(selftrain, "predict_rows", fake_predict_rows)
    assert selftrain.predict_pseudo_labels(tmp_path / "teacher.pt", tmp_path / "u", tmp_path / "pseudo") == 0
    assert selftrain.predict_kitti(tmp_path / "teacher.pt", tmp_path / "v", tmp_path / "val") == 0
    assert seen["pseudo"].fine_classes and seen["pseudo"].format == "kitti"
    assert not seen["val"].fine_classes
    assert selftrain.SelfTrainConfig().rectify.height_mode == "ray"


def test_a_truck_prediction_stays_a_truck_through_pseudo_label_rectify_and_compose(tmp_path):
    frame = toy_sample("f0", CAM, [], [], kind="unlabeled")
    frames = write_shard_set(tmp_path / "frames", [frame])
    preds = tmp_path / "preds"
    preds.mkdir()
    prediction = Prediction(boxes=BOXES, scores=np.array([0.9, 0.8]), categories=["truck", "car"])
    predicted = frame.with_changes(objects=predicted_objects(prediction, frame.camera))
    fine, evaluated = label_texts(predicted, frame.camera, scores=True)  # what `sgv3d predict` writes
    assert [line.split()[0] for line in fine.splitlines()] == ["truck", "car"]
    assert [line.split()[0] for line in evaluated.splitlines()] == ["Car", "Car"]  # without --fine-classes
    (preds / "f0.txt").write_text(fine)
    bg = write_shard_set(tmp_path / "bg", [toy_sample("background@new", NEW_CAM, [], [], kind="background",
                                                      camera_id="new")])
    runner = CliRunner()
    steps = [  # (command and inputs, output, options)
        (["pseudo-label", frames, preds], tmp_path / "pseudo", []),
        (["segment", tmp_path / "pseudo"], tmp_path / "masked", ["--segmenter", "hull"]),
        (["rectify", tmp_path / "masked", bg], tmp_path / "rect", []),
        (["compose", tmp_path / "rect", bg], tmp_path / "composed",
         ["--images-per-background", "1", "--placement", "source"]),
    ]
    for args, out, options in steps:
        res = runner.invoke(ssdg, [str(a) for a in (*args, out, *options)] + ["--quiet", "--json"])
        assert res.exit_code == 0, (args[0], res.output)
        assert json.loads(res.output)["rows"] == 1, (args[0], res.output)
        (row,) = ShardSet(out)
        assert sorted(row.objects.category) == ["car", "truck"], args[0]
    (composed,) = ShardSet(tmp_path / "composed")
    truck = composed.objects.category.index("truck")
    assert composed.objects.origin[truck] == "f0#0"
    assert SEMANTIC_CLASS[composed.objects.category[truck]] == 3  # the BSM learns it as a truck
