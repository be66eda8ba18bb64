"""examples/own_camera.md runs end to end: its bash blocks, in order, on a tiny world.

Small on purpose (192x108 px, 6 frames per camera, one epoch, 4 composed images): it
proves that video -> calibration -> import-video -> selftrain -> annotated video still
runs as the page says, not how good the detector gets.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "examples" / "own_camera.md"
TINY = {"SIZE": "192x108", "FRAMES": "6", "EPOCHS": "1", "IMAGES": "4"}


def bash_blocks(page: Path) -> list[str]:
    """The page's ```bash blocks, in order."""
    return re.findall(r"^```bash\n(.*?)^```", page.read_text(), flags=re.S | re.M)


def test_the_page_runs_end_to_end(tmp_path):
    blocks = bash_blocks(PAGE)
    assert len(blocks) == 6
    script = "set -euo pipefail\n" + "\n".join(blocks)
    env = {**os.environ, **TINY, "OUT": str(tmp_path / "out"), "OMP_NUM_THREADS": "1",
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    res = subprocess.run(["bash", "-c", script], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    own = tmp_path / "out" / "own"
    calib = json.loads((own / "calib.json").read_text())
    truth = json.loads((tmp_path / "out" / "world" / "truth" / "scenes.json").read_text())["scenes"]["scene2"]
    assert abs(calib["camera_height"] - truth["height"]) < 0.05
    capture = cv2.VideoCapture(str(own / "predictions" / "predictions.mp4"))
    assert int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) == 6
    assert len(list((own / "predictions").glob("camera_*.txt"))) == 6
    assert "ssdg calibrate: height" in res.stdout and "no --val so no AP; last model:" in res.stdout
    assert not (tmp_path / "out" / "selftrain" / "ap_per_round.png").exists()
