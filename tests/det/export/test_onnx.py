"""ONNX export and onnxruntime prediction against the PyTorch checkpoint (``sgv3d_det.export``)."""
import json
import sys

import numpy as np
import pytest

pytest.importorskip("onnxruntime", reason="the [onnx] extra is not installed")
pytest.importorskip("onnxscript", reason="the [onnx] extra is not installed")

from sgv3d_det.config import ImageSize  # noqa: E402
from sgv3d_det.data.shards import ShardReader  # noqa: E402
from sgv3d_det.export import onnx_export  # noqa: E402
from sgv3d_det.export.extra import OnnxUnavailable, onnxruntime  # noqa: E402
from sgv3d_det.export.graph import DetectorGraph  # noqa: E402
from sgv3d_det.export.onnx_detector import OnnxDetector, OnnxModelError  # noqa: E402
from sgv3d_det.export.onnx_export import (  # noqa: E402
    ExportCheckError, ExportSettingsError, compare_outputs, export_onnx, random_camera, random_inputs,
)
from sgv3d_det.model.detector import Detector  # noqa: E402
from sgv3d_det.model.lift import check_sees_ground  # noqa: E402

# Boxes of both paths must agree this well (the bar): metres, radians, score.
TOL_M, TOL_RAD, TOL_SCORE = 1e-3, 1e-3, 1e-3


@pytest.fixture(scope="module")
def exported(trained_tiny, exported_tiny):
    path, summary, _ = exported_tiny
    return Detector.from_checkpoint(trained_tiny.checkpoint, device="cpu"), summary, path


def test_export_report_and_metadata(exported):
    model, summary, path = exported
    assert path.is_file() and summary["bytes"] == path.stat().st_size and summary["image_size"] == "96x160"
    assert 0 < max(summary["max_abs_diff"].values()) < 1e-2  # passed the check; float32 kernels differ slightly
    meta = onnxruntime().InferenceSession(str(path)).get_modelmeta().custom_metadata_map
    assert json.loads(meta["sgv3d.classes"]) == list(model.classes)
    assert meta["sgv3d.image_size"] == "96x160"
    assert float(meta["sgv3d.score_threshold"]) == model.head.config.score_threshold
    assert json.loads(meta["sgv3d.export_check"])["max_abs_diff"] == summary["max_abs_diff"]


def test_onnx_settings_equal_the_checkpoint_s(exported):
    model, _, path = exported
    onnx_model = Detector.from_onnx(path)
    assert onnx_model.head_config == model.head.config and onnx_model.bev == model.bev
    assert onnx_model.input_hw == model.input_hw and onnx_model.classes == model.classes


def _matched(a, b):
    """Pair each box of ``a`` with the nearest same-class box of ``b`` (BEV centre)."""
    assert len(a.boxes) == len(b.boxes) > 0
    pairs = []
    for n in range(len(a.boxes)):
        same = [k for k in range(len(b.boxes)) if b.categories[k] == a.categories[n]]
        k = min(same, key=lambda k: np.linalg.norm(a.boxes[n, :2] - b.boxes[k, :2]))
        pairs.append((n, k))
    assert len({k for _, k in pairs}) == len(pairs)
    return pairs


def test_onnx_predictions_equal_checkpoint_on_two_cameras(exported, trained_tiny):
    model, summary, path = exported
    onnx_model = Detector.from_onnx(path, threads=1)
    reader = ShardReader([trained_tiny.shards])
    rows = [reader[n] for n in range(len(reader))]
    assert len({r.camera_id for r in rows}) == 2
    for row in rows:
        want = model.predict(row.image, row.K, row.cam_from_ground, score_threshold=0.0)
        # A threshold in the widest logit gap among the top 30 scores, far wider than the
        # export check's largest heatmap-logit difference: both paths keep the same boxes.
        logits = np.log(want.scores / (1 - want.scores))
        top = np.sort(logits)[::-1][:31]
        n = int(np.argmax(top[:-1] - top[1:]))
        assert top[n] - top[n + 1] > 10 * summary["max_abs_diff"]["heatmap"]
        threshold = float(1 / (1 + np.exp(-(top[n] + top[n + 1]) / 2)))
        want = model.predict(row.image, row.K, row.cam_from_ground, score_threshold=threshold)
        got = onnx_model.predict(row.image, row.K, row.cam_from_ground, score_threshold=threshold)
        for n, k in _matched(want, got):
            assert np.abs(want.boxes[n, :6] - got.boxes[k, :6]).max() < TOL_M, row.sample_id
            yaw = np.angle(np.exp(1j * (want.boxes[n, 6] - got.boxes[k, 6])))
            assert abs(yaw) < TOL_RAD and abs(want.scores[n] - got.scores[k]) < TOL_SCORE


def test_graph_takes_the_camera_as_input(exported):
    """Outputs follow K and cam_from_ground (the geometry is not baked into the file)."""
    _, _, path = exported
    onnx_model = OnnxDetector(path, threads=1)
    inputs = random_inputs(np.random.default_rng(5), ImageSize(96, 160), 2)
    inputs["image"][1] = inputs["image"][0]
    heat = onnx_model(**inputs).head["heatmap"]
    assert float((heat[0] - heat[1]).abs().max()) > 1e-2


def test_exported_size_refuses_another(exported):
    _, _, path = exported
    onnx_model = Detector.from_onnx(path)
    inputs = random_inputs(np.random.default_rng(0), ImageSize(128, 160), 1)
    with pytest.raises(OnnxModelError, match=r"exported for 96x160 \(HxW\) input images, got 128x160"):
        onnx_model(**inputs)
    # predict() takes any frame size: it resizes to the exported size like a checkpoint.
    K, T = random_camera(np.random.default_rng(1), ImageSize(200, 300))
    assert onnx_model.predict(np.zeros((200, 300, 3), np.uint8), K, T).boxes.shape[1] == 7


def test_compare_outputs_tolerance(exported):
    model, _, path = exported
    graph = DetectorGraph(model).eval()
    session = onnxruntime().InferenceSession(str(path))
    inputs = random_inputs(np.random.default_rng(2), ImageSize(96, 160), 1)
    diffs, ok = compare_outputs(graph, session, inputs, 1e-3, 1e-3)
    assert ok and set(diffs) == {"heatmap", "regression"}
    diffs, ok = compare_outputs(graph, session, inputs, 0.0, 0.0)
    assert not ok and max(diffs.values()) > 0  # float32 kernels differ in the last bits


def test_failed_check_writes_no_file(exported, tmp_path, monkeypatch):
    """A zero tolerance fails the real check (float32 kernels differ in the last bits)."""
    import onnx
    model, _, path = exported
    monkeypatch.setattr(onnx_export, "to_onnx_proto", lambda *args: onnx.load(str(path)))
    with pytest.raises(ExportCheckError, match="was not written"):
        export_onnx(model, tmp_path / "bad.onnx", tolerance=(0.0, 0.0))
    assert list(tmp_path.iterdir()) == []


def test_export_settings_are_checked(trained_tiny, tmp_path):
    model = Detector.from_checkpoint(trained_tiny.checkpoint, device="cpu")
    with pytest.raises(ExportSettingsError, match="multiples of 32"):
        export_onnx(model, tmp_path / "m.onnx", image_size=ImageSize(100, 160))
    with pytest.raises(ExportSettingsError, match="opset 18 or newer"):
        export_onnx(model, tmp_path / "m.onnx", opset=11)


def test_foreign_files_are_refused(tmp_path):
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(OnnxModelError, match="not a readable ONNX model"):
        Detector.from_onnx(bad)


def test_random_camera_is_a_roadside_camera():
    size = ImageSize(96, 160)
    for seed in range(5):
        K, T = random_camera(np.random.default_rng(seed), size)
        R = T[:3, :3]
        assert np.allclose(R @ R.T, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        centre = -R.T @ T[:3, 3]
        assert np.allclose(centre[:2], 0) and 4.0 <= centre[2] <= 9.0
        assert R[2] @ np.array([0.0, 0.0, 1.0]) < 0  # optical axis points down
        check_sees_ground(K, T, size.width, size.height)


def test_missing_extra_names_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "onnxruntime", None)
    with pytest.raises(OnnxUnavailable, match=r"pip install 'sgv3d\[onnx\]'"):
        onnxruntime()


def test_export_cli_refuses_existing_output_and_bad_size(trained_tiny, exported_tiny):
    from click.testing import CliRunner

    from sgv3d_cli.sgv3d import sgv3d
    path, _, _ = exported_tiny
    res = CliRunner().invoke(sgv3d, ["export-onnx", str(trained_tiny.checkpoint), str(path)])
    assert res.exit_code == 2 and "--overwrite" in res.output
    for size, message in (("100x160", "multiples of 32"), ("96-160", "HEIGHTxWIDTH")):
        res = CliRunner().invoke(sgv3d, ["export-onnx", str(trained_tiny.checkpoint), str(path), "--overwrite",
                                         "--image-size", size])
        assert res.exit_code == 2 and message in res.output


def test_export_without_the_extra_says_what_to_install(trained_tiny, tmp_path, monkeypatch):
    from click.testing import CliRunner

    from sgv3d_cli.sgv3d import sgv3d
    monkeypatch.setitem(sys.modules, "onnxscript", None)
    res = CliRunner().invoke(sgv3d, ["export-onnx", str(trained_tiny.checkpoint), str(tmp_path / "m.onnx")])
    assert res.exit_code == 2 and "'onnxscript'" in res.output and "pip install 'sgv3d[onnx]'" in res.output
    assert not (tmp_path / "m.onnx").exists()


def test_export_shows_its_stages(exported_tiny):
    from sgv3d_det.export.onnx_export import EXPORT_STAGES

    shown = [line for line in exported_tiny[2].splitlines() if line.startswith("sgv3d export-onnx: ")]
    assert shown == [f"sgv3d export-onnx: {stage} ..." for stage in EXPORT_STAGES]
