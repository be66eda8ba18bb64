"""``ssdg export-kitti``: layout, file contents, refusals, and the round trip through ``ssdg import``."""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.kitti_label import ground_boxes_from_kitti, parse_kitti_line
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.shards.schema import MANIFEST_NAME
from tests.shard_fixtures import mixed_samples, roadside_sample, write_shard_set


def _export(tmp_path, samples, *extra):
    shards = write_shard_set(tmp_path / "s", samples)
    result = CliRunner().invoke(ssdg, ["export-kitti", str(shards), str(tmp_path / "k"), "-q", *extra])
    return result, tmp_path / "k"


def test_layout_and_file_contents(tmp_path):
    samples = mixed_samples()
    result, out = _export(tmp_path, samples)
    assert result.exit_code == 0, result.output
    assert "ssdg export-kitti: 5 rows from 5 items" in result.output
    training = out / "training"
    for s in samples:
        suffix = ".jpg" if s.image_format == "jpeg" else ".png"
        assert (training / "image_2" / f"{s.sample_id}{suffix}").read_bytes() == s.image  # not re-encoded
        calib = (training / "calib" / f"{s.sample_id}.txt").read_text().splitlines()
        assert calib[0].startswith("P2: ")
        P2 = np.array(calib[0].split()[1:], dtype=float).reshape(3, 4)
        np.testing.assert_allclose(P2[:, :3], s.K)
        np.testing.assert_array_equal(P2[:, 3], 0)
        velo = [line for line in calib if line.startswith("Tr_velo_to_cam:")][0]
        np.testing.assert_allclose(np.array(velo.split()[1:], dtype=float).reshape(3, 4), s.cam_from_ground[:3])
        # denorm: the ground plane in C; the ground foot (0, 0, 0)_G is on it, the camera d above it
        plane = np.array((training / "denorm" / f"{s.sample_id}.txt").read_text().split(), dtype=float)
        foot_c = s.cam_from_ground[:3, 3]
        assert abs(plane[:3] @ foot_c + plane[3]) < 1e-8 and abs(plane[3] - s.camera_height) < 1e-8
    assert (out / "ImageSets" / "all.txt").read_text().split() == [s.sample_id for s in samples]
    assert (out / "ImageSets" / "train.txt").read_text().split() == ["a000", "b000"]
    assert (out / "ImageSets" / "val.txt").read_text().split() == ["a001"]
    assert sorted(p.name for p in (out / "ImageSets").iterdir()) == ["all.txt", "train.txt", "val.txt"]
    assert json.loads((out / "camera_ids.json").read_text()) == {s.sample_id: s.camera_id for s in samples}
    assert (out / "_rejected.jsonl").read_text() == ""


def test_labels_parse_back_to_the_stored_boxes(tmp_path):
    sample = roadside_sample("r0", categories=("car", "truck", "pedestrian", "other", "trafficcone"),
                             source_categories=("Car", "truck", "pedestrian", "unknown_unmovable", "Traffic Cone"))
    result, out = _export(tmp_path, [sample])
    assert result.exit_code == 0, result.output
    lines = (out / "training" / "label_2" / "r0.txt").read_text().splitlines()
    labels = [parse_kitti_line(line) for line in lines]
    assert [lab.type for lab in labels] == ["car", "truck", "pedestrian", "unknown_unmovable", "trafficcone"]
    boxes = ground_boxes_from_kitti(np.array([lab.hwl_xyz_ry for lab in labels]), sample.cam_from_ground)
    np.testing.assert_allclose(boxes, sample.objects.boxes, atol=1e-4)
    np.testing.assert_allclose([lab.box2d for lab in labels], sample.objects.box2d, atol=1e-4)
    assert [lab.occluded for lab in labels] == sample.objects.occluded.tolist()
    np.testing.assert_allclose([lab.truncated for lab in labels], sample.objects.truncated, atol=1e-4)
    eval_text = (out / "training" / "label_eval" / "r0.txt").read_text()
    evaluated = [parse_kitti_line(line) for line in eval_text.splitlines()]
    assert [lab.type for lab in evaluated] == ["Car", "Car", "Pedestrian"]  # other and trafficcone dropped
    assert [lab.hwl_xyz_ry for lab in evaluated] == [lab.hwl_xyz_ry for lab in labels[:3]]


def test_refuses_existing_output_and_replaces_it_with_overwrite(tmp_path):
    result, out = _export(tmp_path, mixed_samples()[:1])
    assert result.exit_code == 0
    again = CliRunner().invoke(ssdg, ["export-kitti", str(tmp_path / "s"), str(out)])
    assert again.exit_code == 2 and "--overwrite" in again.output
    (out / "stale.txt").write_text("x")
    replaced = CliRunner().invoke(ssdg, ["export-kitti", str(tmp_path / "s"), str(out), "--overwrite", "--json"])
    assert replaced.exit_code == 0 and json.loads(replaced.output)["rows"] == 1
    assert not (out / "stale.txt").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_unexportable_samples_are_rejected_with_exit_1(tmp_path):
    samples = [roadside_sample("ok"), roadside_sample("ok"), roadside_sample("../evil")]
    result, out = _export(tmp_path, samples)
    assert result.exit_code == 1
    rejected = [json.loads(line) for line in (out / "_rejected.jsonl").read_text().splitlines()]
    assert [r["item"] for r in rejected] == ["ok", "../evil"]
    assert "duplicate sample id" in rejected[0]["reason"] and "file name" in rejected[1]["reason"]
    assert (out / "ImageSets" / "all.txt").read_text().split() == ["ok"]


def test_incomplete_shard_set_exits_2(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:1])
    (shards / MANIFEST_NAME).unlink()
    result = CliRunner().invoke(ssdg, ["export-kitti", str(shards), str(tmp_path / "k")])
    assert result.exit_code == 2 and "incomplete shard set" in result.output and not (tmp_path / "k").exists()


def test_import_of_export_reproduces_the_shard_set(tmp_path):
    samples = [s for s in mixed_samples() if s.kind == "labeled"] + [
        roadside_sample("c000", camera_id="cam2", split="val", categories=("bus", "motorcyclist"),
                        source_categories=("bus", "motorcyclist")),
    ]
    result, out = _export(tmp_path, samples)
    assert result.exit_code == 0, result.output
    back = CliRunner().invoke(ssdg, ["import", str(out), str(tmp_path / "back"), "--allow-empty-labels", "-q"])
    assert back.exit_code == 0, back.output
    imported = {s.sample_id: s for s in ShardSet(tmp_path / "back")}
    assert sorted(imported) == sorted(s.sample_id for s in samples)
    for x in samples:
        y = imported[x.sample_id]
        assert (y.camera_id, y.split, y.kind, y.image, y.image_format) == (x.camera_id, x.split, x.kind, x.image,
                                                                          x.image_format)
        assert (y.width, y.height) == (x.width, x.height)
        np.testing.assert_allclose(y.K, x.K, atol=1e-4)
        np.testing.assert_allclose(y.cam_from_ground, x.cam_from_ground, atol=1e-4)
        assert y.objects.category == x.objects.category
        for ys, xs, category in zip(y.objects.source_category, x.objects.source_category, x.objects.category):
            assert ys == (xs if xs == xs.lower() else category)  # lower-case (Rope3D) names survive
        np.testing.assert_allclose(y.objects.boxes, x.objects.boxes, atol=1e-4)
        np.testing.assert_allclose(y.objects.box2d, x.objects.box2d, atol=1e-4)
        np.testing.assert_allclose(y.objects.truncated, x.objects.truncated, atol=1e-4)
        np.testing.assert_array_equal(y.objects.occluded, x.objects.occluded)


def test_a_nan_2d_box_is_written_as_the_clipped_projection(tmp_path):
    sample = roadside_sample("n0", categories=("car", "car"))
    stored = sample.objects.box2d.copy()
    sample = sample.with_changes(objects=sample.objects.replace(box2d=np.r_[stored[:1], [[np.nan] * 4]]))
    result, out = _export(tmp_path, [sample])
    assert result.exit_code == 0, result.output
    labels = [parse_kitti_line(line) for line in (out / "training" / "label_2" / "n0.txt").read_text().splitlines()]
    np.testing.assert_allclose([lab.box2d for lab in labels], stored, atol=1e-4)  # fixture box2d = projection
