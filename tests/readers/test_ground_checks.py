"""Bad calibration is caught at import: ground planes seen from below, boxes far from the
ground, and DAIR-V2X-I subsets too small for a tilted road-plane fit."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.ground import GroundPlaneError, check_camera_looks_down, ground_gap_m
from sgv3d_data.readers import ImportConfig, list_dataset, load_frame
from tests.readers import fake_datasets as fake
from tests.shard_fixtures import roadside_sample, write_shard_set


def run(*args):
    return CliRunner().invoke(ssdg, [str(a) for a in args])


def rejected(out):
    return [json.loads(line) for line in (out / "_rejected.jsonl").read_text().splitlines()]


def _plane(pitch_deg: float, height: float = 6.0):
    """Upward ground normal in C of a camera pitched ``pitch_deg`` down (negative: up), no roll."""
    p = np.deg2rad(pitch_deg)
    return [0.0, -np.cos(p), -np.sin(p), height]


def test_camera_must_look_down_on_its_ground():
    check_camera_looks_down(_plane(12.0))
    check_camera_looks_down(np.array(_plane(0.5)) * 3.0)  # any positive scale
    for plane in ([-v for v in _plane(12.0)[:3]] + [6.0],  # Rope3D denorm with its normal flipped
                  _plane(-5.0),                            # a camera looking up
                  _plane(0.0)):                            # level: the axis never meets the road
        with pytest.raises(GroundPlaneError, match="does not look down"):
            check_camera_looks_down(plane)


def test_ground_gap_is_the_median_bottom_distance():
    # bottoms at 0.0, 0.1 and 12.0 m: the median is 0.1
    boxes = [[10, 0, 0.75, 4, 2, 1.5, 0], [12, 1, 0.9, 4, 2, 1.6, 0], [20, 1, 12.8, 4, 2, 1.6, 0]]
    assert ground_gap_m(boxes) == pytest.approx(0.1)
    assert ground_gap_m(np.zeros((0, 7))) == 0.0


@pytest.fixture
def kitti(tmp_path):
    """A KITTI-with-denorm dataset whose boxes stand on their ground (export of shard fixtures)."""
    shards = write_shard_set(tmp_path / "s", [roadside_sample(f"f{i}") for i in range(3)])
    assert run("export-kitti", shards, tmp_path / "kitti", "-q").exit_code == 0
    return tmp_path / "kitti"


def test_a_flipped_denorm_is_rejected_naming_the_file(kitti, tmp_path):
    denorm = kitti / "training" / "denorm" / "f1.txt"
    a, b, c, d = map(float, denorm.read_text().split())
    denorm.write_text(f"{-a} {-b} {-c} {d}\n")
    result = run("import", kitti, tmp_path / "out", "-q")
    assert result.exit_code == 1
    (entry,) = rejected(tmp_path / "out")
    assert entry["where"] == str(denorm) and "does not look down" in entry["reason"]


def test_boxes_far_from_the_ground_warn_or_with_a_threshold_reject(kitti, tmp_path):
    denorm = kitti / "training" / "denorm" / "f2.txt"
    a, b, c, d = map(float, denorm.read_text().split())
    denorm.write_text(f"{a} {b} {c} {d + 3.0}\n")  # the road 3 m lower than where the boxes stand
    warned = run("import", kitti, tmp_path / "warned", "-q")
    assert warned.exit_code == 0
    assert "WARNING 1 frames have box bottoms more than 1.0 m" in warned.stderr and "f2 (3.0 m)" in warned.stderr
    strict = run("import", kitti, tmp_path / "strict", "-q", "--max-ground-gap", "1")
    assert strict.exit_code == 1 and "WARNING" not in strict.stderr
    (entry,) = rejected(tmp_path / "strict")
    assert entry["item"] == "f2" and f"3.00 m from the ground plane of {denorm}" in entry["reason"]


def test_unknown_class_names_its_line_and_a_missing_image_is_one_rejection(kitti, tmp_path):
    label = kitti / "training" / "label_2" / "f0.txt"
    lines = label.read_text().splitlines()
    label.write_text("\n".join([lines[0], "spaceship" + lines[1][lines[1].index(" "):], *lines[2:]]) + "\n")
    (kitti / "training" / "image_2" / "f1.png").unlink()
    result = run("import", kitti, tmp_path / "out", "-q", "--split", "train")
    assert result.exit_code == 1
    entries = {e["item"]: e for e in rejected(tmp_path / "out")}
    assert sorted(entries) == ["f0", "f1"]  # f1: its label without an image, once (not also "not in split")
    assert entries["f0"]["where"] == f"{label}:2" and "unknown category 'spaceship'" in entries["f0"]["reason"]


def test_small_dair_subset_fits_one_offset_and_gets_heights_within_10_cm(tmp_path):
    # 2 cameras x 4 frames, 2 boxes per frame: 8 box bottoms per camera (a tilted fit needs 10).
    # The road: 1.7 m below L's origin, 0.1 deg off L's x-y plane, bottoms +- 3 cm.
    tilt = np.deg2rad(0.1)
    plane_l = np.array([np.sin(tilt), 0.0, np.cos(tilt), 1.7])
    heights = (4.5, 6.0)
    fake.make_dair(tmp_path, n_frames=8, boxes_per_frame=2, heights_m=heights, plane_l=plane_l, noise_m=0.03)
    listing = list_dataset(tmp_path, ImportConfig())
    assert len({f.camera_id for f in listing.frames}) == 2
    offset_notes = [n for n in listing.notes if "too few for a tilted road-plane fit" in n]
    assert len(offset_notes) == 2 and all("8 box bottoms" in n for n in offset_notes)
    errors = []
    for i, ref in enumerate(listing.frames):
        sample = load_frame(ref, ImportConfig())
        assert sample.provenance["ground_plane"]["source"] == "offset"
        true_height = plane_l[:3] @ [0.0, 0.0, heights[i % 2]] + plane_l[3]  # camera at (0, 0, h) in L
        errors.append(abs(sample.camera_height - true_height))
    print("camera height errors (m):", np.round(errors, 3).tolist())
    assert max(errors) < 0.1, errors


def test_dair_with_fewer_than_three_boxes_still_falls_back_to_z0(tmp_path):
    fake.make_dair(tmp_path, n_frames=1, boxes_per_frame=2)
    listing = list_dataset(tmp_path, ImportConfig())
    assert any(n.startswith("WARNING") and "z = 0" in n for n in listing.notes)
