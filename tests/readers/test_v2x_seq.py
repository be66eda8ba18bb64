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


# Frame 010949 of the dataset's published example sequence (0058, camera 172_18_9_101): its
# virtuallidar_to_camera file, the sequence's cam_K, and its eight untruncated label objects.
EXAMPLE_ROTATION = [[-0.0018813691480436489, -1.001202227699611, 0.000960825428682549],
                    [-0.2160776094434079, -0.0024443739472460287, -0.80645253852952],
                    [0.9760613066228145, -0.0071593883047026095, -0.1808286238464312]]
EXAMPLE_TRANSLATION = [[-3.62205437666848], [5.386058205289697], [1.1705787874242386]]
EXAMPLE_K = [2175.553931, 0.0, 969.822873, 0.0, 2320.125728, 572.75404, 0.0, 0.0, 1.0]
EXAMPLE_OBJECTS = [  # type, 2d_box (xmin ymin xmax ymax), l w h, x y z, rotation
    ("Car", (255.775574, 266.273956, 433.865296, 325.49469), (4.425479, 1.83732, 1.325593),
     (61.779973, 13.878393, -0.800155), 1.5118052095235874),
    ("Car", (739.330017, 737.459045, 966.58667, 983.687927), (4.265879, 1.655924, 0.553672),
     (17.826724, -2.755211, -0.838495), -0.025218586925979142),
    ("Pedestrian", (560.825867, 220.466187, 584.428528, 269.559021), (0.730234, 0.481603, 1.60962),
     (79.248094, 10.562205, -0.819367), -1.542841155645564),
    ("Car", (1099.37085, 743.173035, 1334.390747, 994.714051), (4.218738, 1.521821, 0.627744),
     (17.903448, -5.676849, -0.952929), 0.0032144030787478223),
    ("Car", (714.826721, 194.831177, 755.823242, 238.806549), (4.336071, 1.646218, 1.511467),
     (97.256314, 6.538161, -1.06863), 0.06545420572788085),
    ("Bus", (1254.692871, 182.730774, 1629.923828, 317.12683100000004), (10.456533, 3.014304, 3.468634),
     (65.905419, -17.81783, 0.416446), 1.5969138996171732),
    ("Car", (814.636475, 262.099945, 987.1839600000001, 322.75091499999996), (4.898237, 1.947451, 1.405818),
     (63.052648, -1.774942, -0.778275), 1.5447069486925082),
    ("Car", (599.254211, 206.209595, 665.255127, 261.828339), (4.313785, 2.064236, 1.660677),
     (84.4052, 9.148882, -0.795623), 0.09995494681224404),
]


def test_published_example_frame_reprojects_its_labelled_2d_boxes(tmp_path):
    import cv2

    from tests.readers.fake_datasets import write
    write(tmp_path / "image" / "010949.jpg", cv2.imencode(".jpg", np.zeros((1080, 1920, 3), np.uint8))[1].tobytes())
    write(tmp_path / "calib" / "camera_intrinsic" / "010949.json", json.dumps({"cam_K": EXAMPLE_K}))
    write(tmp_path / "calib" / "virtuallidar_to_camera" / "010949.json",
          json.dumps({"rotation": EXAMPLE_ROTATION, "translation": EXAMPLE_TRANSLATION}))
    labels = [{"type": t, "track_id": f"{i:06d}", "truncated_state": 0, "occluded_state": 0,
               "2d_box": dict(zip(("xmin", "ymin", "xmax", "ymax"), box)),
               "3d_dimensions": dict(zip("lwh", lwh)), "3d_location": dict(zip("xyz", xyz)), "rotation": rot}
              for i, (t, box, lwh, xyz, rot) in enumerate(EXAMPLE_OBJECTS)]
    write(tmp_path / "label" / "camera" / "010949.json", json.dumps(labels))
    write(tmp_path / "data_info.json", json.dumps([{
        "image_path": "image/010949.jpg", "calib_camera_intrinsic_path": "calib/camera_intrinsic/010949.json",
        "calib_virtuallidar_to_camera_path": "calib/virtuallidar_to_camera/010949.json",
        "label_camera_std_path": "label/camera/010949.json", "intersection_loc": "yizhuang09",
        "camera_ip": "172_18_9_101", "sequence_id": "0058", "frame_id": "010949"}]))
    (ref,) = list_dataset(tmp_path, ImportConfig()).frames
    sample = load_frame(ref, ImportConfig())
    # project the imported ground-frame boxes with the imported camera (plain numpy)
    b = sample.objects.boxes
    signs = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])
    c, s = np.cos(b[:, 6]), np.sin(b[:, 6])
    local = signs[None] * b[:, None, 3:6]
    corners = np.stack([c[:, None] * local[..., 0] - s[:, None] * local[..., 1],
                        s[:, None] * local[..., 0] + c[:, None] * local[..., 1], local[..., 2]], -1) + b[:, None, :3]
    cam = corners @ sample.cam_from_ground[:3, :3].T + sample.cam_from_ground[:3, 3]
    uv = cam @ sample.K.T
    uv = uv[..., :2] / uv[..., 2:]
    projected = np.c_[uv[..., 0].min(1), uv[..., 1].min(1), uv[..., 0].max(1), uv[..., 1].max(1)]
    labelled = np.array([o[1] for o in EXAMPLE_OBJECTS])
    error = np.abs(projected - labelled)
    # for comparison, the stored 3x3 as it is: the label's corners in L through K [M | t]
    corners_l = np.array([signs * o[2] @ np.array([[np.cos(o[4]), np.sin(o[4]), 0], [-np.sin(o[4]), np.cos(o[4]), 0],
                                                     [0, 0, 1]]) + o[3] for o in EXAMPLE_OBJECTS])
    uv_m = (corners_l @ np.array(EXAMPLE_ROTATION).T + np.ravel(EXAMPLE_TRANSLATION)) @ sample.K.T
    uv_m = uv_m[..., :2] / uv_m[..., 2:]
    error_m = np.abs(np.c_[uv_m[..., 0].min(1), uv_m[..., 1].min(1), uv_m[..., 0].max(1), uv_m[..., 1].max(1)] - labelled)
    print("median |2D box edge error| (px, xmin ymin xmax ymax): imported", np.median(error, axis=0).round(1).tolist(),
          "stored 3x3", np.median(error_m, axis=0).round(1).tolist(), "camera height (m):", round(sample.camera_height, 2))
    assert np.median(error, axis=0).max() < 8.0 and np.median(error_m, axis=0).max() < 8.0
    assert 5.0 < sample.camera_height < 9.0 and sample.provenance["track_ids"] == [f"{i:06d}" for i in range(8)]
