"""V2X-Seq SPD (infrastructure side): DAIR geometry plus sequences, checked against the fixture's truth."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.readers import ImportConfig, detect_format, list_dataset, load_frame
from sgv3d_data.shards import ShardSet
from tests.readers import fake_roadside as fake


def run(*args):
    return CliRunner().invoke(ssdg, [str(a) for a in args])


def angle_deg(a, b):
    return np.degrees(np.abs((np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi))


def test_positions_yaw_ground_plane_and_sequence_fields(tmp_path):
    truth = fake.make_v2x_seq_spd(tmp_path)
    assert detect_format(tmp_path) == "v2x-seq-spd"
    listing = list_dataset(tmp_path, ImportConfig())
    assert {f.camera_id for f in listing.frames} == {"yizhuang09_172_18_9_101", "yizhuang06_172_18_6_102"}
    assert any("not orthonormal" in n for n in listing.notes)
    assert sum("road plane fitted to 15/15 box bottoms" in n for n in listing.notes) == 2
    for ref in listing.frames:
        sample = load_frame(ref, ImportConfig())
        assert sample.camera_id == truth.camera_of[ref.sample_id]
        centres, yaw, height = fake.ground_truth(truth, ref.sample_id)
        assert sample.camera_height == pytest.approx(height, abs=0.01)
        L_from_cam = truth.w_from_cam[sample.camera_id]
        normal_cam = L_from_cam[:3, :3].T @ truth.plane[:3]
        assert np.degrees(np.arccos(np.clip(sample.cam_from_ground[:3, 2] @ normal_cam, -1, 1))) < 0.1
        np.testing.assert_allclose(sample.objects.boxes[:, :3], centres, atol=0.01)
        np.testing.assert_allclose(sample.objects.boxes[:, 3:6], truth.sizes[ref.sample_id], atol=1e-6)
        assert angle_deg(sample.objects.boxes[:, 6], yaw).max() < 0.1
        assert sample.objects.category == ["car", "van", "bus", "car", "trafficcone"]
        info = truth.extra["info"][ref.sample_id]
        for key in ("sequence_id", "frame_id", "image_timestamp", "pointcloud_timestamp", "intersection_loc"):
            assert sample.provenance[key] == info[key]
        assert sample.provenance["track_ids"] == truth.extra["track_ids"][ref.sample_id]
        np.testing.assert_allclose(sorted(sample.provenance["extrinsic_singular_values"]),
                                   [fake.SPD_Z_SCALE, 1.0, 1.0], atol=1e-6)


def test_split_file_nests_frames_under_infrastructure_split(tmp_path):
    fake.make_v2x_seq_spd(tmp_path / "src")
    split = tmp_path / "spd-split.json"
    split.write_text(json.dumps({"batch_split": {"train": ["0058"], "val": ["0059"]},
                                 "infrastructure_split": {"train": ["010699", "010700"], "val": ["010703"]},
                                 "vehicle_split": {"train": ["000010"]}}))
    listing = list_dataset(tmp_path / "src", ImportConfig(split=str(split)))
    assert {f.sample_id: f.split for f in listing.frames} == {"010699": "train", "010700": "train", "010703": "val"}
    result = run("import", tmp_path / "src", tmp_path / "out", "--split", f"{split}:val", "--json")
    assert result.exit_code == 0, result.output
    (row,) = ShardSet(tmp_path / "out")
    assert row.sample_id == "010703" and row.split == "val" and row.provenance["sequence_id"] == "0059"


def test_a_rotation_far_from_a_rotation_is_rejected_naming_the_file(tmp_path):
    fake.make_v2x_seq_spd(tmp_path / "src")
    path = tmp_path / "src" / "calib" / "virtuallidar_to_camera" / "010701.json"
    calib = json.loads(path.read_text())
    calib["rotation"] = (np.array(calib["rotation"]) * 2.0).tolist()
    path.write_text(json.dumps(calib))
    result = run("import", tmp_path / "src", tmp_path / "out", "-q")
    assert result.exit_code == 1
    (entry,) = [json.loads(line) for line in (tmp_path / "out" / "_rejected.jsonl").read_text().splitlines()]
    assert entry["item"] == "010701" and entry["where"] == str(path)
    assert "not close to a rotation" in entry["reason"]
    assert len(ShardSet(tmp_path / "out")) == 5


def test_dair_reader_still_demands_a_rotation(tmp_path):
    # the same folder read as DAIR-V2X-I: its scaled rotations are rejected, as DAIR's always were
    fake.make_v2x_seq_spd(tmp_path / "src")
    result = run("import", tmp_path / "src", tmp_path / "out", "-q", "--format", "dair-v2x-i")
    assert result.exit_code == 1
    reasons = [json.loads(line)["reason"] for line in (tmp_path / "out" / "_rejected.jsonl").read_text().splitlines()]
    assert len(reasons) == 6 and all("is not a rotation" in r for r in reasons)
