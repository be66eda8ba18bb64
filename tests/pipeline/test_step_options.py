"""The pipeline commands through the shared runner: pieces, resume, refusal to overwrite."""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .test_rectify import BOXES, COLOURS, OTHER
from .toy_world import CAM, ToyCamera, toy_sample


def inputs(tmp_path):
    sources = write_shard_set(tmp_path / "src", [
        toy_sample(f"s{i}", CAM, BOXES[: 1 + i % 2], COLOURS[: 1 + i % 2], with_instance_mask=True) for i in range(5)])
    low = ToyCamera(**{**OTHER.__dict__, "height_m": 6.1})
    backgrounds = write_shard_set(tmp_path / "bg", [
        toy_sample("background@cam0", CAM, [], [], kind="background"),
        toy_sample("background@low", low, [], [], camera_id="low", kind="background")])
    return sources, backgrounds


def test_rectify_pieces_form_the_same_shard_set_as_one_run(tmp_path):
    sources, backgrounds = inputs(tmp_path)
    runner = CliRunner()
    whole = tmp_path / "whole"
    assert runner.invoke(ssdg, ["rectify", str(sources), str(backgrounds), str(whole), "--quiet"]).exit_code == 0
    pieces = tmp_path / "pieces"
    for index in (0, 1):
        res = runner.invoke(ssdg, ["rectify", str(sources), str(backgrounds), str(pieces), "--num-shards", "2",
                                   "--shard-index", str(index), "--quiet", "--json",
                                   "--include-own-camera"])
        assert res.exit_code == 0, res.output
    a = {s.sample_id: s for s in ShardSet(whole)}
    b = {s.sample_id: s for s in ShardSet(pieces)}
    assert sorted(a) == [f"s{i}@low" for i in range(5)]
    assert set(a) < set(b) and len(b) == 10  # --include-own-camera adds s*@cam0
    for sid, row in a.items():
        assert row.image == b[sid].image and np.allclose(row.objects.boxes, b[sid].objects.boxes)


def test_rerun_resumes_and_other_arguments_need_overwrite(tmp_path):
    sources, backgrounds = inputs(tmp_path)
    out = tmp_path / "out"
    runner = CliRunner()
    args = ["rectify", str(sources), str(backgrounds), str(out), "--height-mode", "shift", "--quiet", "--json"]
    assert runner.invoke(ssdg, args).exit_code == 0
    again = runner.invoke(ssdg, args)
    assert again.exit_code == 0 and json.loads(again.output)["chunks_resumed"] == 1
    other = runner.invoke(ssdg, args + ["--max-height-diff", "0.05"])
    assert other.exit_code == 2 and "--overwrite" in other.output
    forced = runner.invoke(ssdg, args + ["--max-height-diff", "0.05", "--overwrite"])
    assert forced.exit_code == 1 and "nothing produced" in forced.output  # every pair skipped for height
    assert json.loads(forced.stdout)["skipped_height"] == 5


def test_rectify_that_makes_no_pair_exits_1_and_says_why(tmp_path):
    sources, _ = inputs(tmp_path)
    own = write_shard_set(tmp_path / "own", [toy_sample("background@cam0", CAM, [], [], kind="background")])
    res = CliRunner().invoke(ssdg, ["rectify", str(sources), str(own), str(tmp_path / "out"), "--quiet"])
    assert res.exit_code == 1
    assert ("nothing produced: no (source, background camera) pair to rectify between source cameras cam0 and "
            "background cameras cam0: 5 pairs are a source's own camera (pass --include-own-camera") in res.stderr


def test_help_of_every_pipeline_command():
    runner = CliRunner()
    for name in ("extract-bg", "pseudo-label", "segment", "rectify", "compose"):
        res = runner.invoke(ssdg, [name, "--help"])
        assert res.exit_code == 0 and "--num-shards" in res.output and "--json" in res.output
