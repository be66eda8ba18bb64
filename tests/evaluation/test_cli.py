"""``sgv3d eval`` through click's CliRunner, with KITTI directories and shard sets in tmp_path."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_data.evaluation import evaluate, frame_from_sample, load_frames
from sgv3d_data.geometry.ground import cam_from_ground_from_plane
from sgv3d_data.geometry.kitti_label import format_kitti_line, kitti_from_ground_boxes
from sgv3d_data.imageio import encode_rgb
from sgv3d_data.sample import Objects, Sample
from sgv3d_data.shards import ShardSet
from sgv3d_data.shards.manifest import build_manifest, write_manifest
from sgv3d_data.shards.schema import part_file_name
from sgv3d_data.shards.writer import write_part

N_FRAMES = 42
PITCH = np.deg2rad(12.0)
DENORM = np.array([0.0, -np.cos(PITCH), -np.sin(PITCH), 6.0])
K = np.array([[1000.0, 0, 960], [0, 1000.0, 540], [0, 0, 1]])


def ground_objects(i: int, shift: float = 0.0) -> Objects:
    """A car and a pedestrian per frame on the road (ground frame), with large 2D boxes.

    ``shift`` moves the car along x by ``shift * (i % 4)`` m (noisy predictions)."""
    boxes = np.array([[20.0 + i % 5 + shift * (i % 4), 2.0, 0.75, 4.2, 1.8, 1.5, 0.1],
                      [15.0, -3.0, 0.85, 0.6, 0.6, 1.7, 1.0]])
    return Objects(
        category=["car", "pedestrian"], source_category=["Car", "Pedestrian"], boxes=boxes,
        score=[0.9, 0.8], box2d=[[800, 500, 1000, 600], [1200, 450, 1240, 560]], truncated=[0.0, 0.0],
        occluded=[0, 1],
    )


def write_shards(path, *, shift: float = 0.0):
    cam_from_ground = cam_from_ground_from_plane(DENORM)
    image = encode_rgb(np.zeros((8, 8, 3), dtype=np.uint8), "png")
    samples = [
        Sample(sample_id=f"{i:06d}", camera_id="cam0", kind="labeled", image=image, image_format="png",
               width=1920, height=1080, K=K, cam_from_ground=cam_from_ground, objects=ground_objects(i, shift))
        for i in range(N_FRAMES)
    ]
    path.mkdir()
    record = write_part(path / part_file_name(0, 0), samples, created_by="test")
    write_manifest(path, build_manifest([record], command="test", arguments={}, rejected=0))
    return path


def write_kitti(root, *, predictions: bool, denorm: bool = True, shift: float = 0.0):
    """KITTI layout: root/label_2/<id>.txt (+ root/denorm/), or a flat dir for predictions."""
    labels = root if predictions else root / "label_2"
    labels.mkdir(parents=True)
    if denorm and not predictions:
        (root / "denorm").mkdir()
    cam_from_ground = cam_from_ground_from_plane(DENORM)
    for i in range(N_FRAMES):
        objs = ground_objects(i, shift)
        rows = kitti_from_ground_boxes(objs.boxes, cam_from_ground)
        lines = [
            format_kitti_line(objs.source_category[k], objs.truncated[k], objs.occluded[k], objs.box2d[k], rows[k],
                              score=objs.score[k] if predictions else None)
            for k in range(len(objs))
        ]
        (labels / f"{i:06d}.txt").write_text("\n".join(lines) + "\n")
        if denorm and not predictions:
            (root / "denorm" / f"{i:06d}.txt").write_text(" ".join(f"{v:.10f}" for v in DENORM))
    return root


def run(*args):
    result = CliRunner().invoke(sgv3d, ["eval", *map(str, args)])
    return result


@pytest.fixture
def kitti_pair(tmp_path):
    return write_kitti(tmp_path / "gt", predictions=False), write_kitti(tmp_path / "pred", predictions=True)


def test_kitti_dirs_json_layout_and_out_file(kitti_pair, tmp_path):
    gt, pred = kitti_pair
    out = tmp_path / "res" / "metrics.json"
    out.parent.mkdir()
    r = run("--gt", gt, "--pred", pred, "--json", "--out", out)
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["protocol"] == "dair-v2x-i" and data["frame"] == "camera"
    for metric in ("AP3D", "APBEV", "AP2D", "AOS"):
        assert set(data[metric]) == {"Car", "Pedestrian", "Cyclist"}
        assert set(data[metric]["Car"]) == {"strict", "loose"}
        assert set(data[metric]["Car"]["loose"]) == {"easy", "moderate", "hard"}
    assert data["AP3D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)
    assert data["num_gt"]["Car"] == {"easy": 42, "moderate": 42, "hard": 42}
    assert data["num_gt"]["Pedestrian"] == {"easy": 0, "moderate": 42, "hard": 42}
    assert data["thresholds"]["loose"]["AP3D"] == {"Car": 0.5, "Pedestrian": 0.25, "Cyclist": 0.25}
    assert json.loads(out.read_text()) == data
    table = run("--gt", gt, "--pred", pred)
    assert table.exit_code == 0 and "Pedestrian" in table.stdout and "100.00" in table.stdout


def test_missing_prediction_file_is_a_warning(kitti_pair):
    gt, pred = kitti_pair
    (pred / "000007.txt").unlink()
    r = run("--gt", gt, "--pred", pred, "--json")
    assert r.exit_code == 0
    assert "000007" in r.stderr and "without predictions" in r.stderr
    assert json.loads(r.stdout)["missing_predictions"] == ["000007"]


@pytest.mark.parametrize("line, problem", [
    ("Car 0 0 0 1 2 3", "expected 16"),
    ("Car 0 0 0 800 500 1000 600 1.5 1.8 4.2 1 6 20 0.1", "expected 16"),  # no score
    ("Car 0 0 0 800 500 1000 600 1.5 1.8 4.2 1 6 nan 0.1 0.9", "NaN"),
])
def test_malformed_predictions_exit_1_naming_the_file(kitti_pair, line, problem):
    gt, pred = kitti_pair
    with open(pred / "000003.txt", "a") as f:
        f.write(line + "\n")
    r = run("--gt", gt, "--pred", pred)
    assert r.exit_code == 1
    assert "000003.txt:3" in r.stderr and problem in r.stderr


def test_prediction_for_unknown_frame_exits_1(kitti_pair):
    gt, pred = kitti_pair
    (pred / "999999.txt").write_text("")
    r = run("--gt", gt, "--pred", pred)
    assert r.exit_code == 1 and "999999" in r.stderr and "not in the ground truth" in r.stderr


def test_usage_errors_exit_2(kitti_pair, tmp_path):
    gt, pred = kitti_pair
    assert run("--pred", pred).exit_code == 2
    assert run("--gt", gt, "--pred", pred, "--protocol", "kitti").exit_code == 2
    assert run("--gt", tmp_path / "nope", "--pred", pred).exit_code == 2
    bad_out = run("--gt", gt, "--pred", pred, "--out", tmp_path / "no" / "such" / "r.json")
    assert bad_out.exit_code == 2 and "--out" in bad_out.output


def test_ground_frame_needs_denorm(tmp_path):
    gt = write_kitti(tmp_path / "gt", predictions=False, denorm=False)
    pred = write_kitti(tmp_path / "pred", predictions=True)
    assert run("--gt", gt, "--pred", pred).exit_code == 0
    r = run("--gt", gt, "--pred", pred, "--frame", "ground")
    assert r.exit_code == 1 and "denorm" in r.stderr and "000000" in r.stderr


def _flat(result):
    return {(m, c, s, lv): result[m][c][s][lv] for m in ("AP3D", "APBEV", "AP2D", "AOS") for c in result[m]
            for s in result[m][c] for lv in result[m][c][s]}


def test_ground_frame_with_denorm_and_shard_sets_agree(tmp_path):
    gt = write_kitti(tmp_path / "gt", predictions=False)
    pred = write_kitti(tmp_path / "pred", predictions=True, shift=0.4)
    gt_shards, pred_shards = write_shards(tmp_path / "gt_s"), write_shards(tmp_path / "pred_s", shift=0.4)
    results = {}
    for name, (g, p) in {"kitti": (gt, pred), "shards": (gt_shards, pred_shards), "mixed": (gt, pred_shards)}.items():
        r = run("--gt", g, "--pred", p, "--frame", "ground", "--json")
        assert r.exit_code == 0, r.output
        results[name] = json.loads(r.stdout)
    for name in ("shards", "mixed"):
        assert _flat(results[name]) == pytest.approx(_flat(results["kitti"]), abs=1e-6)
    assert results["kitti"]["frame"] == "ground"
    assert 0 < results["kitti"]["AP3D"]["Car"]["strict"]["easy"] < 100
    assert results["kitti"]["AP2D"]["Car"]["strict"]["easy"] == pytest.approx(100.0)


def test_rope3d_protocol_on_shards(tmp_path):
    gt_shards, pred_shards = write_shards(tmp_path / "gt_s"), write_shards(tmp_path / "pred_s")
    r = run("--gt", gt_shards, "--pred", pred_shards, "--protocol", "rope3d", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["similarity"]["Car"]["pairs"] == N_FRAMES
    assert data["similarity"]["Car"]["S"] == pytest.approx(1.0)
    assert "UNCONFIRMED" in data["rope_score_definition"]["status"]
    text = run("--gt", gt_shards, "--pred", pred_shards, "--protocol", "rope3d")
    assert "ACS" in text.stdout and "Rope score" in text.stdout


def test_split_file_restricts_frames(kitti_pair, tmp_path):
    gt, pred = kitti_pair
    split = tmp_path / "val.txt"
    split.write_text("000001\n000002\n\n000005\n")
    r = run("--gt", gt, "--pred", pred, "--split", split, "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["num_frames"] == 3 and data["num_gt"]["Car"]["easy"] == 3 and data["split"] == str(split)
    split.write_text("000001\n123456\n")
    r = run("--gt", gt, "--pred", pred, "--split", split)
    assert r.exit_code == 1 and "val.txt" in r.stderr and "123456" in r.stderr


def test_in_memory_samples_give_the_shard_set_result(tmp_path):
    gt_dir, pred_dir = write_shards(tmp_path / "gt"), write_shards(tmp_path / "pred", shift=0.4)
    on_disk = evaluate(load_frames(gt_dir, predictions=False), load_frames(pred_dir, predictions=True))
    gt = {s.sample_id: frame_from_sample(s, predictions=False) for s in ShardSet(gt_dir)}
    pred = {s.sample_id: frame_from_sample(s, predictions=True) for s in ShardSet(pred_dir)}
    assert evaluate(gt, pred)["AP3D"] == on_disk["AP3D"]


def test_official_rules_and_bootstrap_are_stamped_in_the_json(tmp_path):
    gt = write_kitti(tmp_path / "gt", predictions=False)
    pred = write_kitti(tmp_path / "pred", predictions=True, shift=0.4)
    plain = json.loads(run("--gt", gt, "--pred", pred, "--json").stdout)
    assert plain["rules"]["name"] == "toolkit" and plain["bootstrap"] is None and "ci95" not in plain
    r = run("--gt", gt, "--pred", pred, "--rules", "official", "--bootstrap", 100, "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["rules"]["name"] == "official" and data["bootstrap"]["resamples"] == 100
    lo, hi = data["ci95"]["AP3D"]["Car"]["loose"]["moderate"]
    assert lo <= data["AP3D"]["Car"]["loose"]["moderate"] <= hi
    again = json.loads(run("--gt", gt, "--pred", pred, "--rules", "official", "--bootstrap", 100, "--json").stdout)
    assert again["ci95"] == data["ci95"]
    table = run("--gt", gt, "--pred", pred, "--bootstrap", 20)
    assert "rules toolkit" in table.stdout and "95 % bootstrap intervals" in table.stdout


def test_out_is_not_overwritten_without_overwrite(kitti_pair, tmp_path):
    gt, pred = kitti_pair
    out = tmp_path / "metrics.json"
    out.write_text("keep me\n")
    r = run("--gt", gt, "--pred", pred, "--out", out)
    assert r.exit_code == 2 and "--overwrite" in r.output and out.read_text() == "keep me\n"
    r = run("--gt", gt, "--pred", pred, "--out", out, "--overwrite")
    assert r.exit_code == 2 and "not a result of sgv3d eval" in r.output and out.read_text() == "keep me\n"
    out.unlink()
    assert run("--gt", gt, "--pred", pred, "--out", out).exit_code == 0
    r = run("--gt", gt, "--pred", pred, "--out", out, "--overwrite")  # its own result: replaced
    assert r.exit_code == 0 and json.loads(out.read_text())["num_frames"] == N_FRAMES
    assert run("--gt", gt, "--pred", pred, "--out", tmp_path).exit_code == 2  # a folder


def test_gt_at_a_kitti_dataset_root_finds_training_labels(tmp_path):
    write_kitti(tmp_path / "exported" / "training", predictions=False)  # the ssdg export-kitti layout
    pred = write_kitti(tmp_path / "pred", predictions=True)
    r = run("--gt", tmp_path / "exported", "--pred", pred, "--frame", "ground", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["num_gt"]["Car"]["easy"] == N_FRAMES  # denorm/ found beside training/label_2


def test_gt_without_labels_says_where_to_point(tmp_path):
    write_kitti(tmp_path / "rope" / "validation", predictions=False)
    pred = write_kitti(tmp_path / "pred", predictions=True)
    r = run("--gt", tmp_path / "rope", "--pred", pred)
    assert r.exit_code == 2 and f"point --gt at {tmp_path / 'rope' / 'validation'}" in r.stderr


def test_shard_set_without_manifest_exits_2(tmp_path):
    gt = write_shards(tmp_path / "gt_s")
    (gt / "_manifest.json").unlink()
    r = run("--gt", gt, "--pred", gt)
    assert r.exit_code == 2 and "manifest" in r.stderr and str(gt) in r.stderr


def test_roi_masks_with_kitti_calib_and_shard_sets(tmp_path):
    import cv2

    masks = tmp_path / "mask"
    masks.mkdir()
    image = np.zeros((1080, 1920, 3), dtype=np.uint8)
    image[:, :1100] = 255  # the car's centre (900, 550) is on it, the pedestrian's (1220, 505) is not
    cv2.imwrite(str(masks / "1000.000000_camera1_mask.jpg"), image)
    gt = write_kitti(tmp_path / "gt", predictions=False)
    pred = write_kitti(tmp_path / "pred", predictions=True)
    r = run("--gt", gt, "--pred", pred, "--roi-masks", masks)
    assert r.exit_code == 1 and "calib" in r.stderr  # KITTI GT needs calib/<frame>.txt for the camera
    (gt / "calib").mkdir()
    for i in range(N_FRAMES):
        (gt / "calib" / f"{i:06d}.txt").write_text("P2: 1000.000000 0 960 0 0 1000.000000 540 0 0 0 1 0\n")
    for g, p in ((gt, pred), (write_shards(tmp_path / "gt_s"), write_shards(tmp_path / "pred_s"))):
        r = run("--gt", g, "--pred", p, "--roi-masks", masks, "--json")
        assert r.exit_code == 0, r.output
        data = json.loads(r.stdout)
        assert data["num_gt"]["Pedestrian"]["hard"] == 0 and data["num_gt"]["Car"]["easy"] == N_FRAMES
        assert data["roi_filter"]["gt_dropped"] == N_FRAMES and data["roi_filter"]["pred_dropped"] == N_FRAMES
    other = tmp_path / "other"
    other.mkdir()
    cv2.imwrite(str(other / "2000_mask.jpg"), image)
    r = run("--gt", gt, "--pred", pred, "--roi-masks", other)
    assert r.exit_code == 1 and "no ROI mask for fx 1000.000000" in r.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    r = run("--gt", gt, "--pred", pred, "--roi-masks", empty)
    assert r.exit_code == 2 and "no mask images" in r.output
