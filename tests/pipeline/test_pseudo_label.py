"""Pseudo-labels (Eq. 9) from KITTI files with scores and from prediction shard sets."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.kitti_label import format_kitti_line, kitti_from_ground_boxes
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import roadside_sample, write_shard_set


def kitti_lines(sample, scores, types=None):
    """Label lines of ``sample``'s objects with ``scores`` (via the shared exact conversion)."""
    hwl = kitti_from_ground_boxes(sample.objects.boxes, sample.cam_from_ground)
    types = types or [c.title() for c in sample.objects.category]
    return [format_kitti_line(t, 0.0, 0, b, row, s) for t, b, row, s in zip(types, sample.objects.box2d, hwl, scores)]


def test_pseudo_label_from_kitti_files(tmp_path):
    a = roadside_sample("a", categories=("car", "pedestrian", "truck"), with_instance_mask=True)
    b = roadside_sample("b", camera_id="cam1", height_m=7.5, categories=("car", "cyclist"))
    c = roadside_sample("c", categories=("car",))
    shards = write_shard_set(tmp_path / "in", [a, b, c])
    preds = tmp_path / "preds"
    preds.mkdir()
    (preds / "a.txt").write_text("\n".join(kitti_lines(a, [0.9, 0.7, 0.71])) + "\n")
    (preds / "b.txt").write_text("\n".join(kitti_lines(b, [0.3, 0.95]) + ["Car 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0.99"]))
    (preds / "zzz.txt").write_text("")
    out = tmp_path / "out"
    res = CliRunner().invoke(ssdg, ["pseudo-label", str(shards), str(preds), str(out), "--quiet", "--json"])
    assert res.exit_code == 1, res.output  # c has no prediction
    summary = json.loads(res.output)
    assert summary["rows"] == 2 and summary["unmatched_predictions"] == 1
    assert summary["pseudo_labels"] == 3 and summary["predictions"] == 6  # 0.9, 0.71, 0.95 of six lines
    text = CliRunner().invoke(ssdg, ["pseudo-label", str(shards), str(preds), str(out), "--quiet"])
    assert "3 of 6 predictions above T_conf 0.7" in text.output and "warning" not in text.output
    none = CliRunner().invoke(ssdg, ["pseudo-label", str(shards), str(preds), str(tmp_path / "none"), "--t-conf",
                                     "0.99", "--quiet", "--json"])
    assert json.loads(none.stdout)["pseudo_labels"] == 0
    assert "warning: no prediction scored above --t-conf 0.99" in none.stderr
    (rejected,) = [json.loads(x) for x in (out / "_rejected.jsonl").read_text().splitlines()]
    assert rejected["where"] == "c" and "no prediction file" in rejected["reason"]
    rows = {s.sample_id: s for s in ShardSet(out)}
    ra, rb = rows["a"], rows["b"]
    assert ra.kind == "pseudo" and ra.instance_mask is None and ra.image == a.image
    assert ra.objects.category == ["car", "truck"]  # 0.7 is not above T_conf
    assert np.allclose(ra.objects.boxes, a.objects.boxes[[0, 2]], atol=1e-5)
    assert np.allclose(ra.objects.score, [0.9, 0.71], atol=1e-6)
    assert np.allclose(ra.objects.box2d, a.objects.box2d[[0, 2]], atol=1e-3)
    assert rb.objects.category == ["cyclist"]  # the 2D-only line is skipped
    assert np.allclose(rb.objects.boxes, b.objects.boxes[[1]], atol=1e-5)  # its own (7.5 m) calibration
    assert ra.provenance["t_conf"] == 0.7 and ra.provenance["parents"] == ["a"]


@pytest.mark.parametrize("line, message", [
    ("Car 0 0 0 1 2 3 4 1.5 1.8 4.2 1 2 20 -1.57", "expected 16 (with score) columns, got 15"),
    ("Car 0 0 0 1 2 3 4 1.5 1.8 4.2 1 nan 20 -1.57 0.9", "NaN"),
    ("Car 0 0 0 1 2 3 4 1.5 x 4.2 1 2 20 -1.57 0.9", "non-numeric"),
    ("Car 0 0 0 1 2 3 4 1.5 1.8 4.2 1 2 20 -1.57 1.5", "score 1.5 is outside [0, 1]"),
])
def test_bad_prediction_files_are_rejected_and_the_rest_done(tmp_path, line, message):
    a, b = roadside_sample("a"), roadside_sample("b")
    shards = write_shard_set(tmp_path / "in", [a, b])
    preds = tmp_path / "preds"
    preds.mkdir()
    (preds / "a.txt").write_text(kitti_lines(a, [0.9, 0.9, 0.9])[0] + "\n" + line + "\n")
    (preds / "b.txt").write_text("\n".join(kitti_lines(b, [0.9, 0.9, 0.9])))
    out = tmp_path / "out"
    res = CliRunner().invoke(ssdg, ["pseudo-label", str(shards), str(preds), str(out), "--quiet"])
    assert res.exit_code == 1, res.output
    (rejected,) = [json.loads(x) for x in (out / "_rejected.jsonl").read_text().splitlines()]
    assert rejected["where"].endswith("a.txt:2")  # the file and the line, for every kind of bad line
    assert message in rejected["reason"]
    assert [s.sample_id for s in ShardSet(out)] == ["b"]


def test_pseudo_label_from_a_prediction_shard_set(tmp_path):
    a = roadside_sample("a", kind="unlabeled")
    pred = roadside_sample("a", scores=np.array([0.95, 0.2, 0.8]))
    shards = write_shard_set(tmp_path / "in", [a])
    preds = write_shard_set(tmp_path / "preds", [pred])
    out = tmp_path / "out"
    res = CliRunner().invoke(ssdg, ["pseudo-label", str(shards), str(preds), str(out), "--t-conf", "0.5", "--quiet"])
    assert res.exit_code == 0, res.output
    (row,) = list(ShardSet(out))
    assert row.kind == "pseudo" and np.allclose(row.objects.score, [0.95, 0.8])
    assert np.allclose(row.objects.boxes, pred.objects.boxes[[0, 2]], atol=1e-5)
