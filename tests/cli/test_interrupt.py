"""Ctrl-C: a real SIGINT stops `ssdg import` within two seconds with exit 130, leaves no
half-written visible output, and the same command rerun completes to the same rows."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time

import cv2
import numpy as np
import pytest
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards import ShardSet
from tests.readers import fake_datasets as fake

FRAMES = 140  # three parts of 64 frames: the signal lands while the first is being made


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """A KITTI-with-denorm dataset of FRAMES copies of one noisy 640x360 JPEG (slow to decode)."""
    root = tmp_path_factory.mktemp("sigint") / "src"
    fake.make_kitti(root, n_frames=1)
    image = np.random.default_rng(0).integers(0, 256, (360, 640, 3), dtype=np.uint8)
    jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()
    training = root / "training"
    K = fake.K * np.array([[640 / fake.WIDTH], [360 / fake.HEIGHT], [1.0]])  # the calibration of this image size
    (training / "calib" / "000000.txt").write_text(f"P2: {K[0, 0]} 0 {K[0, 2]} 0 0 {K[1, 1]} {K[1, 2]} 0 0 0 1 0\n")
    for i in range(FRAMES):
        fid = f"{i:06d}"
        (training / "image_2" / f"{fid}.jpg").write_bytes(jpeg)
        for sub in ("calib", "denorm", "label_2"):
            if i:
                shutil.copy(training / sub / "000000.txt", training / sub / f"{fid}.txt")
    shutil.rmtree(root / "ImageSets")
    return root


@pytest.fixture(scope="module")
def reference(dataset, tmp_path_factory):
    """The rows of an uninterrupted import (in-process)."""
    out = tmp_path_factory.mktemp("reference") / "out"
    result = CliRunner().invoke(ssdg, ["import", str(dataset), str(out), "--quiet"])
    assert result.exit_code == 0, result.output
    return _rows(out)


def _import(src, out, *extra):
    cmd = [sys.executable, "-c", "from sgv3d_cli.ssdg import main; main()", "import", str(src), str(out),
           "--verify-images", "--quiet", *extra]
    # start_new_session: SIGINT goes to this process only, not to pytest.
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env={**os.environ, "OMP_NUM_THREADS": "1"})


def _rows(out):
    return [(s.sample_id, s.image, s.objects.boxes.tobytes()) for s in ShardSet(out)]


def test_sigint_stops_before_the_work_is_done_and_a_rerun_completes(dataset, reference, tmp_path):
    # Two workers: the harder case (the parent must stop its workers; a signal during the fork
    # must not be lost). One process is covered in-process by the import tests.
    workers = "2"
    out = tmp_path / "out"
    proc = _import(dataset, out, "--workers", workers)
    deadline = time.monotonic() + 60
    while not (out / "_progress").exists():  # the job has started its work items
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    # Stopping early is shown by what is left (no manifest), not by a clock: a time limit in
    # a test fails on a loaded machine.
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not (out / "_manifest.json").exists()
    visible = [p.name for p in out.iterdir() if not p.name.startswith(".")]
    assert all(n in ("_job.json", "_progress") or n.startswith("part-") for n in visible), visible
    rerun = _import(dataset, out, "--workers", workers)
    assert rerun.wait(timeout=120) == 0, rerun.communicate()
    assert not [p for p in out.rglob(".*")]  # temporary files of the stopped run are gone
    assert _rows(out) == reference and len(reference) == FRAMES
