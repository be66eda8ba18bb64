"""``ssdg synth`` output: the KITTI-with-denorm layout reads back to the generator's truth."""
from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.geometry.ground import cam_from_ground_from_plane, plane_in_cam_from_cam_from_ground
from sgv3d_data.geometry.kitti_label import ground_boxes_from_kitti, parse_kitti_line
from sgv3d_data.imageio import decode_instance_mask
from sgv3d_data.jobs import OutputExistsError
from sgv3d_data.output_guard import UnsafeOutputError
from sgv3d_data.shards.reader import ShardSet
from sgv3d_data.synth import SynthConfig, generate

CONFIG = SynthConfig(scenes=2, heldout_scenes=1, frames=3, width=256, height=144, seed=5, image_format="png")


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    out = tmp_path_factory.mktemp("synth") / "world"
    summary = generate(out, CONFIG)
    return out, summary


def _digest(root):
    files = sorted(p for p in root.rglob("*") if p.is_file())
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def test_layout_and_splits(world):
    out, summary = world
    ids = [f"{i:06d}" for i in range(6)]
    for sub, suffix in (("image_2", ".png"), ("calib", ".txt"), ("denorm", ".txt"), ("label_2", ".txt")):
        assert sorted(p.name for p in (out / "training" / sub).iterdir()) == [i + suffix for i in ids]
    split = {name: (out / "ImageSets" / f"{name}.txt").read_text().split() for name in ("train", "unlabeled", "val")}
    assert split == {"train": ids[:3], "unlabeled": ids[3:5], "val": ids[5:]}
    assert json.loads((out / "camera_ids.json").read_text()) == {i: f"scene{int(i) // 3}" for i in ids}
    scenes = json.loads((out / "truth" / "scenes.json").read_text())
    assert scenes["frames"] == {i: f"scene{int(i) // 3}" for i in ids}
    assert [scenes["scenes"][s]["domain"] for s in ("scene0", "scene1")] == ["source", "target"]
    assert sorted(p.name for p in (out / "truth" / "background").iterdir()) == ["scene0.png", "scene1.png"]
    assert summary["rows"] == 6 and summary["objects"] > 0
    calib = (out / "training" / "calib" / "000000.txt").read_text()
    assert calib.startswith("P2: ") and len(calib.split()) == 13 and "\n" not in calib


def test_labels_read_back_to_the_generator_boxes(world):
    out, _ = world
    truth = json.loads((out / "truth" / "objects.json").read_text())
    scenes = json.loads((out / "truth" / "scenes.json").read_text())["scenes"]
    checked = 0
    for fid, record in truth.items():
        plane = np.array((out / "training" / "denorm" / f"{fid}.txt").read_text().split(), dtype=float)
        T = cam_from_ground_from_plane(plane)
        np.testing.assert_allclose(T, scenes[record["scene"]]["cam_from_ground"], atol=1e-9)
        np.testing.assert_allclose(plane, plane_in_cam_from_cam_from_ground(T), atol=1e-9)
        lines = (out / "training" / "label_2" / f"{fid}.txt").read_text().splitlines()
        labelled = sorted((o for o in record["objects"] if o["label_line"]), key=lambda o: o["label_line"])
        assert [o["label_line"] for o in labelled] == list(range(1, len(lines) + 1))
        mask = decode_instance_mask((out / "truth" / "instance_mask" / f"{fid}.png").read_bytes())
        for line, obj in zip(lines, labelled):
            lab = parse_kitti_line(line)
            assert lab.type == obj["category"]
            box = ground_boxes_from_kitti(np.array([lab.hwl_xyz_ry]), T)[0]
            np.testing.assert_allclose(box[:6], obj["box"][:6], atol=2e-5)
            assert abs((box[6] - obj["box"][6] + np.pi) % (2 * np.pi) - np.pi) < 1e-5
            vs, us = np.nonzero(mask == obj["label_line"])
            assert list(lab.box2d) == [us.min(), vs.min(), us.max(), vs.max()]
            checked += 1
    assert checked > 10


def test_same_arguments_give_identical_bytes(world, tmp_path):
    out, _ = world
    again, parallel = tmp_path / "again", tmp_path / "parallel"
    generate(again, CONFIG)
    generate(parallel, CONFIG, workers=2)
    assert _digest(again) == _digest(out) == _digest(parallel)


def test_refuses_existing_output_unless_overwrite(world, tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    small = SynthConfig(scenes=1, heldout_scenes=0, frames=1, width=64, height=48)
    with pytest.raises(OutputExistsError):
        generate(out, small)
    with pytest.raises(UnsafeOutputError):  # not written by sgv3d: --overwrite leaves it alone
        generate(out, small, overwrite=True)
    assert (out / "keep.txt").exists()
    (out / "keep.txt").unlink()
    generate(out, small, overwrite=True)  # an empty folder may be replaced
    generate(out, small, overwrite=True)  # and so may one sgv3d wrote
    assert (out / "ImageSets" / "train.txt").read_text() == "000000\n"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary leftovers


def test_import_reads_the_world_back(world, tmp_path):
    out, _ = world
    runner = CliRunner()
    result = runner.invoke(ssdg, ["import", str(out), str(tmp_path / "train"), "--split", "train",
                                  "--allow-empty-labels", "--quiet"])
    assert result.exit_code == 0, result.output
    truth = json.loads((out / "truth" / "objects.json").read_text())
    samples = list(ShardSet(tmp_path / "train"))
    assert sorted(s.sample_id for s in samples) == ["000000", "000001", "000002"]
    for s in samples:
        assert s.camera_id == "scene0"
        expect = sorted((o for o in truth[s.sample_id]["objects"] if o["label_line"]), key=lambda o: o["label_line"])
        assert s.objects.category == [o["category"] for o in expect]
        np.testing.assert_allclose(s.objects.boxes[:, :6], np.array([o["box"] for o in expect])[:, :6], atol=1e-4)


def test_command_line(tmp_path):
    runner = CliRunner()
    assert runner.invoke(ssdg, ["synth", "--help"]).exit_code == 0
    out = tmp_path / "cli"
    args = ["synth", str(out), "--scenes", "1", "--heldout-scenes", "0", "--frames", "2", "--size", "96x64",
            "--image-format", "jpeg", "--stopped-vehicle", "0.5"]
    result = runner.invoke(ssdg, args + ["--json"])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["rows"] == 2 and summary["splits"] == {"train": 2, "unlabeled": 0, "val": 0}
    assert sorted(p.suffix for p in (out / "training" / "image_2").iterdir()) == [".jpg", ".jpg"]
    assert runner.invoke(ssdg, args).exit_code == 2  # exists
    assert runner.invoke(ssdg, args + ["--overwrite", "--quiet"]).exit_code == 0
    bad = runner.invoke(ssdg, ["synth", str(tmp_path / "x"), "--size", "96by64"])
    assert bad.exit_code == 2 and "WIDTHxHEIGHT" in bad.output
    bad = runner.invoke(ssdg, ["synth", str(tmp_path / "y"), "--scenes", "2", "--heldout-scenes", "3"])
    assert bad.exit_code == 2
    bad = runner.invoke(ssdg, ["synth", str(tmp_path / "z"), "--size", "8000x6000"])
    assert bad.exit_code == 2 and "exceeds" in bad.output and not (tmp_path / "z").exists()


def test_jpeg_frames_are_deterministic_too(tmp_path):
    small = SynthConfig(scenes=1, heldout_scenes=0, frames=2, width=128, height=72, image_format="jpeg")
    generate(tmp_path / "a", small)
    generate(tmp_path / "b", small)
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")


def test_scene_records_match_the_written_calibration(world):
    out, _ = world
    scenes = json.loads((out / "truth" / "scenes.json").read_text())["scenes"]
    for name, record in scenes.items():
        fid = record["frames"][0]
        plane = np.array((out / "training" / "denorm" / f"{fid}.txt").read_text().split(), dtype=float)
        a, b, c, d = plane
        assert record["height"] == pytest.approx(d, abs=1e-8)
        assert record["pitch"] == pytest.approx(np.rad2deg(np.arcsin(-c)), abs=1e-6)
        assert record["roll"] == pytest.approx(np.rad2deg(np.arctan2(-a, -b)), abs=1e-6)
        assert record["image_size"] == [CONFIG.width, CONFIG.height]
        p2 = (out / "training" / "calib" / f"{fid}.txt").read_text().split()[1:]
        np.testing.assert_allclose(np.array(p2, dtype=float).reshape(3, 4)[:, :3], record["K"], atol=1e-6)
