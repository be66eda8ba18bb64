"""``ssdg import``: bad input is rejected with file and reason, the rest is imported."""
from __future__ import annotations

import json

import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

import sgv3d_data.import_dataset as module
from sgv3d_cli.ssdg import ssdg
from sgv3d_data.import_dataset import import_dataset
from sgv3d_data.jobs import JobOptions
from sgv3d_data.readers import ImportConfig
from sgv3d_data.shards import ShardSet
from tests.readers import fake_datasets as fake


def run(*args):
    return CliRunner().invoke(ssdg, [str(a) for a in args], catch_exceptions=False)


def rejected(out):
    return {json.loads(line)["item"]: json.loads(line) for line in (out / "_rejected.jsonl").read_text().splitlines()}


def test_clean_import_and_plain_pyarrow_reads_it(tmp_path):
    fake.make_kitti(tmp_path / "src")
    result = run("import", tmp_path / "src", tmp_path / "out", "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.stdout)
    assert summary["rows"] == 3 and summary["rejected"] == 0
    table = pq.read_table(tmp_path / "out")  # no project code: plain pyarrow on the folder
    assert table.num_rows == 3 and table.column("objects")[0].as_py()[0]["category"] == "car"
    meta = pq.read_schema(next((tmp_path / "out").glob("part-*.parquet"))).metadata
    assert meta[b"sgv3d.schema_version"] == b"1"


BAD_INPUTS = {
    "truncated image": lambda root, i: (root / "training/image_2" / f"{i}.jpg").write_bytes(
        (root / "training/image_2" / f"{i}.jpg").read_bytes()[:200]),
    "not an image": lambda root, i: (root / "training/image_2" / f"{i}.jpg").write_text("hello"),
    "missing calibration": lambda root, i: (root / "training/calib" / f"{i}.txt").unlink(),
    "singular K": lambda root, i: (root / "training/calib" / f"{i}.txt").write_text("P2: 0 0 0 0 0 0 0 0 0 0 1 0"),
    "non-finite K": lambda root, i: (root / "training/calib" / f"{i}.txt").write_text("P2: nan 0 1 0 0 1 1 0 0 0 1 0"),
    "camera below ground": lambda root, i: (root / "training/denorm" / f"{i}.txt").write_text("0 -1 -0.2 -5"),
    "NaN in label": lambda root, i: (root / "training/label_2" / f"{i}.txt").write_text(
        "car 0 0 0 1 2 3 4 nan 1.8 4 1 5 30 0\n"),
    "negative dimension": lambda root, i: (root / "training/label_2" / f"{i}.txt").write_text(
        "car 0 0 0 1 2 3 4 1.5 -1.8 4 1 5 30 0\n"),
    "empty label file": lambda root, i: (root / "training/label_2" / f"{i}.txt").write_text(""),
    "image of another size than its calibration": lambda root, i: (root / "training/image_2" / f"{i}.jpg").write_bytes(
        cv2.imencode(".jpg", np.zeros((2 * fake.HEIGHT, 2 * fake.WIDTH, 3), np.uint8))[1].tobytes()),
    "unknown category": lambda root, i: (root / "training/label_2" / f"{i}.txt").write_text(
        "spaceship 0 0 0 1 2 3 4 1.5 1.8 4 1 5 30 0\n"),
}


@pytest.mark.parametrize("problem", sorted(BAD_INPUTS))
def test_bad_frame_is_rejected_and_the_rest_imported(tmp_path, problem):
    ids = fake.make_kitti(tmp_path / "src")
    BAD_INPUTS[problem](tmp_path / "src", ids[1])
    result = run("import", tmp_path / "src", tmp_path / "out")
    assert result.exit_code == 1, result.output
    assert "1 rejected" in result.output
    entry = rejected(tmp_path / "out")[ids[1]]
    assert ids[1] in entry["where"] and entry["reason"]
    assert [s.sample_id for s in ShardSet(tmp_path / "out")] == [ids[0], ids[2]]


def test_rotation_that_is_not_a_rotation_is_rejected(tmp_path):
    ids = fake.make_dair(tmp_path / "src")
    path = tmp_path / "src/calib/virtuallidar_to_camera" / f"{ids[2]}.json"
    calib = json.loads(path.read_text())
    calib["rotation"] = (np.array(calib["rotation"]) * 2.0).tolist()
    path.write_text(json.dumps(calib))
    result = run("import", tmp_path / "src", tmp_path / "out")
    assert result.exit_code == 1
    assert "not a rotation" in rejected(tmp_path / "out")[ids[2]]["reason"]


def test_label_without_image_is_reported(tmp_path):
    fake.make_kitti(tmp_path / "src")
    (tmp_path / "src/training/label_2/999999.txt").write_text(fake.ROPE3D_LABELS[0] + "\n")
    result = run("import", tmp_path / "src", tmp_path / "out")
    assert result.exit_code == 1
    reason = rejected(tmp_path / "out")["999999"]["reason"]
    assert reason == "label without an image (no 999999.jpg, .jpeg or .png among the dataset's images)"
    assert len(ShardSet(tmp_path / "out")) == 3


def test_existing_output_is_refused_without_overwrite_and_a_foreign_one_even_with_it(tmp_path):
    fake.make_kitti(tmp_path / "src")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "precious.txt").write_text("keep me")
    result = run("import", tmp_path / "src", tmp_path / "out")
    assert result.exit_code == 2 and "--overwrite" in result.output
    forced = run("import", tmp_path / "src", tmp_path / "out", "--overwrite")
    assert forced.exit_code == 2 and "not written by sgv3d" in forced.output
    assert (tmp_path / "out" / "precious.txt").exists()
    assert run("import", tmp_path / "src", tmp_path / "mine").exit_code == 0
    assert run("import", tmp_path / "src", tmp_path / "mine", "--kind", "unlabeled").exit_code == 2
    assert run("import", tmp_path / "src", tmp_path / "mine", "--kind", "unlabeled", "--overwrite").exit_code == 0


def test_killed_import_rerun_completes_with_the_same_result(tmp_path, monkeypatch):
    fake.make_rope3d(tmp_path / "src", n_frames=5)
    options = JobOptions(items_per_part=2, progress=False)
    import_dataset(tmp_path / "src", tmp_path / "ref", ImportConfig(), options)
    real = module.load_frame
    calls = {"n": 0}

    def killed_at_the_fourth_frame(ref, config):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(ref, config)

    monkeypatch.setattr(module, "load_frame", killed_at_the_fourth_frame)
    with pytest.raises(KeyboardInterrupt):
        import_dataset(tmp_path / "src", tmp_path / "out", ImportConfig(), options)
    monkeypatch.setattr(module, "load_frame", real)
    result, _ = import_dataset(tmp_path / "src", tmp_path / "out", ImportConfig(), options)
    assert result.complete and result.exit_code == 0 and result.chunks_resumed == 1
    rows = [(s.sample_id, s.image, s.objects.boxes.tobytes()) for s in ShardSet(tmp_path / "out")]
    assert rows == [(s.sample_id, s.image, s.objects.boxes.tobytes()) for s in ShardSet(tmp_path / "ref")]
