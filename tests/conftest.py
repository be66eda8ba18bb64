"""Fixtures shared across the test suite."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.geometry.ground import cam_from_ground_from_plane
from sgv3d_data.imageio import encode_rgb
from sgv3d_data.sample import Objects, Sample


def pitched_camera_plane(height_m: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """The ground plane (denorm) seen by a camera ``height_m`` up, pitched down, rolled right.

    Computed from first principles (independent of the code under test): the up vector
    of a level camera is -y; pitching down by p rotates it about +x, rolling about +z.
    """
    p, r = np.deg2rad(pitch_deg), np.deg2rad(roll_deg)
    rot_x = np.array([[1, 0, 0], [0, np.cos(p), -np.sin(p)], [0, np.sin(p), np.cos(p)]])
    rot_z = np.array([[np.cos(r), -np.sin(r), 0], [np.sin(r), np.cos(r), 0], [0, 0, 1]])
    up_cam = rot_z @ rot_x @ np.array([0.0, -1.0, 0.0])
    return np.concatenate([up_cam, [height_m]])


@pytest.fixture
def make_sample():
    """Factory for small valid samples: ``make_sample("id", camera_id="cam0", n_objects=2)``."""

    def factory(sample_id: str, camera_id: str = "cam0", n_objects: int = 1, kind: str = "labeled", size=(64, 48)):
        w, h = size
        rng = np.random.default_rng(abs(hash(sample_id)) % 2**32)
        image = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
        boxes = np.array([[10.0 + 3 * i, 1.0 - i, 0.75, 4.0, 1.8, 1.5, 0.1 * i] for i in range(n_objects)])
        objects = Objects(
            category=["car"] * n_objects,
            source_category=["Car"] * n_objects,
            boxes=boxes,
            score=np.ones(n_objects),
            box2d=np.tile([1.0, 2.0, 30.0, 20.0], (n_objects, 1)),
            truncated=np.zeros(n_objects),
            occluded=np.zeros(n_objects),
        )
        K = np.array([[50.0, 0, w / 2], [0, 50.0, h / 2], [0, 0, 1]])
        return Sample(
            sample_id=sample_id, camera_id=camera_id, kind=kind, image=encode_rgb(image), image_format="png",
            width=w, height=h, K=K, cam_from_ground=cam_from_ground_from_plane(pitched_camera_plane(6.0, 12.0)),
            objects=objects, split="train",
        )

    return factory


@pytest.fixture(scope="session")
def trained_tiny(tmp_path_factory):
    """A tiny detector trained for one epoch on frames of two cameras (``tests/det/trained.py``)."""
    from tests.det.trained import train_tiny
    return train_tiny(tmp_path_factory.mktemp("trained-tiny"))


@pytest.fixture(scope="session")
def exported_tiny(trained_tiny, tmp_path_factory):
    """``trained_tiny`` exported by ``sgv3d export-onnx --json``: ``(path, summary, stderr)``."""
    import json

    from click.testing import CliRunner

    pytest.importorskip("onnxruntime", reason="the [onnx] extra is not installed")
    pytest.importorskip("onnxscript", reason="the [onnx] extra is not installed")
    from sgv3d_cli.sgv3d import sgv3d
    path = tmp_path_factory.mktemp("onnx") / "tiny.onnx"
    res = CliRunner().invoke(sgv3d, ["export-onnx", str(trained_tiny.checkpoint), str(path), "--json"])
    assert res.exit_code == 0, res.output
    return path, json.loads(res.stdout), res.stderr
