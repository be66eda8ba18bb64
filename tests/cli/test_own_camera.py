"""A user's own camera: `ssdg calibrate`, `ssdg import-video` and `sgv3d predict` on a video,
on videos written by cv2.VideoWriter from the synthetic world's new camera."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.sgv3d import sgv3d
from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards import ShardSet

FRAMES = 6


def run(group, *args):
    return CliRunner().invoke(group, [str(a) for a in args], catch_exceptions=False)


@pytest.fixture(scope="module")
def own(tmp_path_factory):
    """``{world, dir, truth}``: a tiny world and the new camera's mp4 + avi, points and focal."""
    root = tmp_path_factory.mktemp("own")
    res = run(ssdg, "synth", root / "world", "--scenes", 2, "--frames", FRAMES, "--size", "192x108",
              "--frame-interval", 2, "--quiet")
    assert res.exit_code == 0, res.output
    for fmt, extra in (("mp4", []), ("avi", ["--overwrite"])):
        res = run(ssdg, "synth-camera", root / "world", root / "own", "--format", fmt, *extra)
        assert res.exit_code == 0 and "6 frames" in res.output, res.output
    assert run(ssdg, "synth-camera", root / "world", root / "own").exit_code == 2  # exists, no --overwrite
    truth = json.loads((root / "world" / "truth" / "scenes.json").read_text())["scenes"]["scene1"]
    calib = root / "own" / "calib.json"
    np.testing.assert_allclose(np.loadtxt(root / "own" / "K.txt").reshape(3, 3), truth["K"], atol=1e-5)
    res = run(ssdg, "calibrate", root / "own" / "camera.mp4", root / "own" / "points.csv", calib, "--K",
              root / "own" / "K.txt")
    assert res.exit_code == 0, res.output
    return {"root": root, "dir": root / "own", "truth": truth, "calib": calib}


def test_calibrate_finds_the_true_camera_and_draws_the_grid(own):
    doc = json.loads(own["calib"].read_text())
    assert doc["camera_height"] == pytest.approx(own["truth"]["height"], abs=0.02)
    assert doc["pitch_deg"] == pytest.approx(own["truth"]["pitch"], abs=0.1)
    assert doc["roll_deg"] == pytest.approx(own["truth"]["roll"], abs=0.1)
    np.testing.assert_allclose(doc["cam_from_ground"], own["truth"]["cam_from_ground"], atol=5e-3)
    assert doc["image_size"] == [192, 108] and doc["rms_px"] < 0.2 and len(doc["points"]) == 8
    picture = cv2.imread(str(own["calib"].with_suffix(".png")))
    frame = cv2.VideoCapture(str(own["dir"] / "camera.avi")).read()[1]
    assert picture.shape == frame.shape and (np.abs(picture.astype(int) - frame).sum(axis=2) > 60).mean() > 0.01


def test_calibrate_with_the_focal_alone_is_near_the_truth(own, tmp_path):
    """Principal point at the centre, ~1 px from the truth in this 192x108 image: ~0.3 deg of pitch."""
    res = run(ssdg, "calibrate", own["dir"] / "camera.mp4", own["dir"] / "points.csv", tmp_path / "c.json",
              "--focal", (own["dir"] / "focal.txt").read_text().strip(), "--json")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["camera_height"] == pytest.approx(own["truth"]["height"], abs=0.05)
    assert doc["pitch_deg"] == pytest.approx(own["truth"]["pitch"], abs=0.5)
    assert doc["focal_fitted"] is False


def test_calibrate_without_the_focal_prints_the_points(own, tmp_path):
    res = run(ssdg, "calibrate", own["dir"] / "camera.avi", own["dir"] / "points.csv", tmp_path / "c.json")
    assert res.exit_code == 0, res.output
    assert "point 8 (line 9):" in res.output and "(fitted)" in res.output
    assert json.loads((tmp_path / "c.json").read_text())["focal_fitted"] is True
    again = run(ssdg, "calibrate", own["dir"] / "camera.avi", own["dir"] / "points.csv", tmp_path / "c.json")
    assert again.exit_code == 2 and "exists; pass --overwrite" in again.output


@pytest.mark.parametrize("edit, message", [
    (lambda lines: lines[:4], "need at least 4 control points, got 3"),
    (lambda lines: lines[:3] + ["500,50,1,1"] + lines[4:], "point 3 (line 4): pixel (500, 50) is off the 192x108"),
    (lambda lines: [lines[0]] + [f"{10 * k},{60 + k},{k},{2 * k}" for k in range(1, 6)], "lie on one line"),
])
def test_calibrate_refuses_bad_points_naming_them(own, tmp_path, edit, message):
    points = tmp_path / "p.csv"
    points.write_text("\n".join(edit((own["dir"] / "points.csv").read_text().splitlines())) + "\n")
    res = run(ssdg, "calibrate", own["dir"] / "camera.mp4", points, tmp_path / "c.json")
    assert res.exit_code == 2 and message in res.output, res.output
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize("video", ["camera.mp4", "camera.avi"])
def test_import_video_rows_carry_the_camera_and_the_frame_times(own, tmp_path, video):
    out = tmp_path / "shards"
    res = run(ssdg, "import-video", own["dir"] / video, out, "--calib", own["calib"], "--every", 4, "--quiet")
    assert res.exit_code == 0, res.output
    rows = list(ShardSet(out))
    assert [r.provenance["time_s"] for r in rows] == [0.0, 4.0, 8.0]  # frames 2 s apart
    assert [r.provenance["frame_index"] for r in rows] == [0, 2, 4]
    doc = json.loads(own["calib"].read_text())
    for row in rows:
        assert row.kind == "unlabeled" and (row.width, row.height) == (192, 108)
        np.testing.assert_allclose(row.K, doc["K"])
        np.testing.assert_allclose(row.cam_from_ground, doc["cam_from_ground"])
    assert rows[1].sample_id == "camera_000004000"
    again = run(ssdg, "import-video", own["dir"] / video, out, "--calib", own["calib"], "--every", 4, "--json")
    assert again.exit_code == 0 and json.loads(again.output)["chunks_resumed"] == 1


def test_import_video_from_a_frame_folder_spreads_max_frames(own, tmp_path):
    folder = tmp_path / "frames"
    folder.mkdir()
    capture = cv2.VideoCapture(str(own["dir"] / "camera.avi"))
    for k in range(FRAMES):
        cv2.imwrite(str(folder / f"f{k:03d}.png"), capture.read()[1])
    out = tmp_path / "shards"
    res = run(ssdg, "import-video", folder, out, "--calib", own["calib"], "--every", 0.5, "--fps", 2, "--max-frames",
              3, "--quiet")
    assert res.exit_code == 0, res.output
    rows = list(ShardSet(out))
    assert [r.provenance["frame_file"] for r in rows] == ["f000.png", "f002.png", "f005.png"]
    assert [r.provenance["time_s"] for r in rows] == [0.0, 1.0, 2.5]


def test_import_video_bad_inputs_exit_2_naming_the_file(own, tmp_path):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"not a video at all")
    empty = tmp_path / "empty.avi"
    writer = cv2.VideoWriter(str(empty), cv2.VideoWriter_fourcc(*"MJPG"), 5, (192, 108))
    writer.release()
    small = tmp_path / "small.avi"
    writer = cv2.VideoWriter(str(small), cv2.VideoWriter_fourcc(*"MJPG"), 5, (96, 54))
    for _ in range(3):
        writer.write(np.zeros((54, 96, 3), np.uint8))
    writer.release()
    bad_calib = tmp_path / "bad.json"
    bad_calib.write_text("{")
    cases = [(junk, own["calib"], "junk.mp4"), (empty, own["calib"], "empty.avi"),
             (small, own["calib"], "calibration is for 192x108 images"), (own["dir"] / "camera.mp4", bad_calib, "bad.json")]
    for video, calib, message in cases:
        res = run(ssdg, "import-video", video, tmp_path / f"out-{video.stem}", "--calib", calib, "--quiet")
        assert res.exit_code == 2 and message in res.output and "Traceback" not in res.output, res.output


def _frames_of(path: Path) -> int:
    capture = cv2.VideoCapture(str(path))
    count = 0
    while capture.read()[0]:
        count += 1
    return count


def test_predict_on_a_video_writes_labels_and_an_annotated_mp4(own, trained_tiny, tmp_path):
    out = tmp_path / "pred"
    res = run(sgv3d, "predict", trained_tiny.checkpoint, own["dir"] / "camera.mp4", out, "--calib", own["calib"],
              "--score-threshold", 0.0, "--quiet", "--json")
    assert res.exit_code == 0, res.output
    summary = json.loads(res.output)
    assert summary["items"] == FRAMES and summary["boxes"] > 0
    assert sorted(p.name for p in out.glob("*.txt"))[:2] == ["camera_000000000.txt", "camera_000002000.txt"]
    assert _frames_of(out / "predictions.mp4") == FRAMES
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    frame = cv2.VideoCapture(str(out / "predictions.mp4")).read()[1]
    original = cv2.VideoCapture(str(own["dir"] / "camera.mp4")).read()[1]
    inset = np.abs(frame[:40, -60:].astype(int) - original[:40, -60:]).mean()
    assert inset > 20  # the BEV inset covers the top-right corner


def test_predict_on_a_video_with_the_onnx_model(own, exported_tiny, tmp_path):
    path = exported_tiny[0]
    res = run(sgv3d, "predict", path, own["dir"] / "camera.avi", tmp_path / "pred", "--calib", own["calib"],
              "--max-frames", 2, "--video", tmp_path / "watch.mp4", "--quiet")
    assert res.exit_code == 0, res.output
    assert _frames_of(tmp_path / "watch.mp4") == 2 and len(list((tmp_path / "pred").glob("*.txt"))) == 2


def test_predict_on_a_video_needs_its_calibration(own, trained_tiny, tmp_path):
    res = run(sgv3d, "predict", trained_tiny.checkpoint, own["dir"] / "camera.mp4", tmp_path / "p")
    assert res.exit_code == 2 and "needs --calib" in res.output
    shutil.rmtree(tmp_path / "p", ignore_errors=True)


def test_an_interrupted_prediction_leaves_no_video(own, trained_tiny, tmp_path, monkeypatch):
    from sgv3d_cli import predict_video as module

    calls = []
    real = module.predict_image

    def stop_on_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(module, "predict_image", stop_on_the_third)
    config = module.VideoPredictConfig(model=str(trained_tiny.checkpoint), calib=str(own["calib"]))
    with pytest.raises(KeyboardInterrupt):
        module.predict_video(own["dir"] / "camera.mp4", tmp_path / "pred", config, progress=False)
    assert not (tmp_path / "pred" / "predictions.mp4").exists()
    assert not [p for p in (tmp_path / "pred").iterdir() if p.name.startswith(".")]
    monkeypatch.setattr(module, "predict_image", real)
    summary = module.predict_video(own["dir"] / "camera.mp4", tmp_path / "pred", config, progress=False)
    assert summary["items"] == FRAMES and _frames_of(tmp_path / "pred" / "predictions.mp4") == FRAMES
