"""bench/heterologous.py --records: each trained seed's predictions are kept, a later run
scores a recorded seed with the same settings without training it again (and exactly as it
scored when trained), and a record measured with other settings is refused, not mixed in."""
from __future__ import annotations

import json

import pytest

from sgv3d_data.evaluation import load_frames
from tests.evaluation.test_cli import write_kitti, write_shards


@pytest.fixture
def fake_training(tmp_path, heterologous, monkeypatch):
    """The benchmark with training replaced: seed s predicts the frames shifted by 0.2 s per method."""
    val = write_shards(tmp_path / "val")
    trained = []
    monkeypatch.setattr(heterologous, "world_of", lambda args: {"val": val})

    def run_jobs(argv, args, shards, seeds):
        trained.append(list(seeds))
        return [{"seed": seed} for seed in seeds]

    def measured_seed(args, shards, seed, part):
        methods = ["baseline", "round-0", "round-1", "homologous", *heterologous.CONTROLS]
        predictions = {m: load_frames(write_kitti(tmp_path / f"pred-{seed}-{m}", predictions=True,
                                                  shift=0.2 * (seed + k)), predictions=True)
                       for k, m in enumerate(methods)}
        return {"predictions": predictions, "diagnostics": {"seed": seed}, "steps_per_model": {"bsm": 64 * 60},
                "scores": part}

    monkeypatch.setattr(heterologous, "run_jobs", run_jobs)
    monkeypatch.setattr(heterologous, "measured_seed", measured_seed)
    monkeypatch.setattr(heterologous, "summary_over_seeds", lambda runs: {"runs": runs})
    monkeypatch.setattr(heterologous, "diagnostics_table", lambda summary: "")
    monkeypatch.setattr(heterologous, "write_figures", lambda *a: None)
    return trained


def _run(heterologous, tmp_path, *extra):
    out = tmp_path / "results.json"
    heterologous.main(["--out", str(tmp_path / "out"), "--records", str(tmp_path / "records"),
                       "--bootstrap", "20", "--json", str(out), *extra])
    return json.loads(out.read_text())


def test_a_recorded_seed_is_scored_without_training_it_again(tmp_path, heterologous, fake_training):
    first = _run(heterologous, tmp_path, "--seeds", "0")
    assert fake_training == [[0]] and (tmp_path / "records" / "seed0.npz").is_file()
    both = _run(heterologous, tmp_path, "--seeds", "0", "1")
    assert fake_training == [[0], [1]]  # seed 0 came from its record
    assert both["seeds_from_records"] == [0] and both["seeds"] == [0, 1]
    assert both["baseline"]["per_seed"][0] == first["baseline"]["per_seed"][0]
    assert both["diagnostics"]["per_seed"] == {"0": {"seed": 0}, "1": {"seed": 1}}
    again = _run(heterologous, tmp_path, "--seeds", "0", "1")
    assert fake_training == [[0], [1]] and again["seeds_from_records"] == [0, 1]
    assert again["baseline"] == both["baseline"] and again["differences"] == both["differences"]


def test_a_record_with_other_settings_is_refused(tmp_path, heterologous, fake_training, capsys):
    _run(heterologous, tmp_path, "--seeds", "0")
    with pytest.raises(SystemExit) as exit_info:
        _run(heterologous, tmp_path, "--seeds", "0", "--epochs", "9")
    assert exit_info.value.code == 2
    assert "seed0.npz was measured with other settings (epochs)" in capsys.readouterr().err
    assert fake_training == [[0]]
