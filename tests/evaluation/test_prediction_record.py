"""Prediction records: a run's per-frame predictions kept in one file score exactly as the
prediction folders they came from."""
from __future__ import annotations

import numpy as np
import pytest

from sgv3d_data.evaluation import load_frames
from sgv3d_data.evaluation.comparison import heterologous_results
from sgv3d_data.evaluation.inputs import EvalInputError
from sgv3d_data.evaluation.prediction_record import OBJECT_ARRAYS, load_prediction_record, save_prediction_record
from tests.evaluation.test_cli import write_kitti, write_shards


def test_a_record_round_trips_every_frame_and_scores_the_same(tmp_path):
    folders = {name: load_frames(write_kitti(tmp_path / name, predictions=True, shift=shift), predictions=True)
               for name, shift in (("a", 0.0), ("b", 0.7))}
    folders["a"]["000003"].names.clear()  # a frame without detections stays a frame
    for key in OBJECT_ARRAYS:
        setattr(folders["a"]["000003"], key, np.asarray(getattr(folders["a"]["000003"], key))[:0])
    save_prediction_record(tmp_path / "rec" / "seed0.npz", folders, {"seed": 0})
    loaded, info = load_prediction_record(tmp_path / "rec" / "seed0.npz")
    assert info == {"seed": 0, "methods": ["a", "b"]}
    for name, frames in folders.items():
        assert list(loaded[name]) == list(frames)
        for frame_id, frame in frames.items():
            got = loaded[name][frame_id]
            assert got.names == list(frame.names)
            for key in OBJECT_ARRAYS:
                np.testing.assert_allclose(getattr(got, key),  # stored in single precision
                                           np.asarray(getattr(frame, key)).reshape(getattr(got, key).shape),
                                           rtol=1e-6, atol=1e-6)
    gt = load_frames(write_shards(tmp_path / "val"), predictions=False)

    def scored(p):
        return heterologous_results(gt, baseline=[p["b"]], rounds=[[p["a"]]], homologous=[p["a"]], seeds=[0],
                                    settings={}, resamples=20)["baseline"]

    assert scored(loaded) == scored(folders)
    assert not list((tmp_path / "rec").glob(".*"))  # no temporary file left behind


def test_an_unreadable_record_names_its_file(tmp_path):
    path = tmp_path / "seed0.npz"
    path.write_bytes(b"not a zip")
    (tmp_path / "seed0.json").write_text('{"methods": ["a"]}')
    with pytest.raises(EvalInputError, match="seed0.npz"):
        load_prediction_record(path)
    with pytest.raises(EvalInputError, match="seed1.npz"):
        load_prediction_record(tmp_path / "seed1.npz")


def test_method_names_with_a_slash_are_refused(tmp_path):
    with pytest.raises(ValueError, match="must not contain"):
        save_prediction_record(tmp_path / "r.npz", {"a/b": {}}, {})
