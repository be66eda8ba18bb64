"""Rows without objects go through every step (a teacher that found nothing, an empty road)."""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg
from sgv3d_data.imageio import decode_instance_mask
from sgv3d_data.shards.reader import ShardSet
from tests.shard_fixtures import write_shard_set

from .toy_world import CAM, toy_sample


def test_empty_rows_through_the_chain(tmp_path):
    runner = CliRunner()
    frames = write_shard_set(tmp_path / "frames", [toy_sample(f"e{i}", CAM, [], [], kind="unlabeled") for i in range(3)])
    preds = tmp_path / "preds"
    preds.mkdir()
    for i in range(3):
        (preds / f"e{i}.txt").write_text("")  # the teacher found nothing
    steps = [
        ["pseudo-label", frames, preds, tmp_path / "pseudo"],
        ["extract-bg", tmp_path / "pseudo", tmp_path / "bg"],
        ["segment", tmp_path / "pseudo", tmp_path / "masked", "--segmenter", "bgdiff", "--backgrounds", tmp_path / "bg"],
        ["rectify", tmp_path / "masked", tmp_path / "bg", tmp_path / "rect", "--include-own-camera"],
    ]
    for args in steps:
        res = runner.invoke(ssdg, [str(a) for a in args] + ["--quiet", "--json"])
        assert res.exit_code == 0, (args[0], res.output)
        assert json.loads(res.stdout)["rejected"] == 0
    # Compose plans only sources with objects: none here, so the camera has nothing to compose from.
    res = runner.invoke(ssdg, ["compose", str(tmp_path / "rect"), str(tmp_path / "bg"), str(tmp_path / "composed"),
                               "--images-per-background", "2", "--quiet", "--json"])
    assert res.exit_code == 1, res.output
    summary = json.loads(res.stdout)
    assert summary["sources_without_objects"] == 3 and summary["rows"] == 0 and summary["rejected"] == 1
    (reject,) = map(json.loads, (tmp_path / "composed" / "_rejected.jsonl").read_text().splitlines())
    assert "no usable rectified sources" in reject["reason"]
    assert all(np.array_equal(decode_instance_mask(s.instance_mask), np.zeros((CAM.height, CAM.width)))
               for s in ShardSet(tmp_path / "masked"))
