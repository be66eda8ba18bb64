"""``ssdg inspect`` and sgv3d_data.summary."""
from __future__ import annotations

import json

from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards.schema import MANIFEST_NAME
from sgv3d_data.summary import format_summary, summarize_shard_set
from tests.shard_fixtures import mixed_samples, roadside_sample, write_shard_set


def test_summary_counts(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples(), command="ssdg synth OUT", rejected=2)
    s = summarize_shard_set(shards)
    assert s["rows"] == 5 and s["rejected"] == 2 and s["command"] == "ssdg synth OUT"
    assert s["schema_version"] == 1 and s["created_by"] == ["sgv3d 0.1.0: ssdg synth OUT"]
    assert s["rows_per_kind"] == {"labeled": 3, "pseudo": 1, "unlabeled": 1}
    assert s["rows_per_camera"] == {"cam0": 2, "cam1": 3}
    assert s["rows_per_split"] == {"(none)": 2, "train": 2, "val": 1}
    assert s["objects"] == {
        "total": 11,
        "per_category": {"car": 4, "van": 1, "truck": 2, "bus": 1, "pedestrian": 2, "cyclist": 1},
        "per_image_mean": 2.2,
        "per_image_max": 3,
    }
    assert s["masks"] == {"instance": 1, "valid": 1}
    assert s["image_sizes"] == {"320x180": 5}
    assert s["camera_height_m"]["cam1"] == {"min": 7.5, "max": 7.5, "mean": 7.5}


def test_terminal_summary_fits_80_columns(tmp_path):
    samples = [roadside_sample(f"id{k}", camera_id=f"camera-with-a-very-long-name-{k:03d}-" + "x" * 40)
               for k in range(3)]
    text = format_summary(summarize_shard_set(write_shard_set(tmp_path / "s", samples, command="c " * 60)))
    assert max(len(line) for line in text.splitlines()) <= 80
    assert "objects    9 (3.0 mean, 3 max per image)" in text


def test_inspect_command_text_and_json(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples())
    runner = CliRunner()
    text = runner.invoke(ssdg, ["inspect", str(shards)])
    assert text.exit_code == 0, text.output
    assert "kinds      labeled 3, pseudo 1, unlabeled 1" in text.output
    assert "masks      instance 1/5, valid 1/5" in text.output
    as_json = runner.invoke(ssdg, ["inspect", str(shards), "--json"])
    assert as_json.exit_code == 0
    assert json.loads(as_json.output) == summarize_shard_set(shards)


def test_inspect_refuses_an_incomplete_set_with_exit_2(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:2])
    (shards / MANIFEST_NAME).unlink()
    result = CliRunner().invoke(ssdg, ["inspect", str(shards)])
    assert result.exit_code == 2
    assert "incomplete shard set" in result.output
    missing = CliRunner().invoke(ssdg, ["inspect", str(tmp_path / "nothing")])
    assert missing.exit_code == 2


def test_inspect_says_what_a_folder_of_another_kind_is_and_what_to_run(tmp_path):
    from sgv3d_data.evaluation.inputs import PREDICT_JOB_DIR
    from sgv3d_data.jobs import JOB_FILE
    from sgv3d_data.synth import SynthConfig, generate
    from sgv3d_det.train.run_record import RUN_RECORD

    generate(tmp_path / "world", SynthConfig(scenes=1, heldout_scenes=0, frames=1, width=64, height=48))
    (tmp_path / "pred" / PREDICT_JOB_DIR).mkdir(parents=True)
    (tmp_path / "pred" / PREDICT_JOB_DIR / JOB_FILE).write_text('{"command": "sgv3d predict"}')
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / RUN_RECORD).write_text("{}")
    expected = {"world": "synthetic world written by ssdg synth", "pred": "KITTI prediction files",
                "run": "a training run of sgv3d train"}
    runs = {"world": "ssdg import", "pred": "sgv3d eval --gt GT --pred", "run": "sgv3d predict MODEL"}
    for name, what in expected.items():
        result = CliRunner().invoke(ssdg, ["inspect", str(tmp_path / name)])
        assert result.exit_code == 2, result.output
        assert what in result.output and runs[name] in result.output and "incomplete" not in result.output
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:2])
    (shards / MANIFEST_NAME).unlink()  # a shard job stopped before its manifest: said so, with its command
    result = CliRunner().invoke(ssdg, ["inspect", str(shards)])
    assert result.exit_code == 2 and "incomplete shard set" in result.output


def test_inspect_verify_says_that_the_check_passed(tmp_path):
    shards = write_shard_set(tmp_path / "s", mixed_samples()[:2])
    result = CliRunner().invoke(ssdg, ["inspect", str(shards), "--verify"])
    assert result.exit_code == 0 and "verified   every part's SHA-256 matches the manifest (1 part)" in result.output


def test_summary_line_says_1_row():
    from sgv3d_cli.options import summary_line

    line = summary_line({"command": "ssdg import", "rows": 1, "items": 1, "chunks_resumed": 1, "out": "o"})
    assert line == "ssdg import: 1 row from 1 item, 1 part resumed -> o"
