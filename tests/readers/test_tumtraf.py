"""TUMTraf Intersection (OpenLABEL): boxes, yaw and ground plane against the fixture's truth."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.cuboids import ground_boxes_from_cuboids
from sgv3d_data.readers import ImportConfig, detect_format, list_dataset, load_frame
from sgv3d_data.shards import ShardSet
from tests.readers import fake_roadside as fake


def run(*args):
    return CliRunner().invoke(ssdg, [str(a) for a in args])


def rejected(out):
    return {json.loads(line)["item"]: json.loads(line) for line in (out / "_rejected.jsonl").read_text().splitlines()}


def angle_deg(a, b):
    return np.degrees(np.abs((np.asarray(a) - np.asarray(b) + np.pi) % (2 * np.pi) - np.pi))


def assert_frames_match_truth(listing, truth):
    """Every listed frame's camera height, box centres (1 cm) and yaws (0.1 deg) equal the fixture's."""
    for ref in listing.frames:
        sample = load_frame(ref, ImportConfig())
        centres, yaw, height = fake.ground_truth(truth, ref.sample_id)
        assert sample.camera_height == pytest.approx(height, abs=0.01)
        np.testing.assert_allclose(sample.objects.boxes[:, :3], centres, atol=0.01)
        assert angle_deg(sample.objects.boxes[:, 6], yaw).max() < 0.1


@pytest.mark.parametrize("lidar_pose", ["child_from_parent", "parent_from_child"])
def test_positions_yaw_and_ground_plane_to_1cm_and_a_tenth_of_a_degree(tmp_path, lidar_pose):
    truth = fake.make_tumtraf(tmp_path, lidar_pose=lidar_pose)
    assert detect_format(tmp_path) == "tumtraf"
    listing = list_dataset(tmp_path, ImportConfig())
    # 3 label frames x 2 cameras, one image missing; the north LiDAR's copies are not read
    assert sorted(f.sample_id for f in listing.frames) == sorted(truth.camera_of)
    assert {f.split for f in listing.frames} == {"train"} and not listing.problems
    assert {f.camera_id for f in listing.frames} == set(fake.CAMERAS)
    assert any("ignored s110_lidar_ouster_north" in n for n in listing.notes)
    assert any(f"read as {lidar_pose.replace('_', ' ')}" in n for n in listing.notes)
    assert any("road plane fitted to 18/18 box bottoms" in n for n in listing.notes)
    for ref in listing.frames:
        sample = load_frame(ref, ImportConfig())
        centres, yaw, height = fake.ground_truth(truth, ref.sample_id)
        assert sample.camera_height == pytest.approx(height, abs=0.01)
        # the ground plane: G's +z written in C must be the road normal seen from this camera
        base_from_cam = truth.w_from_cam[ref.camera_id]
        normal_cam = base_from_cam[:3, :3].T @ truth.plane[:3]
        assert np.degrees(np.arccos(np.clip(sample.cam_from_ground[:3, 2] @ normal_cam, -1, 1))) < 0.1
        boxes = sample.objects.boxes
        assert len(boxes) == len(centres) and sample.provenance["objects_out_of_view"] == 1
        np.testing.assert_allclose(boxes[:, :3], centres, atol=0.01)
        np.testing.assert_allclose(boxes[:, 3:6], truth.sizes[ref.sample_id], atol=1e-6)
        assert angle_deg(boxes[:, 6], yaw).max() < 0.1
        assert sample.objects.source_category == ["CAR", "VAN", "TRUCK", "BUS", "TRAILER"]
        assert sample.objects.category == ["car", "van", "truck", "bus", "other"]
        assert sample.objects.occluded.tolist() == [0, 1, 2, 0, 1]
        assert sample.provenance["timestamp"] == pytest.approx(int(ref.sample_id.split("_")[0]) + 0.05)


@pytest.mark.parametrize("lidar_pose", ["child_from_parent", "parent_from_child"])
def test_with_few_boxes_the_road_is_level_in_s110_base_which_settles_the_lidar_pose(tmp_path, lidar_pose):
    # 1 frame, 2 boxes in view + 1 behind: 3 bottoms, too few to tilt a plane, so the road is taken
    # parallel to s110_base's x-y plane; only the right reading of the LiDAR's pose makes that level
    truth = fake.make_tumtraf(tmp_path, lidar_pose=lidar_pose, frames_per_split=1, boxes_per_frame=2,
                              north_copy=False, plane=[0.0, 0.0, 1.0, 0.8])
    listing = list_dataset(tmp_path, ImportConfig())
    assert any("only 3 box bottoms" in n for n in listing.notes)
    assert_frames_match_truth(listing, truth)


def test_without_a_lidar_pose_the_road_is_fitted_in_the_lidar_frame(tmp_path):
    truth = fake.make_tumtraf(tmp_path, north_copy=False)
    for path in truth.extra["label_files"]:
        _edit_label(path, lambda o: o["coordinate_systems"][fake.SOUTH_LIDAR].pop("pose_wrt_parent"))
    listing = list_dataset(tmp_path, ImportConfig())
    assert any("no pose to s110_base" in n for n in listing.notes)
    assert_frames_match_truth(listing, truth)


def test_the_quaternion_is_read_scalar_last():
    # a box turned 30 deg about the LiDAR's +z; read with qx as the scalar part (val[3:7] taken as
    # w, x, y, z, as the dev kit's KITTI converter does) the same numbers give a yaw of 180 deg
    q = fake.quaternion_xyzw([0, 0, 1], 30.0)
    box = ground_boxes_from_cuboids([[5.0, 1.0, 0.8, *q, 4.5, 1.8, 1.6]], np.eye(4))
    assert angle_deg(box[0, 6], np.deg2rad(30.0)) < 1e-6
    w, x, y, z = q  # the converter's reading, handed to a scalar-last reader as (x, y, z, w)
    scalar_first = ground_boxes_from_cuboids([[5.0, 1.0, 0.8, x, y, z, w, 4.5, 1.8, 1.6]], np.eye(4))
    assert angle_deg(scalar_first[0, 6], np.pi) < 1e-6


def test_import_command_keeps_one_row_per_image_and_val_split(tmp_path):
    fake.make_tumtraf(tmp_path / "src", splits=("train", "val"))
    result = run("import", tmp_path / "src", tmp_path / "out", "--json")
    assert result.exit_code == 0, result.output
    rows = list(ShardSet(tmp_path / "out"))
    assert len(rows) == 10 and {r.split for r in rows} == {"train", "val"}
    assert len({r.sample_id for r in rows}) == 10
    assert all(r.provenance["format"] == "tumtraf" and r.provenance["lidar"] == fake.SOUTH_LIDAR for r in rows)
    unlabeled = run("import", tmp_path / "src", tmp_path / "unlabeled", "--kind", "unlabeled", "--json")
    assert unlabeled.exit_code == 0, unlabeled.output
    again = {r.sample_id: r for r in ShardSet(tmp_path / "unlabeled")}
    assert all(len(again[r.sample_id].objects) == 0 and np.allclose(again[r.sample_id].cam_from_ground,
                                                                      r.cam_from_ground) for r in rows)


def _edit_label(path, change):
    data = json.loads(path.read_text())
    change(data["openlabel"])
    path.write_text(json.dumps(data))


def _first_object(openlabel):
    return next(iter(next(iter(openlabel["frames"].values()))["objects"].values()))["object_data"]


BAD_LABELS = {  # damage, reason, (rejected entries, rows lost)
    "not JSON": (lambda p: p.write_text("{oops"), "not valid JSON", (3, 2)),
    "full projection": (lambda p: _edit_label(p, lambda o: o["streams"][fake.CAMERAS[0]]["stream_properties"]
                                              ["intrinsics_pinhole"].update(camera_matrix_3x4=[[1, 0, 0, 5]] * 3)),
                        "non-zero 4th column", (1, 1)),  # only camera 1's stream
    "quaternion": (lambda p: _edit_label(p, lambda o: _first_object(o)["cuboid"]["val"].__setitem__(6, 3.0)),
                   "not unit length", (2, 2)),
    "unknown class": (lambda p: _edit_label(p, lambda o: _first_object(o).update(type="SPACESHIP")),
                      "unknown category 'SPACESHIP'", (2, 2)),
}


@pytest.mark.parametrize("problem", sorted(BAD_LABELS))
def test_bad_label_file_is_rejected_and_the_rest_imported(tmp_path, problem):
    truth = fake.make_tumtraf(tmp_path / "src")
    label = truth.extra["label_files"][0]
    damage, reason, (count, lost) = BAD_LABELS[problem]
    damage(label)
    result = run("import", tmp_path / "src", tmp_path / "out", "-q")
    assert result.exit_code == 1, result.output
    entries = rejected(tmp_path / "out")
    about_label = [e for e in entries.values() if e["where"].startswith(str(label))]
    assert about_label and all(reason in e["reason"] for e in about_label)
    # an unreadable label file leaves its two images without labels: they are listed, saying why
    others = [e for e in entries.values() if e not in about_label]
    assert all("1 of its label files could not be read" in e["reason"] for e in others)
    assert len(about_label) + len(others) == count
    assert len(ShardSet(tmp_path / "out")) == len(truth.camera_of) - lost


def test_a_folder_that_is_no_dataset_exits_2(tmp_path):
    (tmp_path / "empty").mkdir()
    result = run("import", tmp_path / "empty", tmp_path / "out", "--format", "tumtraf")
    assert result.exit_code == 2 and "TUMTraf layout" in result.output
