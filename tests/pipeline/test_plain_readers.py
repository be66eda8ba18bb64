"""Every command's output folder opens with plain pyarrow, no project code: nothing but shards where readers look."""
from __future__ import annotations

import json

import pyarrow.dataset as ds
from click.testing import CliRunner

from sgv3d_cli.ssdg import ssdg


def test_every_shard_set_opens_with_plain_pyarrow_dataset(tmp_path):
    runner = CliRunner()

    def run(*args):
        res = runner.invoke(ssdg, [str(a) for a in args] + ["--quiet", "--json"])
        assert res.exit_code == 0, (args[0], res.output)
        return json.loads(res.output)

    world = tmp_path / "world"
    run("synth", world, "--scenes", "2", "--frames", "6", "--size", "192x108", "--seed", "1")
    preds = tmp_path / "preds"
    preds.mkdir()
    for sid in (world / "ImageSets" / "unlabeled.txt").read_text().split():
        lines = (world / "training" / "label_2" / f"{sid}.txt").read_text().splitlines()
        (preds / f"{sid}.txt").write_text("".join(f"{line} 0.9\n" for line in lines))
    t = tmp_path
    steps = [  # (output, command line)
        (t / "labeled", ["import", world, t / "labeled", "--split", "train", "--allow-empty-labels"]),
        (t / "unlabeled", ["import", world, t / "unlabeled", "--split", "unlabeled", "--kind", "unlabeled"]),
        (t / "pseudo", ["pseudo-label", t / "unlabeled", preds, t / "pseudo"]),
        (t / "bg", ["extract-bg", t / "pseudo", t / "bg"]),
        (t / "bg-labeled", ["extract-bg", t / "labeled", t / "bg-labeled"]),
        (t / "masked", ["segment", t / "labeled", t / "masked", "--segmenter", "bgdiff",
                        "--backgrounds", t / "bg-labeled"]),
        (t / "rectified", ["rectify", t / "masked", t / "bg", t / "rectified", "--height-mode", "ray"]),
        (t / "composed", ["compose", t / "rectified", t / "bg", t / "composed", "--images-per-background", "2"]),
    ]
    for out, args in steps:
        summary = run(*args)
        table = ds.dataset(out, format="parquet").to_table(columns=["sample_id", "kind"])
        assert table.num_rows == summary["rows"] > 0, args[0]
    assert (t / "bg" / "_previews").is_dir()  # previews are there, where readers do not look
