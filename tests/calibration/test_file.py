"""The calibration file: written and read back, and refused when it contradicts itself."""
from __future__ import annotations

import json

import numpy as np
import pytest

from sgv3d_data.calibration.file import CalibrationFileError, read_calibration, write_calibration
from sgv3d_data.calibration.fit import calibrate
from tests.calibration.test_fit import H, K_TRUE, W, points_of, truth_camera


def test_round_trip(tmp_path):
    camera = truth_camera()
    points = points_of(camera, 6)
    calib = calibrate(points, W, H, K=K_TRUE)
    write_calibration(tmp_path / "c.json", calib, points)
    back = read_calibration(tmp_path / "c.json").camera
    np.testing.assert_allclose(back.K, K_TRUE)
    np.testing.assert_allclose(back.cam_from_ground, camera.cam_from_ground, atol=1e-6)
    assert (back.width, back.height) == (W, H)
    doc = json.loads((tmp_path / "c.json").read_text())
    np.testing.assert_allclose(doc["denorm"][:3], np.array(camera.cam_from_ground)[:3, 2], atol=1e-6)
    assert doc["denorm"][3] == pytest.approx(6.0, abs=1e-5) and doc["points"][2]["name"] == "point 3"


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(denorm=[0.0, -1.0, 0.0, 5.0]), "denorm disagrees with cam_from_ground"),
    (lambda d: d.pop("K"), "missing field 'K'"),
    (lambda d: d.update(format="other"), "not a calibration file"),
    (lambda d: d.update(K=[[1.0, 0, 0], [0, -1.0, 0], [0, 0, 1]]), "non-positive focal"),
])
def test_refuses_a_broken_file_naming_it(tmp_path, edit, message):
    points = points_of(truth_camera(), 6)
    write_calibration(tmp_path / "c.json", calibrate(points, W, H, K=K_TRUE), points)
    doc = json.loads((tmp_path / "c.json").read_text())
    edit(doc)
    (tmp_path / "c.json").write_text(json.dumps(doc))
    with pytest.raises(CalibrationFileError, match=message) as info:
        read_calibration(tmp_path / "c.json")
    assert str(tmp_path / "c.json") in str(info.value)
