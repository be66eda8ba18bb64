"""``ssdg import --calib``: one calibration file of ``ssdg calibrate`` serves every frame of a KITTI layout."""
from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards import ShardSet


def run(*args):
    return CliRunner().invoke(ssdg, [str(a) for a in args])


def _world(tmp_path):
    """A rendered world, its normal import, and a copy of its images and labels without calib/ or denorm/."""
    world, reference = tmp_path / "world", tmp_path / "reference"
    assert run("synth", world, "--scenes", "1", "--frames", "3", "--size", "320x180", "--quiet").exit_code == 0
    assert run("import", world, reference, "--allow-empty-labels", "--quiet").exit_code == 0
    bare = tmp_path / "bare"
    for folder in ("image_2", "label_2"):
        shutil.copytree(world / "training" / folder, bare / folder)
    return bare, list(ShardSet(reference).iter_samples())


def _calibration_file(path, sample):
    """The calibration file of ``sample``'s camera, written to the documented layout (not by the project)."""
    H = sample.camera_height
    plane = [*sample.cam_from_ground[:3, 2], H]
    path.write_text(json.dumps({"format": "sgv3d-calibration/1", "image_size": [sample.width, sample.height],
                                "K": sample.K.tolist(), "cam_from_ground": sample.cam_from_ground.tolist(),
                                "denorm": plane, "camera_height": H}))
    return path


def test_calibrated_import_equals_the_import_of_the_frames_own_calibration(tmp_path):
    bare, reference = _world(tmp_path)
    calib = _calibration_file(tmp_path / "calib.json", reference[0])
    out = tmp_path / "out"
    result = run("import", bare, out, "--calib", calib, "--allow-empty-labels", "--quiet")
    assert result.exit_code == 0, result.output
    rows = {s.sample_id: s for s in ShardSet(out).iter_samples()}
    assert sorted(rows) == sorted(s.sample_id for s in reference)
    for want in reference:
        got = rows[want.sample_id]
        np.testing.assert_allclose(got.K, want.K, atol=1e-9)
        np.testing.assert_allclose(got.cam_from_ground, want.cam_from_ground, atol=1e-9)
        np.testing.assert_allclose(got.objects.boxes, want.objects.boxes, atol=1e-4)
        assert got.provenance["calibration"] == str(calib)


def test_a_frame_of_another_size_is_rejected_and_the_rest_imported(tmp_path):
    bare, reference = _world(tmp_path)
    calib = _calibration_file(tmp_path / "calib.json", reference[0])
    cv2.imwrite(str(bare / "image_2" / "000009.jpg"), np.zeros((360, 640, 3), np.uint8))
    (bare / "label_2" / "000009.txt").write_text("")
    out = tmp_path / "out"
    result = run("import", bare, out, "--calib", calib, "--allow-empty-labels", "--quiet")
    assert result.exit_code == 1, result.output
    rejected = [json.loads(line) for line in (out / "_rejected.jsonl").read_text().splitlines()]
    assert len(rejected) == 1 and "000009.jpg" in rejected[0]["where"]
    assert "640x360" in rejected[0]["reason"] and "320x180" in rejected[0]["reason"]
    assert len(list(ShardSet(out).iter_samples())) == len(reference)


def test_a_bad_calibration_file_or_a_dataset_with_its_own_calibration_is_refused(tmp_path):
    bare, reference = _world(tmp_path)
    broken = tmp_path / "broken.json"
    broken.write_text("{not json")
    result = run("import", bare, tmp_path / "out", "--calib", broken)
    assert result.exit_code == 2 and "broken.json" in result.output
    calib = _calibration_file(tmp_path / "calib.json", reference[0])
    result = run("import", bare, tmp_path / "out", "--calib", calib, "--format", "dair-v2x-i")
    assert result.exit_code == 2 and "brings its own calibration" in result.output
    assert not (tmp_path / "out").exists()
